//! The numbers a paper reports, kept as data (`reports/paper/*.csv`, one
//! row per printed table cell: table, method, dataset, setting, metric id,
//! value as printed, unit), and the table `hortbench report` builds from them
//! and from measured runs.
//!
//! A table with a built-in [`Layout`] (the eight tables of the HORT paper,
//! [`LAYOUTS`]) is printed in the paper's layout: one row per method and
//! setting, the setting's parts as columns (`palm`, `mesh`, `noise σ`, …),
//! the paper's column groups (predicted / GT hand, HO3D / DexYCB, …), and
//! measured rows (run folders, or sweep folders for `hand-noise`) added
//! below and marked `measured`. Any other table of the data is printed as
//! one row per (method, dataset and setting), one column per metric.
//!
//! Either way: the best value of each column in bold (direction from the
//! metric id; counts have none), ↑/↓ and units in the header, and every
//! converted cell under a note that says how (10⁻³ m² → cm² × 10, fraction
//! → % × 100: exact decimal shifts of the printed text).

use super::runs::StoredRun;
use crate::formats::csv_records;
use crate::metrics::Metric;
use crate::sweep::report::StoredSweep;
use crate::{Error, Result};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The header of a reported-rows file, in this order.
pub const COLUMNS: [&str; 9] = ["source", "table", "method", "dataset", "setting", "metric", "value", "unit", "note"];

/// What the paper prints where a number does not apply (kept, shown as printed).
pub const NOT_APPLICABLE: &str = "N/A";

/// One reported table cell.
#[derive(Clone, Debug, PartialEq)]
pub struct ReportedRow {
    /// The file it was read from.
    pub file: PathBuf,
    /// Its line there.
    pub line: usize,
    /// The table (e.g. `ho3d-dexycb`).
    pub table: String,
    /// The method, as the paper names it.
    pub method: String,
    /// The dataset (`obman`, `dexycb`, …).
    pub dataset: String,
    /// The setting within the table (`hand=gt`, `row=R1;mesh=yes`, …; may be empty).
    pub setting: String,
    /// The metric the value is stated in.
    pub metric: Metric,
    /// The value in the metric's unit; `None` for a cell printed `N/A`.
    pub value: Option<f64>,
    /// The value exactly as printed in the paper (`0.98`, `0.25k`, `N/A`).
    pub text: String,
    /// A remark on the cell (footnote, marker), free text.
    pub note: String,
}

/// Parses a cell as printed: a plain decimal (`0.98`, `-1.5`, `76`), one
/// with the suffix `k` (× 10³) or `M` (× 10⁶) as the paper prints counts
/// (`0.25k`, `366M`), or [`NOT_APPLICABLE`] (`None`). The suffix is applied
/// by moving the decimal point, so the value is exact.
pub fn parse_printed(text: &str) -> std::result::Result<Option<f64>, String> {
    if text == NOT_APPLICABLE {
        return Ok(None);
    }
    let mantissa = text.strip_suffix(['k', 'M']).unwrap_or(text);
    let digits = mantissa.strip_prefix(['-', '+']).unwrap_or(mantissa);
    let (int, frac) = digits.split_once('.').unwrap_or((digits, "0"));
    let plain = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    if !plain(int) || !plain(frac) {
        return Err(format!("`{text}` is not a number as printed (a decimal such as 0.98, optionally with k or M, or {NOT_APPLICABLE})"));
    }
    let v: f64 = expand_suffix(text).parse().map_err(|_| format!("`{text}` is not a number"))?;
    if !v.is_finite() {
        return Err(format!("`{text}` is not finite"));
    }
    Ok(Some(v))
}

/// A printed number with its `k` / `M` suffix applied by moving the decimal
/// point (`0.25k` → `250`); other text unchanged.
pub fn expand_suffix(text: &str) -> String {
    match (text.strip_suffix('k'), text.strip_suffix('M')) {
        (Some(m), _) => shift_decimal(m, 3),
        (_, Some(m)) => shift_decimal(m, 6),
        _ => text.to_string(),
    }
}

/// Reads one reported-rows file. Every error names the file, the line and the field.
pub fn read_file(path: &Path) -> Result<Vec<ReportedRow>> {
    let bytes = crate::error::read_file(path)?;
    let text = String::from_utf8(bytes).map_err(|_| Error::format(path, "not UTF-8"))?;
    let records = csv_records::parse(&text).map_err(|m| Error::format(path, m))?;
    let Some((header, body)) = records.split_first() else {
        return Err(Error::format(path, format!("empty file; the header is {}", COLUMNS.join(","))));
    };
    if header.fields != COLUMNS {
        return Err(Error::format(path, format!("line {}: the header must be {} (found {})", header.line, COLUMNS.join(","), header.fields.join(","))));
    }
    let mut out = Vec::new();
    let mut seen = BTreeSet::new();
    for r in body {
        let field = |name: &str, msg: String| Error::field(path, format!("line {}, {name}", r.line), msg);
        if r.fields.len() != COLUMNS.len() {
            return Err(Error::format(path, format!("line {}: {} fields, expected {}", r.line, r.fields.len(), COLUMNS.len())));
        }
        let f: Vec<&str> = r.fields.iter().map(|s| s.trim()).collect();
        if f[0] != "reported" {
            return Err(field("source", format!("`{}`: rows of this file are `reported` (numbers printed in a paper)", f[0])));
        }
        for (i, name) in [(1, "table"), (2, "method"), (3, "dataset")] {
            if f[i].is_empty() {
                return Err(field(name, "empty".into()));
            }
        }
        let metric = Metric::parse(f[5]).map_err(|e| field("metric", e.to_string()))?;
        let value = parse_printed(f[6]).map_err(|m| field("value", m))?;
        if f[7] != metric.unit() {
            return Err(field("unit", format!("`{}`, but {} is in `{}`", f[7], metric.id(), metric.unit())));
        }
        let key = (f[1].to_string(), f[2].to_string(), f[3].to_string(), f[4].to_string(), metric);
        if !seen.insert(key) {
            return Err(field("metric", format!("{} of {} ({} {}) in table {} is given twice", metric.id(), f[2], f[3], f[4], f[1])));
        }
        out.push(ReportedRow {
            file: path.to_path_buf(),
            line: r.line,
            table: f[1].into(),
            method: f[2].into(),
            dataset: f[3].into(),
            setting: f[4].into(),
            metric,
            value,
            text: f[6].into(),
            note: f[8].into(),
        });
    }
    Ok(out)
}

