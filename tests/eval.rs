//! The evaluator's promises: `--jobs 1` and `--jobs 2` write identical files, two shards merged
//! equal the single run, a killed run resumed loses and duplicates nothing, a replayed episode
//! reproduces its row exactly (batched units included), and bad experiments fail before any
//! episode runs with errors that say where.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use shopfloor::core::PluginSet;
use shopfloor::core::episode::run_episode;
use shopfloor::core::observation::Observation;
use shopfloor::core::policy::{Policy, PolicyContext, RandomPolicy, ScriptedPolicy};
use shopfloor::core::scenario::Scenario;
use shopfloor_eval::policies::{PolicyRequest, ScriptedFactory};
use shopfloor_eval::runner::run_lanes;
use shopfloor_eval::{
    BatchPolicy, BuiltinPolicies, EvalError, MergeOptions, PerEnv, PolicyError, PolicyFactory,
    PolicyResolver, RunOptions, Shard, load_experiment, merge, replay,
};

fn plugins() -> PluginSet {
    shopfloor::default_plugins()
}

fn write_experiment(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(format!("{name}.ron"));
    std::fs::write(&p, text).unwrap();
    p
}

/// Scripted and random on the factory, scripted among people, random on the corridor.
const MIXED: &str = r#"(
    name: "mixed",
    seeds: List([4, 0, 9]),
    episodes_per_seed: 2,
    arms: [
        (name: "scripted", scenario: "factory", policy: "scripted"),
        (name: "random", scenario: "factory", policy: "random"),
        (name: "people", scenario: "factory_people", policy: "scripted", overrides: {"people.count": 4}),
        (name: "corridor", scenario: "corridor", policy: "random", seeds: Range(start: 10, end: 20), episodes_per_seed: 1),
    ],
    plots: (trajectories: 3),
)"#;

fn opts(out: &Path, jobs: usize) -> RunOptions {
    RunOptions {
        jobs,
        out: out.to_path_buf(),
        resume: false,
        shard: None,
        plots: false,
        progress: false,
    }
}

fn read(p: impl AsRef<Path>) -> Vec<u8> {
    std::fs::read(p.as_ref()).unwrap_or_else(|e| panic!("{}: {e}", p.as_ref().display()))
}

