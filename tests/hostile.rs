//! Hostile sizes (issue 23): files that claim far more than they hold, or
//! inflate far beyond their size, are refused with an error naming the file
//! before the reader allocates more than a stated bound. The bound is
//! measured: this test binary counts the bytes it allocates (a counting
//! global allocator), and every case must stay under 2 × its file's size
//! plus 8 MiB — the zip bombs too, since their declared sizes are refused
//! before anything is inflated (npz: 1 GiB in all; checkpoints: 100 × each
//! entry's compressed size).

use hortbench::formats::pickle::writer::{PyObj, Style, write};
use std::alloc::{GlobalAlloc, Layout, System};
use std::io::Write;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static CURRENT: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(l) };
        if !p.is_null() {
            let now = CURRENT.fetch_add(l.size(), Ordering::Relaxed) + l.size();
            PEAK.fetch_max(now, Ordering::Relaxed);
        }
        p
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) };
        CURRENT.fetch_sub(l.size(), Ordering::Relaxed);
    }
}

#[global_allocator]
static A: Counting = Counting;

/// Runs `f` and returns its result and the most bytes allocated at once
/// above what was allocated when it started.
fn peak<T>(f: impl FnOnce() -> T) -> (T, usize) {
    let base = CURRENT.load(Ordering::Relaxed);
    PEAK.store(base, Ordering::Relaxed);
    let r = f();
    (r, PEAK.load(Ordering::Relaxed).saturating_sub(base))
}

const SLACK: usize = 8 << 20;

/// Asserts `read(path)` fails with a message naming the file and `needle`,
/// allocating at most `bound` bytes.
#[track_caller]
fn refused<T: std::fmt::Debug>(what: &str, path: &Path, bound: usize, needle: &str, read: impl FnOnce(&Path) -> Result<T, String>) {
    let (r, used) = peak(|| read(path));
    let e = r.expect_err(what);
    let name = path.file_name().unwrap().to_str().unwrap();
    assert!(e.contains(name) && e.contains(needle), "{what}: {e}");
    assert!(used <= bound, "{what}: allocated {used} bytes, bound {bound}");
}

fn file_bound(p: &Path) -> usize {
    2 * std::fs::metadata(p).unwrap().len() as usize + SLACK
}