/// Reads every `*.csv` of `dir` (sorted by name).
pub fn read_dir(dir: &Path) -> Result<Vec<ReportedRow>> {
    let entries = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
    let mut files: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.extension().is_some_and(|x| x == "csv")).collect();
    files.sort();
    let mut rows = Vec::new();
    for f in files {
        rows.extend(read_file(&f)?);
    }
    Ok(rows)
}

/// The table names, in order of first appearance.
pub fn tables(rows: &[ReportedRow]) -> Vec<String> {
    let mut v: Vec<String> = Vec::new();
    for r in rows {
        if !v.contains(&r.table) {
            v.push(r.table.clone());
        }
    }
    v
}

/// The column a reported metric is shown in, and the exact decimal shift
/// that converts it: CD in 10⁻³ m² → cm² is × 10, Cr as a fraction → % is × 100.
pub fn display_metric(m: Metric) -> (Metric, usize) {
    match m {
        Metric::ChamferX1000M2 => (Metric::ChamferCm2, 1),
        Metric::ContactRatioFraction => (Metric::ContactRatioPct, 2),
        other => (other, 0),
    }
}

/// Multiplies a decimal number written as text by 10^`k` (k ≥ 0) by moving
/// its decimal point: exact, and it keeps the printed precision.
pub fn shift_decimal(text: &str, k: usize) -> String {
    let (sign, digits) = match text.strip_prefix('-') {
        Some(d) => ("-", d),
        None => ("", text.strip_prefix('+').unwrap_or(text)),
    };
    let (int, frac) = digits.split_once('.').unwrap_or((digits, ""));
    let mut frac: String = frac.to_string();
    while frac.len() < k {
        frac.push('0');
    }
    let (moved, rest) = frac.split_at(k);
    let int = format!("{int}{moved}");
    let int = int.trim_start_matches('0');
    let int = if int.is_empty() { "0" } else { int };
    if rest.is_empty() { format!("{sign}{int}") } else { format!("{sign}{int}.{rest}") }
}

/// A column group of a paper table: the cells of one dataset, or of one
/// setting value (`hand=gt`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Group {
    /// The name `--group` takes (`pred-hand`, `dexycb`, …).
    pub id: &'static str,
    /// The header over its columns (empty: a table without groups).
    pub header: &'static str,
    /// The dataset of its cells.
    pub dataset: &'static str,
    /// The setting part `(key, value)` that selects its cells, if any.
    pub setting: Option<(&'static str, &'static str)>,
}

/// The layout of one table of the paper.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Layout {
    /// The table id of the data and of `--paper`.
    pub id: &'static str,
    /// The paper's `\label` of the table.
    pub label: &'static str,
    /// What the table shows.
    pub caption: &'static str,
    /// The parts of the setting shown as columns, `(key, header)`, in order.
    pub keys: &'static [(&'static str, &'static str)],
    /// The column groups, left to right.
    pub groups: &'static [Group],
    /// The metric columns of each group, `(metric, printed in the paper)`;
    /// a column the paper does not have is shown only when a row has a value.
    pub metrics: &'static [(Metric, bool)],
    /// Notes under the table (Markdown; plain text, no LaTeX specials but `%`).
    pub notes: &'static [&'static str],
}

const fn single(dataset: &'static str) -> [Group; 1] {
    [Group { id: dataset, header: "", dataset, setting: None }]
}

const OBJECT: [(Metric, bool); 3] = [(Metric::FS5, true), (Metric::FS10, true), (Metric::ChamferCm2, true)];
const OBJECT_CONTACT: [(Metric, bool); 5] =
    [(Metric::FS5, true), (Metric::FS10, true), (Metric::ChamferCm2, true), (Metric::ContactRatioPct, true), (Metric::PenetrationDepthCm, true)];
const OBMAN: [Group; 1] = single("obman");
const DEXYCB: [Group; 1] = single("dexycb");

/// A100 note of the runtime table.
pub const RUNTIME_NOTE: &str = "reported rows: the paper's caption: \"Inference speed and GFLOPs are measured on an NVIDIA A100 GPU for hand-held object \
reconstruction including hand prediction\"; meshing is alpha shapes (Open3D) in the paper's text.";

