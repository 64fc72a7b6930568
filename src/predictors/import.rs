//! Importing other methods' predictions: scan a source folder in one of the
//! known layouts ([`Format`]), validate every file against a dataset split
//! before any metric runs ([`validate`]), and write the canonical
//! prediction folder that `hortbench run --predictions` reads
//! ([`write_canonical`]), with an import manifest (`import.toml`).
//!
//! Problems are reported per class ([`ProblemClass`]) with the ids:
//! missing ids, extra ids, duplicate ids (two files for one id), wrong
//! shapes (unreadable, not N×3, empty, non-finite, faces out of range, zero
//! area) and wrong units ([`unit_check`]).
//!
//! **Unit rule** (hortbench's choice, UNCONFIRMED against any official
//! tool): two scale factors are measured per sample. The *extent ratio* is
//! the diagonal of the box between the 2nd and 98th percentiles (per axis)
//! of the placed prediction's points (a mesh: its vertices) divided by the
//! diagonal of the GT object mesh's bounding box, camera frame. For
//! camera-frame predictions (generic, gSDF), the *position ratio* is the
//! distance from the camera of the per-axis median point divided by that
//! of the GT palm (a held object lies a few cm from the palm, which lies
//! 0.3–1 m from the camera). The larger factor k decides: k ≥ 300 "looks
//! like mm", 20 ≤ k < 300 "looks like cm", otherwise metres. A correct
//! prediction, even a poor one, has k of about 0.3–3; one in mm about 1000,
//! in cm about 100. Smaller-than-expected clouds are not flagged (a
//! collapsed prediction is a legitimate, if bad, output).

use super::files::{HAND_SUFFIX, INVALID_EXTENSION, MESH_DIR, OBJECT_SUFFIX, file_names, list_files, mesh_file_id, read_prediction};
use crate::datasets::{Dataset, Record};
use crate::formats::{extension, hort_json, ply};
use crate::placement::{PlacementOptions, PredictedCloud, place};
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The layouts `hortbench import` reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    /// The official HORT output folder: `<id>.json` (other files, such as
    /// the `<id>.jpg` crops and `<id>.obj` input hands, are ignored).
    Hort,
    /// gSDF/AlignSDF meshes: `sdf_mesh/<id>_obj.ply` (+ optional
    /// `<id>_hand.ply`), camera frame, metres; `--from` is the folder that
    /// holds `sdf_mesh/`, or `sdf_mesh/` itself.
    Gsdf,
    /// `<id>.ply` / `<id>.obj` / `<id>.npy` in the camera frame (metres): a
    /// PLY with faces or an OBJ is a mesh, a PLY without faces or an N×3
    /// NPY a point cloud.
    Generic,
}

impl Format {
    /// The name on the command line and in manifests.
    pub fn as_str(&self) -> &'static str {
        match self {
            Format::Hort => "hort",
            Format::Gsdf => "gsdf",
            Format::Generic => "generic",
        }
    }
}

/// The unit the source is in (`--units`); every coordinate is multiplied by
/// [`Units::to_metres`] on import.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Units {
    /// Metres (the protocol's unit; no scaling).
    #[default]
    M,
    /// Centimetres.
    Cm,
    /// Millimetres.
    Mm,
}

impl Units {
    /// The name on the command line and in manifests.
    pub fn as_str(&self) -> &'static str {
        match self {
            Units::M => "m",
            Units::Cm => "cm",
            Units::Mm => "mm",
        }
    }

    /// The factor that converts to metres.
    pub fn to_metres(&self) -> f64 {
        match self {
            Units::M => 1.0,
            Units::Cm => 0.01,
            Units::Mm => 0.001,
        }
    }
}

/// The problem classes, in report order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ProblemClass {
    /// A split id without a prediction.
    Missing,
    /// A prediction whose id is not in the split.
    Extra,
    /// Two or more files for one id.
    Duplicate,
    /// Unreadable, or not N×3 / empty / non-finite / faces out of range / zero area.
    Shape,
    /// A scale that looks like cm or mm.
    Units,
}