#[test]
fn jobs_do_not_change_the_results_and_shards_merge_to_the_single_run() {
    let dir = tempfile::tempdir().unwrap();
    let exp = write_experiment(dir.path(), "mixed", MIXED);
    let plugins = plugins();
    let prepared = load_experiment(&exp, &plugins, &BuiltinPolicies).unwrap();
    let one = dir.path().join("one");
    let two = dir.path().join("two");
    let r1 = shopfloor_eval::run(
        &prepared,
        &plugins,
        &RunOptions {
            plots: true,
            ..opts(&one, 1)
        },
    )
    .unwrap();
    shopfloor_eval::run(
        &prepared,
        &plugins,
        &RunOptions {
            plots: true,
            ..opts(&two, 2)
        },
    )
    .unwrap();
    assert_eq!(r1.ran, 3 * 6 + 10);
    for f in [
        "episodes.csv",
        "summary.json",
        "summary.md",
        "failures.csv",
        "manifest.json",
        "success.png",
        "trajectories_people.png",
    ] {
        assert_eq!(
            read(one.join(f)),
            read(two.join(f)),
            "{f} differs between --jobs 1 and 2"
        );
    }
    // The rows are in plan order: arm, then seed as listed, then episode.
    let csv = String::from_utf8(read(one.join("episodes.csv"))).unwrap();
    let keys: Vec<&str> = csv
        .lines()
        .skip(1)
        .take(4)
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert!(
        keys[0].contains(":scripted:4:0:")
            && keys[1].contains(":scripted:4:1:")
            && keys[2].contains(":scripted:0:0:"),
        "{keys:?}"
    );

    let shards: Vec<PathBuf> = (0..3)
        .map(|i| {
            let out = dir.path().join(format!("shard{i}"));
            let r = shopfloor_eval::run(
                &prepared,
                &plugins,
                &RunOptions {
                    shard: Some(Shard { index: i, count: 3 }),
                    ..opts(&out, 2)
                },
            )
            .unwrap();
            assert!(r.ran > 0 && r.ran < r1.ran);
            out
        })
        .collect();
    let merged = dir.path().join("merged");
    let mo = MergeOptions {
        out: merged.clone(),
        plots: true,
        jobs: 2,
    };
    // Order of the folders does not matter.
    merge(
        &[shards[2].clone(), shards[0].clone(), shards[1].clone()],
        &plugins,
        &BuiltinPolicies,
        &mo,
    )
    .unwrap();
    for f in [
        "episodes.csv",
        "summary.json",
        "summary.md",
        "failures.csv",
        "manifest.json",
        "trajectories_scripted.png",
    ] {
        assert_eq!(
            read(one.join(f)),
            read(merged.join(f)),
            "{f}: merged shards differ from the single run"
        );
    }
    // A missing shard or a shard given twice is an error that says so.
    let e = merge(
        &shards[..2],
        &plugins,
        &BuiltinPolicies,
        &MergeOptions {
            out: dir.path().join("m2"),
            ..mo.clone()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("missing") && e.contains("shards found: 0/3, 1/3"),
        "{e}"
    );
    let e = merge(
        &[shards[0].clone(), shards[0].clone()],
        &plugins,
        &BuiltinPolicies,
        &MergeOptions {
            out: dir.path().join("m3"),
            ..mo
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("given twice"), "{e}");
}

#[test]
fn replayed_episodes_reproduce_their_rows() {
    let dir = tempfile::tempdir().unwrap();
    let exp = write_experiment(dir.path(), "mixed", MIXED);
    let plugins = plugins();
    let prepared = load_experiment(&exp, &plugins, &BuiltinPolicies).unwrap();
    let out = dir.path().join("out");
    shopfloor_eval::run(&prepared, &plugins, &opts(&out, 2)).unwrap();
    let rows =
        shopfloor_eval::results::read_rows(&out.join("episodes.csv"), &prepared.plan.metrics)
            .unwrap();
    let failures = std::fs::read_to_string(out.join("failures.csv")).unwrap();
    assert_eq!(
        failures.lines().count() - 1,
        rows.iter().filter(|r| r.failed()).count()
    );
    // Replay a failure of every arm that has one, and a success.
    let mut keys: Vec<_> = Vec::new();
    for arm in ["random", "people", "corridor"] {
        if let Some(r) = rows.iter().find(|r| r.key.arm == arm && r.failed()) {
            keys.push(r.key.clone());
        }
    }
    keys.push(rows.iter().find(|r| r.success).unwrap().key.clone());
    assert!(keys.len() >= 3);
    for key in keys {
        let parsed: shopfloor_eval::ReplayKey = key.to_string().parse().unwrap();
        let r = replay(&parsed, &out, &plugins, &BuiltinPolicies, None).unwrap();
        assert_eq!(r.matches(), Some(true), "{key}: {:?}", r.differences());
        let traj = r.result.trajectory.unwrap();
        assert_eq!(traj.len(), r.row.steps as usize + 1);
    }
    // A key from another run is refused with a reason.
    let mut wrong = rows[0].key.clone();
    wrong.scenario_hash = "0000000000000000".into();
    let e = replay(&wrong, &out, &plugins, &BuiltinPolicies, None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("another run"), "{e}");
    wrong = rows[0].key.clone();
    wrong.seed = 1234;
    let e = replay(&wrong, &out, &plugins, &BuiltinPolicies, None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("not among"), "{e}");
}

#[test]
fn a_killed_run_resumes_without_losing_or_duplicating_rows() {
    let dir = tempfile::tempdir().unwrap();
    let exp = write_experiment(
        dir.path(),
        "long",
        r#"(name: "long", seeds: Range(start: 0, end: 600), arms: [
            (name: "a", scenario: "corridor", policy: "random"),
            (name: "b", scenario: "corridor", policy: "scripted"),
        ])"#,
    );
    let out = dir.path().join("out");
    let bin = env!("CARGO_BIN_EXE_shopfloor");
    let mut child = std::process::Command::new(bin)
        .args([
            "eval",
            exp.to_str().unwrap(),
            "--jobs",
            "2",
            "--no-plots",
            "--out",
            out.to_str().unwrap(),
        ])
        .env("SHOPFLOOR_NO_PROGRESS", "1")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let csv = out.join("episodes.csv");
    let started = std::time::Instant::now();
    loop {
        let lines = std::fs::read(&csv)
            .map(|b| b.iter().filter(|&&c| c == b'\n').count())
            .unwrap_or(0);
        if lines > 100 || started.elapsed().as_secs() > 60 {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    child.kill().unwrap(); // SIGKILL: no chance to clean up
    child.wait().unwrap();
    let cut = std::fs::read(&csv).unwrap();
    let rows_at_kill = cut.iter().filter(|&&c| c == b'\n').count() - 1;
    assert!(
        rows_at_kill > 0 && rows_at_kill < 3000,
        "killed after {rows_at_kill} of 3000 rows"
    );
    assert!(!out.join("summary.json").exists());

    // Without --resume the folder is refused; with it the run completes.
    let status = std::process::Command::new(bin)
        .args([
            "eval",
            exp.to_str().unwrap(),
            "--no-plots",
            "--out",
            out.to_str().unwrap(),
        ])
        .env("SHOPFLOOR_NO_PROGRESS", "1")
        .output()
        .unwrap();
    assert_eq!(status.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&status.stderr).contains("--resume"));
    let status = std::process::Command::new(bin)
        .args([
            "eval",
            exp.to_str().unwrap(),
            "--jobs",
            "2",
            "--no-plots",
            "--resume",
            "--out",
            out.to_str().unwrap(),
        ])
        .env("SHOPFLOOR_NO_PROGRESS", "1")
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let stderr = String::from_utf8_lossy(&status.stderr);
    assert!(stderr.contains("were already done"), "{stderr}");

    let plugins = plugins();
    let prepared = load_experiment(&exp, &plugins, &BuiltinPolicies).unwrap();
    let whole = dir.path().join("whole");
    shopfloor_eval::run(&prepared, &plugins, &opts(&whole, 1)).unwrap();
    assert_eq!(
        read(out.join("episodes.csv")),
        read(whole.join("episodes.csv"))
    );
    assert_eq!(
        read(out.join("summary.json")),
        read(whole.join("summary.json"))
    );
}

/// A resumed run draws the same plots as the uninterrupted one: the trajectories of plotted
/// episodes it did not run now are recorded by re-running them in the batch (the report runs
/// nothing).
#[test]
fn a_resumed_run_draws_the_same_plots() {
    let dir = tempfile::tempdir().unwrap();
    let exp = write_experiment(dir.path(), "mixed", MIXED);
    let plugins = plugins();
    let prepared = load_experiment(&exp, &plugins, &BuiltinPolicies).unwrap();
    let with_plots = |out: &Path, resume: bool| RunOptions {
        plots: true,
        resume,
        ..opts(out, 2)
    };
    let whole = dir.path().join("whole");
    shopfloor_eval::run(&prepared, &plugins, &with_plots(&whole, false)).unwrap();
    // An interrupted run: the manifest and the first 5 rows (all of them scripted episodes,
    // among them the 3 the scripted arm's plot shows).
    let cut = dir.path().join("cut");
    std::fs::create_dir_all(&cut).unwrap();
    std::fs::copy(whole.join("manifest.json"), cut.join("manifest.json")).unwrap();
    let csv = String::from_utf8(read(whole.join("episodes.csv"))).unwrap();
    let head: String = csv.lines().take(6).map(|l| format!("{l}\n")).collect();
    std::fs::write(cut.join("episodes.csv"), head).unwrap();
    let r = shopfloor_eval::run(&prepared, &plugins, &with_plots(&cut, true)).unwrap();
    assert_eq!((r.resumed, r.ran), (5, 3 * 6 + 10 - 5));
    for f in [
        "episodes.csv",
        "summary.json",
        "summary.md",
        "success.png",
        "reward.png",
        "trajectories_scripted.png",
        "trajectories_random.png",
        "trajectories_people.png",
        "trajectories_corridor.png",
    ] {
        assert_eq!(
            read(whole.join(f)),
            read(cut.join(f)),
            "{f} differs between the resumed and the whole run"
        );
    }
}

/// An arm whose policy is a training run folder evaluates the run's kept parameters
/// (`best.safetensors`), as `shopfloor run --policy checkpoint:FOLDER` does.
#[test]
fn an_arm_with_a_run_folder_policy_loads_its_kept_parameters() {
    let dir = tempfile::tempdir().unwrap();
    let run_dir = dir.path().join("runs").join("late");
    std::fs::create_dir_all(&run_dir).unwrap();
    let asset = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/policy_late.safetensors");
    std::fs::copy(&asset, run_dir.join("best.safetensors")).unwrap();
    // The last parameters are not what the folder means: loading them would fail.
    std::fs::write(run_dir.join("checkpoint.safetensors"), b"not a checkpoint").unwrap();
    let exp = write_experiment(
        dir.path(),
        "folder",
        r#"(seeds: List([0]), arms: [
            (name: "folder", scenario: "factory_people", policy: "checkpoint:runs/late", safety: Off),
            (name: "file", scenario: "factory_people", policy: "checkpoint:runs/late/best.safetensors", safety: Off),
        ])"#,
    );
    let prepared = load_experiment(&exp, &plugins(), &BuiltinPolicies).unwrap();
    let (folder, file) = (&prepared.plan.arms[0].files, &prepared.plan.arms[1].files);
    assert_eq!(folder.len(), 1, "{folder:?}");
    assert_eq!(folder, file, "the folder means its best.safetensors");
    assert!(
        folder.keys().all(|f| f.ends_with("best.safetensors")),
        "{folder:?}"
    );
    assert!(prepared.arms[0].factory.batched());
    // Without kept parameters the folder means its checkpoint.safetensors.
    std::fs::remove_file(run_dir.join("best.safetensors")).unwrap();
    let e = load_experiment(&exp, &plugins(), &BuiltinPolicies)
        .err()
        .expect("the folder's checkpoint.safetensors is not a checkpoint")
        .to_string();
    assert!(e.contains("checkpoint.safetensors"), "{e}");
}