/// The eight tables of the HORT paper (ICCV 2025, arXiv 2503.21313), in the paper's order.
pub const LAYOUTS: [Layout; 8] = [
    Layout {
        id: "obman",
        label: "tab:sota_obman",
        caption: "ObMan, with predicted and with ground-truth hands",
        keys: &[],
        groups: &[
            Group { id: "pred-hand", header: "predicted hand", dataset: "obman", setting: Some(("hand", "pred")) },
            Group { id: "gt-hand", header: "GT hand", dataset: "obman", setting: Some(("hand", "gt")) },
        ],
        metrics: &OBJECT,
        notes: &[],
    },
    Layout {
        id: "ho3d-dexycb",
        label: "tab:sota_ho3d_dexycb",
        caption: "HO3D and DexYCB",
        keys: &[],
        groups: &[
            Group { id: "ho3d", header: "HO3D", dataset: "ho3d", setting: None },
            Group { id: "dexycb", header: "DexYCB", dataset: "dexycb", setting: None },
        ],
        metrics: &OBJECT,
        notes: &["DexYCB hands: from a hand model trained on DexYCB (HOISDF's), as the paper states."],
    },
    Layout {
        id: "mow",
        label: "tab:sota_mow",
        caption: "MOW, two training settings",
        keys: &[],
        groups: &[
            Group { id: "ft-obman", header: "fine-tune from ObMan", dataset: "mow", setting: Some(("train", "ft-obman")) },
            Group { id: "multi", header: "multiple datasets", dataset: "mow", setting: Some(("train", "multi")) },
        ],
        metrics: &OBJECT,
        notes: &["fine-tune from ObMan: pre-trained on ObMan, fine-tuned on MOW; multiple datasets: trained jointly on DexYCB, HOI4D and MOW."],
    },
    Layout {
        id: "runtime",
        label: "tab:sota_runtime",
        caption: "runtime on ObMan",
        keys: &[],
        groups: &OBMAN,
        metrics: &[
            (Metric::OutputPoints, true),
            (Metric::MeshVertices, true),
            (Metric::Gflops1PerMac, true),
            (Metric::Gflops2PerMac, false),
            (Metric::Parameters, true),
            (Metric::FpsModel, true),
            (Metric::FpsMesh, true),
            (Metric::ChamferCm2, true),
        ],
        notes: &[
            RUNTIME_NOTE,
            "GFLOPs [10⁹, 1 per MAC] is the paper's GFLOPs column: its 0.25k for HORT (258 in its text) counts one multiply-add as one FLOP \
             and includes the hand estimator (HORT alone: 238.7 G multiply-adds). GFLOPs [10⁹, 2 per MAC] counts two FLOPs per multiply-add \
             (477.4 for HORT alone, as `hortbench model info` prints); the paper has no such column.",
            "#points: output points; #verts: mesh vertices; k = 10³, M = 10⁶ and N/A as printed in the paper.",
        ],
    },
    Layout {
        id: "ablation-encoder",
        label: "tab:ablation_encoder",
        caption: "encoder ablation on ObMan",
        keys: &[("row", "Row"), ("palm", "hand enc.: palm"), ("joints", "hand enc.: joints"), ("image", "image encoder")],
        groups: &OBMAN,
        metrics: &OBJECT_CONTACT,
        notes: &[],
    },
    Layout {
        id: "ablation-decoder",
        label: "tab:ablation_decoder",
        caption: "decoder ablation on ObMan",
        keys: &[("row", "Row"), ("j-decode", "sparse: J-decode"), ("upsample", "dense: upsample"), ("aligned", "dense: aligned feat."), ("hand-feat", "dense: hand feat.")],
        groups: &OBMAN,
        metrics: &OBJECT,
        notes: &["J-decode: the sparse point cloud decoded jointly with the hand-relative 3D translation."],
    },
    Layout {
        id: "mesh-dexycb",
        label: "tab:supmat_T1",
        caption: "point clouds and meshes on DexYCB, predicted hands",
        keys: &[("row", "Row"), ("mesh", "mesh")],
        groups: &DEXYCB,
        metrics: &OBJECT_CONTACT,
        notes: &["mesh: whether the evaluated output is a mesh (R6: HORT's cloud turned into a mesh by alpha shapes, Open3D)."],
    },
    Layout {
        id: "hand-noise",
        label: "tab:supmat_T2",
        caption: "hand accuracy (noisy ground-truth hands) on DexYCB",
        keys: &[("sigma", "noise σ")],
        groups: &DEXYCB,
        metrics: &[
            (Metric::EhMm, true),
            (Metric::FS5, true),
            (Metric::FS10, true),
            (Metric::ChamferCm2, true),
            (Metric::ContactRatioPct, true),
            (Metric::PenetrationDepthCm, true),
        ],
        notes: &[
            "noise σ: the standard deviation of the Gaussian noise the paper adds to the ground-truth hand pose (it does not say on which \
             parameters); E_h [mm]: the hand joint error, in mm by the paper's text (\"E_h increases from 7.67 mm to 36.11 mm\"), absolute or \
             root-relative not stated.",
        ],
    },
];

/// The built-in layout of a table id.
pub fn layout(table: &str) -> Option<&'static Layout> {
    LAYOUTS.iter().find(|l| l.id == table)
}

/// Where a row of the combined table comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    /// Printed in the paper.
    Reported,
    /// Measured by hortbench (a run or sweep folder).
    Measured,
}

impl Source {
    /// The word in the table.
    pub fn as_str(&self) -> &'static str {
        match self {
            Source::Reported => "reported",
            Source::Measured => "measured",
        }
    }
}

/// One value of the combined table.
#[derive(Clone, Debug, PartialEq)]
pub struct Cell {
    /// The value, in the column's unit (`None`: printed `N/A`).
    pub value: Option<f64>,
    /// How it is printed.
    pub text: String,
}

/// One metric column: its group header (empty when none) and metric.
#[derive(Clone, Debug, PartialEq)]
pub struct Column {
    /// The group header.
    pub group: String,
    /// The metric.
    pub metric: Metric,
}

