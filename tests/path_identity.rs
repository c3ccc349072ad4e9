//! Content-addressed identities: the same experiment, with a detector, a checkpoint and a map arm,
//! gives byte-identical `episodes.csv`, `summary.json`, `manifest.json` and replay keys whether it
//! is run from its tree with a relative path, from another directory with an absolute path, or
//! through a `../x/..` spelling; replays and resumes work from anywhere, after the tree moved,
//! and refuse a detector or checkpoint whose bytes changed.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const EXPERIMENT: &str = r#"(
    name: "identity",
    seeds: List([0, 1]),
    arms: [
        (name: "detector", scenario: "factory_people", policy: "scripted",
         safety: Detector("../assets/detector.safetensors"), overrides: {"timing.max_steps": 25}),
        (name: "trained", scenario: "factory_people", policy: "checkpoint:./../assets/policy.safetensors",
         safety: Off, overrides: {"timing.max_steps": 25}),
        (name: "map", scenario: "../scenarios/./factory_map.ron", policy: "scripted",
         overrides: {"timing.max_steps": 25}),
    ],
    plots: (trajectories: 1),
)"#;

fn shopfloor(cwd: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_shopfloor"))
        .args(args)
        .current_dir(cwd)
        .env("SHOPFLOOR_NO_PROGRESS", "1")
        .output()
        .unwrap()
}

fn ok(o: &Output) -> String {
    let stderr = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(o.status.success(), "{stderr}");
    stderr
}

fn read(p: impl AsRef<Path>) -> Vec<u8> {
    std::fs::read(p.as_ref()).unwrap_or_else(|e| panic!("{}: {e}", p.as_ref().display()))
}

/// `tree/exp/identity.ron`, `tree/assets/{detector,policy}.safetensors`,
/// `tree/scenarios/factory_map.ron` and its map, `tree/x/`.
fn make_tree(tree: &Path) -> PathBuf {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    for d in ["exp", "assets", "x", "runs", "scenarios/maps"] {
        std::fs::create_dir_all(tree.join(d)).unwrap();
    }
    for f in [
        "factory_map.ron",
        "maps/factory_hall.yaml",
        "maps/factory_hall.pgm",
    ] {
        std::fs::copy(
            repo.join("scenarios").join(f),
            tree.join("scenarios").join(f),
        )
        .unwrap();
    }
    std::fs::copy(
        repo.join("assets/detector.safetensors"),
        tree.join("assets/detector.safetensors"),
    )
    .unwrap();
    std::fs::copy(
        repo.join("assets/policy_late.safetensors"),
        tree.join("assets/policy.safetensors"),
    )
    .unwrap();
    let exp = tree.join("exp/identity.ron");
    std::fs::write(&exp, EXPERIMENT).unwrap();
    exp
}

fn keys(dir: &Path) -> Vec<String> {
    String::from_utf8(read(dir.join("episodes.csv")))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().to_string())
        .collect()
}

