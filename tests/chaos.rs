//! Chaos: `kill -9` at random points of `shopfloor train`, `shopfloor eval`, `shopfloor detector
//! dataset` + `detector train` and the Slurm array tasks (`deploy/slurm/*.sbatch` run by bash
//! with the variables Slurm sets, so no Slurm daemons are needed), each time followed by a rerun
//! with `--resume`, must lose, duplicate and tear no row and end with the bytes of an
//! uninterrupted run.
//!
//! Each command (a list of steps run in order in one folder) is first run uninterrupted: the
//! reference, which also gives its duration `D`. Then a seeded RNG draws kill delays uniform in
//! `(0, D)`. An attempt runs the steps from the first unfinished one and, when its delay has
//! passed, kills the whole process group with SIGKILL (bash and the `shopfloor` it started: a
//! lost node); the next attempt reruns the step it interrupted. After every kill each CSV file
//! of the command must consist of complete rows that are the reference's first rows (a torn last
//! line is counted: resume drops it), every row parsed. When an attempt finishes, every file
//! of the folder is compared with the reference byte for byte (a training `summary.json` without
//! the invocation's timings: `wall_seconds`, `steps_per_second`, `phase_seconds`,
//! `resumed_from`), and the next round starts in an empty folder until every kill is done.
//!
//! `cargo test --workspace --test chaos` runs a bounded version (2 kills per command);
//! `cargo test --workspace --test chaos -- --ignored --nocapture` the full one (10 kills per
//! command, 40 in all) and prints the kills, rounds and rows checked.
//!
//! Also here: writes that fail (a file-size limit, `RLIMIT_FSIZE`, with SIGXFSZ ignored so a
//! write fails with EFBIG as on a full disk; a folder in the way of a file; a read-only folder
//! when not root) end with exit code 1 and a message naming the file and the OS error, never a
//! panic, leave the earlier results intact and no temp file behind, and a rerun with
//! `--resume` completes them to the reference bytes.
#![cfg(unix)]

use std::collections::BTreeMap;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

const BIN: &str = env!("CARGO_BIN_EXE_shopfloor");

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// One command line of a case, run in the case's folder.
#[derive(Clone)]
struct Step {
    program: PathBuf,
    args: Vec<String>,
    env: Vec<(String, String)>,
}

impl Step {
    fn shopfloor(args: &[&str]) -> Self {
        Self {
            program: BIN.into(),
            args: args.iter().map(|s| s.to_string()).collect(),
            env: Vec::new(),
        }
    }

    /// A Slurm array task: `bash SCRIPT ARGS` with the array variables set.
    fn array_task(script: &str, args: &[&str], index: usize, count: usize) -> Self {
        let mut a = vec![
            repo()
                .join("deploy/slurm")
                .join(script)
                .display()
                .to_string(),
        ];
        a.extend(args.iter().map(|s| s.to_string()));
        Self {
            program: "bash".into(),
            args: a,
            env: vec![
                ("SLURM_ARRAY_TASK_ID".into(), index.to_string()),
                ("SLURM_ARRAY_TASK_COUNT".into(), count.to_string()),
                ("SLURM_ARRAY_JOB_ID".into(), "7".into()),
                ("SLURM_CPUS_PER_TASK".into(), "1".into()),
                ("SHOPFLOOR".into(), BIN.into()),
            ],
        }
    }

    fn command(&self, dir: &Path, log: &Path) -> Command {
        let mut c = Command::new(&self.program);
        c.args(&self.args)
            .current_dir(dir)
            .env("SHOPFLOOR_NO_PROGRESS", "1")
            .envs(self.env.iter().map(|(k, v)| (k, v)))
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(log).unwrap())
            // Its own process group, so that a kill takes bash and its children together.
            .process_group(0);
        c
    }

    fn show(&self) -> String {
        let program = self.program.file_name().unwrap().to_string_lossy();
        format!("{program} {}", self.args.join(" "))
    }
}