/// One row of the combined table.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// Method.
    pub method: String,
    /// Reported or measured.
    pub source: Source,
    /// Dataset and split or setting.
    pub data: String,
    /// The values of the setting columns ([`CombinedTable::keys`]).
    pub keys: Vec<String>,
    /// Per column ([`CombinedTable::columns`]): the value, if any.
    pub cells: Vec<Option<Cell>>,
    /// Scored / samples (measured rows).
    pub scored: Option<(usize, usize)>,
}

/// A note under the table, in Markdown and in LaTeX.
#[derive(Clone, Debug, PartialEq)]
pub struct Note {
    /// Markdown text.
    pub md: String,
    /// LaTeX text.
    pub tex: String,
}

impl Note {
    /// A note whose LaTeX is its escaped text (Unicode kept).
    pub fn plain(text: impl Into<String>) -> Note {
        let md = text.into();
        Note { tex: super::latex::escape(&md.replace('`', "")), md }
    }
}

/// The table `hortbench report` prints.
#[derive(Clone, Debug, PartialEq)]
pub struct CombinedTable {
    /// A title line.
    pub title: String,
    /// Headers of the setting columns (a paper layout's keys).
    pub keys: Vec<String>,
    /// The metric columns, in order.
    pub columns: Vec<Column>,
    /// Reported rows first (in file order), then measured rows.
    pub rows: Vec<Row>,
    /// Whether the Data and scored / samples columns are shown (always
    /// without a layout; with one, when there are measured rows).
    pub show_data: bool,
    /// Notes on units, conversions and data.
    pub notes: Vec<Note>,
}

/// What to build: the table (if any), the column group of the measured
/// rows (`--group`), and where the reported rows came from.
#[derive(Clone, Copy, Debug)]
pub struct Request<'a> {
    /// `--paper TABLE`.
    pub table: Option<&'a str>,
    /// `--group`.
    pub group: Option<&'a str>,
    /// The folder of the reported rows (named in a note).
    pub paper_dir: &'a Path,
}

fn conversion_note(m: Metric, converted: &[String], all: bool) -> Option<Note> {
    if converted.is_empty() {
        return None;
    }
    let which = if all { "every reported row".to_string() } else { converted.join(", ") };
    Some(match m {
        Metric::ChamferCm2 => Note {
            md: format!("CD of {which} is printed in 10⁻³ m² and shown in cm² (× 10, an exact decimal shift)."),
            tex: super::latex::escape(&format!("CD of {which} is printed in 1e-3 m^2 and shown in cm^2 (x 10, an exact decimal shift).")),
        },
        Metric::ContactRatioPct => Note {
            md: format!("Cr of {which}: printed in the paper as a fraction (0.98 = 98 %), shown in % (× 100, an exact decimal shift)."),
            tex: super::latex::escape(&format!("Cr of {which}: printed in the paper as a fraction (0.98 = 98 %), shown in % (x 100, an exact decimal shift).")),
        },
        _ => return None,
    })
}

fn cd_note() -> Note {
    Note {
        md: "CD [cm²]: measured = `chamfer_cm2`, the sum of the two directional mean squared distances in m² × 1e4; reported = the paper's CD, \
             whose values are consistent with cm² (an inference, not stated with the code: protocol notes §2.1 4b)."
            .into(),
        tex: "CD [cm$^2$]: measured = chamfer\\_cm2, the sum of the two directional mean squared distances in m$^2 \\times 10^4$; reported = \
              the paper's CD, whose values are consistent with cm$^2$ (an inference, protocol notes \\S2.1 4b)."
            .into(),
    }
}

fn pd_note() -> Note {
    Note::plain(
        "Pd [cm]: the paper prints no unit; cm is the unit of gSDF's eval_contact.py, whose output the paper's values (0.88-2.15) fit \
         (an inference, protocol notes §4); measured = penetration_depth_cm.",
    )
}

/// The mean of `m` in a stored run, shown in a column of metric `m`.
fn run_cell(r: &StoredRun, m: Metric) -> Option<Cell> {
    r.mean(m).map(|v| Cell { value: Some(v), text: super::format_value(m, v) })
}

/// Builds the table: measured run and sweep folders and, with
/// `req.table`, the reported rows of that table (in its paper layout when
/// it has one). An unknown table is an error listing the known ones.
pub fn build(measured: &[StoredRun], sweeps: &[StoredSweep], reported: &[ReportedRow], req: Request) -> Result<CombinedTable> {
    let Some(t) = req.table else {
        if req.group.is_some() {
            return Err(Error::Config("--group picks a column group of a paper table: it needs --paper TABLE".into()));
        }
        if !sweeps.is_empty() {
            return Err(Error::Config(format!("{}: a sweep folder goes with --paper hand-noise", sweeps[0].dir.display())));
        }
        return Ok(measured_only(measured));
    };
    let sel: Vec<&ReportedRow> = reported.iter().filter(|r| r.table == t).collect();
    if sel.is_empty() {
        let known = tables(reported);
        let known = if known.is_empty() { "none".to_string() } else { known.join(", ") };
        return Err(Error::Config(format!(
            "--paper {t}: no reported rows of table `{t}` in {} (tables there: {known}; its README lists what was transcribed)",
            req.paper_dir.display()
        )));
    }
    match layout(t) {
        Some(l) => build_layout(l, measured, sweeps, &sel, req),
        None => {
            if req.group.is_some() {
                return Err(Error::Config(format!("--group: table `{t}` has no built-in layout with column groups")));
            }
            if !sweeps.is_empty() {
                return Err(Error::Config(format!("{}: a sweep folder goes with --paper hand-noise", sweeps[0].dir.display())));
            }
            build_generic(t, measured, &sel, req.paper_dir)
        }
    }
}

