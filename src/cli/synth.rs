//! `hortbench synth`: writes the synthetic benchmark to a folder (the same
//! files `run` generates in its cache), for inspection or for `--root`.

use crate::datasets::synth;
use crate::{Error, Result};
use clap::Args;
use std::path::PathBuf;

/// Arguments of `hortbench synth`.
#[derive(Args, Debug)]
pub struct SynthArgs {
    /// The folder to create (must not exist).
    #[arg(long)]
    pub out: PathBuf,
    /// Generator seed.
    #[arg(long, default_value_t = synth::DEFAULT_SEED)]
    pub seed: u64,
    /// Number of samples.
    #[arg(long, default_value_t = synth::DEFAULT_COUNT)]
    pub count: usize,
}

/// Runs `hortbench synth`.
pub fn synth(a: SynthArgs) -> Result<i32> {
    if a.out.exists() {
        return Err(Error::Config(format!("{} already exists", a.out.display())));
    }
    synth::generate(&a.out, a.seed, a.count)?;
    eprintln!("wrote {} synthetic samples to {}", a.count, a.out.display());
    Ok(0)
}
