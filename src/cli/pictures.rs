//! `hortbench pictures RUN_DIR`: PNG pictures of a run's best and worst
//! samples by one metric, an HTML index with their scores and SVG
//! histograms of the per-sample CD and F@5, written to `RUN_DIR/pictures/`.
//!
//! Inputs, all from the run folder: `run.toml` (method, dataset, split),
//! `per_sample.csv` (statuses and scores; the ranking and the tables) and
//! the clouds that `run --save-clouds` writes to `clouds/`: `<id>_pred.ply`
//! (the placed prediction), `<id>_gt.ply` (the GT surface samples) and
//! `<id>_hand.ply` (the GT hand mesh, or its vertices). Each predicted point
//! is coloured by its distance to the nearest GT sample, recomputed here with
//! the run's exact nearest-neighbour search. A chosen sample without saved
//! clouds gets a row without a picture, is counted and named on stderr.

use crate::geometry::nearest::CloudIndex;
use crate::geometry::vecmath::Vec3;
use crate::metrics::Metric;
use crate::render::scene::{self, HandGeometry, RenderOptions, Scene};
use crate::report::html::{self, IndexPage, PictureRow};
use crate::report::manifest;
use crate::report::svg::{Histogram, histogram_svg};
use crate::{Error, Result};
use clap::Args;
use polars::prelude::*;
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// Arguments of `hortbench pictures`.
#[derive(Args, Debug, Clone)]
pub struct PicturesArgs {
    /// A run folder written by `hortbench run --save-clouds`.
    pub run_dir: PathBuf,
    /// The metric id that ranks the samples; its direction decides best and worst.
    #[arg(long, default_value = "fscore_5mm")]
    pub metric: String,
    /// Pictures of the N best samples.
    #[arg(long, default_value_t = 5)]
    pub best: usize,
    /// Pictures of the N worst samples.
    #[arg(long, default_value_t = 5)]
    pub worst: usize,
    /// Views per picture: 1 front, 2 + side, 3 + top.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u8).range(1..=3))]
    pub views: u8,
    /// Width and height of each view (pixels).
    #[arg(long, default_value_t = 320, value_parser = clap::value_parser!(u32).range(64..=2048))]
    pub size: u32,
    /// The top of the error colour range (mm); larger errors are drawn red.
    #[arg(long, default_value_t = 10.0)]
    pub max_error_mm: f64,
    /// Output folder (default: `<RUN_DIR>/pictures`).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// `per_sample.csv` as text cells (empty cells are `None`).
#[derive(Clone, Debug)]
pub struct PerSampleTable {
    /// The file read.
    pub path: PathBuf,
    /// Column names, in file order.
    pub columns: Vec<String>,
    /// Rows of cells, one per column.
    pub rows: Vec<Vec<Option<String>>>,
}

impl PerSampleTable {
    /// Reads a per-sample CSV with every column as text (so ids keep their
    /// leading zeros); it must have `id` and `status` columns.
    pub fn read(path: &Path) -> Result<PerSampleTable> {
        if !path.is_file() {
            return Err(Error::io(path, std::io::Error::new(std::io::ErrorKind::NotFound, "per-sample table not found")));
        }
        let err = |e: PolarsError| Error::format(path, format!("CSV: {e}"));
        let df = CsvReadOptions::default()
            .with_has_header(true)
            .with_infer_schema_length(Some(0))
            .try_into_reader_with_file_path(Some(path.to_path_buf()))
            .map_err(err)?
            .finish()
            .map_err(err)?;
        let columns: Vec<String> = df.columns().iter().map(|c| c.name().to_string()).collect();
        let mut rows = vec![Vec::with_capacity(columns.len()); df.height()];
        for c in df.columns() {
            let s = c.str().map_err(err)?;
            for (i, v) in s.iter().enumerate() {
                rows[i].push(v.filter(|v| !v.is_empty()).map(str::to_string));
            }
        }
        let t = PerSampleTable { path: path.to_path_buf(), columns, rows };
        for need in ["id", "status"] {
            t.column(need)?;
        }
        for (i, _) in t.rows.iter().enumerate() {
            if t.cell(i, "id").is_none() {
                return Err(Error::field(path, format!("row {} column id", i + 1), "empty sample id"));
            }
        }
        Ok(t)
    }

