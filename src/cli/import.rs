//! `hortbench import`: validate another method's predictions (as
//! `hortbench validate` does), then write the canonical prediction folder
//! that `hortbench run --predictions OUT` reads, with `import.toml` (format,
//! source, counts, problems). Invalid samples are carried as
//! `<id>.invalid` files holding the problem, so `run` reports them
//! `invalid` with that reason; none is dropped silently. Exit 0 clean, 1
//! when problems were found (the folder is still written), 2 on errors.

use super::validate::SourceArgs;
use crate::Result;
use crate::predictors::import::write_canonical;
use clap::Args;
use std::path::PathBuf;

/// Arguments of `hortbench import`.
#[derive(Args, Debug)]
pub struct ImportArgs {
    /// The source and the split.
    #[command(flatten)]
    pub source: SourceArgs,
    /// The canonical prediction folder to write (new or empty).
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs `hortbench import`.
pub fn import(a: ImportArgs) -> Result<i32> {
    // Checked before the (long) validation: nothing is overwritten.
    crate::report::run_dir::check_output_dir(&a.out, false, "--out")?;
    let (dataset, v) = a.source.validate()?;
    print!("{}", v.render());
    let m = write_canonical(&v, &dataset, &a.out)?;
    eprintln!("wrote {} ({} valid, {} problems; see {})", a.out.display(), v.valid(), m.problems.len(), crate::predictors::import::MANIFEST);
    Ok(if v.problems.is_empty() { 0 } else { 1 })
}
