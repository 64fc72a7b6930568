//! Reliability of the run store (issue 23): runs killed at random moments
//! resume to the very bytes of an uninterrupted run, and no killed folder is
//! read as a valid but wrong result; a second run into a folder another live
//! process writes is refused, a dead process's lock taken over; unwritable
//! and full disks give a clear error and leave earlier results intact.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn cmd(work: &Path, args: &[&str]) -> Command {
    let mut c = Command::new(common::binary());
    c.current_dir(work).env("HORTBENCH_CACHE_DIR", work.join("cache")).args(args);
    c
}

fn run(work: &Path, args: &[&str]) -> Output {
    cmd(work, args).output().unwrap()
}


fn same_tree(a: &Path, b: &Path) -> Result<(), String> {
    let (x, y) = (common::tree(a), common::tree(b));
    let names = |t: &[(PathBuf, Vec<u8>)]| t.iter().map(|e| e.0.display().to_string()).collect::<Vec<_>>();
    if names(&x) != names(&y) {
        return Err(format!("files differ: {:?} vs {:?}", names(&x), names(&y)));
    }
    let changed: Vec<String> = x.iter().zip(&y).filter(|(p, q)| p.1 != q.1).map(|(p, _)| p.0.display().to_string()).collect();
    if changed.is_empty() { Ok(()) } else { Err(format!("bytes differ: {changed:?}")) }
}

const RUN: [&str; 14] = [
    "run", "--root", "synth", "--predictor", "gt,gt-noisy,palm-sphere", "--gt-points", "20000", "--pred-points", "20000", "--out", "out",
    "--threads", "2", "--quiet",
];

fn bench(work: &Path, n: usize) {
    hortbench::datasets::synth::generate(&work.join("synth"), 2025, n).unwrap();
}

/// A deterministic stream of choices (an LCG; the seed is in the test name).
struct Choices(u64);

impl Choices {
    fn below(&mut self, n: u64) -> u64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 33) % n.max(1)
    }
}

/// When a trial kills the run: by progress, not by the clock (the machine's
/// load changes how long a run takes).
#[derive(Debug, Clone, Copy)]
enum KillAt {
    /// A few milliseconds after the start (loading, GT sampling).
    Early(u64),
    /// Once `n` sample lines are in the stores of the run's methods (appends).
    Lines(usize),
    /// Once a method's reports are being written (its per_sample.csv exists).
    Reports(usize),
}

fn lines_in_stores(out: &Path) -> usize {
    ["gt", "gt-noisy", "palm-sphere"]
        .iter()
        .map(|m| std::fs::read(out.join(m).join("samples.jsonl")).map(|b| b.iter().filter(|&&c| c == b'\n').count()).unwrap_or(0))
        .sum()
}

fn reached(at: KillAt, out: &Path, start: Instant) -> bool {
    match at {
        KillAt::Early(ms) => start.elapsed() >= Duration::from_millis(ms),
        KillAt::Lines(n) => lines_in_stores(out) >= n,
        KillAt::Reports(k) => out.join(["gt", "gt-noisy", "palm-sphere"][k]).join("per_sample.csv").exists(),
    }
}