fn arrows_note() -> Note {
    Note {
        md: "↑ higher is better, ↓ lower is better; **bold**: the best value of its column over all rows.".into(),
        tex: "$\\uparrow$ higher is better, $\\downarrow$ lower is better; bold: the best value of its column over all rows.".into(),
    }
}

/// Notes on measured rows: the data they are on, and what a timing run measured.
fn measured_notes(notes: &mut Vec<Note>, measured: &[StoredRun], measured_data: &BTreeSet<String>, reported_data: &BTreeSet<String>) {
    for r in measured {
        let p = &r.manifest.protocol;
        if let Some(timing) = p.get("timing") {
            let parts: Vec<&str> = ["device", "weights"].iter().filter_map(|k| p.get(*k).map(String::as_str)).chain([timing.as_str()]).collect();
            notes.push(Note::plain(format!("measured `{}` ({}): {}.", r.summary.method, r.dir.display(), parts.join("; "))));
        }
    }
    if !reported_data.is_empty() && !measured_data.is_empty() && reported_data != measured_data {
        let j = |s: &BTreeSet<String>| s.iter().cloned().collect::<Vec<_>>().join(", ");
        notes.push(Note::plain(format!(
            "measured rows are on {}, reported rows on {}: different data, so the numbers are not comparable one for one.",
            j(measured_data),
            j(reported_data)
        )));
    }
}

fn measured_only(measured: &[StoredRun]) -> CombinedTable {
    let mut metrics: BTreeSet<Metric> = BTreeSet::new();
    for r in measured {
        metrics.extend(r.metrics());
    }
    let columns: Vec<Column> = metrics.iter().map(|&metric| Column { group: String::new(), metric }).collect();
    let rows = measured.iter().map(|r| measured_row(r, &columns, None, Vec::new())).collect();
    let mut notes = vec![arrows_note()];
    measured_notes(&mut notes, measured, &BTreeSet::new(), &BTreeSet::new());
    CombinedTable { title: format!("{} measured run(s); means over scored samples.", measured.len()), keys: Vec::new(), columns, rows, show_data: true, notes }
}

/// A measured run's row: its means in the columns of `group` (all columns when `None`).
fn measured_row(r: &StoredRun, columns: &[Column], group: Option<&str>, keys: Vec<String>) -> Row {
    let s = &r.summary;
    let cells = columns.iter().map(|c| if group.is_none_or(|g| g == c.group) { run_cell(r, c.metric) } else { None }).collect();
    // A timing run says in its row where and with what it ran.
    let data = match r.manifest.method.params.get("row") {
        Some(what) => format!("{} {} ({what})", s.dataset, s.split),
        None => format!("{} {}", s.dataset, s.split),
    };
    Row { method: s.method.clone(), source: Source::Measured, data, keys, cells, scored: Some((s.ok, s.samples)) }
}

/// A table without a built-in layout: one row per (method, dataset and
/// setting), one column per metric.
fn build_generic(t: &str, measured: &[StoredRun], sel: &[&ReportedRow], paper_dir: &Path) -> Result<CombinedTable> {
    let mut notes = vec![arrows_note()];
    let metrics: BTreeSet<Metric> = sel.iter().map(|r| display_metric(r.metric).0).collect();
    let columns: Vec<Column> = metrics.iter().map(|&metric| Column { group: String::new(), metric }).collect();
    let mut rows: Vec<Row> = Vec::new();
    let mut reported_data = BTreeSet::new();
    let mut converted: BTreeMap<Metric, (Vec<String>, usize)> = BTreeMap::new();
    for r in sel {
        let (m, shift) = display_metric(r.metric);
        let data = if r.setting.is_empty() { r.dataset.clone() } else { format!("{} {}", r.dataset, r.setting) };
        reported_data.insert(r.dataset.clone());
        let i = match rows.iter().position(|x| x.method == r.method && x.data == data) {
            Some(i) => i,
            None => {
                rows.push(Row { method: r.method.clone(), source: Source::Reported, data: data.clone(), keys: Vec::new(), cells: vec![None; columns.len()], scored: None });
                rows.len() - 1
            }
        };
        let c = columns.iter().position(|c| c.metric == m).expect("every display metric has a column");
        if rows[i].cells[c].is_some() {
            return Err(Error::field(&r.file, format!("line {}, metric", r.line), format!("a second value of {} for {} ({data})", m.id(), r.method)));
        }
        rows[i].cells[c] = Some(reported_cell(r, shift));
        let e = converted.entry(m).or_default();
        e.1 += 1;
        if shift > 0 {
            e.0.push(format!("{} ({data})", r.method));
        }
        if !r.note.is_empty() {
            notes.push(Note::plain(format!("{} ({data}), {}: {}", r.method, r.metric.id(), r.note)));
        }
    }
    notes.push(Note::plain(format!("reported: table `{t}` of the paper, transcribed in {} (values as printed).", paper_dir.display())));
    for (m, (conv, total)) in &converted {
        notes.extend(conversion_note(*m, conv, conv.len() == *total && conv.len() > 1));
    }
    if metrics.contains(&Metric::ChamferCm2) {
        notes.push(cd_note());
    }
    if metrics.contains(&Metric::PenetrationDepthCm) {
        notes.push(pd_note());
    }
    let mut measured_data = BTreeSet::new();
    for r in measured {
        measured_data.insert(r.summary.dataset.clone());
        rows.push(measured_row(r, &columns, None, Vec::new()));
    }
    measured_notes(&mut notes, measured, &measured_data, &reported_data);
    Ok(CombinedTable {
        title: format!("Table `{t}` of the HORT paper (reported) with {} measured run(s).", measured.len()),
        keys: Vec::new(),
        columns,
        rows,
        show_data: true,
        notes,
    })
}

