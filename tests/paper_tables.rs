//! The HORT paper's eight tables as `hortbench report --paper T` prints them
//! from the committed `reports/paper/*.csv`, checked against the paper's
//! printed cells written out below — independently of the CSV reader: the
//! expectations are the paper's rows as printed (its LaTeX source, as
//! transcribed in `../shared/spec/paper_tables.md`), compared with the
//! Markdown and LaTeX `report` prints. Every cell of every table is
//! checked, the DexYCB table included in full; the cell counts per table are
//! checked against counts made by hand from the paper; with `../shared`,
//! the rows below are checked to be the transcription's, verbatim.

mod common;

use common::{hortbench, shared_file};

/// One table: its `--paper` id, the number of printed cells (numbers and
/// `N/A`; `-` is an empty cell), the header `report` prints, the paper's
/// columns that are not metric cells (method, row label, settings), which
/// metric columns are Cr (printed as a fraction, shown in %), and the
/// paper's rows exactly as printed (`paper_tables.md` syntax).
struct Table {
    id: &'static str,
    cells: usize,
    header: &'static str,
    /// Per paper column before the metrics: where it goes in `report`'s row
    /// (`Some(i)`: column i; `None`: the method, column 0).
    descriptors: &'static [Option<usize>],
    /// Per metric column: printed as a fraction (Cr).
    fraction: &'static [bool],
    rows: &'static [&'static str],
}

const N3: &[bool] = &[false; 3];
const N6: &[bool] = &[false; 6];
const WITH_CR: &[bool] = &[false, false, false, true, false];