impl ProblemClass {
    /// Every class, in report order.
    pub const ALL: [ProblemClass; 5] = [ProblemClass::Missing, ProblemClass::Extra, ProblemClass::Duplicate, ProblemClass::Shape, ProblemClass::Units];

    /// The name in reports.
    pub fn as_str(&self) -> &'static str {
        match self {
            ProblemClass::Missing => "missing",
            ProblemClass::Extra => "extra",
            ProblemClass::Duplicate => "duplicate",
            ProblemClass::Shape => "shape",
            ProblemClass::Units => "units",
        }
    }

    /// What the class means, for report headings.
    pub fn description(&self) -> &'static str {
        match self {
            ProblemClass::Missing => "split ids without a prediction",
            ProblemClass::Extra => "predictions whose id is not in the split (not imported)",
            ProblemClass::Duplicate => "ids with more than one file",
            ProblemClass::Shape => "unreadable or wrong shape (not N×3, empty, non-finite, faces out of range, zero area)",
            ProblemClass::Units => "scale looks like cm or mm, not metres",
        }
    }
}

/// One problem found by validation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Problem {
    /// The class.
    pub class: ProblemClass,
    /// The sample id.
    pub id: String,
    /// What is wrong, naming the file and field.
    pub detail: String,
}

/// The files of one id in a source folder.
#[derive(Clone, Debug, Default)]
pub struct Entry {
    /// Prediction files (object mesh or cloud).
    pub files: Vec<PathBuf>,
    /// Hand mesh files (gSDF `<id>_hand.ply`).
    pub hands: Vec<PathBuf>,
}

/// A scanned source folder.
#[derive(Clone, Debug)]
pub struct Scan {
    /// The format.
    pub format: Format,
    /// The folder given.
    pub from: PathBuf,
    /// The folder whose files were read.
    pub dir: PathBuf,
    /// Files by id.
    pub entries: BTreeMap<String, Entry>,
    /// Files that are not predictions in this format (listed, not read).
    pub ignored: Vec<PathBuf>,
}

/// Indexes the prediction files of `from` in `format`.
pub fn scan(format: Format, from: &Path) -> Result<Scan> {
    if !from.is_dir() {
        return Err(Error::format(from, "not a folder of predictions"));
    }
    let dir = match format {
        Format::Gsdf if from.join(MESH_DIR).is_dir() => from.join(MESH_DIR),
        _ => from.to_path_buf(),
    };
    let mut entries: BTreeMap<String, Entry> = BTreeMap::new();
    let mut ignored = Vec::new();
    for path in list_files(&dir)? {
        let ext = extension(&path);
        let stem = path.file_stem().and_then(|s| s.to_str()).map(String::from);
        match (format, stem) {
            (Format::Hort, Some(id)) if ext == "json" => entries.entry(id).or_default().files.push(path),
            (Format::Generic, Some(id)) if matches!(ext.as_str(), "ply" | "obj" | "npy") => entries.entry(id).or_default().files.push(path),
            (Format::Gsdf, Some(_)) => match mesh_file_id(&path) {
                Some((id, false)) => entries.entry(id).or_default().files.push(path),
                Some((id, true)) => entries.entry(id).or_default().hands.push(path),
                None => ignored.push(path),
            },
            _ => ignored.push(path),
        }
    }
    if entries.is_empty() {
        let want = match format {
            Format::Hort => "<id>.json".to_string(),
            Format::Gsdf => format!("{MESH_DIR}/<id>{OBJECT_SUFFIX}.ply"),
            Format::Generic => "<id>.ply, <id>.obj or <id>.npy".to_string(),
        };
        return Err(Error::format(&dir, format!("no prediction file of format `{}` ({want}) in this folder ({} other files)", format.as_str(), ignored.len())));
    }
    Ok(Scan { format, from: from.to_path_buf(), dir, entries, ignored })
}

/// The scale factors of one prediction ([`unit_check`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UnitCheck {
    /// Robust extent of the prediction / GT bounding-box diagonal.
    pub extent_ratio: f64,
    /// Camera distance of the prediction's median point / of the GT palm
    /// (camera-frame predictions only).
    pub position_ratio: Option<f64>,
}

