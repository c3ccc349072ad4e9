//! The files the targets mutate: every scenario under `scenarios/` (a relative map path made
//! absolute, since text has no folder to resolve it against), the training configs, the
//! learning and evaluation experiments, and the shipped checkpoints.

use std::path::PathBuf;
use std::sync::LazyLock;

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn ron_files(dir: &str) -> Vec<(String, String)> {
    let dir = root().join(dir);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .collect();
    files.sort();
    files
        .into_iter()
        .map(|p| {
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            (name, std::fs::read_to_string(&p).unwrap())
        })
        .collect()
}

/// Named file texts.
pub type Files = Vec<(String, String)>;

/// `scenarios/*.ron` and the suite's `scenarios/benchmark/*.ron` (authored people), with
/// `maps/...` paths made absolute.
pub static SCENARIOS: LazyLock<Vec<(String, String)>> = LazyLock::new(|| {
    let maps = root().join("scenarios/maps/");
    ron_files("scenarios")
        .into_iter()
        .chain(ron_files("scenarios/benchmark"))
        .map(|(n, t)| {
            let t = t.replace("\"maps/", &format!("\"{}", maps.display()));
            (n, t)
        })
        .collect()
});

/// The bundled factory with plugin sections (`plugins: {..}`, raw RON with comments, lists,
/// options and enum variants), for the targets that load and round-trip text only: no plugin
/// of the standard set reads the sections, so building its world is an error by design.
pub static WITH_SECTIONS: LazyLock<Files> = LazyLock::new(|| {
    let factory = std::fs::read_to_string(root().join("scenarios/factory.ron")).unwrap();
    let end = factory.rfind(')').unwrap();
    let sections = "    plugins: {\n        \"beacon\": (range_m: 2.5, channels: [\"a\", \"b\",], \
                    mode: Some(Fast)), // trailing\n        \"grid\": [1, 2, /* three */ 3],\n        \
                    \"note\": r#\"a \"quoted\" // not a comment\"#,\n    },\n";
    vec![(
        "factory+plugins.ron".into(),
        format!("{}{sections}{}", &factory[..end], &factory[end..]),
    )]
});

/// `configs/*.ron`.
pub static CONFIGS: LazyLock<Vec<(String, String)>> = LazyLock::new(|| ron_files("configs"));

/// The experiment files of `shopfloor experiment` (learning) and of `shopfloor eval`, told
/// apart by whether the learning loader's schema accepts them.
pub static EXPERIMENTS: LazyLock<(Files, Files)> = LazyLock::new(|| {
    ron_files("experiments")
        .into_iter()
        .partition(|(n, t)| shopfloor_learn::experiment::Experiment::from_ron_str(t, n).is_ok())
});

/// The folder eval experiments resolve their relative paths against.
pub fn experiments_dir() -> PathBuf {
    root().join("experiments")
}

/// A shipped file's bytes.
pub fn asset(name: &str) -> Vec<u8> {
    std::fs::read(root().join("assets").join(name)).unwrap()
}

/// Picks an item by a proptest index.
pub fn pick<'a, T>(items: &'a [T], i: &proptest::sample::Index) -> &'a T {
    &items[i.index(items.len())]
}

/// A unique scratch path for one case (cases run one at a time per target, each target in
/// its own test thread).
pub fn scratch(tag: &str, name: &str) -> PathBuf {
    static DIR: LazyLock<tempfile::TempDir> = LazyLock::new(|| tempfile::tempdir().unwrap());
    let dir = DIR.path().join(tag);
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}
