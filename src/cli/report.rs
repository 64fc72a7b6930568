//! `hortbench report`: one table from finished runs (their `summary.json`)
//! and, with `--paper TABLE`, the rows the paper reports for that table
//! (`reports/paper/*.csv`), in the paper's layout for its eight tables
//! ([`crate::report::paper::LAYOUTS`]), in Markdown or booktabs LaTeX, on
//! stdout. With `--paper hand-noise`, sweep folders (`hortbench sweep`)
//! give the measured rows.

use crate::report::{paper, runs};
use crate::sweep::report::{is_sweep_dir, read_sweep};
use crate::{Error, Result};
use clap::{Args, ValueEnum};
use std::path::PathBuf;

/// Arguments of `hortbench report`.
#[derive(Args, Debug)]
pub struct ReportArgs {
    /// Run folders (`<out>/<dataset>-<split>/<method>/`), folders of run
    /// folders (`<out>/<dataset>-<split>/`), saved baselines, or (with
    /// `--paper hand-noise`) sweep folders.
    pub run_dirs: Vec<PathBuf>,
    /// Combine with the reported rows of this table of the paper: obman,
    /// ho3d-dexycb, mow, runtime, ablation-encoder, ablation-decoder,
    /// mesh-dexycb, hand-noise (reports/paper/README.md).
    #[arg(long)]
    pub paper: Option<String>,
    /// With --paper: the column group the measured rows fill, where the
    /// table has several (obman: pred-hand, gt-hand; ho3d-dexycb: ho3d,
    /// dexycb; mow: ft-obman, multi). Default: the group of the runs' dataset.
    #[arg(long, requires = "paper")]
    pub group: Option<String>,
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
    let mut sweeps = Vec::new();
    for d in &a.run_dirs {
        if is_sweep_dir(d) {
            sweeps.push(read_sweep(d)?);
        } else {
            measured.extend(runs::find(d)?);
        }
    }
    let reported = match &a.paper {
        Some(_) => paper::read_dir(&a.paper_dir)?,
        None => Vec::new(),
    };
    let req = paper::Request { table: a.paper.as_deref(), group: a.group.as_deref(), paper_dir: &a.paper_dir };
    let table = paper::build(&measured, &sweeps, &reported, req)?;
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