/// A scripted policy behind the batch hook, recording the batch sizes it was called with.
struct CountingFactory {
    inner: ScriptedFactory,
    sizes: Arc<Mutex<Vec<usize>>>,
}

struct CountingBatch {
    inner: PerEnv,
    sizes: Arc<Mutex<Vec<usize>>>,
}

impl BatchPolicy for CountingBatch {
    fn reset(&mut self, lane: usize, ctx: &PolicyContext) {
        self.inner.reset(lane, ctx);
    }
    fn act_batch(
        &mut self,
        lanes: &[usize],
        obs: &[&Observation],
        ctx: &[PolicyContext],
        actions: &mut Vec<usize>,
    ) -> Result<(), PolicyError> {
        self.sizes.lock().unwrap().push(lanes.len());
        self.inner.act_batch(lanes, obs, ctx, actions)
    }
}

impl PolicyFactory for CountingFactory {
    fn make(&self) -> Result<Box<dyn Policy>, PolicyError> {
        self.inner.make()
    }
    fn batched(&self) -> bool {
        true
    }
    fn make_batch(&self, lanes: usize) -> Result<Box<dyn BatchPolicy>, PolicyError> {
        let policies = (0..lanes)
            .map(|_| self.inner.make())
            .collect::<Result<_, _>>()?;
        Ok(Box::new(CountingBatch {
            inner: PerEnv(policies),
            sizes: self.sizes.clone(),
        }))
    }
}

