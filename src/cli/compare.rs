//! `hortbench compare`: the regression gate. Compares finished runs with a
//! baseline (a folder, or a named baseline saved with `--save-baseline`),
//! prints the diff table and exits 1 when a metric got worse beyond its
//! tolerance, 0 otherwise, 2 on errors (runs on different data or protocol
//! included).

use crate::report::compare::{Tolerances, compare_all, render};
use crate::report::{baseline, runs};
use crate::{Error, Result};
use clap::Args;
use std::path::PathBuf;

/// Arguments of `hortbench compare`.
#[derive(Args, Debug)]
#[command(group = clap::ArgGroup::new("named").args(["baseline", "save_baseline"]).multiple(true))]
pub struct CompareArgs {
    /// The new runs: a run folder, a folder of run folders, or a saved baseline.
    pub new: PathBuf,
    /// The baseline runs (same forms as NEW); or use --baseline NAME.
    #[arg(value_name = "BASELINE")]
    pub baseline_dir: Option<PathBuf>,
    /// Compare with the named baseline `<baselines-dir>/NAME`.
    #[arg(long, value_name = "NAME", conflicts_with = "baseline_dir")]
    pub baseline: Option<String>,
    /// Save the new runs as the named baseline NAME (replacing an older one).
    #[arg(long, value_name = "NAME")]
    pub save_baseline: Option<String>,
    /// Folder of named baselines (with --baseline or --save-baseline).
    #[arg(long, default_value = baseline::DEFAULT_DIR, requires = "named")]
    pub baselines_dir: PathBuf,
    /// Absolute tolerances in each metric's unit, KEY=VALUE, comma-separated:
    /// fs5, fs10 (any fs<mm>), cd (chamfer_cm2), cd1e3, ce, cr, pd, iv, a
    /// metric id, or * for the others (default 0: any worsening fails).
    #[arg(long, value_delimiter = ',')]
    pub tol: Vec<String>,
    /// Skip the per-sample count (read from both per_sample.csv files).
    #[arg(long)]
    pub no_per_sample: bool,
}

/// Runs `hortbench compare`; returns 1 on a regression.
pub fn compare(a: CompareArgs) -> Result<i32> {
    let tol = Tolerances::parse(&a.tol)?;
    if let Some(n) = &a.save_baseline {
        baseline::validate_name(n)?;
    }
    let new = runs::find(&a.new)?;
    let base_dir = match (&a.baseline_dir, &a.baseline) {
        (Some(d), _) => Some(d.clone()),
        (None, Some(name)) => Some(baseline::existing(&a.baselines_dir, name)?),
        (None, None) => None,
    };
    let mut code = 0;
    match &base_dir {
        Some(dir) => {
            let base = runs::find(dir)?;
            let (diffs, notes) = compare_all(&new, &base, &tol, !a.no_per_sample)?;
            for n in &notes {
                eprintln!("note: {n}");
            }
            println!("Comparing {} (new) with {} (baseline).\n", a.new.display(), dir.display());
            print!("{}", render(&diffs));
            let bad: Vec<String> = diffs.iter().filter(|d| d.regressed()).map(|d| format!("{} on {} {}", d.key.2, d.key.0, d.key.1)).collect();
            let compared: usize = diffs.iter().map(|d| d.metrics.len()).sum();
            if bad.is_empty() {
                println!("No regression: {} method(s), {compared} metric(s) compared.", diffs.len());
            } else {
                println!("REGRESSION in {} of {} method(s): {}.", bad.len(), diffs.len(), bad.join("; "));
                code = 1;
            }
        }
        None if a.save_baseline.is_none() => {
            return Err(Error::Config("nothing to compare with: give BASELINE, --baseline NAME, or --save-baseline NAME to only save".into()));
        }
        None => {}
    }
    if let Some(name) = &a.save_baseline {
        let p = baseline::save(&a.baselines_dir, name, &new)?;
        eprintln!("saved baseline `{name}` ({} run(s)) in {}", new.len(), p.display());
    }
    Ok(code)
}
