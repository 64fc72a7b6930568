//! `summary.json`: counts and reduced metrics, with each metric's unit and
//! exact definition next to its numbers.

use super::{Exporter, RunReport};
use crate::Result;

/// The file name of the summary.
pub const SUMMARY_FILE: &str = "summary.json";

/// The summary exporter.
pub struct SummaryJson;

impl Exporter for SummaryJson {
    fn file_name(&self) -> &'static str {
        SUMMARY_FILE
    }

    fn render(&self, runs: &[&RunReport]) -> Result<Vec<u8>> {
        let summaries: Vec<_> = runs.iter().map(|r| r.summary()).collect();
        let v = if summaries.len() == 1 {
            serde_json::to_value(&summaries[0])
        } else {
            serde_json::to_value(&summaries)
        }
        .expect("summaries serialise");
        let mut text = serde_json::to_string_pretty(&v).expect("values serialise");
        text.push('\n');
        Ok(text.into_bytes())
    }
}
