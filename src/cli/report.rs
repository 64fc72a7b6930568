//! `hortbench report`: one table from finished runs (their `summary.json`)
//! and, with `--paper TABLE`, the rows the paper reports for that table
//! (`reports/paper/*.csv`), in Markdown or booktabs LaTeX, on stdout.

use crate::report::{paper, runs};
use crate::{Error, Result};
use clap::{Args, ValueEnum};
use std::path::PathBuf;

/// Arguments of `hortbench report`.
#[derive(Args, Debug)]
pub struct ReportArgs {
    /// Run folders (`<out>/<dataset>-<split>/<method>/`), folders of run
    /// folders (`<out>/<dataset>-<split>/`) or saved baselines.
    pub run_dirs: Vec<PathBuf>,
    /// Combine with the reported rows of this table of the paper (e.g.
    /// `tab2-dexycb`; the tables are listed in reports/paper/README.md).
    #[arg(long)]
    pub paper: Option<String>,
    /// Folder of the reported-rows files (with --paper).
    #[arg(long, default_value = "reports/paper", requires = "paper")]
    pub paper_dir: PathBuf,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Md)]
    pub format: Format,
    /// Also write the table to this file.
    #[arg(long, short)]
    pub out: Option<PathBuf>,
}

/// `--format`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// GitHub Markdown pipe table.
    Md,
    /// LaTeX tabular with booktabs rules.
    Tex,
}

/// Builds the table `hortbench report` prints.
pub fn build(a: &ReportArgs) -> Result<String> {
    if a.run_dirs.is_empty() && a.paper.is_none() {
        return Err(Error::Config("give run folders, --paper TABLE, or both".into()));
    }
    let mut measured = Vec::new();
    for d in &a.run_dirs {
        measured.extend(runs::find(d)?);
    }
    let reported = match &a.paper {
        Some(_) => paper::read_dir(&a.paper_dir)?,
        None => Vec::new(),
    };
    let table = paper::build(&measured, &reported, a.paper.as_deref(), &a.paper_dir)?;
    Ok(match a.format {
        Format::Md => table.markdown(),
        Format::Tex => table.latex(),
    })
}

/// Runs `hortbench report`.
pub fn report(a: ReportArgs) -> Result<i32> {
    let text = build(&a)?;
    if let Some(p) = &a.out {
        crate::error::write_file_atomic(p, text.as_bytes())?;
        eprintln!("wrote {}", p.display());
    }
    print!("{text}");
    Ok(0)
}