const TABLES: [Table; 8] = [
    Table {
        id: "obman",
        cells: 33,
        header: "| Method | Source | predicted hand: FS@5mm ↑ | predicted hand: FS@10mm ↑ | predicted hand: CD [cm²] ↓ | GT hand: FS@5mm ↑ | GT hand: FS@10mm ↑ | GT hand: CD [cm²] ↓ |",
        descriptors: &[None],
        fraction: N6,
        rows: &[
            "| HO | 0.23 | 0.56 | 6.4 | - | - | - |",
            "| GF | 0.30 | 0.51 | 13.9 | - | - | - |",
            "| IHOI | 0.42 | 0.63 | 10.2 | 0.49 | 0.70 | 9.2 |",
            "| AlignSDF | 0.40 | 0.64 | 9.2 | - | - | - |",
            "| gSDF | 0.44 | 0.66 | 8.8 | - | - | - |",
            "| DDF-HO | 0.55 | 0.67 | 1.4 | - | - | - |",
            "| D-SCO | 0.61 | 0.81 | 1.1 | 0.65 | 0.85 | 1.0 |",
            "| HORT | 0.66 | 0.88 | 1.0 | 0.72 | 0.91 | 0.9 |",
        ],
    },
    Table {
        id: "ho3d-dexycb",
        cells: 36,
        header: "| Method | Source | HO3D: FS@5mm ↑ | HO3D: FS@10mm ↑ | HO3D: CD [cm²] ↓ | DexYCB: FS@5mm ↑ | DexYCB: FS@10mm ↑ | DexYCB: CD [cm²] ↓ |",
        descriptors: &[None],
        fraction: N6,
        rows: &[
            "| HO | 0.11 | 0.22 | 41.9 | 0.38 | 0.64 | 4.2 |",
            "| GF | 0.12 | 0.24 | 49.6 | 0.39 | 0.66 | 4.5 |",
            "| IHOI | 0.28 | 0.50 | 15.3 | - | - | - |",
            "| AlignSDF | - | - | - | 0.41 | 0.68 | 3.9 |",
            "| gSDF | - | - | - | 0.44 | 0.71 | 3.4 |",
            "| DDF-HO | 0.27 | 0.40 | 8.6 | - | - | - |",
            "| D-SCO | 0.41 | 0.63 | 3.4 | 0.63 | 0.82 | 1.3 |",
            "| HORT | 0.45 | 0.72 | 2.6 | 0.63 | 0.85 | 1.1 |",
        ],
    },
    Table {
        id: "mow",
        cells: 21,
        header: "| Method | Source | fine-tune from ObMan: FS@5mm ↑ | fine-tune from ObMan: FS@10mm ↑ | fine-tune from ObMan: CD [cm²] ↓ | multiple datasets: FS@5mm ↑ | multiple datasets: FS@10mm ↑ | multiple datasets: CD [cm²] ↓ |",
        descriptors: &[None],
        fraction: N6,
        rows: &[
            "| IHOI | 0.13 | 0.24 | 49.8 | - | - | - |",
            "| DDF-HO | 0.17 | 0.24 | 15.9 | - | - | - |",
            "| D-SCO | 0.30 | 0.47 | 13.5 | - | - | - |",
            "| WildHOI | - | - | - | 0.08 | 0.20 | 27.2 |",
            "| MCC-HO | - | - | - | 0.15 | 0.31 | 15.2 |",
            "| HORT | 0.30 | 0.49 | 10.2 | 0.37 | 0.57 | 5.4 |",
        ],
    },
    Table {
        id: "runtime",
        cells: 53,
        header: "| Method | Source | #points | #verts | GFLOPs [10⁹, 1 per MAC] ↓ | Params ↓ | fps [1/s] ↑ | fps mesh [1/s] ↑ | CD [cm²] ↓ |",
        descriptors: &[None],
        fraction: &[false; 7],
        rows: &[
            "| HO | N/A | 0.6k | 76 | 25M | 55.2 | 55.2 | 6.4 |",
            "| GF | N/A | 20k | 6.4k | 26M | 0.37 | 0.37 | 13.9 |",
            "| IHOI | N/A | 20k | 5.9k | 24M | 0.37 | 0.37 | 10.2 |",
            "| AlignSDF | N/A | 20k | 6.6k | 33M | 0.48 | 0.48 | 9.2 |",
            "| gSDF | N/A | 20k | 6.7k | 35M | 0.44 | 0.44 | 8.8 |",
            "| DDF-HO | N/A | 20k | 8.9k | 25M | 0.35 | 0.35 | 1.4 |",
            "| D-SCO | 16k | 1k | - | - | 0.08 | - | 1.1 |",
            "| HORT | 16k | 1k | 0.25k | 366M | 16.9 | 4.8 | 1.0 |",
        ],
    },
    Table {
        id: "ablation-encoder",
        cells: 25,
        header: "| Method | Source | Row | hand enc.: palm | hand enc.: joints | image encoder | FS@5mm ↑ | FS@10mm ↑ | CD [cm²] ↓ | Cr [%] ↑ | Pd [cm] ↓ |",
        descriptors: &[Some(2), Some(3), Some(4), Some(5)],
        fraction: WITH_CR,
        rows: &[
            "| R1 | no | no | fine-tune | 0.45 | 0.75 | 3.1 | 0.76 | 2.15 |",
            "| R2 | yes | no | fine-tune | 0.53 | 0.82 | 2.4 | 0.85 | 1.76 |",
            "| R3 | yes | yes | fine-tune | 0.60 | 0.87 | 1.8 | 0.92 | 1.37 |",
            "| R4 | yes | yes | scratch | 0.51 | 0.79 | 2.6 | 0.88 | 1.48 |",
            "| R5 | yes | yes | frozen | 0.48 | 0.76 | 2.9 | 0.87 | 1.62 |",
        ],
    },
    Table {
        id: "ablation-decoder",
        cells: 15,
        header: "| Method | Source | Row | sparse: J-decode | dense: upsample | dense: aligned feat. | dense: hand feat. | FS@5mm ↑ | FS@10mm ↑ | CD [cm²] ↓ |",
        descriptors: &[Some(2), Some(3), Some(4), Some(5), Some(6)],
        fraction: N3,
        rows: &[
            "| R1 | no | no | no | no | 0.41 | 0.69 | 3.8 |",
            "| R2 | yes | no | no | no | 0.47 | 0.77 | 3.0 |",
            "| R3 | yes | yes | no | no | 0.54 | 0.82 | 2.3 |",
            "| R4 | yes | yes | yes | no | 0.58 | 0.85 | 2.0 |",
            "| R5 | yes | yes | yes | yes | 0.60 | 0.87 | 1.8 |",
        ],
    },
    Table {
        id: "mesh-dexycb",
        cells: 28,
        header: "| Method | Source | Row | mesh | FS@5mm ↑ | FS@10mm ↑ | CD [cm²] ↓ | Cr [%] ↑ | Pd [cm] ↓ |",
        descriptors: &[Some(2), None, Some(3)],
        fraction: WITH_CR,
        rows: &[
            "| R1 | GF | yes | 0.39 | 0.66 | 4.5 | 0.96 | 0.92 |",
            "| R2 | AlignSDF | yes | 0.41 | 0.68 | 3.9 | 0.97 | 1.08 |",
            "| R3 | gSDF | yes | 0.44 | 0.71 | 3.4 | 0.95 | 0.94 |",
            "| R4 | D-SCO | no | 0.63 | 0.82 | 1.3 | - | - |",
            "| R5 | HORT | no | 0.63 | 0.85 | 1.1 | 0.98 | 0.90 |",
            "| R6 | HORT | yes | 0.62 | 0.85 | 1.1 | 0.98 | 0.90 |",
        ],
    },
    Table {
        id: "hand-noise",
        cells: 18,
        header: "| Method | Source | noise σ | E_h [mm] ↓ | FS@5mm ↑ | FS@10mm ↑ | CD [cm²] ↓ | Cr [%] ↑ | Pd [cm] ↓ |",
        descriptors: &[None, Some(2)],
        fraction: &[false, false, false, false, true, false],
        rows: &[
            "| HORT | σ=0.0 | 0.00 | 0.64 | 0.88 | 1.0 | 0.98 | 0.88 |",
            "| HORT | σ=0.1 | 7.67 | 0.60 | 0.85 | 1.3 | 0.96 | 0.93 |",
            "| HORT | σ=0.5 | 36.11 | 0.54 | 0.79 | 1.6 | 0.91 | 1.02 |",
        ],
    },
];