/// A command under test: input files, steps, and the CSV files checked after every kill.
struct Case {
    name: &'static str,
    inputs: Vec<(&'static str, String)>,
    steps: Vec<Step>,
    csvs: Vec<String>,
}

/// What a case's chaos run did.
#[derive(Debug, Default)]
struct Tally {
    kills: usize,
    rounds: usize,
    attempts: usize,
    rows_checked: usize,
    torn_lines_seen: usize,
    files_compared: usize,
}

fn prepare(case: &Case, dir: &Path) {
    if dir.exists() {
        std::fs::remove_dir_all(dir).unwrap();
    }
    std::fs::create_dir_all(dir).unwrap();
    for (name, text) in &case.inputs {
        std::fs::write(dir.join(name), text).unwrap();
    }
}

fn kill_group(child: &mut Child) {
    // SAFETY: plain libc call on a process group this test created.
    unsafe { libc::kill(-(child.id() as i32), libc::SIGKILL) };
    child.wait().unwrap();
}

/// Runs a step to its end; panics with its log when it fails.
fn run_step(step: &Step, dir: &Path, log: &Path) {
    let status = step.command(dir, log).status().unwrap();
    assert!(
        status.success(),
        "`{}` in {} failed ({status}):\n{}",
        step.show(),
        dir.display(),
        std::fs::read_to_string(log).unwrap_or_default()
    );
}

/// Runs the steps from `*next` on; kills the running one when `deadline` passes. Returns
/// whether every step finished.
fn attempt(case: &Case, dir: &Path, log: &Path, next: &mut usize, deadline: Instant) -> bool {
    while *next < case.steps.len() {
        let step = &case.steps[*next];
        let mut child = step.command(dir, log).spawn().unwrap();
        loop {
            if let Some(status) = child.try_wait().unwrap() {
                assert!(
                    status.success(),
                    "`{}` in {} failed ({status}):\n{}",
                    step.show(),
                    dir.display(),
                    std::fs::read_to_string(log).unwrap_or_default()
                );
                *next += 1;
                break;
            }
            if Instant::now() >= deadline {
                kill_group(&mut child);
                return false;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }
    true
}

/// Every file under `dir` (relative paths), logs excluded.
fn files(dir: &Path) -> Vec<PathBuf> {
    fn walk(root: &Path, d: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(d).unwrap() {
            let e = e.unwrap();
            let p = e.path();
            if e.file_type().unwrap().is_dir() {
                if e.file_name() != "logs" {
                    walk(root, &p, out);
                }
            } else {
                out.push(p.strip_prefix(root).unwrap().to_path_buf());
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out.sort();
    out
}

/// A file's bytes as compared: a training summary loses the invocation's timings, and an
/// evaluation manifest where the experiment file lies (`experiment` is its absolute path and
/// `experiment_from_results` the path to it from the results folder, so replays find it; the
/// reference and each killed round use folders of their own).
fn comparable(path: &Path) -> Vec<u8> {
    let bytes = std::fs::read(path).unwrap();
    if path.file_name().is_some_and(|n| n == "manifest.json")
        && let Ok(serde_json::Value::Object(mut m)) = serde_json::from_slice(&bytes)
        && m.remove("experiment").is_some()
    {
        m.remove("experiment_from_results");
        return serde_json::to_vec_pretty(&m).unwrap();
    }
    if path.file_name().is_some_and(|n| n == "summary.json")
        && let Ok(serde_json::Value::Object(mut m)) = serde_json::from_slice(&bytes)
        && m.contains_key("wall_seconds")
    {
        for k in [
            "wall_seconds",
            "steps_per_second",
            "phase_seconds",
            "resumed_from",
        ] {
            m.remove(k);
        }
        return serde_json::to_vec_pretty(&m).unwrap();
    }
    bytes
}

/// Compares every file of `dir` with `reference`; returns how many files and CSV rows.
fn compare_folders(reference: &Path, dir: &Path) -> (usize, usize) {
    let (want, got) = (files(reference), files(dir));
    assert_eq!(
        got,
        want,
        "{} holds other files than the uninterrupted run's {}",
        dir.display(),
        reference.display()
    );
    let mut rows = 0;
    for f in &want {
        let (a, b) = (comparable(&reference.join(f)), comparable(&dir.join(f)));
        assert!(
            a == b,
            "{} differs from the uninterrupted run's",
            dir.join(f).display()
        );
        if f.extension().is_some_and(|e| e == "csv") {
            rows += parse_rows(&dir.join(f), &b);
        }
    }
    (want.len(), rows)
}

/// Parses every row of a CSV file (all with the header's number of fields); returns the rows.
fn parse_rows(path: &Path, bytes: &[u8]) -> usize {
    let mut r = csv::ReaderBuilder::new().from_reader(bytes);
    let width = r.headers().unwrap().len();
    let mut n = 0;
    for rec in r.records() {
        let rec = rec.unwrap_or_else(|e| panic!("{}: row {}: {e}", path.display(), n + 1));
        assert_eq!(
            rec.len(),
            width,
            "{}: row {} is torn",
            path.display(),
            n + 1
        );
        n += 1;
    }
    n
}

/// After a kill: each CSV holds complete rows that begin the reference's (and at most one
/// torn last line). Returns (rows checked, torn lines).
fn check_csvs_after_kill(case: &Case, reference: &Path, dir: &Path) -> (usize, usize) {
    let (mut rows, mut torn) = (0, 0);
    for rel in &case.csvs {
        let Ok(bytes) = std::fs::read(dir.join(rel)) else {
            continue;
        };
        let want = std::fs::read(reference.join(rel)).unwrap();
        let complete = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
        if complete < bytes.len() {
            torn += 1;
        }
        let (got, want) = (&bytes[..complete], &want[..]);
        assert!(
            want.starts_with(got),
            "{} after a kill is not a prefix of the uninterrupted run's: a row was lost, \
             duplicated or changed",
            dir.join(rel).display()
        );
        if !got.is_empty() {
            rows += parse_rows(&dir.join(rel), got);
        }
    }
    (rows, torn)
}

/// Runs the reference, then `kills` kills and resumes (in rounds); returns the tally.
fn chaos(case: &Case, root: &Path, kills: usize, seed: u64) -> Tally {
    let reference = root.join(case.name).join("reference");
    let logs = root.join(case.name).join("logs");
    std::fs::create_dir_all(&logs).unwrap();
    prepare(case, &reference);
    let started = Instant::now();
    for (i, s) in case.steps.iter().enumerate() {
        run_step(s, &reference, &logs.join(format!("reference-{i}.log")));
    }
    let d = started.elapsed();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut tally = Tally::default();
    while tally.kills < kills {
        tally.rounds += 1;
        let dir = root.join(case.name).join(format!("round-{}", tally.rounds));
        prepare(case, &dir);
        let mut next = 0;
        loop {
            tally.attempts += 1;
            let log = logs.join(format!("attempt-{}.log", tally.attempts));
            let deadline = if tally.kills < kills {
                Instant::now() + d.mul_f64(rng.random_range(0.0..1.0))
            } else {
                Instant::now() + Duration::from_secs(3600)
            };
            if attempt(case, &dir, &log, &mut next, deadline) {
                break;
            }
            tally.kills += 1;
            let (rows, torn) = check_csvs_after_kill(case, &reference, &dir);
            tally.rows_checked += rows;
            tally.torn_lines_seen += torn;
        }
        let (files, rows) = compare_folders(&reference, &dir);
        tally.files_compared += files;
        tally.rows_checked += rows;
        std::fs::remove_dir_all(&dir).unwrap();
    }
    eprintln!(
        "chaos {}: uninterrupted run {:.1} s; {} kills in {} rounds ({} attempts), {} rows checked \
         ({} torn last lines seen after kills, all dropped on resume), {} files compared, 0 failures",
        case.name,
        d.as_secs_f64(),
        tally.kills,
        tally.rounds,
        tally.attempts,
        tally.rows_checked,
        tally.torn_lines_seen,
        tally.files_compared
    );
    tally
}

// The commands.

/// A tiny training config of `total_steps` steps on the corridor.
fn train_config(total_steps: u64) -> String {
    format!(
        r#"(
    fusion: "late",
    seed: 4,
    total_steps: {total_steps},
    network: (hidden: 16, vector_hidden: 8),
    learning_starts: 100,
    train_freq: 2,
    batch_size: 16,
    replay_capacity: 2000,
    target_update: Hard(period: 100),
    exploration: (start: 1.0, end: 0.1, decay_steps: 800, shape: Linear),
    eval: (every_steps: 300, episodes: 2, seed: 77, validation_seed: 78, final_episodes: 3, keep_best: true),
    checkpoint_every: 250,
    num_envs: 2,
)"#
    )
}

fn train_case(total_steps: u64) -> Case {
    Case {
        name: "train",
        inputs: vec![("train.ron", train_config(total_steps))],
        steps: vec![Step::shopfloor(&[
            "train",
            "corridor",
            "--config",
            "train.ron",
            "--out",
            "run",
            "--resume",
        ])],
        csvs: vec!["run/episodes.csv".into(), "run/eval.csv".into()],
    }
}

/// An experiment of `seeds` seeds of two arms with short corridor episodes.
fn eval_experiment(seeds: u64) -> String {
    format!(
        r#"(name: "chaos", seeds: Range(start: 0, end: {seeds}), arms: [
    (name: "scripted", scenario: "corridor", policy: "scripted"),
    (name: "random", scenario: "corridor", policy: "random"),
], plots: (trajectories: 2))"#
    )
}

fn eval_case(seeds: u64) -> Case {
    Case {
        name: "eval",
        inputs: vec![("exp.ron", eval_experiment(seeds))],
        steps: vec![Step::shopfloor(&[
            "eval", "exp.ron", "--jobs", "2", "--out", "out", "--resume",
        ])],
        csvs: vec!["out/episodes.csv".into()],
    }
}

fn detector_case(frames: usize, epochs: usize) -> Case {
    let (frames, epochs) = (frames.to_string(), epochs.to_string());
    Case {
        name: "detector",
        inputs: Vec::new(),
        steps: vec![
            Step::shopfloor(&[
                "detector",
                "dataset",
                "factory_people",
                "--frames",
                &frames,
                "--shard-frames",
                "16",
                "--out",
                "data",
                "--resume",
            ]),
            Step::shopfloor(&[
                "detector",
                "train",
                "--data",
                "data",
                "--out",
                "det",
                "--epochs",
                &epochs,
                "--batch-size",
                "16",
                "--hidden",
                "16",
                "--resume",
            ]),
        ],
        csvs: vec!["det/training.csv".into()],
    }
}

/// A training sweep of two cells of `total_steps` steps each.
fn sweep(total_steps: u64) -> String {
    format!(
        r#"(
    name: "sweep",
    scenario: "corridor",
    seeds: [0, 1],
    arms: [(label: "Late DDQN", fusion: "late")],
    train: (
        total_steps: {total_steps},
        network: (hidden: 16, vector_hidden: 8),
        learning_starts: 60,
        train_freq: 2,
        replay_capacity: 1000,
        target_update: Hard(period: 30),
        exploration: (start: 1.0, end: 0.1, decay_steps: 300, shape: Linear),
        eval: (every_steps: 200, episodes: 2, seed: 77, final_episodes: 3),
        checkpoint_every: 150,
    ),
)"#
    )
}

const SHARDS: usize = 3;

/// The Slurm arrays as their tasks run: eval shards, the merge, training cells, the collect.
fn slurm_case(seeds: u64, total_steps: u64) -> Case {
    let mut steps: Vec<Step> = (0..SHARDS)
        .map(|i| {
            Step::array_task(
                "eval_array.sbatch",
                &["exp.ron", "eout", &SHARDS.to_string()],
                i,
                SHARDS,
            )
        })
        .collect();
    steps.push(Step::array_task("eval_merge.sbatch", &["eout"], 0, 1));
    steps.extend(
        (0..2).map(|i| Step::array_task("train_array.sbatch", &["sweep.ron", "tout"], i, 2)),
    );
    steps.push(Step::shopfloor(&[
        "experiment",
        "sweep.ron",
        "--collect",
        "--out",
        "tout",
    ]));
    let mut csvs: Vec<String> = (0..SHARDS)
        .map(|i| format!("eout/shard-{i}/episodes.csv"))
        .collect();
    for cell in ["late-ddqn-s0", "late-ddqn-s1"] {
        csvs.push(format!("tout/{cell}/episodes.csv"));
        csvs.push(format!("tout/{cell}/eval.csv"));
    }
    Case {
        name: "slurm",
        inputs: vec![
            ("exp.ron", eval_experiment(seeds)),
            ("sweep.ron", sweep(total_steps)),
        ],
        steps,
        csvs,
    }
}

/// The four commands: small (a second or two each) or, for the full run, a few times larger.
fn all_cases(full: bool) -> Vec<Case> {
    let k = if full { 4 } else { 1 };
    vec![
        train_case(1500 * k),
        eval_case(150 * k),
        detector_case(96 * k as usize, 4 + 2 * k as usize),
        slurm_case(150 * k, 600 * k),
    ]
}

fn run_all(kills: usize, full: bool) -> BTreeMap<&'static str, Tally> {
    let tmp = tempfile::tempdir().unwrap();
    let mut out = BTreeMap::new();
    for (i, case) in all_cases(full).iter().enumerate() {
        out.insert(case.name, chaos(case, tmp.path(), kills, 17 + i as u64));
    }
    let total: usize = out.values().map(|t| t.kills).sum();
    let rows: usize = out.values().map(|t| t.rows_checked).sum();
    eprintln!(
        "chaos: {total} kills, {rows} rows checked, 0 lost, duplicated or torn, every final file identical"
    );
    out
}

#[test]
fn killed_and_resumed_runs_end_with_the_uninterrupted_bytes() {
    let tallies = run_all(2, false);
    for t in tallies.values() {
        assert_eq!(t.kills, 2);
    }
}

#[test]
#[ignore = "the full chaos run (10 kills per command, 40 in all): minutes"]
fn forty_kills_lose_nothing() {
    let tallies = run_all(10, true);
    assert_eq!(tallies.values().map(|t| t.kills).sum::<usize>(), 40);
}

// Writes that fail.

/// Runs `shopfloor ARGS` in `dir` with a file-size limit of `fsize` bytes (SIGXFSZ ignored, so
/// a write past it fails with EFBIG like one on a full disk).
fn run_limited(dir: &Path, args: &[&str], fsize: Option<u64>) -> std::process::Output {
    let mut c = Command::new(BIN);
    c.args(args)
        .current_dir(dir)
        .env("SHOPFLOOR_NO_PROGRESS", "1");
    if let Some(limit) = fsize {
        // SAFETY: only async-signal-safe libc calls between fork and exec.
        unsafe {
            c.pre_exec(move || {
                libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
                let r = libc::rlimit {
                    rlim_cur: limit as libc::rlim_t,
                    rlim_max: limit as libc::rlim_t,
                };
                if libc::setrlimit(libc::RLIMIT_FSIZE, &r) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                Ok(())
            });
        }
    }
    c.output().unwrap()
}

/// A failed write: exit code 1, no panic, a message naming `file` (in `dir`) and `os_error`.
fn assert_write_error(out: &std::process::Output, file: &str, os_error: &str) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(stderr.contains(file), "the message names {file}: {stderr}");
    assert!(
        stderr.contains(os_error),
        "the message has `{os_error}`: {stderr}"
    );
}