#[test]
fn results_do_not_depend_on_the_working_directory_or_the_spelling_of_paths() {
    let tmp = tempfile::tempdir().unwrap();
    let tree = tmp.path().join("tree");
    let exp = make_tree(&tree);
    let elsewhere = tmp.path().join("elsewhere");
    std::fs::create_dir_all(&elsewhere).unwrap();
    let abs = exp.display().to_string();
    let runs = tree.join("runs");
    let out = |name: &str| runs.join(name).display().to_string();

    // (a) from the tree, relative; (b) from elsewhere, absolute; (c) a `../x/..` spelling;
    // (d) from the experiment's own folder.
    ok(&shopfloor(
        &tree,
        &["eval", "exp/identity.ron", "--out", "runs/a", "--no-plots"],
    ));
    ok(&shopfloor(
        &elsewhere,
        &["eval", &abs, "--out", &out("b"), "--no-plots", "-j", "2"],
    ));
    ok(&shopfloor(
        &tree,
        &[
            "eval",
            "./x/../exp/../x/../exp/./identity.ron",
            "--out",
            "./runs/../runs/c",
            "--no-plots",
        ],
    ));
    ok(&shopfloor(
        &tree.join("exp"),
        &["eval", "identity.ron", "--out", "../runs/d", "--no-plots"],
    ));
    let a = runs.join("a");
    for other in ["b", "c", "d"] {
        for f in [
            "episodes.csv",
            "summary.json",
            "failures.csv",
            "manifest.json",
        ] {
            assert_eq!(
                read(a.join(f)),
                read(runs.join(other).join(f)),
                "{f} of run {other} differs from run a"
            );
        }
    }
    assert_eq!(keys(&a).len(), 6);

    // The summary names the files by display path and content, never by a location.
    let summary = String::from_utf8(read(a.join("summary.json"))).unwrap();
    let tree_text = tree.canonicalize().unwrap().display().to_string();
    assert!(!summary.contains(&tree_text), "{summary}");
    assert!(
        summary.contains("\"safety\": \"detector:../assets/detector.safetensors\""),
        "{summary}"
    );
    assert!(
        summary.contains("\"policy\": \"checkpoint:../assets/policy.safetensors\""),
        "{summary}"
    );
    let json: serde_json::Value = serde_json::from_str(&summary).unwrap();
    let sha256 = |v: &serde_json::Value| {
        let s = v.as_str().unwrap_or_default().to_string();
        assert!(
            s.len() == 64 && s.chars().all(|c| c.is_ascii_hexdigit()),
            "{v}"
        );
        s
    };
    let detector_digest = sha256(&json["arms"][0]["files"]["../assets/detector.safetensors"]);
    sha256(&json["arms"][1]["files"]["../assets/policy.safetensors"]);

    // The same detector bytes under another name and folder: the same scenario hash, so the
    // same replay keys; the summary shows the other path beside the same digest.
    std::fs::copy(
        tree.join("assets/detector.safetensors"),
        tree.join("x/renamed.safetensors"),
    )
    .unwrap();
    std::fs::write(
        tree.join("exp/renamed.ron"),
        r#"(name: "identity", seeds: List([0, 1]), arms: [
            (name: "detector", scenario: "factory_people", policy: "scripted",
             safety: Detector("../x/renamed.safetensors"), overrides: {"timing.max_steps": 25}),
        ])"#,
    )
    .unwrap();
    ok(&shopfloor(
        &tree,
        &[
            "eval",
            "exp/renamed.ron",
            "--out",
            "runs/renamed",
            "--no-plots",
        ],
    ));
    assert_eq!(keys(&runs.join("renamed")), keys(&a)[..2].to_vec());
    let renamed: serde_json::Value =
        serde_json::from_slice(&read(runs.join("renamed/summary.json"))).unwrap();
    assert_eq!(
        sha256(&renamed["arms"][0]["files"]["../x/renamed.safetensors"]),
        detector_digest
    );
    assert!(
        summary.contains("\"scenario\": \"../scenarios/factory_map.ron\""),
        "{summary}"
    );
    // The manifest's plan holds no absolute path either (only `experiment` does).
    let manifest: serde_json::Value =
        serde_json::from_slice(&read(a.join("manifest.json"))).unwrap();
    assert!(
        !manifest["plan"].to_string().contains(&tree_text),
        "{manifest}"
    );
    assert_eq!(
        manifest["experiment_from_results"],
        "../../exp/identity.ron"
    );
    let map_ron = manifest["plan"]["arms"][2]["scenario_ron"]
        .as_str()
        .unwrap();
    assert!(
        map_ron.contains("yaml: \"../scenarios/maps/factory_hall.yaml\""),
        "{map_ron}"
    );

    // Shards run from two directories (as array tasks may be) hold one plan and merge to the
    // single run.
    ok(&shopfloor(
        &tree,
        &[
            "eval",
            "exp/identity.ron",
            "--shard",
            "0/2",
            "--out",
            "runs/s0",
            "--no-plots",
        ],
    ));
    ok(&shopfloor(
        &elsewhere,
        &[
            "eval",
            &abs,
            "--shard",
            "1/2",
            "--out",
            &out("s1"),
            "--no-plots",
        ],
    ));
    ok(&shopfloor(
        &elsewhere,
        &[
            "merge",
            &out("s0"),
            &out("s1"),
            "--out",
            &out("merged"),
            "--no-plots",
        ],
    ));
    for f in ["episodes.csv", "summary.json", "manifest.json"] {
        assert_eq!(
            read(a.join(f)),
            read(runs.join("merged").join(f)),
            "merged {f}"
        );
    }

    // Replays work from anywhere, with any spelling of the results folder.
    let key = keys(&a)[0].clone();
    let trained = keys(&a)[2].clone();
    let map = keys(&a)[4].clone();
    for (cwd, from) in [(&elsewhere, out("a")), (&tree, "runs/x/../a".to_string())] {
        let _ = std::fs::create_dir_all(runs.join("x"));
        let e = ok(&shopfloor(cwd, &["replay", &key, "--from", &from]));
        assert!(e.contains("reproduces its row"), "{e}");
    }

    // A resume from elsewhere, spelled otherwise, finishes an interrupted run identically.
    let cut = runs.join("cut");
    std::fs::create_dir_all(&cut).unwrap();
    std::fs::copy(a.join("manifest.json"), cut.join("manifest.json")).unwrap();
    let csv = String::from_utf8(read(a.join("episodes.csv"))).unwrap();
    let head: Vec<&str> = csv.lines().take(2).collect();
    std::fs::write(cut.join("episodes.csv"), format!("{}\n", head.join("\n"))).unwrap();
    let spelled = format!("{}/../exp/identity.ron", tree.join("x").display());
    ok(&shopfloor(
        &elsewhere,
        &[
            "eval",
            &spelled,
            "--out",
            &out("cut"),
            "--resume",
            "--no-plots",
        ],
    ));
    for f in ["episodes.csv", "summary.json"] {
        assert_eq!(read(a.join(f)), read(cut.join(f)), "{f} after the resume");
    }

    // The whole tree moves: the recorded experiment folder is gone, the replay still finds the
    // files from the results folder.
    let moved = tmp.path().join("moved");
    std::fs::rename(&tree, &moved).unwrap();
    let moved_a = moved.join("runs/a").display().to_string();
    for k in [&key, &trained, &map] {
        let e = ok(&shopfloor(&elsewhere, &["replay", k, "--from", &moved_a]));
        assert!(e.contains("reproduces its row"), "{e}");
    }

    // Other bytes under the same names: the replays refuse and name the file.
    std::fs::write(moved.join("assets/detector.safetensors"), b"other bytes").unwrap();
    let o = shopfloor(&elsewhere, &["replay", &key, "--from", &moved_a]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("detector") && e.contains("changed"), "{e}");
    let bytes = read(moved.join("assets/policy.safetensors"));
    let mut flipped = bytes.clone();
    let last = flipped.len() - 1;
    flipped[last] ^= 1;
    std::fs::write(moved.join("assets/policy.safetensors"), flipped).unwrap();
    let o = shopfloor(&elsewhere, &["replay", &trained, "--from", &moved_a]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("../assets/policy.safetensors changed"), "{e}");
}
