//! `hortbench validate`: check another method's prediction folder against a
//! dataset split before any metric runs, and list the problems per class
//! with their ids (exit 0 clean, 1 problems found, 2 error). The source
//! arguments here are shared with `hortbench import`.

use super::run::SplitArgs;
use crate::datasets::Dataset;
use crate::predictors::import::{self, Format, Units, Validation};
use crate::{Error, Result};
use clap::Args;
use std::path::PathBuf;

/// Where the predictions come from, and the split they are checked against
/// (the dataset options are those of `run`).
#[derive(Args, Debug, Clone)]
pub struct SourceArgs {
    /// The layout of --from: `hort` (`<id>.json`), `gsdf`
    /// (`sdf_mesh/<id>_obj.ply` + `<id>_hand.ply`) or `generic`
    /// (`<id>.ply|obj|npy`, camera frame).
    #[arg(long, value_enum)]
    pub format: Format,
    /// The folder of predictions.
    #[arg(long)]
    pub from: PathBuf,
    /// The unit of the source coordinates; they are converted to metres.
    #[arg(long, value_enum, default_value_t = Units::M)]
    pub units: Units,
    /// The dataset split, as for `run`.
    #[command(flatten)]
    pub data: SplitArgs,
    /// Worker threads (default: one per core).
    #[arg(long, value_parser = super::run::parse_count)]
    pub threads: Option<usize>,
}

impl SourceArgs {
    /// Loads the split exactly as `run` does with the same dataset options.
    pub fn dataset(&self) -> Result<Dataset> {
        let l = super::run::load_dataset(&self.data)?;
        self.data.check_used(&l.source, l.kind, false, false)?;
        Ok(l.dataset)
    }

    /// Scans and validates the source; returns the dataset with the result.
    pub fn validate(&self) -> Result<(Dataset, Validation)> {
        let dataset = self.dataset()?;
        let scan = import::scan(self.format, &self.from)?;
        let pool = {
            let mut b = rayon::ThreadPoolBuilder::new();
            if let Some(t) = self.threads {
                b = b.num_threads(t);
            }
            b.build().map_err(|e| Error::Config(format!("thread pool: {e}")))?
        };
        eprintln!("checking {} prediction ids against {} split ids of {} on {} thread(s)", scan.entries.len(), dataset.records.len(), dataset.name, pool.current_num_threads());
        let v = pool.install(|| import::validate(scan, &dataset, self.units));
        Ok((dataset, v))
    }
}

/// Arguments of `hortbench validate`.
#[derive(Args, Debug)]
pub struct ValidateArgs {
    /// The source and the split.
    #[command(flatten)]
    pub source: SourceArgs,
}

/// Runs `hortbench validate`: the report on stdout; 0 clean, 1 problems.
pub fn validate(a: ValidateArgs) -> Result<i32> {
    let (_, v) = a.source.validate()?;
    print!("{}", v.render());
    Ok(if v.problems.is_empty() { 0 } else { 1 })
}
