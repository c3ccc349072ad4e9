//! Mutated files through the real binary: scenarios (`shopfloor run FILE`), training configs
//! (`shopfloor train --config FILE`), learning experiments (`shopfloor experiment FILE`) and
//! evaluation experiments (`shopfloor eval FILE`). The mutations come from the same generators
//! as the library targets (fixed seed); every file the library rejects must exit with code 2
//! and a message that names the file and a line:column or a field, and none may panic or die
//! of a signal. `SHOPFLOOR_FUZZ_CLI_FILES=N` sets the files per kind (default 12).

use std::path::{Path, PathBuf};
use std::process::Command;

use proptest::sample::Index;
use proptest::strategy::{Strategy, ValueTree};
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};

use crate::corpus::{CONFIGS, EXPERIMENTS, SCENARIOS, pick, scratch};
use crate::located;
use crate::mutate::{apply_bytes, mutations};

fn files_per_kind() -> usize {
    std::env::var("SHOPFLOOR_FUZZ_CLI_FILES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(12)
}

/// Mutated copies of `bases` written under `tag` that `rejects` says the library refuses, up to
/// [`files_per_kind`] of them (at most 20 tries per file).
fn rejected_files(
    tag: &str,
    bases: &[(String, String)],
    rejects: impl Fn(&Path) -> bool,
) -> Vec<PathBuf> {
    let mut bytes = [0u8; 32];
    bytes[..tag.len().min(32)].copy_from_slice(&tag.as_bytes()[..tag.len().min(32)]);
    let mut runner = TestRunner::new_with_rng(
        Config::default(),
        TestRng::from_seed(RngAlgorithm::ChaCha, &bytes),
    );
    let strategy = (proptest::prelude::any::<Index>(), mutations());
    let want = files_per_kind();
    let mut out = Vec::new();
    for n in 0..want * 20 {
        if out.len() == want {
            break;
        }
        let (file, muts) = strategy.new_tree(&mut runner).unwrap().current();
        let (name, base) = pick(bases, &file);
        let path = scratch(tag, &format!("{n}_{name}"));
        std::fs::write(&path, apply_bytes(base, &muts)).unwrap();
        if rejects(&path) {
            out.push(path);
        }
    }
    assert_eq!(
        out.len(),
        want,
        "{tag}: too few mutated files were rejected"
    );
    out
}

/// Runs the binary; asserts exit code 2 and a located message about `file`.
fn expect_rejected(args: &[&str], file: &Path) {
    let out = Command::new(env!("CARGO_BIN_EXE_shopfloor"))
        .args(args)
        .env("SHOPFLOOR_NO_PROGRESS", "1")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    let text = String::from_utf8_lossy(&std::fs::read(file).unwrap()).into_owned();
    assert!(
        !stderr.contains("panicked"),
        "{args:?} panicked:\n{stderr}\n--- file ---\n{text}"
    );
    assert_eq!(
        out.status.code(),
        Some(2),
        "{args:?}: expected exit code 2, got {:?}:\n{stderr}\n--- file ---\n{text}",
        out.status
    );
    located::cli_message(&stderr, &file.display().to_string())
        .unwrap_or_else(|e| panic!("{args:?}: {e}\n--- file ---\n{text}"));
}

#[test]
fn mutated_scenarios_exit_2_with_location() {
    let files = rejected_files("cli_scenario", &SCENARIOS, |p| {
        shopfloor_core::scenario::Scenario::from_path(p).is_err()
    });
    for f in files {
        expect_rejected(&["run", f.to_str().unwrap(), "--episodes", "1"], &f);
    }
}

#[test]
fn mutated_train_configs_exit_2_with_location() {
    let files = rejected_files("cli_config", &CONFIGS, |p| {
        shopfloor_learn::TrainConfig::from_path(p).is_err()
    });
    let out = scratch("cli_config", "out");
    for f in files {
        let args = [
            "train",
            "factory",
            "--config",
            f.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        expect_rejected(&args, &f);
    }
}

#[test]
fn mutated_learning_experiments_exit_2_with_location() {
    let files = rejected_files("cli_experiment", &EXPERIMENTS.0, |p| {
        shopfloor_learn::experiment::Experiment::from_path(p).is_err()
    });
    let out = scratch("cli_experiment", "out");
    for f in files {
        let args = [
            "experiment",
            f.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        expect_rejected(&args, &f);
    }
}

#[test]
fn mutated_eval_experiments_exit_2_with_location() {
    // Beside an `assets` folder, as in the repository, so `../assets/...` paths resolve.
    std::os::unix::fs::symlink(
        crate::corpus::root().join("assets"),
        scratch("cli_eval", "assets"),
    )
    .unwrap();
    let files = rejected_files("cli_eval/experiments", &EXPERIMENTS.1, |p| {
        shopfloor_eval::load_experiment(
            p,
            &shopfloor::standard_plugins(),
            &shopfloor_eval::BuiltinPolicies,
        )
        .is_err()
    });
    let out = scratch("cli_eval", "out");
    for f in files {
        let args = ["eval", f.to_str().unwrap(), "--out", out.to_str().unwrap()];
        expect_rejected(&args, &f);
    }
}
