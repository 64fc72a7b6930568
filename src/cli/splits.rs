//! `hortbench splits`: list the shipped split definitions, or verify that a
//! dataset root yields a split's expected ids (count and sha256 of the sorted ids).

use super::run::SplitArgs;
use crate::datasets::catalog::{split_spec, split_specs};
use crate::datasets::source::{detect, open};
use crate::Result;
use clap::{Args, Subcommand};

/// Arguments of `hortbench splits`.
#[derive(Args, Debug)]
pub struct SplitsArgs {
    /// What to do.
    #[command(subcommand)]
    pub action: SplitsAction,
}

/// The `splits` subcommands.
#[derive(Subcommand, Debug)]
pub enum SplitsAction {
    /// Print every shipped split definition (name, count, sha256, rule).
    List,
    /// Recompute a split's ids from a dataset root and compare them with its
    /// definition. Exit code 0: equal; 1: different; 2: error.
    Verify(SplitArgs),
}

/// Runs `hortbench splits`.
pub fn splits(a: SplitsArgs) -> Result<i32> {
    match a.action {
        SplitsAction::List => {
            for s in split_specs()? {
                println!("{}\t{} ids\tsha256 {}", s.name, s.expected_count, s.sha256_sorted_ids);
                println!("  rule: {}", s.rule);
                for u in &s.unconfirmed {
                    println!("  UNCONFIRMED: {u}");
                }
            }
            Ok(0)
        }
        SplitsAction::Verify(d) => {
            let src = d.source()?;
            let spec = split_spec(src.dataset, &src.split)?;
            let kind = detect(&src)?;
            let ds = open(&src)?;
            d.check_used(&src, kind, false, false)?;
            let count = ds.records.len();
            let ok = count == spec.expected_count && ds.split_hash == spec.sha256_sorted_ids;
            println!("split      {}", spec.name);
            println!("layout     {}", format!("{kind:?}").to_lowercase());
            println!("ids from   {}", ds.split_file.display());
            println!("count      {count} (expected {})", spec.expected_count);
            println!("sha256     {} (expected {})", ds.split_hash, spec.sha256_sorted_ids);
            println!("result     {}", if ok { "MATCH" } else { "MISMATCH" });
            if !ok {
                for u in &spec.unconfirmed {
                    eprintln!("note: {u}");
                }
            }
            Ok(if ok { 0 } else { 1 })
        }
    }
}