/// A reported cell in its display column: the printed text, shifted when
/// the column's unit differs (exact).
fn reported_cell(r: &ReportedRow, shift: usize) -> Cell {
    match r.value {
        None => Cell { value: None, text: r.text.clone() },
        Some(v) if shift > 0 => Cell { value: Some(v * 10f64.powi(shift as i32)), text: shift_decimal(&expand_suffix(&r.text), shift) },
        Some(v) => Cell { value: Some(v), text: r.text.clone() },
    }
}

/// The `key=value` parts of a setting (`;`-separated).
pub fn setting_parts(setting: &str) -> std::result::Result<Vec<(String, String)>, String> {
    setting
        .split(';')
        .map(str::trim)
        .filter(|p| !p.is_empty())
        .map(|p| match p.split_once('=') {
            Some((k, v)) if !k.trim().is_empty() => Ok((k.trim().to_string(), v.trim().to_string())),
            _ => Err(format!("`{p}` is not key=value (settings of a paper layout are key=value parts separated by `;`)")),
        })
        .collect()
}

/// The column group of a measured row on `dataset`.
fn measured_group(l: &Layout, dataset: &str, flag: Option<&str>, what: &str) -> Result<&'static Group> {
    let ids = || l.groups.iter().map(|g| format!("{} ({})", g.id, g.dataset)).collect::<Vec<_>>().join(", ");
    if let Some(f) = flag {
        return l.groups.iter().find(|g| g.id == f).ok_or_else(|| Error::Config(format!("--group {f}: table `{}` has the column groups {}", l.id, ids())));
    }
    let matching: Vec<&Group> = l.groups.iter().filter(|g| g.dataset == dataset).collect();
    match (matching.as_slice(), l.groups) {
        ([g], _) => Ok(g),
        ([], [g]) => Ok(g),
        _ => Err(Error::Config(format!(
            "{what} on {dataset}: which column group of table `{}` does it fill? Give --group, one of {}",
            l.id,
            ids()
        ))),
    }
}

