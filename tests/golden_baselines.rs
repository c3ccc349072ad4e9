//! Golden episodes of the bundled baselines: the rows `shopfloor eval` writes for
//! `experiments/baselines.ron` (the scripted follower and random actions on factory.ron, the
//! follower among people with the oracle arbiter) and for the ORCA baselines among people
//! (ground truth and `orca:perceived`) are pinned in `tests/golden/`, byte for byte. A change
//! of any baseline's behaviour (a route 0.6 m longer, one more step, another metric value)
//! fails here with the rows that moved, so it is made on purpose and said in the commit:
//!
//! ```text
//! SHOPFLOOR_BLESS=1 cargo test --workspace --test golden_baselines
//! ```
//!
//! rewrites the golden files from the current code.

use std::path::{Path, PathBuf};

use shopfloor_eval::{BuiltinPolicies, RunOptions, load_experiment};

/// The ORCA baselines among the bundled people: the planner that sees every person, and the
/// one that sees only what the lidar tracks.
const ORCA: &str = r#"(
    name: "orca_baselines",
    seeds: Range(start: 0, end: 10),
    episodes_per_seed: 1,
    arms: [
        (name: "orca", scenario: "factory_people", policy: "orca", safety: Off),
        (name: "orca_perceived", scenario: "factory_people", policy: "orca:perceived", safety: Off,
         overrides: {"sensors.lidar": Some(())}),
    ],
)"#;

fn golden_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

/// The episodes.csv that `shopfloor eval` writes for the experiment at `path`.
fn episodes_of(path: &Path) -> String {
    let plugins = shopfloor::default_plugins();
    let prepared = load_experiment(path, &plugins, &BuiltinPolicies)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let out = tempfile::tempdir().unwrap();
    let options = RunOptions {
        jobs: 2,
        out: out.path().to_path_buf(),
        resume: false,
        shard: None,
        plots: false,
        progress: false,
    };
    shopfloor_eval::run(&prepared, &plugins, &options).unwrap();
    std::fs::read_to_string(out.path().join("episodes.csv")).unwrap()
}

/// The rows of `actual` that differ from `golden`, each by its episode key and the columns
/// that moved, as a readable list.
fn moved_rows(golden: &str, actual: &str) -> String {
    let header: Vec<&str> = golden.lines().next().unwrap_or("").split(',').collect();
    let rows = |text: &str| -> Vec<String> { text.lines().skip(1).map(str::to_string).collect() };
    let (want, got) = (rows(golden), rows(actual));
    let mut out = Vec::new();
    if golden.lines().next() != actual.lines().next() {
        out.push("the header changed".to_string());
    }
    for (w, g) in want.iter().zip(&got) {
        if w == g {
            continue;
        }
        let (wf, gf): (Vec<&str>, Vec<&str>) = (w.split(',').collect(), g.split(',').collect());
        let moved: Vec<String> = wf
            .iter()
            .zip(&gf)
            .enumerate()
            .filter(|(_, (a, b))| a != b)
            .map(|(i, (a, b))| {
                let name = header.get(i).copied().unwrap_or("?");
                let cut = |v: &str| v.chars().take(60).collect::<String>();
                format!("{name}: {} -> {}", cut(a), cut(b))
            })
            .collect();
        out.push(format!("  {}: {}", wf[0], moved.join("; ")));
    }
    if want.len() != got.len() {
        out.push(format!("{} rows pinned, {} now", want.len(), got.len()));
    }
    let n = out.len();
    out.truncate(8);
    format!("{n} rows differ; the first:\n{}", out.join("\n"))
}

fn check(name: &str, actual: &str) {
    let path = golden_dir().join(format!("{name}.episodes.csv"));
    if std::env::var_os("SHOPFLOOR_BLESS").is_some() {
        std::fs::create_dir_all(golden_dir()).unwrap();
        std::fs::write(&path, actual).unwrap();
        eprintln!("wrote {}", path.display());
        return;
    }
    let golden = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        panic!(
            "{}: {e}; write it with SHOPFLOOR_BLESS=1 cargo test --workspace --test golden_baselines",
            path.display()
        )
    });
    assert!(
        golden == actual,
        "the episodes of {name} changed: {}\nIf that is meant, rerun with SHOPFLOOR_BLESS=1 \
         and say why in the commit.",
        moved_rows(&golden, actual)
    );
}

#[test]
fn the_bundled_baselines_give_their_pinned_episodes() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/baselines.ron");
    check("baselines", &episodes_of(&path));
}

#[test]
fn the_orca_baselines_give_their_pinned_episodes() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("orca_baselines.ron");
    std::fs::write(&path, ORCA).unwrap();
    check("orca_baselines", &episodes_of(&path));
}

#[test]
fn a_moved_row_is_reported_by_its_key() {
    let golden = "key,steps,outcome\na,10,success\nb,20,success\n";
    let report = moved_rows(golden, "key,steps,outcome\na,10,success\nb,21,success\n");
    assert!(report.starts_with("1 rows differ"), "{report}");
    assert!(report.contains("b: steps: 20 -> 21"), "{report}");
    assert!(!report.contains("outcome"), "{report}");
    assert!(
        moved_rows(golden, "key,steps,outcome\na,10,success\n").contains("2 rows pinned, 1 now")
    );
}