fn split_row(line: &str) -> Vec<String> {
    line.trim().trim_matches('|').split('|').map(|c| c.trim().to_string()).collect()
}

fn unbold(s: &str) -> &str {
    s.strip_prefix("**").and_then(|s| s.strip_suffix("**")).unwrap_or(s)
}

/// What `report` shows for a cell printed `printed`: `–` for an empty cell,
/// a fraction as an integer percentage (the paper's fractions have two
/// decimals), the printed text otherwise.
fn expected(printed: &str, fraction: bool) -> String {
    match printed {
        "-" => "–".into(),
        p if fraction => {
            let v: f64 = p.parse().unwrap();
            let pct = v * 100.0;
            assert!((pct - pct.round()).abs() < 1e-9, "{p} has more than two decimals");
            format!("{}", pct.round() as i64)
        }
        p => p.into(),
    }
}

fn report(args: &[&str]) -> (Option<i32>, String, String) {
    let mut full = vec!["report", "--paper-dir", concat!(env!("CARGO_MANIFEST_DIR"), "/reports/paper")];
    full.extend_from_slice(args);
    let o = hortbench(&full);
    (o.status.code(), String::from_utf8_lossy(&o.stdout).into_owned(), String::from_utf8_lossy(&o.stderr).into_owned())
}

/// The body rows of the Markdown table in `out` (after the alignment line).
fn md_body(out: &str) -> Vec<Vec<String>> {
    out.lines().skip_while(|l| !l.starts_with("|:---")).skip(1).take_while(|l| l.starts_with('|')).map(split_row).collect()
}

#[test]
fn every_table_is_printed_as_the_paper_prints_it() {
    let mut total = 0;
    for t in &TABLES {
        let (code, out, err) = report(&["--paper", t.id]);
        assert_eq!(code, Some(0), "{}: {err}", t.id);
        assert_eq!(out.lines().find(|l| l.starts_with("| Method |")), Some(t.header), "{}:\n{out}", t.id);
        let body = md_body(&out);
        assert_eq!(body.len(), t.rows.len(), "{}: rows\n{out}", t.id);
        let ncols = split_row(t.header).len();
        let mut printed_cells = 0;
        let mut shown_cells = 0;
        for (paper_line, got) in t.rows.iter().zip(&body) {
            let paper = split_row(paper_line);
            assert_eq!(got.len(), ncols, "{}: {got:?}", t.id);
            assert_eq!(got[1], "reported", "{}: {got:?}", t.id);
            let (desc, metrics) = paper.split_at(t.descriptors.len());
            assert_eq!(metrics.len(), t.fraction.len(), "{}: {paper_line}", t.id);
            let mut method = "HORT".to_string(); // the ablations print no method: they are HORT's
            for (d, at) in desc.iter().zip(t.descriptors) {
                match at {
                    None => method = d.clone(),
                    Some(i) => assert_eq!(&got[*i], d.strip_prefix("σ=").unwrap_or(d), "{}: {paper_line} against {got:?}", t.id),
                }
            }
            assert_eq!(got[0], method, "{}: {paper_line}", t.id);
            let first = ncols - metrics.len();
            for (k, (p, &frac)) in metrics.iter().zip(t.fraction).enumerate() {
                assert_eq!(unbold(&got[first + k]), expected(p, frac), "{} {method}, column {k}: paper {p}, report {}", t.id, got[first + k]);
                printed_cells += usize::from(p != "-");
                shown_cells += usize::from(got[first + k] != "–");
            }
        }
        assert_eq!(printed_cells, t.cells, "{}: printed cells (counted by hand from the paper)", t.id);
        assert_eq!(shown_cells, t.cells, "{}: cells report shows", t.id);
        // The data hold exactly those cells: none lost, none added.
        let rows = hortbench::report::paper::read_dir(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("reports/paper")).unwrap();
        assert_eq!(rows.iter().filter(|r| r.table == t.id).count(), t.cells, "{}: rows in reports/paper", t.id);
        // Without runs: no Data or scored column, nothing measured.
        assert!(!out.contains("| measured |") && !out.contains("scored / samples"), "{}:\n{out}", t.id);
        // Every converted cell has its note.
        if t.fraction.contains(&true) {
            assert!(out.contains("- Cr of every reported row: printed in the paper as a fraction (0.98 = 98 %), shown in % (× 100, an exact decimal shift)."), "{}:\n{out}", t.id);
        } else {
            assert!(!out.contains("as a fraction"), "{}:\n{out}", t.id);
        }
        total += t.cells;
    }
    assert_eq!(total, 229);
    let rows = hortbench::report::paper::read_dir(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("reports/paper")).unwrap();
    assert_eq!(rows.len(), 229, "reports/paper holds the eight tables and nothing else");
}