fn build_layout(l: &'static Layout, measured: &[StoredRun], sweeps: &[StoredSweep], sel: &[&ReportedRow], req: Request) -> Result<CombinedTable> {
    if !sweeps.is_empty() && l.id != "hand-noise" {
        return Err(Error::Config(format!("{}: a sweep folder goes with --paper hand-noise, not --paper {}", sweeps[0].dir.display(), l.id)));
    }
    if req.group.is_some() && l.groups.len() < 2 {
        return Err(Error::Config(format!("--group: table `{}` has a single column group", l.id)));
    }
    let all_columns: Vec<(usize, Column, bool)> = l
        .groups
        .iter()
        .enumerate()
        .flat_map(|(gi, g)| l.metrics.iter().map(move |&(metric, printed)| (gi, Column { group: g.header.to_string(), metric }, printed)))
        .collect();
    let ncol = all_columns.len();
    let mut rows: Vec<Row> = Vec::new();
    let mut row_datasets: Vec<BTreeSet<String>> = Vec::new();
    let mut reported_data = BTreeSet::new();
    let mut notes = vec![arrows_note()];
    let mut converted: BTreeMap<Metric, (Vec<String>, usize)> = BTreeMap::new();
    for r in sel {
        let at = |msg: String| Error::field(&r.file, format!("line {}, setting", r.line), msg);
        let parts = setting_parts(&r.setting).map_err(at)?;
        let group = l
            .groups
            .iter()
            .position(|g| g.dataset == r.dataset && g.setting.is_none_or(|(k, v)| parts.iter().any(|(pk, pv)| pk == k && pv == v)))
            .ok_or_else(|| {
                Error::field(&r.file, format!("line {}, dataset / setting", r.line), format!("{} `{}`: no column group of table `{}` holds it", r.dataset, r.setting, l.id))
            })?;
        let group_key = l.groups[group].setting.map(|(k, _)| k);
        if let Some((k, _)) = parts.iter().find(|(k, _)| Some(k.as_str()) != group_key && !l.keys.iter().any(|(lk, _)| lk == k)) {
            let known: Vec<&str> = l.keys.iter().map(|(k, _)| *k).chain(group_key).collect();
            return Err(at(format!("`{k}` is not a setting of table `{}` (its settings: {})", l.id, if known.is_empty() { "none".into() } else { known.join(", ") })));
        }
        let keys: Vec<String> = l.keys.iter().map(|(k, _)| parts.iter().find(|(pk, _)| pk == k).map(|(_, v)| v.clone()).unwrap_or_else(|| "–".into())).collect();
        let (m, shift) = display_metric(r.metric);
        let Some(c) = all_columns.iter().position(|(gi, col, _)| *gi == group && col.metric == m) else {
            return Err(Error::field(&r.file, format!("line {}, metric", r.line), format!("{}: table `{}` has no such column", r.metric.id(), l.id)));
        };
        reported_data.insert(r.dataset.clone());
        let i = match rows.iter().position(|x| x.method == r.method && x.keys == keys) {
            Some(i) => i,
            None => {
                rows.push(Row { method: r.method.clone(), source: Source::Reported, data: String::new(), keys: keys.clone(), cells: vec![None; ncol], scored: None });
                row_datasets.push(BTreeSet::new());
                rows.len() - 1
            }
        };
        row_datasets[i].insert(r.dataset.clone());
        if rows[i].cells[c].is_some() {
            return Err(Error::field(&r.file, format!("line {}, metric", r.line), format!("a second value of {} for {} in table {}", m.id(), r.method, l.id)));
        }
        let label = if keys.is_empty() { r.method.clone() } else { format!("{} ({})", r.method, keys.join(", ")) };
        rows[i].cells[c] = Some(reported_cell(r, shift));
        let e = converted.entry(m).or_default();
        e.1 += 1;
        if shift > 0 {
            e.0.push(label.clone());
        }
        if !r.note.is_empty() {
            notes.push(Note::plain(format!("{label}, {}: {}", r.metric.id(), r.note)));
        }
    }
    for (row, ds) in rows.iter_mut().zip(&row_datasets) {
        row.data = ds.iter().cloned().collect::<Vec<_>>().join(", ");
    }
    // Measured rows.
    let mut measured_data = BTreeSet::new();
    for r in measured {
        let g = measured_group(l, &r.summary.dataset, req.group, &format!("run {}", r.dir.display()))?;
        measured_data.insert(r.summary.dataset.clone());
        let cols: Vec<Column> = all_columns.iter().map(|(_, c, _)| c.clone()).collect();
        rows.push(measured_row(r, &cols, Some(g.header), vec!["–".into(); l.keys.len()]));
    }
    for s in sweeps {
        measured_data.insert(s.dataset.clone());
        for sr in &s.rows {
            let cells = all_columns
                .iter()
                .map(|(_, c, _)| sr.metrics.get(&c.metric).copied().filter(|v| v.is_finite()).map(|v| Cell { value: Some(v), text: super::format_value(c.metric, v) }))
                .collect();
            rows.push(Row {
                method: sr.method.clone(),
                source: Source::Measured,
                data: format!("{} {} (sweep)", s.dataset, s.split),
                keys: vec![sr.sigma.clone()],
                cells,
                scored: Some((sr.scored, sr.samples)),
            });
        }
        let seeds: Vec<String> = s.seeds.iter().map(|x| x.to_string()).collect();
        notes.push(Note::plain(format!(
            "measured rows of sweep {}: noise σ in rad on the hand's MANO axis-angle pose (noise `{}`, σ per {}, global rotation {}), hand model `{}`; \
             E_h [mm] = e_h_mm, absolute camera frame; Cr, Pd only when the sweep scored contact; means over seeds {} of the means over scored samples.",
            s.dir.display(),
            s.noise,
            if s.unit == "joint-rms" { "joint (RMS rotation angle)" } else { "axis-angle component" },
            if s.global_rotation { "perturbed" } else { "kept" },
            s.hand_model,
            seeds.join(", ")
        )));
    }
    // Columns the paper does not have: only when a row has a value.
    let keep: Vec<usize> = (0..ncol).filter(|&c| all_columns[c].2 || rows.iter().any(|r| r.cells[c].is_some())).collect();
    let columns: Vec<Column> = keep.iter().map(|&c| all_columns[c].1.clone()).collect();
    for r in &mut rows {
        r.cells = keep.iter().map(|&c| r.cells[c].take()).collect();
    }
    let shown: BTreeSet<Metric> = columns.iter().map(|c| c.metric).collect();
    notes.push(Note::plain(format!(
        "reported: table `{}` ({} in the paper's LaTeX source), transcribed in {} (values as printed).",
        l.id,
        l.label,
        req.paper_dir.display()
    )));
    for (m, (conv, total)) in &converted {
        notes.extend(conversion_note(*m, conv, conv.len() == *total && conv.len() > 1));
    }
    if shown.contains(&Metric::ChamferCm2) {
        notes.push(cd_note());
    }
    if shown.contains(&Metric::PenetrationDepthCm) {
        notes.push(pd_note());
    }
    notes.extend(l.notes.iter().map(|n| Note::plain(*n)));
    measured_notes(&mut notes, measured, &measured_data, &reported_data);
    let n_measured = rows.iter().filter(|r| r.source == Source::Measured).count();
    Ok(CombinedTable {
        title: format!("Table `{}` of the HORT paper ({}): {}; reported rows with {n_measured} measured row(s).", l.id, l.label, l.caption),
        keys: l.keys.iter().map(|(_, h)| h.to_string()).collect(),
        columns,
        rows,
        show_data: n_measured > 0,
        notes,
    })
}

impl CombinedTable {
    /// Per column: the best value (by the metric's direction) over all rows;
    /// `None` for a column without values or whose metric has no direction.
    pub fn best(&self) -> Vec<Option<f64>> {
        (0..self.columns.len())
            .map(|c| {
                let m = self.columns[c].metric;
                if !m.is_ranked() {
                    return None;
                }
                let vals = self.rows.iter().filter_map(|r| r.cells[c].as_ref().and_then(|x| x.value));
                let b = if m.higher_is_better() { vals.fold(f64::NEG_INFINITY, f64::max) } else { vals.fold(f64::INFINITY, f64::min) };
                b.is_finite().then_some(b)
            })
            .collect()
    }