    /// The position of a column.
    pub fn column(&self, name: &str) -> Result<usize> {
        self.columns.iter().position(|c| c == name).ok_or_else(|| Error::field(&self.path, name, "no such column"))
    }

    /// The text of a cell (`None` when empty or the column is absent).
    pub fn cell(&self, row: usize, name: &str) -> Option<&str> {
        let c = self.columns.iter().position(|c| c == name)?;
        self.rows[row][c].as_deref()
    }

    /// The sample id of a row.
    pub fn id(&self, row: usize) -> &str {
        self.cell(row, "id").unwrap_or("")
    }

    /// A numeric cell; an unparsable one is an error naming the file, the
    /// sample id and the column.
    pub fn number(&self, row: usize, name: &str) -> Result<Option<f64>> {
        match self.cell(row, name) {
            None => Ok(None),
            Some(s) => s.parse::<f64>().map(Some).map_err(|_| {
                Error::field(&self.path, format!("row {} (id {}) column {name}", row + 1, self.id(row)), format!("`{s}` is not a number"))
            }),
        }
    }
}

/// The rows to picture: the best `best` and the worst `worst` of the rows
/// with a finite value (`(row, value)`, in id order), best first in the
/// first list and worst first in the second; ties go to the earlier id.
pub fn rank(values: &[(usize, f64)], higher_is_better: bool, best: usize, worst: usize) -> (Vec<usize>, Vec<usize>) {
    let mut order: Vec<(usize, f64)> = values.to_vec();
    order.sort_by(|a, b| {
        let c = if higher_is_better { b.1.total_cmp(&a.1) } else { a.1.total_cmp(&b.1) };
        c.then(a.0.cmp(&b.0))
    });
    let best_rows = order.iter().take(best).map(|x| x.0).collect();
    let mut worst_order = order.clone();
    worst_order.sort_by(|a, b| {
        let c = if higher_is_better { a.1.total_cmp(&b.1) } else { b.1.total_cmp(&a.1) };
        c.then(a.0.cmp(&b.0))
    });
    (best_rows, worst_order.iter().take(worst).map(|x| x.0).collect())
}

fn as_f32(p: &[Vec3]) -> Vec<[f32; 3]> {
    p.iter().map(|q| [q[0] as f32, q[1] as f32, q[2] as f32]).collect()
}

/// What one picture came to.
struct Drawn {
    id: String,
    image: Option<String>,
    note: String,
    missing_clouds: bool,
}

/// Draws one sample's picture from the saved clouds into `out/<id>.png`.
fn draw(run_dir: &Path, out: &Path, id: &str, o: &RenderOptions) -> Result<Drawn> {
    let clouds = run_dir.join("clouds");
    let (pred_path, gt_path, hand_path) = (clouds.join(format!("{id}_pred.ply")), clouds.join(format!("{id}_gt.ply")), clouds.join(format!("{id}_hand.ply")));
    let missing: Vec<String> = [&pred_path, &gt_path].iter().filter(|p| !p.is_file()).map(|p| p.display().to_string()).collect();
    if !missing.is_empty() {
        return Ok(Drawn {
            id: id.into(),
            image: None,
            note: format!("no picture: {} missing (run with --save-clouds)", missing.join(", ")),
            missing_clouds: true,
        });
    }
    let pred: Vec<Vec3> = crate::formats::ply::read_points(&pred_path)?;
    let gt: Vec<Vec3> = crate::formats::ply::read_points(&gt_path)?;
    if gt.is_empty() {
        return Err(Error::format(&gt_path, format!("sample {id}: the GT cloud has no point")));
    }
    let mut notes = Vec::new();
    let hand_mesh = if hand_path.is_file() {
        let verts = crate::formats::ply::read_points(&hand_path)?;
        Some(match crate::formats::ply::read_mesh(&hand_path) {
            Ok(m) => m,
            Err(_) => crate::geometry::TriMesh { vertices: verts, faces: Vec::new() },
        })
    } else {
        notes.push("no hand file".to_string());
        None
    };
    let index = CloudIndex::build(as_f32(&gt));
    let errors: Vec<f64> = index.nearest_sq(&as_f32(&pred)).into_iter().map(|d2| d2.sqrt() * 1000.0).collect();
    let scene_ = Scene {
        gt: &gt,
        pred: &pred,
        pred_error_mm: &errors,
        hand: hand_mesh.as_ref().map(|m| HandGeometry { vertices: &m.vertices, faces: &m.faces }),
    };
    let r = scene::render(&scene_, o);
    if r.clipped_pred > 0 {
        notes.push(format!("{} of {} predicted points lie outside the frame", r.clipped_pred, pred.len()));
    }
    let file = format!("{id}.png");
    crate::error::write_file_atomic(&out.join(&file), &r.image.to_png()?)?;
    Ok(Drawn { id: id.into(), image: Some(file), note: notes.join("; "), missing_clouds: false })
}

/// What `pictures` wrote.
#[derive(Clone, Debug)]
pub struct PicturesOutcome {
    /// The index page.
    pub index: PathBuf,
    /// Pictures drawn.
    pub pictures: usize,
    /// Chosen samples without saved clouds (no picture).
    pub missing_clouds: Vec<String>,
    /// Histogram files written.
    pub histograms: Vec<PathBuf>,
}

/// Writes the pictures, histograms and index page of a run folder.
pub fn execute(a: &PicturesArgs) -> Result<PicturesOutcome> {
    let metric = Metric::parse(&a.metric)?;
    if !(a.max_error_mm.is_finite() && a.max_error_mm > 0.0) {
        return Err(Error::Config(format!("--max-error-mm must be a positive number of mm, not {}", a.max_error_mm)));
    }
    crate::report::runs::require_method_dir(&a.run_dir)?;
    let m = manifest::read(&a.run_dir.join("run.toml"))?;
    let table = PerSampleTable::read(&a.run_dir.join("per_sample.csv"))?;
    table.column(&metric.id())?;
    let out = a.out.clone().unwrap_or_else(|| a.run_dir.join("pictures"));
    std::fs::create_dir_all(&out).map_err(|e| Error::io(&out, e))?;

    // Statuses and the ranking.
    let mut counts = std::collections::BTreeMap::<String, usize>::new();
    let mut ranked = Vec::new();
    for i in 0..table.rows.len() {
        *counts.entry(table.cell(i, "status").unwrap_or("(empty)").to_string()).or_default() += 1;
        if table.cell(i, "status") == Some("ok")
            && let Some(v) = table.number(i, &metric.id())?
            && v.is_finite()
        {
            ranked.push((i, v));
        }
    }
    let (best, worst) = rank(&ranked, metric.higher_is_better(), a.best, a.worst);
    let mut chosen: Vec<usize> = best.iter().chain(&worst).copied().collect();
    chosen.sort_unstable();
    chosen.dedup();
    for &i in &chosen {
        crate::datasets::split::validate_id(table.id(i)).map_err(|msg| Error::field(&table.path, format!("row {} column id", i + 1), msg))?;
    }

    // Pictures (in parallel; each is a pure function of its files).
    let o = RenderOptions { views: scene::VIEWS[..a.views as usize].to_vec(), view_px: a.size, max_error_mm: a.max_error_mm, ..RenderOptions::default() };
    let drawn: Vec<Drawn> = chosen.par_iter().map(|&i| draw(&a.run_dir, &out, table.id(i), &o)).collect::<Result<_>>()?;
    let by_id = |id: &str| drawn.iter().find(|d| d.id == id);
    let missing_clouds: Vec<String> = drawn.iter().filter(|d| d.missing_clouds).map(|d| d.id.clone()).collect();

    // Histograms of CD and F@5 (and of the ranking metric if it is another).
    let mut hist_metrics = vec![Metric::ChamferCm2, Metric::FS5];
    if !hist_metrics.contains(&metric) {
        hist_metrics.push(metric);
    }
    let mut notes = Vec::new();
    let mut histograms = Vec::new();
    let mut hist_files = Vec::new();
    let scored = counts.get("ok").copied().unwrap_or(0);
    for hm in hist_metrics {
        if table.column(&hm.id()).is_err() {
            notes.push(format!("per_sample.csv has no {} column: no histogram of it.", hm.id()));
            continue;
        }
        let mut vals = Vec::new();
        for i in 0..table.rows.len() {
            if table.cell(i, "status") == Some("ok")
                && let Some(v) = table.number(i, &hm.id())?
            {
                vals.push(v);
            }
        }
        let h = Histogram::of(hm, &vals, 20);
        let file = format!("hist_{}.svg", hm.id());
        let title = format!("{} over {} scored samples", hm.label(), vals.len());
        crate::error::write_file_atomic(&out.join(&file), histogram_svg(&h, &title).as_bytes())?;
        histograms.push((file.clone(), title));
        hist_files.push(out.join(&file));
    }

    let status_text = counts.iter().map(|(s, n)| format!("{s} {n}")).collect::<Vec<_>>().join(", ");
    let mut page_notes = vec![
        format!("{} samples in per_sample.csv: {status_text}.", table.rows.len()),
        format!(
            "Ranked by {} ({} is better) over the {} scored samples with a value; {} samples without one are not ranked; ties go to the earlier id.",
            metric.label(),
            if metric.higher_is_better() { "higher" } else { "lower" },
            ranked.len(),
            table.rows.len() - ranked.len()
        ),
        format!(
            "Pictures: orthographic views in the camera frame (front = the camera's view along +z, side = from +x, top = from above), one scale for all views of a sample, \
             framed on the GT samples and the hand. Predicted points coloured by their distance to the nearest GT sample, 0 to {} mm (blue, cyan, green, yellow, red; \
             larger errors red); GT samples grey, darker further away; the hand skin-coloured at 55 % opacity where it is in front.",
            a.max_error_mm
        ),
    ];
    if scored == 0 {
        page_notes.push("No sample was scored: nothing to rank.".into());
    }
    if !missing_clouds.is_empty() {
        page_notes.push(format!("{} of the {} chosen samples have no saved clouds (run `hortbench run --save-clouds`): {}.", missing_clouds.len(), chosen.len(), missing_clouds.join(", ")));
    }
    page_notes.extend(notes);

    let mut columns: Vec<Metric> = table.columns.iter().filter_map(|c| Metric::parse(c).ok()).collect();
    columns.dedup();
    let row = |rank: usize, i: usize| -> Result<PictureRow> {
        let d = by_id(table.id(i));
        let values = columns.iter().map(|c| table.number(i, &c.id())).collect::<Result<Vec<_>>>()?;
        Ok(PictureRow {
            rank,
            id: table.id(i).to_string(),
            image: d.and_then(|d| d.image.clone()),
            note: d.map(|d| d.note.clone()).unwrap_or_default(),
            values,
            n_pred_points: table.number(i, "n_pred_points")?.map(|v| v as u64),
        })
    };
    let best_rows = best.iter().enumerate().map(|(k, &i)| row(k + 1, i)).collect::<Result<Vec<_>>>()?;
    let worst_rows = worst.iter().enumerate().map(|(k, &i)| row(k + 1, i)).collect::<Result<Vec<_>>>()?;
    let page = IndexPage {
        title: format!("{} on {} {}", m.method.name, m.dataset.name, m.dataset.split),
        notes: page_notes,
        histograms,
        columns,
        sections: vec![(format!("Best {} by {}", best_rows.len(), metric.label()), best_rows), (format!("Worst {} by {}", worst_rows.len(), metric.label()), worst_rows)],
    };
    let index = out.join("index.html");
    crate::error::write_file_atomic(&index, html::render(&page).as_bytes())?;
    Ok(PicturesOutcome { index, pictures: drawn.iter().filter(|d| d.image.is_some()).count(), missing_clouds, histograms: hist_files })
}

/// Runs `hortbench pictures` from the command line: exit 0, or 2 when no
/// chosen sample had saved clouds.
pub fn pictures(a: PicturesArgs) -> Result<i32> {
    let o = execute(&a)?;
    println!("{}", o.index.display());
    eprintln!("wrote {} pictures and {} histograms", o.pictures, o.histograms.len());
    for id in &o.missing_clouds {
        eprintln!("  {id}: no saved clouds (run `hortbench run --save-clouds`): no picture");
    }
    if o.pictures == 0 && !o.missing_clouds.is_empty() {
        eprintln!("error: none of the {} chosen samples has saved clouds in {}", o.missing_clouds.len(), a.run_dir.join("clouds").display());
        return Ok(2);
    }
    Ok(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranking_follows_the_metric_direction_and_breaks_ties_by_id() {
        let v = [(0, 0.5), (1, 0.9), (2, 0.1), (3, 0.9), (4, 0.3)];
        assert_eq!(rank(&v, true, 2, 2), (vec![1, 3], vec![2, 4]));
        assert_eq!(rank(&v, false, 2, 1), (vec![2, 4], vec![1]));
        assert_eq!(rank(&v, true, 10, 0), (vec![1, 3, 0, 4, 2], vec![]));
    }
}
