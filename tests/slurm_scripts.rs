//! The Slurm deployment scripts (`deploy/slurm/shopfloor-slurm` and its job scripts) against a
//! stand-in `sbatch` that runs the array's tasks one after the other with the variables Slurm
//! sets, so the failed-shard report, resubmission of only the failed shards and the merge (of an
//! evaluation and of a training sweep) are checked wherever `cargo test` runs. `deploy/slurm/live_test.sh` runs the same flow on a real
//! Slurm.
#![cfg(unix)]

use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs `SCRIPT ARGS` once per index of `--array=LIST` (`0-3`, `2,5`), each task's output in
/// `--output` with `%a` replaced, and prints a job id; with `--wait` it exits with the highest
/// task exit code, like sbatch.
const FAKE_SBATCH: &str = r#"#!/usr/bin/env bash
set -u
array="" output="" cpus=1 chdir=. wait=0
while [[ $1 == --* ]]; do
    case $1 in
        --array=*) array=${1#--array=} ;;
        --output=*) output=${1#--output=} ;;
        --cpus-per-task=*) cpus=${1#--cpus-per-task=} ;;
        --chdir=*) chdir=${1#--chdir=} ;;
        --wait) wait=1 ;;
    esac
    shift
done
script=$1; shift
n=$(( $(cat "$FAKE_SLURM_DIR/next" 2>/dev/null || echo 100) + 1 )); echo "$n" > "$FAKE_SLURM_DIR/next"
echo "$array" >> "$FAKE_SLURM_DIR/arrays"
indices=()
IFS=, read -ra parts <<< "$array"
for p in "${parts[@]}"; do
    if [[ $p == *-* ]]; then for ((i = ${p%-*}; i <= ${p#*-}; i++)); do indices+=("$i"); done; else indices+=("$p"); fi
done
worst=0
for i in "${indices[@]}"; do
    (cd "$chdir" && SLURM_ARRAY_TASK_ID=$i SLURM_ARRAY_JOB_ID=$n SLURM_ARRAY_TASK_COUNT=${#indices[@]} \
        SLURM_CPUS_PER_TASK=$cpus bash "$script" "$@" > "${output//%a/$i}" 2>&1)
    rc=$?; (( rc > worst )) && worst=$rc
done
echo "$n"
(( wait )) && exit "$worst"
exit 0
"#;

struct Fake {
    _tmp: tempfile::TempDir,
    root: PathBuf,
    bin: PathBuf,
}

impl Fake {
    fn new() -> Self {
        let tmp = tempfile::tempdir().unwrap();
        let root = tmp.path().to_path_buf();
        let bin = root.join("bin");
        std::fs::create_dir_all(&bin).unwrap();
        for (name, text) in [("sbatch", FAKE_SBATCH), ("squeue", "#!/bin/sh\nexit 0\n")] {
            let p = bin.join(name);
            std::fs::write(&p, text).unwrap();
            std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).unwrap();
        }
        std::fs::write(
            root.join("tiny.ron"),
            r#"(name: "tiny", seeds: Range(start: 0, end: 6), arms: [
                (name: "scripted", scenario: "corridor", policy: "scripted"),
                (name: "random", scenario: "corridor", policy: "random"),
            ], plots: (trajectories: 0))"#,
        )
        .unwrap();
        Fake {
            _tmp: tmp,
            root,
            bin,
        }
    }

    fn helper(&self, args: &[&str], fail: Option<&str>) -> Output {
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("deploy/slurm/shopfloor-slurm");
        let path = format!(
            "{}:{}",
            self.bin.display(),
            std::env::var("PATH").unwrap_or_default()
        );
        let mut cmd = Command::new("bash");
        cmd.arg(script)
            .args(args)
            .env("PATH", path)
            .env("SHOPFLOOR", env!("CARGO_BIN_EXE_shopfloor"))
            .env("FAKE_SLURM_DIR", &self.root)
            .env("SHOPFLOOR_NO_PROGRESS", "1")
            .env_remove("SHOPFLOOR_SLURM_FAIL_SHARDS")
            .current_dir(&self.root);
        if let Some(f) = fail {
            cmd.env("SHOPFLOOR_SLURM_FAIL_SHARDS", f);
        }
        cmd.output().unwrap()
    }
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

#[test]
fn a_failed_shard_is_reported_resubmitted_alone_and_the_merge_equals_one_run() {
    let f = Fake::new();
    let out = f.root.join("array");
    let out_s = out.to_str().unwrap();
    let o = f.helper(
        &[
            "submit", "eval", "tiny.ron", "--shards", "4", "--cpus", "1", "--out", "array",
            "--wait",
        ],
        Some("1,3"),
    );
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    for i in [1, 3] {
        let log = format!("shard {i}: FAILED (exit code 3), log {out_s}/logs/shard-{i}.out");
        assert!(t.contains(&log), "{t}");
    }
    assert!(t.contains("2 of 4 done, 2 failed"), "{t}");
    assert!(
        std::fs::read_to_string(out.join("logs/shard-1.out"))
            .unwrap()
            .contains("fails on purpose")
    );

    let o = f.helper(&["collect", "array", "--no-plots"], None);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(
        text(&o).contains("nothing collected") && !out.join("merged").exists(),
        "{}",
        text(&o)
    );

    let o = f.helper(&["resubmit", "array", "--wait"], None);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("resubmitted tasks 1,3"), "{}", text(&o));
    let arrays = std::fs::read_to_string(f.root.join("arrays")).unwrap();
    assert_eq!(arrays, "0-3\n1,3\n");

    let o = f.helper(&["status", "array"], None);
    assert!(
        o.status.success() && text(&o).contains("4 of 4 done, 0 failed"),
        "{}",
        text(&o)
    );
    let o = f.helper(&["resubmit", "array"], None);
    assert!(
        o.status.success() && text(&o).contains("nothing to resubmit"),
        "{}",
        text(&o)
    );

    let o = f.helper(&["collect", "array", "--no-plots"], None);
    assert!(o.status.success(), "{}", text(&o));
    let local = f.root.join("local");
    let o = Command::new(env!("CARGO_BIN_EXE_shopfloor"))
        .args(["eval", "tiny.ron", "--jobs", "1", "--no-plots", "--out"])
        .arg(&local)
        .current_dir(&f.root)
        .env("SHOPFLOOR_NO_PROGRESS", "1")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    for file in ["episodes.csv", "summary.json", "failures.csv"] {
        let (a, b) = (
            std::fs::read(local.join(file)).unwrap(),
            std::fs::read(out.join("merged").join(file)).unwrap(),
        );
        assert!(
            a == b,
            "{file} differs between the local run and the merged array"
        );
    }
}

#[test]
fn bad_submissions_are_refused_with_a_reason() {
    let f = Fake::new();
    let o = f.helper(&["submit", "eval", "tiny.ron", "--out", "x"], None);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("--shards N"), "{}", text(&o));
    let o = f.helper(
        &[
            "submit",
            "eval",
            "missing.ron",
            "--shards",
            "2",
            "--out",
            "x",
        ],
        None,
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("missing.ron not found"), "{}", text(&o));
    let o = f.helper(&["status", "nowhere"], None);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("slurm.env not found"), "{}", text(&o));

    let o = f.helper(
        &[
            "submit", "eval", "tiny.ron", "--shards", "2", "--out", "y", "--wait",
        ],
        None,
    );
    assert!(o.status.success(), "{}", text(&o));
    let o = f.helper(
        &["submit", "eval", "tiny.ron", "--shards", "2", "--out", "y"],
        None,
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o).contains("already holds a submission"),
        "{}",
        text(&o)
    );
}