/// The factor at and above which a prediction "looks like mm".
pub const MM_FACTOR: f64 = 300.0;
/// The factor at and above which (below [`MM_FACTOR`]) it "looks like cm".
pub const CM_FACTOR: f64 = 20.0;

impl UnitCheck {
    /// The larger of the two factors.
    pub fn factor(&self) -> f64 {
        self.extent_ratio.max(self.position_ratio.unwrap_or(0.0))
    }

    /// The unit the scale suggests when it is not metres.
    pub fn suspected(&self) -> Option<&'static str> {
        let k = self.factor();
        if k >= MM_FACTOR {
            Some("mm")
        } else if k >= CM_FACTOR {
            Some("cm")
        } else {
            None
        }
    }
}

/// The element of rank round((n−1)·q) (what indexing the sorted values
/// gives), by selection: linear time, the column's order is not needed.
fn quantile(values: &mut [f64], q: f64) -> f64 {
    let k = ((values.len() - 1) as f64 * q).round() as usize;
    *values.select_nth_unstable_by(k, f64::total_cmp).1
}

fn diag(lo: [f64; 3], hi: [f64; 3]) -> f64 {
    (0..3).map(|k| (hi[k] - lo[k]).powi(2)).sum::<f64>().sqrt()
}

/// Measures the scale factors of placed points (camera frame) against the
/// GT object mesh (camera frame) and the GT palm; `camera_frame` says the
/// method gave the points in the camera frame itself (so their position
/// carries its unit too).
pub fn unit_check(points: &[[f32; 3]], camera_frame: bool, gt_mesh: &crate::geometry::TriMesh, palm: [f64; 3]) -> UnitCheck {
    let mut lo = [0.0; 3];
    let mut hi = [0.0; 3];
    let mut med = [0.0; 3];
    for k in 0..3 {
        let mut c: Vec<f64> = points.iter().map(|p| p[k] as f64).collect();
        lo[k] = quantile(&mut c, 0.02);
        hi[k] = quantile(&mut c, 0.98);
        med[k] = quantile(&mut c, 0.5);
    }
    let mut glo = [f64::INFINITY; 3];
    let mut ghi = [f64::NEG_INFINITY; 3];
    for v in &gt_mesh.vertices {
        for k in 0..3 {
            glo[k] = glo[k].min(v[k]);
            ghi[k] = ghi[k].max(v[k]);
        }
    }
    let norm = |v: [f64; 3]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    UnitCheck { extent_ratio: diag(lo, hi) / diag(glo, ghi), position_ratio: camera_frame.then(|| norm(med) / norm(palm)) }
}

/// The GT object mesh of a record in the camera frame.
fn gt_mesh(record: &Record) -> std::result::Result<crate::geometry::TriMesh, String> {
    if let Some(why) = &record.unavailable {
        return Err(format!("sample not loaded: {why}"));
    }
    let mut m = record.read_gt_mesh().map_err(|e| e.to_string())?;
    if let Some(t) = &record.gt_mesh_to_camera {
        m = m.transformed(t);
    }
    m.validate().map_err(|e| format!("{}: {e}", record.gt_mesh.display()))?;
    Ok(m)
}

/// Multiplies every coordinate of a prediction by `f`.
pub fn scaled(pred: PredictedCloud, f: f64) -> PredictedCloud {
    if f == 1.0 {
        return pred;
    }
    let sc = |v: &mut [f64; 3]| v.iter_mut().for_each(|x| *x *= f);
    match pred {
        PredictedCloud::Camera(mut p) => {
            p.iter_mut().for_each(sc);
            PredictedCloud::Camera(p)
        }
        PredictedCloud::Hort(mut h) => {
            h.pointclouds_up.iter_mut().for_each(sc);
            sc(&mut h.objtrans);
            PredictedCloud::Hort(h)
        }
        PredictedCloud::Mesh(mut m) => {
            m.object.vertices.iter_mut().for_each(sc);
            if let Some(h) = &mut m.hand {
                h.vertices.iter_mut().for_each(sc);
            }
            PredictedCloud::Mesh(m)
        }
    }
}