    /// Column headers: Method, Source, [Data], setting columns, metric
    /// columns (with their group unless `grouped` prints groups apart),
    /// [scored / samples]. The left-aligned (text) columns come first.
    fn header(&self, latex: bool, grouped: bool) -> (Vec<String>, usize) {
        let esc = |s: &str| if latex { super::latex::escape(s) } else { s.to_string() };
        let mut header: Vec<String> = vec!["Method".into(), "Source".into()];
        if self.show_data {
            header.push("Data".into());
        }
        header.extend(self.keys.iter().map(|k| esc(k)));
        let left = header.len();
        for c in &self.columns {
            let label = if latex { c.metric.latex_label() } else { c.metric.label() };
            header.push(if c.group.is_empty() || grouped { label } else { format!("{}: {label}", esc(&c.group)) });
        }
        if self.show_data {
            header.push("scored / samples".into());
        }
        (header, left)
    }

    fn cells(&self, latex: bool) -> Vec<Vec<String>> {
        let esc = |s: &str| if latex { super::latex::escape(s) } else { s.to_string() };
        let best = self.best();
        self.rows
            .iter()
            .map(|r| {
                let mut row = vec![esc(&r.method), r.source.as_str().to_string()];
                if self.show_data {
                    row.push(esc(&r.data));
                }
                row.extend(r.keys.iter().map(|k| esc(k)));
                for (c, cell) in r.cells.iter().enumerate() {
                    row.push(match cell {
                        Some(x) if x.value.is_some() && best[c] == x.value => {
                            if latex {
                                format!("\\textbf{{{}}}", esc(&x.text))
                            } else {
                                format!("**{}**", x.text)
                            }
                        }
                        Some(x) => esc(&x.text),
                        None => "–".into(),
                    });
                }
                if self.show_data {
                    row.push(r.scored.map(|(ok, n)| format!("{ok} / {n}")).unwrap_or_else(|| "–".into()));
                }
                row
            })
            .collect()
    }

    /// The table as Markdown, notes below it; a grouped column's header is
    /// `group: label`.
    pub fn markdown(&self) -> String {
        let (header, left) = self.header(false, false);
        let rows = self.cells(false);
        let mut s = format!("{}\n\n", self.title);
        s.push_str(&super::markdown::pipe_table(&header, &rows, left));
        s.push('\n');
        for n in &self.notes {
            s.push_str(&format!("- {}\n", n.md));
        }
        s
    }

    /// The table as booktabs LaTeX: the column groups as a header row with
    /// `\cmidrule`s, a rule between reported and measured rows, notes as
    /// full-width lines below it.
    pub fn latex(&self) -> String {
        let (header, left) = self.header(true, true);
        let rows = self.cells(true);
        let mut groups: Vec<(String, usize)> = vec![(String::new(), left)];
        for c in &self.columns {
            let g = super::latex::escape(&c.group);
            match groups.last_mut() {
                Some((last, n)) if *last == g && !g.is_empty() => *n += 1,
                _ => groups.push((g, 1)),
            }
        }
        if self.show_data {
            groups.push((String::new(), 1));
        }
        let split = self.rows.iter().position(|r| r.source == Source::Measured).filter(|&i| i > 0);
        let footer: Vec<String> = self.notes.iter().map(|n| n.tex.clone()).collect();
        super::latex::booktabs_grouped(&groups, &header, &rows, left, split.as_slice(), &footer)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimal_shift_is_exact() {
        assert_eq!(shift_decimal("0.110", 1), "1.10");
        assert_eq!(shift_decimal("0.067", 1), "0.67");
        assert_eq!(shift_decimal("1.5", 1), "15");
        assert_eq!(shift_decimal("2", 1), "20");
        assert_eq!(shift_decimal("-0.05", 1), "-0.5");
        // Fraction → %: the paper's Cr cells.
        assert_eq!(shift_decimal("0.98", 2), "98");
        assert_eq!(shift_decimal("0.76", 2), "76");
        assert_eq!(shift_decimal("0.05", 2), "5");
        assert_eq!(shift_decimal("0.925", 2), "92.5");
    }

    #[test]
    fn printed_cells_parse_exactly() {
        assert_eq!(parse_printed("0.98").unwrap(), Some(0.98));
        assert_eq!(parse_printed("0.25k").unwrap(), Some(250.0));
        assert_eq!(parse_printed("6.4k").unwrap(), Some(6400.0));
        assert_eq!(parse_printed("366M").unwrap(), Some(366e6));
        assert_eq!(parse_printed("16k").unwrap(), Some(16000.0));
        assert_eq!(parse_printed("N/A").unwrap(), None);
        for bad in ["", "n/a", "-", "1e3", "inf", "NaN", "0.2.5", "k", ".5", "5.", "1,5", "3 M"] {
            assert!(parse_printed(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn settings_are_key_value_parts() {
        assert_eq!(setting_parts("").unwrap(), vec![]);
        assert_eq!(setting_parts("row=R1;mesh=yes").unwrap(), vec![("row".into(), "R1".into()), ("mesh".into(), "yes".into())]);
        assert!(setting_parts("gt-hand").is_err());
        assert!(setting_parts("=x").is_err());
    }

    #[test]
    fn layouts_are_consistent() {
        let ids: BTreeSet<&str> = LAYOUTS.iter().map(|l| l.id).collect();
        assert_eq!(ids.len(), 8);
        for l in &LAYOUTS {
            assert!(!l.groups.is_empty() && !l.metrics.is_empty(), "{}", l.id);
            assert!(l.groups.len() == 1 || l.groups.iter().all(|g| !g.header.is_empty()), "{}", l.id);
            // Every column is a display metric (never a unit that is converted away).
            assert!(l.metrics.iter().all(|(m, _)| display_metric(*m).1 == 0), "{}", l.id);
        }
    }
}