fn no_temp_files(dir: &Path) {
    for f in files(dir) {
        let name = f.file_name().unwrap().to_string_lossy().to_string();
        assert!(
            !name.contains(".tmp-"),
            "{} was left behind",
            dir.join(&f).display()
        );
    }
}

fn ok(out: &std::process::Output) {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn is_root() -> bool {
    // SAFETY: a plain libc query.
    unsafe { libc::geteuid() == 0 }
}

#[test]
fn eval_write_failures_name_the_file_and_keep_the_rows() {
    let tmp = tempfile::tempdir().unwrap();
    let (reference, dir) = (tmp.path().join("reference"), tmp.path().join("limited"));
    for d in [&reference, &dir] {
        std::fs::create_dir_all(d).unwrap();
        std::fs::write(d.join("exp.ron"), eval_experiment(150)).unwrap();
    }
    let args = ["eval", "exp.ron", "--jobs", "2", "--out", "out", "--resume"];
    ok(&run_limited(&reference, &args, None));
    let csv = std::fs::read(reference.join("out/episodes.csv")).unwrap();
    let manifest = std::fs::metadata(reference.join("out/manifest.json"))
        .unwrap()
        .len();
    // Room for the manifest and about half the rows.
    let limit = (csv.len() as u64 / 2).max(manifest + 1);
    assert!(
        limit < csv.len() as u64,
        "the experiment is too small for this test"
    );
    let out = run_limited(&dir, &args, Some(limit));
    assert_write_error(&out, "episodes.csv", "File too large");
    let cut = std::fs::read(dir.join("out/episodes.csv")).unwrap();
    assert!(cut.ends_with(b"\n"), "a torn row was left in episodes.csv");
    assert!(
        csv.starts_with(&cut) && cut.len() > 200,
        "the rows written before are intact"
    );
    no_temp_files(&dir);

    // A folder where summary.json should go: the rename fails, the rows stay.
    std::fs::create_dir_all(dir.join("out/summary.json/x")).unwrap();
    let out = run_limited(&dir, &args, None);
    assert_write_error(&out, "summary.json", "");
    assert_eq!(std::fs::read(dir.join("out/episodes.csv")).unwrap(), csv);
    std::fs::remove_dir_all(dir.join("out/summary.json")).unwrap();
    no_temp_files(&dir);

    if is_root() {
        eprintln!("running as root: read-only folders cannot be tested (root writes anyway)");
    } else {
        use std::os::unix::fs::PermissionsExt;
        let p = dir.join("out");
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o555)).unwrap();
        let out = run_limited(&dir, &args, None);
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).unwrap();
        assert_write_error(&out, "out", "Permission denied");
    }
    ok(&run_limited(&dir, &args, None));
    compare_folders(&reference.join("out"), &dir.join("out"));
}