/// The validation outcome of one split id.
#[derive(Clone, Debug)]
pub enum Verdict {
    /// Valid: the prediction (in metres) and the file it came from.
    Valid {
        /// The prediction, scaled to metres.
        pred: PredictedCloud,
        /// The source file.
        file: PathBuf,
    },
    /// No file (the problem says where it was looked for).
    Missing(Problem),
    /// A problem (duplicate, shape or units).
    Invalid(Problem),
}

/// Everything validation found.
#[derive(Clone, Debug)]
pub struct Validation {
    /// The scanned source.
    pub scan: Scan,
    /// The unit the source was taken to be in.
    pub units: Units,
    /// Per split id, in id order.
    pub verdicts: BTreeMap<String, Verdict>,
    /// Every problem, in class then id order.
    pub problems: Vec<Problem>,
    /// Split ids whose unit check could not run (GT mesh unreadable), with why.
    pub unit_check_skipped: Vec<(String, String)>,
    /// Split ids.
    pub split_ids: usize,
}

impl Validation {
    /// The ids of one class.
    pub fn ids(&self, class: ProblemClass) -> Vec<&str> {
        self.problems.iter().filter(|p| p.class == class).map(|p| p.id.as_str()).collect()
    }

    /// Valid split ids.
    pub fn valid(&self) -> usize {
        self.verdicts.values().filter(|v| matches!(v, Verdict::Valid { .. })).count()
    }

    /// The counts written in reports: split ids, valid, and per class.
    pub fn counts(&self) -> BTreeMap<String, usize> {
        let mut c = BTreeMap::from([
            ("split_ids".to_string(), self.split_ids),
            ("valid".to_string(), self.valid()),
            ("ignored_files".to_string(), self.scan.ignored.len()),
            ("unit_check_skipped".to_string(), self.unit_check_skipped.len()),
        ]);
        for class in ProblemClass::ALL {
            c.insert(class.as_str().to_string(), self.ids(class).len());
        }
        c
    }

    /// The report printed by `validate` and `import` (stdout): a summary
    /// line, then each class with its ids and details.
    pub fn render(&self) -> String {
        let mut s = format!(
            "{} predictions in {} (units {}): {} split ids, {} valid, {} problems\n",
            self.scan.format.as_str(),
            self.scan.from.display(),
            self.units.as_str(),
            self.split_ids,
            self.valid(),
            self.problems.len()
        );
        for class in ProblemClass::ALL {
            let of: Vec<&Problem> = self.problems.iter().filter(|p| p.class == class).collect();
            s.push_str(&format!("{} ({}): {}\n", class.as_str(), class.description(), of.len()));
            for p in of {
                s.push_str(&format!("  {}: {}\n", p.id, p.detail));
            }
        }
        if !self.scan.ignored.is_empty() {
            s.push_str(&format!("ignored files (not predictions in this format): {}\n", self.scan.ignored.len()));
        }
        if !self.unit_check_skipped.is_empty() {
            s.push_str(&format!("unit check not run (GT mesh unreadable): {}\n", self.unit_check_skipped.len()));
            for (id, why) in &self.unit_check_skipped {
                s.push_str(&format!("  {id}: {why}\n"));
            }
        }
        s
    }
}

/// The unit rule ([`unit_check`]) applied to one prediction file: `None`
/// when its scale looks like metres, else what it looks like, naming the
/// file and the fix. `units` is the `--units` of an import (`None` in `run`).
pub fn unit_problem(
    file: &Path,
    pred: &PredictedCloud,
    placed: &[[f32; 3]],
    gt: &crate::geometry::TriMesh,
    record: &Record,
    units: Option<Units>,
) -> Option<String> {
    let camera_frame = !matches!(pred, PredictedCloud::Hort(_));
    let u = unit_check(placed, camera_frame, gt, record.hand_palm);
    let unit = u.suspected()?;
    let pos = u.position_ratio.map(|r| format!(", its median point {r:.0}× as far from the camera as the GT palm")).unwrap_or_default();
    let fix = match units {
        Some(units) => format!(" (after --units {}); import with --units {unit} if the whole source is in {unit}", units.as_str()),
        None => format!("; convert it with `hortbench import --units {unit}`, or pass --no-unit-check to score it as it is"),
    };
    Some(format!("{}: looks like {unit}: the prediction's extent is {:.0}× the GT object's{pos}{fix}", file.display(), u.extent_ratio))
}