/// The DexYCB table (HO3D and DexYCB), in full, in booktabs LaTeX.
#[test]
fn the_dexycb_table_in_latex() {
    let (code, out, err) = report(&["--paper", "ho3d-dexycb", "--format", "tex"]);
    assert_eq!(code, Some(0), "{err}");
    let lines: Vec<&str> = out.lines().collect();
    let expect = [
        "\\begin{tabular}{llrrrrrr}",
        "\\toprule",
        " &  & \\multicolumn{3}{c}{HO3D} & \\multicolumn{3}{c}{DexYCB} \\\\",
        "\\cmidrule(lr){3-5} \\cmidrule(lr){6-8}",
        "Method & Source & FS@5mm $\\uparrow$ & FS@10mm $\\uparrow$ & CD [cm$^2$] $\\downarrow$ & FS@5mm $\\uparrow$ & FS@10mm $\\uparrow$ & CD [cm$^2$] $\\downarrow$ \\\\",
        "\\midrule",
        "HO & reported & 0.11 & 0.22 & 41.9 & 0.38 & 0.64 & 4.2 \\\\",
        "GF & reported & 0.12 & 0.24 & 49.6 & 0.39 & 0.66 & 4.5 \\\\",
        "IHOI & reported & 0.28 & 0.50 & 15.3 & – & – & – \\\\",
        "AlignSDF & reported & – & – & – & 0.41 & 0.68 & 3.9 \\\\",
        "gSDF & reported & – & – & – & 0.44 & 0.71 & 3.4 \\\\",
        "DDF-HO & reported & 0.27 & 0.40 & 8.6 & – & – & – \\\\",
        "D-SCO & reported & 0.41 & 0.63 & 3.4 & \\textbf{0.63} & 0.82 & 1.3 \\\\",
        "HORT & reported & \\textbf{0.45} & \\textbf{0.72} & \\textbf{2.6} & \\textbf{0.63} & \\textbf{0.85} & \\textbf{1.1} \\\\",
        "\\bottomrule",
    ];
    let start = lines.iter().position(|l| *l == expect[0]).unwrap_or_else(|| panic!("{out}"));
    assert_eq!(&lines[start..start + expect.len()], expect, "{out}");
    // Every table has as many LaTeX body rows as the paper.
    for t in &TABLES {
        let (_, out, _) = report(&["--paper", t.id, "--format", "tex"]);
        assert_eq!(out.lines().filter(|l| l.contains(" & reported & ")).count(), t.rows.len(), "{}:\n{out}", t.id);
        assert!(out.contains("\\multicolumn") || !t.header.contains(": "), "{}", t.id);
    }
    // The hand-noise table: σ and E_h in LaTeX, Cr in % with the note.
    let (_, out, _) = report(&["--paper", "hand-noise", "--format", "tex"]);
    assert!(out.contains("Method & Source & noise $\\sigma$ & $E_h$ [mm] $\\downarrow$ &"), "{out}");
    assert!(out.contains("HORT & reported & 0.1 & 7.67 & 0.60 & 0.85 & 1.3 & 96 & 0.93 \\\\"), "{out}");
    assert!(out.contains("printed in the paper as a fraction (0.98 = 98 \\%), shown in \\% (x 100"), "{out}");
}

/// The rows above are the transcription's, verbatim.
#[test]
#[cfg_attr(not(hortbench_shared), ignore = "needs ../shared/spec/paper_tables.md (or HORTBENCH_SHARED_DIR)")]
fn the_rows_above_are_the_transcription() {
    let Some(p) = shared_file("spec/paper_tables.md", "the_rows_above_are_the_transcription") else { return };
    let text = std::fs::read_to_string(p).unwrap();
    let sections: Vec<&str> = text.split("\n## ").skip(1).collect();
    assert_eq!(sections.len(), 8);
    for (t, s) in TABLES.iter().zip(&sections) {
        let rows: Vec<&str> = s.lines().filter(|l| l.starts_with('|')).skip(2).collect();
        assert_eq!(rows, t.rows, "{}", t.id);
    }
}