#[test]
fn a_training_sweep_runs_one_task_per_cell_and_collects_table_2() {
    let f = Fake::new();
    std::fs::write(
        f.root.join("sweep.ron"),
        r#"(name: "sweep", scenario: "corridor", seeds: [0, 1], arms: [(label: "Late DDQN", fusion: "late")],
            train: (total_steps: 120, network: (hidden: 16, vector_hidden: 8), learning_starts: 40,
                    train_freq: 2, replay_capacity: 500, target_update: Hard(period: 20),
                    exploration: (start: 1.0, end: 0.1, decay_steps: 100, shape: Linear),
                    eval: (every_steps: 0, episodes: 1, seed: 77, final_episodes: 2), checkpoint_every: 60))"#,
    )
    .unwrap();
    let o = f.helper(
        &["submit", "train", "sweep.ron", "--out", "sweep", "--wait"],
        Some("1"),
    );
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    assert!(t.contains("submitted job array 101: 2 train tasks"), "{t}");
    assert!(
        t.contains("shard 1 (Late DDQN seed 1): FAILED (exit code 3), log "),
        "{t}"
    );
    assert!(
        f.root
            .join("sweep/late-ddqn-s0/checkpoint.safetensors")
            .exists()
    );

    let o = f.helper(&["resubmit", "sweep", "--wait"], None);
    assert!(
        o.status.success() && text(&o).contains("resubmitted tasks 1 "),
        "{}",
        text(&o)
    );
    let o = f.helper(&["collect", "sweep"], None);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(t.contains("| Late DDQN "), "{t}");
    for file in ["sweep.md", "sweep.json", "sweep_learning_curves.png"] {
        assert!(f.root.join("sweep").join(file).exists(), "{file} missing");
    }
}