/// Checks the single file of an id: readable, right shape, plausible unit
/// (`skipped` says why the unit check could not run, when it could not).
fn check(record: &Record, file: &Path, hand: Option<&Path>, units: Units, skipped: &mut Option<String>) -> std::result::Result<PredictedCloud, Problem> {
    let problem = |class, detail: String| Problem { class, id: record.id.clone(), detail };
    let pred = read_prediction(file, hand).map_err(|m| problem(ProblemClass::Shape, m))?;
    let pred = scaled(pred, units.to_metres());
    let placed = place(&pred, record, PlacementOptions::default()).map_err(|m| problem(ProblemClass::Shape, format!("{}: {m}", file.display())))?;
    match gt_mesh(record) {
        Err(why) => *skipped = Some(why),
        Ok(gt) => {
            if let Some(detail) = unit_problem(file, &pred, &placed.points, &gt, record, Some(units)) {
                return Err(problem(ProblemClass::Units, detail));
            }
        }
    }
    Ok(pred)
}

/// Validates a scanned source against a dataset split, before any metric
/// runs. Every split id gets a verdict; files of other ids are `extra`.
pub fn validate(scan: Scan, dataset: &Dataset, units: Units) -> Validation {
    use rayon::prelude::*;
    let checked: Vec<(String, Verdict, Option<String>)> = dataset
        .records
        .par_iter()
        .map(|record| {
            let id = record.id.clone();
            let problem = |class, detail: String| Verdict::Invalid(Problem { class, id: id.clone(), detail });
            let Some(entry) = scan.entries.get(&id).filter(|e| !e.files.is_empty()) else {
                let detail = match scan.entries.get(&id) {
                    Some(e) => format!("only a hand mesh ({}), no object mesh {id}{OBJECT_SUFFIX}.ply", file_names(&e.hands)),
                    None => format!("no prediction file for this id in {}", scan.dir.display()),
                };
                return (id.clone(), Verdict::Missing(Problem { class: ProblemClass::Missing, id: id.clone(), detail }), None);
            };
            if entry.files.len() > 1 {
                return (id.clone(), problem(ProblemClass::Duplicate, format!("{} files for one id: {}", entry.files.len(), file_names(&entry.files))), None);
            }
            if entry.hands.len() > 1 {
                return (id.clone(), problem(ProblemClass::Duplicate, format!("{} hand meshes for one id: {}", entry.hands.len(), file_names(&entry.hands))), None);
            }
            let file = &entry.files[0];
            let mut skipped = None;
            let v = match check(record, file, entry.hands.first().map(PathBuf::as_path), units, &mut skipped) {
                Ok(pred) => {
                    if !entry.hands.is_empty() && !matches!(pred, PredictedCloud::Mesh(_)) {
                        problem(ProblemClass::Shape, format!("{}: a hand mesh was given but the object prediction {} is a point cloud", file_names(&entry.hands), file.display()))
                    } else {
                        Verdict::Valid { pred, file: file.clone() }
                    }
                }
                Err(p) => Verdict::Invalid(p),
            };
            (id.clone(), v, skipped)
        })
        .collect();
    let mut problems = Vec::new();
    let mut verdicts = BTreeMap::new();
    let mut unit_check_skipped = Vec::new();
    for (id, v, skipped) in checked {
        if let Verdict::Invalid(p) | Verdict::Missing(p) = &v {
            problems.push(p.clone());
        }
        if let Some(why) = skipped {
            unit_check_skipped.push((id.clone(), why));
        }
        verdicts.insert(id, v);
    }
    for (id, e) in &scan.entries {
        if !verdicts.contains_key(id) {
            let all: Vec<PathBuf> = e.files.iter().chain(&e.hands).cloned().collect();
            problems.push(Problem { class: ProblemClass::Extra, id: id.clone(), detail: format!("not in split `{}`: {}", dataset.split, file_names(&all)) });
        }
    }
    problems.sort_by(|a, b| (a.class, &a.id).cmp(&(b.class, &b.id)));
    Validation { split_ids: dataset.records.len(), scan, units, verdicts, problems, unit_check_skipped }
}