/// The readers of a run folder either refuse a killed folder or give the
/// reference answer: `report` (needs summary.json), `rescore` (needs every
/// sample), `compare` (against the reference run).
fn readers_refuse_or_agree(work: &Path, reference: &Path) -> Result<(), String> {
    let out = work.join("out/synth-test");
    for m in ["gt", "gt-noisy", "palm-sphere"] {
        let dir = out.join(m);
        if !dir.exists() {
            continue;
        }
        let r = run(work, &["report", dir.to_str().unwrap()]);
        if r.status.code() == Some(0) {
            let want = run(work, &["report", reference.join("synth-test").join(m).to_str().unwrap()]);
            if r.stdout != want.stdout {
                return Err(format!("report read a killed {m} folder as a different valid run"));
            }
        }
        let rescored = work.join(format!("rescored-{m}"));
        let _ = std::fs::remove_dir_all(&rescored);
        let r = run(work, &["rescore", dir.to_str().unwrap(), "--out", rescored.to_str().unwrap(), "--fscore-mm", "3"]);
        if r.status.code() == Some(0) {
            let want_dir = work.join(format!("rescored-ref-{m}"));
            let _ = std::fs::remove_dir_all(&want_dir);
            let w = run(work, &["rescore", reference.join("synth-test").join(m).to_str().unwrap(), "--out", want_dir.to_str().unwrap(), "--fscore-mm", "3"]);
            assert_eq!(w.status.code(), Some(0));
            if std::fs::read(rescored.join("per_sample.csv")).ok() != std::fs::read(want_dir.join("per_sample.csv")).ok() {
                return Err(format!("rescore read a killed {m} folder as a different valid run"));
            }
        }
    }
    let r = run(work, &["compare", out.to_str().unwrap(), reference.join("synth-test").to_str().unwrap(), "--tol", "*=0"]);
    match r.status.code() {
        Some(0) | Some(2) => Ok(()),
        other => Err(format!("compare of a killed folder: exit {other:?}: {}", String::from_utf8_lossy(&r.stdout))),
    }
}

#[test]
fn twenty_kills_at_seeded_moments_seed_2026_resume_byte_identical() {
    let tmp = tempfile::tempdir().unwrap();
    let base = tmp.path().join("base");
    std::fs::create_dir_all(&base).unwrap();
    bench(&base, 8);
    // The uninterrupted run, and how long it takes.
    let refdir = tmp.path().join("ref");
    common_copy(&base, &refdir);
    let t = Instant::now();
    let o = run(&refdir, &RUN);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let full_ms = t.elapsed().as_millis() as u64;
    let samples = 8 * 3;
    let mut choose = Choices(2026);
    let mut problems = Vec::new();
    let mut killed_running = 0;
    for k in 0..20 {
        let work = tmp.path().join(format!("kill-{k}"));
        common_copy(&base, &work);
        // During loading and sampling, an append, or the reports.
        let at = match choose.below(4) {
            0 => KillAt::Early(5 + choose.below(300)),
            1 | 2 => KillAt::Lines(1 + choose.below(samples as u64 - 1) as usize),
            _ => KillAt::Reports(choose.below(3) as usize),
        };
        let out = work.join("out/synth-test");
        let mut child = cmd(&work, &RUN).stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
        let start = Instant::now();
        let mut running = true;
        while !reached(at, &out, start) {
            if child.try_wait().unwrap().is_some() {
                running = false;
                break;
            }
            std::thread::sleep(Duration::from_micros(200));
        }
        if running && child.try_wait().unwrap().is_none() {
            killed_running += 1;
        }
        let _ = child.kill(); // SIGKILL
        let _ = child.wait();
        let delay = format!("{at:?} ({} ms)", start.elapsed().as_millis());
        if let Err(e) = readers_refuse_or_agree(&work, &refdir.join("out")) {
            problems.push(format!("kill {k} at {delay}: {e}"));
        }
        let o = run(&work, &[&RUN[..], &["--resume"]].concat());
        if o.status.code() != Some(0) {
            problems.push(format!("kill {k} at {delay}: resume exit {:?}: {}", o.status.code(), String::from_utf8_lossy(&o.stderr)));
            continue;
        }
        if let Err(e) = same_tree(&refdir.join("out"), &work.join("out")) {
            problems.push(format!("kill {k} at {delay}: resumed run differs: {e}"));
        }
    }
    eprintln!("20 kills (seed 2026) of a {full_ms} ms run; {killed_running} hit the running process");
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    assert!(killed_running >= 10, "only {killed_running} of 20 kills hit the run: the run is too short for the test");
}

fn common_copy(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let p = e.unwrap().path();
        let t = to.join(p.file_name().unwrap());
        if p.is_dir() {
            common_copy(&p, &t);
        } else {
            std::fs::copy(&p, &t).unwrap();
        }
    }
}