#[test]
fn train_write_failures_name_the_file_and_resume_to_the_same_bytes() {
    let tmp = tempfile::tempdir().unwrap();
    let (reference, dir) = (tmp.path().join("reference"), tmp.path().join("limited"));
    for d in [&reference, &dir] {
        std::fs::create_dir_all(d).unwrap();
        std::fs::write(d.join("train.ron"), train_config(1500)).unwrap();
    }
    let args = [
        "train",
        "corridor",
        "--config",
        "train.ron",
        "--out",
        "run",
        "--resume",
    ];
    ok(&run_limited(&reference, &args, None));
    let ckpt = std::fs::metadata(reference.join("run/checkpoint.safetensors"))
        .unwrap()
        .len();
    let out = run_limited(&dir, &args, Some(ckpt - 1));
    assert_write_error(&out, "run/", "File too large");
    no_temp_files(&dir);
    ok(&run_limited(&dir, &args, None));
    compare_folders(&reference.join("run"), &dir.join("run"));
}

#[test]
fn detector_write_failures_name_the_file_and_resume_to_the_same_bytes() {
    let tmp = tempfile::tempdir().unwrap();
    let (reference, dir) = (tmp.path().join("reference"), tmp.path().join("limited"));
    let case = detector_case(48, 3);
    for d in [&reference, &dir] {
        std::fs::create_dir_all(d).unwrap();
    }
    for s in &case.steps {
        let args: Vec<&str> = s.args.iter().map(String::as_str).collect();
        ok(&run_limited(&reference, &args, None));
    }
    let data: Vec<&str> = case.steps[0].args.iter().map(String::as_str).collect();
    let train: Vec<&str> = case.steps[1].args.iter().map(String::as_str).collect();
    // The dataset: shards past the limit fail; the finished ones are kept and reused.
    let shard = std::fs::metadata(reference.join("data/train-000.safetensors"))
        .unwrap()
        .len();
    let out = run_limited(&dir, &data, Some(shard - 1));
    assert_write_error(&out, "train-000.safetensors", "File too large");
    no_temp_files(&dir);
    ok(&run_limited(&dir, &data, None));
    compare_folders(&reference.join("data"), &dir.join("data"));

    // Training: the per-epoch state is larger than the detector, so the first epoch's fails.
    let det = std::fs::metadata(reference.join("det/detector.safetensors"))
        .unwrap()
        .len();
    let out = run_limited(&dir, &train, Some(det - 1));
    assert_write_error(&out, "train_state.safetensors", "File too large");
    no_temp_files(&dir);
    // A folder in the way of the curves: the error names the plot.
    std::fs::create_dir_all(dir.join("det/loss.png/x")).unwrap();
    let out = run_limited(&dir, &train, None);
    assert_write_error(&out, "loss.png", "");
    std::fs::remove_dir_all(dir.join("det/loss.png")).unwrap();
    // Without --resume an interrupted run is not overwritten.
    let fresh: Vec<&str> = train.iter().copied().filter(|a| *a != "--resume").collect();
    let out = run_limited(&dir, &fresh, None);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--resume"));
    ok(&run_limited(&dir, &train, None));
    no_temp_files(&dir);
    compare_folders(&reference.join("det"), &dir.join("det"));
}