// One test: the allocation counter is global, so the cases run one after the other.
#[test]
fn hostile_sizes_are_refused_within_a_bound() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();

    // PLY: a 75-byte binary file claiming 10¹¹ vertices without properties,
    // and one claiming 10¹² floats.
    let p = d.join("no-props.ply");
    std::fs::write(&p, "ply\nformat binary_little_endian 1.0\nelement vertex 100000000000\nend_header\n").unwrap();
    refused("PLY without properties", &p, file_bound(&p), "no property", |p| hortbench::formats::ply::read_mesh(p).map_err(|e| e.to_string()));
    let p = d.join("claims.ply");
    std::fs::write(&p, "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\nproperty float x\nproperty float y\nproperty float z\nend_header\n\0\0\0\0").unwrap();
    refused("PLY claiming 10^12 vertices", &p, file_bound(&p), "bytes follow", |p| hortbench::formats::ply::read_points(p).map_err(|e| e.to_string()));

    // NPY: a header claiming 10¹² rows.
    let p = d.join("claims.npy");
    let mut h = "{'descr': '<f4', 'fortran_order': False, 'shape': (1000000000000, 3), }".to_string();
    while (10 + h.len() + 1) % 64 != 0 {
        h.push(' ');
    }
    h.push('\n');
    let mut b = b"\x93NUMPY\x01\x00".to_vec();
    b.extend((h.len() as u16).to_le_bytes());
    b.extend(h.as_bytes());
    b.extend([0u8; 12]);
    std::fs::write(&p, &b).unwrap();
    refused("NPY claiming 10^12 rows", &p, file_bound(&p), "rows", |p| hortbench::formats::npy::read_points(p).map_err(|e| e.to_string()));

    // Pickle: a numpy array claiming 10¹² elements with 8 bytes of data.
    let p = d.join("claims.pkl");
    std::fs::write(&p, write(&PyObj::array("<f8", &[1_000_000, 1_000_000], vec![0u8; 8]), Style::Py3Protocol3)).unwrap();
    refused("pickle array claiming 10^12 elements", &p, file_bound(&p), "", |p| {
        let bytes = std::fs::read(p).unwrap();
        hortbench::formats::pickle::from_bytes(&bytes, p).map_err(|e| e.to_string())
    });

    // safetensors: a header claiming a 10⁶ × 10⁶ tensor, and one whose
    // shape overflows usize.
    for (name, shape) in [("claims.safetensors", "[1000000, 1000000]"), ("overflow.safetensors", "[4294967296, 4294967296, 16]")] {
        let p = d.join(name);
        let header = format!("{{\"w\": {{\"dtype\": \"F32\", \"shape\": {shape}, \"data_offsets\": [0, 4]}}}}");
        let mut b = (header.len() as u64).to_le_bytes().to_vec();
        b.extend(header.as_bytes());
        b.extend([0u8; 4]);
        std::fs::write(&p, &b).unwrap();
        refused(name, &p, file_bound(&p), "data_offsets", |p| hortbench::model::hort::Checkpoint::load(p).map(|_| ()).map_err(|e| e.to_string()));
    }

    // OBJ: a 3 MiB line, and tobj's overflowing normal index.
    let p = d.join("long-line.obj");
    let mut text = String::from("v 0 0 0\nv 1 0 0\nv 0 1 0\nf");
    text.extend(std::iter::repeat_n(" 1", 3 << 19));
    std::fs::write(&p, &text).unwrap();
    refused("OBJ with a 3 MiB line", &p, file_bound(&p), "KiB", |p| hortbench::formats::read_mesh(p).map_err(|e| e.to_string()));
    let p = d.join("huge-index.obj");
    std::fs::write(&p, "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1/1/8888888888888888880 2 3\nf 1/-5 2 3\n").unwrap();
    refused("OBJ with a huge vn index", &p, file_bound(&p), "refers to no record", |p| hortbench::formats::read_mesh(p).map_err(|e| e.to_string()));

    // Deeply nested JSON: a prediction and an annotation file.
    let nested = format!("{{\"pointclouds_up\": {}0{}}}", "[".repeat(100_000), "]".repeat(100_000));
    let p = d.join("nested.json");
    std::fs::write(&p, &nested).unwrap();
    refused("nested prediction JSON", &p, file_bound(&p), "recursion limit", |p| {
        let bytes = std::fs::read(p).unwrap();
        hortbench::formats::hort_json::parse(&bytes).map_err(|e| format!("{}: {e}", p.display()))
    });

    let root = d.join("nested-layout");
    std::fs::create_dir_all(root.join("splits")).unwrap();
    std::fs::create_dir_all(root.join("data")).unwrap();
    std::fs::write(root.join("splits/test.json"), r#"["00000010"]"#).unwrap();
    let p = root.join("data/synth_test.json");
    std::fs::write(&p, format!("{{\"annotations\": {}{}}}", "[".repeat(100_000), "]".repeat(100_000))).unwrap();
    refused("nested annotation JSON", &p, file_bound(&p), "recursion limit", |_| {
        hortbench::datasets::layout::load(&root, &hortbench::datasets::synth::layout()).map(|_| ()).map_err(|e| e.to_string())
    });

    // npz: members whose declared sizes add up to more than the 1 GiB cap
    // (one deflated 100 MiB member of zeros, copied raw 11 times).
    let p = d.join("bomb.npz");
    let member = {
        let mut zw = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
        let opts = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated).large_file(true);
        zw.start_file("a.npy", opts).unwrap();
        let zeros = vec![0u8; 1 << 20];
        for _ in 0..100 {
            zw.write_all(&zeros).unwrap();
        }
        zw.finish().unwrap().into_inner()
    };
    {
        let mut src = zip::ZipArchive::new(std::io::Cursor::new(member)).unwrap();
        let mut zw = zip::ZipWriter::new(std::fs::File::create(&p).unwrap());
        for k in 0..11 {
            zw.raw_copy_file_rename(src.by_index_raw(0).unwrap(), format!("m{k}.npy")).unwrap();
        }
        zw.finish().unwrap();
    }
    refused("npz bomb", &p, file_bound(&p), "zip bomb", |p| hortbench::formats::npz::read(p).map(|_| ()).map_err(|e| e.to_string()));

    // A checkpoint zip with a deflated entry of ratio ~1000.
    let p = d.join("bomb.pth.tar");
    {
        let mut zw = zip::ZipWriter::new(std::fs::File::create(&p).unwrap());
        let stored = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
        let deflated = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
        zw.start_file("archive/data.pkl", stored).unwrap();
        zw.write_all(b"\x80\x02}q\x00.").unwrap();
        zw.start_file("archive/data/0", deflated).unwrap();
        zw.write_all(&vec![0u8; 20 << 20]).unwrap();
        zw.finish().unwrap();
    }
    refused("checkpoint zip bomb", &p, file_bound(&p), "zip bomb", |p| hortbench::model::hort::Checkpoint::load(p).map(|_| ()).map_err(|e| e.to_string()));
}