/// The import manifest `import.toml`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ImportManifest {
    /// hortbench version.
    pub hortbench_version: String,
    /// The source format.
    pub format: Format,
    /// The folder given with `--from`.
    pub source: String,
    /// The folder whose files were read.
    pub scanned: String,
    /// The unit the source was taken to be in.
    pub units: Units,
    /// Dataset name.
    pub dataset: String,
    /// Split name.
    pub split: String,
    /// sha256 of the sorted split ids.
    pub split_hash: String,
    /// How each kind of sample is carried into the folder.
    pub layout: BTreeMap<String, String>,
    /// Counts: split ids, valid, per problem class, ignored files.
    pub counts: BTreeMap<String, usize>,
    /// Every problem.
    pub problems: Vec<Problem>,
    /// Files of the source that are not predictions in its format.
    pub ignored_files: Vec<String>,
}

/// The file name of the import manifest.
pub const MANIFEST: &str = "import.toml";

/// Writes the canonical prediction folder `out` (which must not exist or be
/// empty) from a validation:
///
/// - a valid official JSON → `<id>.json` (copied byte for byte; rewritten
///   with scaled numbers under `--units cm|mm`);
/// - a valid point cloud → `<id>.ply` (binary, float32: the scorer casts
///   camera-frame points to float32, so nothing it sees changes);
/// - a valid mesh → `sdf_mesh/<id>_obj.ply` (+ `sdf_mesh/<id>_hand.ply`),
///   binary, float64;
/// - an id with a duplicate, shape or units problem → `<id>.invalid`, a
///   text file with the problem, which `run` reports as the sample's
///   `invalid` reason;
/// - missing ids get no file (`run` reports them `missing`); extra ids are
///   not imported; both are listed in `import.toml`.
pub fn write_canonical(v: &Validation, dataset: &Dataset, out: &Path) -> Result<ImportManifest> {
    if out.exists() {
        let non_empty = std::fs::read_dir(out).map_err(|e| Error::io(out, e))?.next().is_some();
        if non_empty {
            return Err(Error::format(out, "the output folder exists and is not empty; give a new folder (nothing was written)"));
        }
    }
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    let write = |p: PathBuf, bytes: &[u8]| crate::error::write_file_atomic(&p, bytes);
    for (id, verdict) in &v.verdicts {
        match verdict {
            Verdict::Valid { pred: PredictedCloud::Hort(h), file } => {
                let bytes = if v.units == Units::M { crate::error::read_file(file)? } else { hort_json::to_json(h).into_bytes() };
                write(out.join(format!("{id}.json")), &bytes)?;
            }
            Verdict::Valid { pred: PredictedCloud::Camera(points), .. } => {
                let pts: Vec<[f32; 3]> = points.iter().map(|p| [p[0] as f32, p[1] as f32, p[2] as f32]).collect();
                write(out.join(format!("{id}.ply")), &ply::points_to_ply(&pts, None))?;
            }
            Verdict::Valid { pred: PredictedCloud::Mesh(m), .. } => {
                write(out.join(MESH_DIR).join(format!("{id}{OBJECT_SUFFIX}.ply")), &ply::mesh_to_ply(&m.object))?;
                if let Some(h) = &m.hand {
                    write(out.join(MESH_DIR).join(format!("{id}{HAND_SUFFIX}.ply")), &ply::mesh_to_ply(h))?;
                }
            }
            Verdict::Invalid(p) => {
                let text = format!("{}: {}\n", p.class.as_str(), p.detail);
                write(out.join(format!("{id}.{INVALID_EXTENSION}")), text.as_bytes())?;
            }
            Verdict::Missing(_) => {}
        }
    }
    let layout = BTreeMap::from([
        ("official_json".to_string(), "<id>.json, copied (rescaled under --units cm|mm)".to_string()),
        ("point_cloud".to_string(), "<id>.ply, binary float32, camera frame, metres".to_string()),
        ("mesh".to_string(), format!("{MESH_DIR}/<id>{OBJECT_SUFFIX}.ply (+ <id>{HAND_SUFFIX}.ply), binary float64, camera frame, metres")),
        ("invalid".to_string(), format!("<id>.{INVALID_EXTENSION}: the problem; `run` reports the sample invalid with it")),
        ("missing".to_string(), "no file; `run` reports the sample missing".to_string()),
        ("extra".to_string(), "not imported; listed under problems".to_string()),
    ]);
    let m = ImportManifest {
        hortbench_version: crate::VERSION.to_string(),
        format: v.scan.format,
        source: v.scan.from.display().to_string(),
        scanned: v.scan.dir.display().to_string(),
        units: v.units,
        dataset: dataset.name.clone(),
        split: dataset.split.clone(),
        split_hash: dataset.split_hash.clone(),
        layout,
        counts: v.counts(),
        problems: v.problems.clone(),
        ignored_files: v.scan.ignored.iter().filter_map(|p| p.file_name()?.to_str().map(String::from)).collect(),
    };
    let text = toml::to_string(&m).map_err(|e| Error::Report { path: out.join(MANIFEST), msg: e.to_string() })?;
    write(out.join(MANIFEST), format!("# hortbench import manifest\n{text}").as_bytes())?;
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::shapes::cuboid;

    fn moved(points: &[[f64; 3]], f: f64, d: [f64; 3]) -> Vec<[f32; 3]> {
        points.iter().map(|p| [(p[0] * f + d[0]) as f32, (p[1] * f + d[1]) as f32, (p[2] * f + d[2]) as f32]).collect()
    }

    #[test]
    fn unit_rule_flags_mm_and_cm_and_keeps_metres() {
        let mut gt = cuboid([0.08, 0.05, 0.1]);
        gt.vertices.iter_mut().for_each(|v| v[2] += 0.5);
        let palm = [0.03, 0.0, 0.48];
        let cloud: Vec<[f64; 3]> = (0..500).map(|i| {
            let t = i as f64 / 500.0;
            [0.04 * (t * 40.0).sin(), 0.025 * (t * 23.0).cos(), 0.5 + 0.05 * (t * 7.0).sin()]
        }).collect();
        let m = unit_check(&moved(&cloud, 1.0, [0.0; 3]), true, &gt, palm);
        assert_eq!(m.suspected(), None, "{m:?}");
        assert!(m.extent_ratio > 0.5 && m.extent_ratio < 1.5, "{m:?}");
        let mm = unit_check(&moved(&cloud, 1000.0, [0.0; 3]), true, &gt, palm);
        assert_eq!(mm.suspected(), Some("mm"), "{mm:?}");
        let cm = unit_check(&moved(&cloud, 100.0, [0.0; 3]), true, &gt, palm);
        assert_eq!(cm.suspected(), Some("cm"), "{cm:?}");
        // A bad but metric prediction (3× too big, 20 cm off) is not a unit problem.
        let bad = unit_check(&moved(&cloud, 3.0, [0.2, 0.0, -1.0]), true, &gt, palm);
        assert_eq!(bad.suspected(), None, "{bad:?}");
        // Object-relative (official) clouds are judged by extent alone.
        let rel = unit_check(&moved(&cloud, 1000.0, [0.0, 0.0, -500.0]), false, &gt, palm);
        assert_eq!((rel.position_ratio, rel.suspected()), (None, Some("mm")));
        // Outliers do not move the robust extent much.
        let mut noisy = moved(&cloud, 1.0, [0.0; 3]);
        noisy[0] = [50.0, 50.0, 50.0];
        assert_eq!(unit_check(&noisy, true, &gt, palm).suspected(), None);
    }
}