#[test]
fn a_second_run_into_a_live_runs_folder_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let work = tmp.path();
    bench(work, 8);
    let mut first = cmd(work, &RUN).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap();
    let lock = work.join("out/synth-test/gt/.hortbench.lock");
    let t = Instant::now();
    while !lock.exists() && t.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(lock.exists(), "the first run never took the lock");
    let second = run(work, &[&RUN[..], &["--resume"]].concat());
    let first_pid = first.id();
    let out = first.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let err = String::from_utf8_lossy(&second.stderr);
    // The second either met the live lock, or (rarely) came after the first finished.
    if second.status.code() == Some(2) {
        assert!(err.contains(&format!("being written by process {first_pid}")), "{err}");
    } else {
        assert_eq!(second.status.code(), Some(0), "{err}");
    }
    assert!(!lock.exists(), "the lock is released when the run ends");
    // A lock left by a process that is gone is taken over.
    let mut gone = Command::new("true").spawn().unwrap();
    let gone_pid = gone.id();
    gone.wait().unwrap();
    std::fs::write(&lock, format!("{gone_pid}\n")).unwrap();
    let o = run(work, &[&RUN[..], &["--resume"]].concat());
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains(&format!("taking over the lock of process {gone_pid}")), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!lock.exists());
}

/// A tmpfs mounted for the test (root only; the guard unmounts it).
struct Mount(PathBuf);

impl Mount {
    fn new(at: &Path, opts: &str) -> Option<Mount> {
        std::fs::create_dir_all(at).unwrap();
        let ok = Command::new("mount").args(["-t", "tmpfs", "-o", opts, "tmpfs"]).arg(at).stderr(Stdio::null()).status().is_ok_and(|s| s.success());
        ok.then(|| Mount(at.to_path_buf()))
    }
}

impl Drop for Mount {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

#[test]
fn unwritable_and_full_disks_give_an_error_and_keep_earlier_results() {
    let tmp = tempfile::tempdir().unwrap();
    let work = tmp.path();
    bench(work, 4);
    let small = ["--gt-points", "2000", "--pred-points", "2000", "--builtin-points", "2000"];
    let Some(ro) = Mount::new(&work.join("ro"), "ro,size=1m") else {
        eprintln!("SKIPPED unwritable_and_full_disks: mounting a tmpfs needs root (run the suite as root, as CI does)");
        return;
    };
    // A read-only --out, and a read-only cache.
    let o = run(work, &[&["run", "--root", "synth", "--predictor", "gt", "--out", "ro/out"][..], &small].concat());
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("ro/out") && err.contains("Read-only file system"), "{err}");
    let o = run(work, &[&["run", "--root", "synth", "--predictor", "gt", "--out", "out", "--cache-dir", "ro/cache"][..], &small].concat());
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("GT sample cache cannot be written") && err.contains("--no-gt-cache"), "{err}");
    assert!(!work.join("out").exists());
    drop(ro);
    // A disk that fills up midway: an earlier run stays as it was.
    let Some(_full) = Mount::new(&work.join("small"), "size=400k") else { panic!("tmpfs mounted once, not twice") };
    let o = run(work, &[&["run", "--root", "synth", "--predictor", "gt", "--out", "small/out", "--no-gt-cache"][..], &small].concat());
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let earlier = common::tree(&work.join("small/out/synth-test/gt"));
    // Fill the disk, then free half of what a run writes: the next run
    // starts, and its writes fail midway.
    let run_bytes: u64 = earlier.iter().map(|e| e.1.len() as u64).sum();
    let filler = work.join("small/filler");
    {
        use std::io::Write;
        let mut f = std::fs::File::create(&filler).unwrap();
        let chunk = vec![1u8; 4096];
        while f.write_all(&chunk).and_then(|_| f.flush()).is_ok() {}
        let len = f.metadata().unwrap().len();
        f.set_len(len.saturating_sub(run_bytes / 2)).unwrap();
    }
    let o = run(work, &[&["run", "--root", "synth", "--predictor", "gt-noisy", "--out", "small/out", "--no-gt-cache"][..], &small].concat());
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("No space left on device") && err.contains("small/out"), "{err}");
    assert!(common::tree(&work.join("small/out/synth-test/gt")) == earlier, "the earlier run changed");
    assert!(!work.join("small/out/synth-test/gt-noisy/summary.json").exists(), "no finished-looking folder");
}