struct Counting(Arc<Mutex<Vec<usize>>>);

impl PolicyResolver for Counting {
    fn resolve(&self, r: &PolicyRequest) -> Result<Arc<dyn PolicyFactory>, PolicyError> {
        match r.spec {
            "batched" => Ok(Arc::new(CountingFactory {
                inner: ScriptedFactory::new(r.map, r.scenario),
                sizes: self.0.clone(),
            })),
            _ => BuiltinPolicies.resolve(r),
        }
    }
}

#[test]
fn the_batch_hook_steps_lanes_in_lockstep_and_stays_exact() {
    let dir = tempfile::tempdir().unwrap();
    let exp = write_experiment(
        dir.path(),
        "batched",
        r#"(name: "batched", seeds: Range(start: 0, end: 7), batch_size: 3, arms: [
            (name: "one", scenario: "factory_people", policy: "scripted"),
            (name: "lanes", scenario: "factory_people", policy: "batched"),
        ])"#,
    );
    let plugins = plugins();
    let sizes = Arc::new(Mutex::new(Vec::new()));
    let resolver = Counting(sizes.clone());
    let prepared = load_experiment(&exp, &plugins, &resolver).unwrap();
    assert_eq!(prepared.plan.arms[0].lanes, 1);
    assert_eq!(prepared.plan.arms[1].lanes, 3);
    let units: Vec<usize> = prepared.plan.units().iter().map(|u| u.len).collect();
    assert_eq!(units, vec![1, 1, 1, 1, 1, 1, 1, 3, 3, 1]);
    let a = dir.path().join("a");
    let b = dir.path().join("b");
    shopfloor_eval::run(&prepared, &plugins, &opts(&a, 1)).unwrap();
    assert!(sizes.lock().unwrap().contains(&3), "lanes were batched");
    shopfloor_eval::run(&prepared, &plugins, &opts(&b, 2)).unwrap();
    assert_eq!(read(a.join("episodes.csv")), read(b.join("episodes.csv")));
    let rows = shopfloor_eval::results::read_rows(&a.join("episodes.csv"), &prepared.plan.metrics)
        .unwrap();
    // A per-environment policy gives the same episodes whether batched or not.
    for seed in 0..7 {
        let one = rows
            .iter()
            .find(|r| r.key.arm == "one" && r.key.seed == seed)
            .unwrap();
        let lanes = rows
            .iter()
            .find(|r| r.key.arm == "lanes" && r.key.seed == seed)
            .unwrap();
        assert_eq!(one.outcome, lanes.outcome);
        assert_eq!(one.reward, lanes.reward);
        assert_eq!(one.steps, lanes.steps);
    }
    // Replaying a lane in the middle of a unit re-runs its unit.
    let key = rows
        .iter()
        .find(|r| r.key.arm == "lanes" && r.key.seed == 4)
        .unwrap()
        .key
        .clone();
    let r = replay(&key, &a, &plugins, &resolver, None).unwrap();
    assert_eq!(r.matches(), Some(true), "{:?}", r.differences());

    // A run killed inside a unit (some of its rows on file, the rest lost) resumes exactly.
    let csv = std::fs::read_to_string(a.join("episodes.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    let c = dir.path().join("c");
    std::fs::create_dir_all(&c).unwrap();
    std::fs::copy(a.join("manifest.json"), c.join("manifest.json")).unwrap();
    // Header, the 7 single-lane rows, one row of the first 3-lane unit, half a row.
    let cut = format!("{}\n{}", lines[..9].join("\n"), &lines[9][..20]);
    std::fs::write(c.join("episodes.csv"), cut).unwrap();
    let r = shopfloor_eval::run(
        &prepared,
        &plugins,
        &RunOptions {
            resume: true,
            ..opts(&c, 2)
        },
    )
    .unwrap();
    assert_eq!((r.resumed, r.ran), (8, 6));
    assert_eq!(read(a.join("episodes.csv")), read(c.join("episodes.csv")));
    assert_eq!(read(a.join("summary.json")), read(c.join("summary.json")));
}

#[test]
fn one_lane_is_run_episode_and_lanes_are_independent() {
    let scenario = Scenario::bundled("factory_people").unwrap();
    let plugins = plugins();
    let mut env = plugins.build(scenario.clone()).unwrap();
    let ids = [(3u64, 0u64), (3, 1), (8, 0)];
    let reference: Vec<_> = ids
        .iter()
        .map(|&(s, e)| {
            run_episode(&mut env, &mut RandomPolicy::default(), s, e, true, &mut ()).unwrap()
        })
        .collect();
    // The same environment reused after other episodes gives the same episode.
    let again = run_episode(&mut env, &mut RandomPolicy::default(), 3, 0, true, &mut ()).unwrap();
    assert_eq!(again, reference[0]);
    let mut envs: Vec<_> = (0..3)
        .map(|_| plugins.build(scenario.clone()).unwrap())
        .collect();
    let mut batch = PerEnv(
        (0..3)
            .map(|_| Box::new(RandomPolicy::default()) as Box<dyn Policy>)
            .collect(),
    );
    let lanes = run_lanes(&mut envs, &mut batch, &ids, true, None).unwrap();
    assert_eq!(lanes, reference);
    let mut single = PerEnv(vec![Box::new(ScriptedPolicy::default())]);
    let one = run_lanes(&mut envs[..1], &mut single, &ids[..1], false, None).unwrap();
    let plain = run_episode(
        &mut plugins.build(scenario).unwrap(),
        &mut ScriptedPolicy::default(),
        3,
        0,
        false,
        &mut (),
    )
    .unwrap();
    assert_eq!(one[0], plain);
}

fn load_err(text: &str) -> (EvalError, String) {
    let dir = tempfile::tempdir().unwrap();
    let exp = write_experiment(dir.path(), "bad", text);
    let e = load_experiment(&exp, &plugins(), &BuiltinPolicies)
        .err()
        .expect("the experiment is refused");
    let msg = e.to_string();
    (e, msg)
}

#[test]
fn malformed_experiments_fail_with_their_location() {
    let (e, msg) = load_err(
        "(\n  seeds: Range(start: 0, end: 3),\n  arms: [(name: \"a\", polcy: \"random\")],\n)",
    );
    assert!(matches!(&e, EvalError::Parse(p) if p.line == 3), "{msg}");
    assert!(msg.contains("bad.ron:3:") && msg.contains("polcy"), "{msg}");
    let (_, msg) = load_err("(seeds: Range(start: 0, end: 3), arms: [(name: \"a\")]");
    assert!(msg.contains("bad.ron:1:"), "{msg}");
    let cases = [
        (
            r#"(seeds: Range(start: 5, end: 5), arms: [(name: "a")])"#,
            "seeds: the range 5..5 is empty",
        ),
        (
            r#"(seeds: List([1, 2, 1]), arms: [(name: "a")])"#,
            "seed 1 is listed twice",
        ),
        (r#"(seeds: List([1]), arms: [])"#, "arms: at least one arm"),
        (
            r#"(seeds: List([1]), arms: [(name: "a b")])"#,
            "arms[0].name",
        ),
        (
            r#"(seeds: List([1]), arms: [(name: "a"), (name: "a")])"#,
            "two arms are named `a`",
        ),
        (
            r#"(seeds: List([1]), arms: [(name: "a", policy: "greedy")])"#,
            "arms[0] (`a`).policy: unknown policy `greedy`",
        ),
        (
            r#"(seeds: List([1]), arms: [(name: "a", scenario: "nowhere.ron")])"#,
            "arms[0] (`a`).scenario",
        ),
        (
            r#"(seeds: List([1]), arms: [(name: "a", overrides: {"people.cont": 3})])"#,
            "arms[0] (`a`).overrides.\"people.cont\": `people` has no field `cont`",
        ),
        (
            r#"(seeds: List([1]), arms: [(name: "a", overrides: {"people.count": "three"})])"#,
            "overrides.\"people.count\"",
        ),
        (
            r#"(seeds: List([1]), arms: [(name: "a", overrides: {"timing.physics_substeps": 0})])"#,
            "timing.physics_substeps",
        ),
        (
            r#"(seeds: List([1]), arms: [(name: "a", overrides: {"people.count": 2, "people.model": "flying"})])"#,
            "unknown pedestrian model `flying`",
        ),
        (
            r#"(seeds: List([1]), arms: [(name: "a", safety: Detector("missing.safetensors"))])"#,
            "arms[0] (`a`).safety: detector file missing.safetensors does not exist",
        ),
        (
            r#"(seeds: List([1]), baseline: "b", arms: [(name: "a")])"#,
            "baseline: no arm is named `b`",
        ),
        (
            r#"(seeds: List([1]), metrics: ["reward"], arms: [(name: "a")])"#,
            "metrics[0]: `reward` is already a column",
        ),
    ];
    for (text, needle) in cases {
        let (e, msg) = load_err(text);
        assert!(msg.contains(needle), "expected `{needle}` in: {msg}");
        assert!(e.is_bad_input());
    }
}

#[test]
fn an_arm_with_a_missing_checkpoint_fails_before_any_episode_runs() {
    let dir = tempfile::tempdir().unwrap();
    let exp = write_experiment(
        dir.path(),
        "ckpt",
        r#"(seeds: Range(start: 0, end: 50), arms: [
            (name: "scripted", policy: "scripted"),
            (name: "trained", policy: "checkpoint:runs/none/checkpoint.safetensors"),
        ])"#,
    );
    let out = dir.path().join("out");
    let output = std::process::Command::new(env!("CARGO_BIN_EXE_shopfloor"))
        .args([
            "eval",
            exp.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("arms[1] (`trained`).policy")
            && stderr.contains("runs/none/checkpoint.safetensors does not exist"),
        "{stderr}"
    );
    assert!(!out.exists(), "nothing ran, nothing was written");
}

#[test]
fn a_folder_of_another_plan_is_not_resumed() {
    let dir = tempfile::tempdir().unwrap();
    let plugins = plugins();
    let a = write_experiment(
        dir.path(),
        "a",
        r#"(seeds: Range(start: 0, end: 3), arms: [(name: "x", scenario: "corridor")])"#,
    );
    let b = write_experiment(
        dir.path(),
        "b",
        r#"(seeds: Range(start: 0, end: 4), arms: [(name: "x", scenario: "corridor")])"#,
    );
    let out = dir.path().join("out");
    let pa = load_experiment(&a, &plugins, &BuiltinPolicies).unwrap();
    shopfloor_eval::run(&pa, &plugins, &opts(&out, 1)).unwrap();
    let pb = load_experiment(&b, &plugins, &BuiltinPolicies).unwrap();
    let e = shopfloor_eval::run(
        &pb,
        &plugins,
        &RunOptions {
            resume: true,
            ..opts(&out, 1)
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("another plan") && e.contains("seeds"), "{e}");
    let e = shopfloor_eval::run(
        &pa,
        &plugins,
        &RunOptions {
            resume: true,
            shard: Some(Shard { index: 0, count: 2 }),
            ..opts(&out, 1)
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("holds shard all"), "{e}");
    // Resuming a finished run runs nothing and changes nothing.
    let before = read(out.join("episodes.csv"));
    let r = shopfloor_eval::run(
        &pa,
        &plugins,
        &RunOptions {
            resume: true,
            ..opts(&out, 2)
        },
    )
    .unwrap();
    assert_eq!((r.resumed, r.ran), (3, 0));
    assert_eq!(read(out.join("episodes.csv")), before);
}

#[test]
fn replay_on_the_command_line_is_a_regression_check() {
    let dir = tempfile::tempdir().unwrap();
    let exp = write_experiment(
        dir.path(),
        "small",
        r#"(seeds: Range(start: 0, end: 4), arms: [(name: "random", scenario: "factory", policy: "random")])"#,
    );
    let out = dir.path().join("out");
    let bin = env!("CARGO_BIN_EXE_shopfloor");
    let run = |args: &[&str]| {
        std::process::Command::new(bin)
            .args(args)
            .env("SHOPFLOOR_NO_PROGRESS", "1")
            .output()
            .unwrap()
    };
    let o = run(&[
        "eval",
        exp.to_str().unwrap(),
        "--jobs",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let failures = std::fs::read_to_string(out.join("failures.csv")).unwrap();
    let key = failures
        .lines()
        .nth(1)
        .expect("random fails")
        .split(',')
        .next()
        .unwrap()
        .to_string();
    let o = run(&["replay", &key, "--from", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("reproduces its row"));
    assert!(String::from_utf8_lossy(&o.stdout).contains(&key));

    // Change the recorded row: the replay now fails and names the column.
    let csv = std::fs::read_to_string(out.join("episodes.csv")).unwrap();
    let tampered: Vec<String> = csv
        .lines()
        .map(|l| {
            if l.starts_with(&key) {
                let mut cells: Vec<&str> = l.split(',').collect();
                cells[7] = "99999";
                cells.join(",")
            } else {
                l.to_string()
            }
        })
        .collect();
    std::fs::write(out.join("episodes.csv"), tampered.join("\n") + "\n").unwrap();
    let o = run(&["replay", &key, "--from", out.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("no longer reproduces") && stderr.contains("steps: recorded `99999`"),
        "{stderr}"
    );

    // Malformed keys and unknown folders are bad input.
    let o = run(&[
        "replay",
        "sf1:nothex:random:0:0:0.1.0",
        "--from",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("16 hex digits"));
    let o = run(&[
        "replay",
        &key,
        "--from",
        dir.path().join("nowhere").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("manifest.json"));
}

/// Every evaluation experiment shipped under experiments/ loads against the standard plugins:
/// scenarios resolve, overrides apply, and the shipped checkpoints and detector they name exist
/// and fit; the learning experiments (table2*.ron) parse and validate as such.
#[test]
fn shipped_experiment_files_load() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments");
    let mut checked = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if !name.ends_with(".ron") {
            continue;
        }
        if name.starts_with("table2") {
            if let Err(e) = shopfloor_learn::experiment::Experiment::from_path(&path) {
                panic!("{name}: {e}");
            }
            checked += 1;
            continue;
        }
        if let Err(e) = load_experiment(&path, &plugins(), &BuiltinPolicies) {
            panic!("{name}: {e}");
        }
        checked += 1;
    }
    assert!(checked >= 6, "only {checked} experiment files found");
}

#[test]
fn arms_that_share_seeds_get_paired_differences() {
    let dir = tempfile::tempdir().unwrap();
    let exp = write_experiment(dir.path(), "mixed", MIXED);
    let plugins = plugins();
    let prepared = load_experiment(&exp, &plugins, &BuiltinPolicies).unwrap();
    let out = dir.path().join("out");
    let report = shopfloor_eval::run(&prepared, &plugins, &opts(&out, 2)).unwrap();
    let s = &report.summary;
    let find = |a: &str, b: &str| {
        s.comparisons
            .iter()
            .find(|c| c.a == a && c.b == b)
            .unwrap_or_else(|| panic!("no comparison {a} - {b}"))
    };
    // random and scripted ran the same 3 seeds x 2 episodes: six pairs.
    let c = find("random", "scripted");
    let p = c.paired.as_ref().expect("arms sharing seeds are paired");
    assert_eq!(p.pairs, 6);
    let arm = |name: &str| s.arms.iter().find(|a| a.name == name).unwrap();
    let successes = |name: &str| (arm(name).success_rate.value * 6.0).round() as u64;
    assert_eq!(
        p.success_rate.both + p.success_rate.a_only,
        successes("random")
    );
    assert_eq!(
        p.success_rate.both + p.success_rate.b_only,
        successes("scripted")
    );
    // The paired point estimate is the unpaired one when every episode is paired.
    assert!((p.success_rate.difference.value - c.success_rate.value).abs() < 1e-12);
    assert!((p.reward.difference.value - c.reward.value).abs() < 1e-9);
    assert!((0.0..=1.0).contains(&p.success_rate.p_value));
    // The corridor arm ran other seeds: nothing to pair.
    assert!(find("corridor", "scripted").paired.is_none());
    let md = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(md.contains("## Paired differences"), "{md}");
    let json = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(json.contains("\"person_collision_rate\""));
}

/// Two groups of the corridor, each with the scripted follower and random actions.
const SUITE: &str = r#"(
    name: "suite",
    seeds: Range(start: 0, end: 6),
    group_baseline: "scripted",
    arms: [
        (name: "short.scripted", scenario: "corridor", policy: "scripted"),
        (name: "short.random", scenario: "corridor", policy: "random"),
        (name: "long.scripted", scenario: "corridor", policy: "scripted", overrides: {"timing.max_steps": 400}),
        (name: "long.random", scenario: "corridor", policy: "random", overrides: {"timing.max_steps": 400}),
    ],
)"#;

#[test]
fn a_suite_compares_each_arm_with_its_own_groups_baseline() {
    let dir = tempfile::tempdir().unwrap();
    let exp = write_experiment(dir.path(), "suite", SUITE);
    let plugins = plugins();
    let prepared = load_experiment(&exp, &plugins, &BuiltinPolicies).unwrap();
    let (one, two) = (dir.path().join("one"), dir.path().join("two"));
    for (out, jobs) in [(&one, 1), (&two, 2)] {
        shopfloor_eval::run(
            &prepared,
            &plugins,
            &RunOptions {
                plots: true,
                ..opts(out, jobs)
            },
        )
        .unwrap();
    }
    for f in ["summary.json", "summary.md", "suite_success.png"] {
        assert_eq!(
            read(one.join(f)),
            read(two.join(f)),
            "{f} differs between --jobs 1 and 2"
        );
    }
    let summary: serde_json::Value =
        serde_json::from_slice(&read(one.join("summary.json"))).unwrap();
    let pairs: Vec<(String, String)> = summary["comparisons"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            (
                c["a"].as_str().unwrap().into(),
                c["b"].as_str().unwrap().into(),
            )
        })
        .collect();
    assert_eq!(
        pairs,
        [
            ("short.random".to_string(), "short.scripted".to_string()),
            ("long.random".to_string(), "long.scripted".to_string())
        ],
        "each arm against its own group's baseline only"
    );
    let suite = &summary["suite"];
    assert_eq!(suite["baseline"], "scripted");
    let groups: Vec<&str> = suite["groups"]
        .as_array()
        .unwrap()
        .iter()
        .map(|g| g["group"].as_str().unwrap())
        .collect();
    assert_eq!(groups, ["short", "long"]);
    let overall = suite["overall"].as_array().unwrap();
    assert_eq!(overall.len(), 2);
    assert_eq!(overall[0]["label"], "scripted");
    assert_eq!(overall[0]["episodes"], 12);
    assert!(
        overall[0].get("paired").is_none(),
        "the baseline has no paired row"
    );
    // The overall paired test pairs each group's episodes with its own baseline's: 2 x 6.
    assert_eq!(overall[1]["paired"]["pairs"], 12);
    assert_eq!(overall[0]["success_rate"]["value"], 1.0);
    let md = String::from_utf8(read(one.join("summary.md"))).unwrap();
    assert!(
        md.contains("## Overall") && md.contains("## short") && md.contains("## long"),
        "{md}"
    );
    assert!(
        !md.contains("## Paired differences"),
        "the per-arm sections give way to the suite's"
    );
}

#[test]
fn a_suite_without_its_baseline_in_a_group_is_refused() {
    for (text, want) in [
        (
            SUITE.replace(r#"(name: "long.scripted""#, r#"(name: "long.follower""#),
            "group `long` has no arm labelled `scripted`",
        ),
        (
            SUITE.replace(r#""short.random""#, r#""shortrandom""#),
            "arm `shortrandom` is not named GROUP.LABEL",
        ),
    ] {
        let (_, msg) = load_err(&text);
        assert!(
            msg.contains("group_baseline") && msg.contains(want),
            "{msg}"
        );
    }
}

/// A batch policy that fails at its first step, or gives one action too few.
struct Failing {
    too_few: bool,
}

impl BatchPolicy for Failing {
    fn reset(&mut self, _lane: usize, _ctx: &PolicyContext) {}

    fn act_batch(
        &mut self,
        lanes: &[usize],
        _observations: &[&Observation],
        _contexts: &[PolicyContext],
        actions: &mut Vec<usize>,
    ) -> Result<(), PolicyError> {
        if !self.too_few {
            return Err("the network is on fire".into());
        }
        actions.extend(lanes.iter().skip(1).map(|_| 0));
        Ok(())
    }
}

/// `run_lanes` says why it stopped with a typed `RunError`: the policy's own error kept whole,
/// or the lockstep runner's (here, fewer actions than lanes).
#[test]
fn run_lanes_errors_are_typed() {
    use shopfloor::core::lockstep::LockstepError;
    use shopfloor_eval::runner::RunError;
    let plugins = shopfloor::default_plugins();
    let scenario = Scenario::bundled("corridor").unwrap();
    let mut envs: Vec<_> = (0..2)
        .map(|_| plugins.build(scenario.clone()).unwrap())
        .collect();
    let ids = [(0, 0), (1, 0)];
    let e = run_lanes(
        &mut envs,
        &mut Failing { too_few: false },
        &ids,
        false,
        None,
    )
    .unwrap_err();
    assert!(
        matches!(&e, RunError::Policy(PolicyError::Other(m)) if m == "the network is on fire"),
        "{e}"
    );
    let e = run_lanes(&mut envs, &mut Failing { too_few: true }, &ids, false, None).unwrap_err();
    assert!(
        matches!(
            &e,
            RunError::Lockstep(LockstepError::ActionCount { got: 1, want: 2 })
        ),
        "{e}"
    );
}
