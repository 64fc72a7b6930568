//! Typed errors of the hortbench library.
//!
//! Every error names the file (and, where it applies, the sample id and the
//! field) it is about, so that a user can fix the input without reading code.
//! Only the binary turns them into a message ([`chain`]) and an exit code.

use std::path::{Path, PathBuf};

/// The result type of the library.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Everything that can go wrong outside a single sample's scoring.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// An operating-system error while reading or writing a file.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder concerned.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A file whose content does not follow its format.
    #[error("{}: {msg}", path.display())]
    Format {
        /// The file concerned.
        path: PathBuf,
        /// What is wrong, naming the field or line where possible.
        msg: String,
    },
    /// A field of a structured file (JSON, TOML) that is missing or malformed.
    #[error("{}: field `{field}`: {msg}", path.display())]
    Field {
        /// The file concerned.
        path: PathBuf,
        /// The field, as a path (`annotations[3].hand_palm`).
        field: String,
        /// What is wrong with it.
        msg: String,
    },
    /// An invalid combination of options or configuration values.
    #[error("configuration: {0}")]
    Config(String),
    /// A model failure (checkpoint keys, tensor library).
    #[error(transparent)]
    Model(#[from] crate::model::hort::ModelError),
    /// A failure of the table engine while writing a report.
    #[error("{}: writing report: {msg}", path.display())]
    Report {
        /// The report file concerned.
        path: PathBuf,
        /// The engine's message.
        msg: String,
    },
}

impl Error {
    /// An I/O error about `path`.
    pub fn io(path: impl AsRef<Path>, source: std::io::Error) -> Self {
        Error::Io { path: path.as_ref().to_path_buf(), source }
    }

    /// A format error about `path`.
    pub fn format(path: impl AsRef<Path>, msg: impl Into<String>) -> Self {
        Error::Format { path: path.as_ref().to_path_buf(), msg: msg.into() }
    }

    /// A field error about `field` of `path`.
    pub fn field(path: impl AsRef<Path>, field: impl Into<String>, msg: impl Into<String>) -> Self {
        Error::Field { path: path.as_ref().to_path_buf(), field: field.into(), msg: msg.into() }
    }
}

/// Reads a whole file, naming it in the error.
pub fn read_file(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|e| Error::io(path, e))
}

/// Writes a whole file through a temporary sibling and a rename, so that an
/// interrupted write never leaves a truncated file behind.
pub fn write_file_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    if let Some(dir) = path.parent()
        && !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        }
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    std::fs::write(&tmp, bytes).map_err(|e| Error::io(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e))
}

/// The message of an error and of its causes, each cause once: a cause
/// whose text the message already holds (an `Io` error prints its OS error)
/// is not repeated.
pub fn chain(e: &(dyn std::error::Error + 'static)) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        let t = s.to_string();
        if !text.contains(&t) {
            text.push_str(": ");
            text.push_str(&t);
        }
        source = s.source();
    }
    text
}
