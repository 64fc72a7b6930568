//! `per_sample.csv`: one row per split id with its status, reason and every
//! metric (column names are metric ids), written through polars.

use super::{Exporter, RunReport};
use crate::{Error, Result};
use polars::prelude::*;

/// The per-sample CSV exporter.
pub struct PerSampleCsv;

impl Exporter for PerSampleCsv {
    fn file_name(&self) -> &'static str {
        "per_sample.csv"
    }

    fn render(&self, runs: &[&RunReport]) -> Result<Vec<u8>> {
        let rows: Vec<&crate::eval::SampleResult> = runs.iter().flat_map(|r| r.results.iter()).collect();
        let err = |e: PolarsError| Error::Report { path: "per_sample.csv".into(), msg: e.to_string() };
        let mut cols: Vec<Column> = Vec::new();
        if runs.len() > 1 {
            let m: Vec<&str> = runs.iter().flat_map(|r| r.results.iter().map(|_| r.method.as_str())).collect();
            cols.push(Column::new("method".into(), m));
        }
        cols.push(Column::new("id".into(), rows.iter().map(|x| x.id.as_str()).collect::<Vec<_>>()));
        cols.push(Column::new("status".into(), rows.iter().map(|x| x.status.as_str()).collect::<Vec<_>>()));
        cols.push(Column::new("reason".into(), rows.iter().map(|x| x.reason.as_str()).collect::<Vec<_>>()));
        cols.push(Column::new("n_pred_points".into(), rows.iter().map(|x| x.n_pred_points.map(|n| n as u64)).collect::<Vec<_>>()));
        let metrics = &runs.first().map(|r| r.metrics.clone()).unwrap_or_default();
        for &m in metrics {
            let mut vals: Vec<Option<f64>> = Vec::with_capacity(rows.len());
            for r in runs {
                vals.extend(r.column(m));
            }
            cols.push(Column::new(m.id().into(), vals));
        }
        let dir = |f: fn(&crate::metrics::distances::DistanceSummary) -> f64| -> Vec<Option<f64>> {
            rows.iter().map(|x| x.distances.as_ref().map(f)).collect()
        };
        cols.push(Column::new("mean_sq_pred_to_gt_m2".into(), dir(|d| d.pred_to_gt.mean_sq_m2)));
        cols.push(Column::new("mean_sq_gt_to_pred_m2".into(), dir(|d| d.gt_to_pred.mean_sq_m2)));
        let mut df = DataFrame::new_infer_height(cols).map_err(err)?;
        let mut out = Vec::new();
        CsvWriter::new(&mut out).include_header(true).finish(&mut df).map_err(err)?;
        Ok(out)
    }
}
