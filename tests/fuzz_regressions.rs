//! Every failure the fuzz targets (tests/fuzz/) found, kept as a fixed input:
//!
//! - checkpoints whose embedded metadata describes a network far larger than the file (found by
//!   `checkpoint_policy`: an overflow panic, then an abort allocating 5.9 EB) are refused before
//!   anything is allocated;
//! - checkpoints with NaN or infinite weights (`checkpoint_policy`, `checkpoint_detector`)
//!   loaded without a word and made every output NaN: now corrupt-file errors;
//! - a detector whose metadata describes an unbuildable network (`checkpoint_detector`: a 65x5
//!   input) gave an error that did not name the file;
//! - scenario, config and experiment files that are not UTF-8 (the CLI files target) gave an
//!   I/O error with no place in the file: now `file:line:col:`;
//! - `procedural.ron` with `robot.axle_length` = 1e-300 (`scenario_struct`) gave NaN
//!   observations: a wheel track under a centimetre is now refused;
//! - `warehouse.ron` with `sensors.gps.bias` = (1e300, ..) (`scenario_struct`, seed
//!   1798126996039089136) gave a NaN reward: a bias beyond 1 km is now refused.
//! - twelve ORCA people in `factory_people` (by hand, before the `crowds` target) panicked in
//!   the solver's 3-D fallback: it now runs like RVO2's.
//! - `procedural_people.ron` with `people.count` = 515 (`scenario_struct`, seed
//!   1798191045602265483) validated and then could not place its last person: the capacity
//!   check keeps a margin below the jamming coverage.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;
use shopfloor_learn::{CheckpointError, CheckpointPolicy};
use shopfloor_safety::{CnnDetector, SafetyError};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A safetensors file's header JSON and data.
fn split(bytes: &[u8]) -> (serde_json::Map<String, Value>, Vec<u8>) {
    let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    let header: Value = serde_json::from_slice(&bytes[8..8 + n]).unwrap();
    (header.as_object().unwrap().clone(), bytes[8 + n..].to_vec())
}

fn join(header: &serde_json::Map<String, Value>, data: &[u8]) -> Vec<u8> {
    let json = serde_json::to_vec(header).unwrap();
    let mut out = (json.len() as u64).to_le_bytes().to_vec();
    out.extend(json);
    out.extend(data);
    out
}

/// `asset` with its embedded metadata changed by `edit`, written into `dir`.
fn with_meta(asset: &str, dir: &Path, edit: impl FnOnce(&mut Value)) -> PathBuf {
    let bytes = std::fs::read(root().join("assets").join(asset)).unwrap();
    let (mut header, data) = split(&bytes);
    let slot = &mut header["__metadata__"]["shopfloor"];
    let mut meta: Value = serde_json::from_str(slot.as_str().unwrap()).unwrap();
    edit(&mut meta);
    *slot = Value::String(meta.to_string());
    let path = dir.join(asset);
    std::fs::write(&path, join(&header, &data)).unwrap();
    path
}

/// `asset` with the first value of its first tensor set to `x`, written into `dir`.
fn with_first_weight(asset: &str, dir: &Path, x: f32) -> PathBuf {
    let bytes = std::fs::read(root().join("assets").join(asset)).unwrap();
    let (header, mut data) = split(&bytes);
    let first = header
        .iter()
        .filter(|(k, _)| *k != "__metadata__")
        .map(|(_, v)| v["data_offsets"][0].as_u64().unwrap() as usize)
        .min()
        .unwrap();
    data[first..first + 4].copy_from_slice(&x.to_le_bytes());
    let path = dir.join(asset);
    std::fs::write(&path, join(&header, &data)).unwrap();
    path
}

fn policy_error(path: &Path) -> String {
    match CheckpointPolicy::load(path) {
        Ok(_) => panic!("{} loaded", path.display()),
        Err(e @ (CheckpointError::Corrupt { .. } | CheckpointError::Net { .. })) => {
            let m = e.to_string();
            assert!(m.starts_with(&path.display().to_string()), "{m}");
            m
        }
        Err(e) => panic!("not a corrupt-file error: {e}"),
    }
}

fn detector_error(path: &Path) -> String {
    match CnnDetector::load(path) {
        Ok(_) => panic!("{} loaded", path.display()),
        Err(e @ SafetyError::Corrupt { .. }) => {
            let m = e.to_string();
            assert!(m.starts_with(&path.display().to_string()), "{m}");
            m
        }
        Err(e) => panic!("not a corrupt-file error: {e}"),
    }
}

#[test]
fn policy_metadata_claiming_a_huge_network_is_refused_before_allocating() {
    let dir = tempfile::tempdir().unwrap();
    let huge = 1u64 << 40;
    let edits: [(&str, Value); 5] = [
        ("/network/layers/hidden", huge.into()),
        ("/network/layers/vector_hidden", huge.into()),
        ("/network/vector_len", u64::MAX.into()),
        ("/network/actions", huge.into()),
        ("/network/image", serde_json::json!([3, huge, huge])),
    ];
    for (field, value) in edits {
        let path = with_meta("policy_late.safetensors", dir.path(), |m| {
            *m.pointer_mut(field).unwrap() = value.clone();
        });
        let m = policy_error(&path);
        assert!(
            m.contains("parameters") || m.contains("too large") || m.contains("larger than"),
            "{field}: {m}"
        );
    }
}

#[test]
fn detector_metadata_claiming_a_huge_network_is_refused_before_allocating() {
    let dir = tempfile::tempdir().unwrap();
    let edits: [(&str, Value); 4] = [
        ("/spec/hidden", (1u64 << 40).into()),
        ("/spec/input", serde_json::json!([4, u64::MAX, u64::MAX])),
        ("/spec/input", serde_json::json!([4, 1 << 20, 1 << 20])),
        ("/spec/input", serde_json::json!([1 << 30, 64, 64])),
    ];
    for (field, value) in edits {
        let path = with_meta("detector.safetensors", dir.path(), |m| {
            *m.pointer_mut(field).unwrap() = value.clone();
        });
        let m = detector_error(&path);
        assert!(
            m.contains("no usable detector") || m.contains("channels"),
            "{m}"
        );
    }
}

#[test]
fn unbuildable_detector_spec_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = with_meta("detector.safetensors", dir.path(), |m| {
        m["spec"]["input"] = serde_json::json!([4, 65, 5]);
    });
    let m = detector_error(&path);
    assert!(m.contains("too small for the CNN"), "{m}");
}

#[test]
fn non_finite_weights_are_corrupt() {
    let dir = tempfile::tempdir().unwrap();
    for x in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        let path = with_first_weight("policy_late.safetensors", dir.path(), x);
        let m = policy_error(&path);
        assert!(m.contains("is corrupt: value 0 is"), "{m}");
        let path = with_first_weight("detector.safetensors", dir.path(), x);
        let m = detector_error(&path);
        assert!(m.contains("is corrupt: value 0 is"), "{m}");
    }
}

/// `text` with its byte at `line` (1-based) and `col` (1-based, ASCII lines) replaced by 0xff.
fn not_utf8(text: &str, line: usize, col: usize) -> Vec<u8> {
    let mut bytes = text.as_bytes().to_vec();
    let start: usize = text.split('\n').take(line - 1).map(|l| l.len() + 1).sum();
    bytes[start + col - 1] = 0xff;
    bytes
}

#[test]
fn files_that_are_not_utf8_are_located() {
    let dir = tempfile::tempdir().unwrap();
    let cases: [(&str, &str, Vec<&str>); 3] = [
        (
            "scenarios/factory.ron",
            "s.ron",
            vec!["run", "@", "--episodes", "1"],
        ),
        (
            "configs/factory_late.ron",
            "c.ron",
            vec!["train", "factory", "--config", "@", "--out", "out"],
        ),
        (
            "experiments/baselines.ron",
            "e.ron",
            vec!["eval", "@", "--out", "out"],
        ),
    ];
    for (source, name, args) in cases {
        let text = std::fs::read_to_string(root().join(source)).unwrap();
        let path = dir.path().join(name);
        std::fs::write(&path, not_utf8(&text, 9, 5)).unwrap();
        let file = path.display().to_string();
        let args: Vec<&str> = args
            .iter()
            .map(|a| if *a == "@" { file.as_str() } else { a })
            .collect();
        let out = Command::new(env!("CARGO_BIN_EXE_shopfloor"))
            .args(&args)
            .current_dir(dir.path())
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{source}: {stderr}");
        assert!(
            stderr.contains(&format!("{file}:9:5: not UTF-8 text")),
            "{source}: {stderr}"
        );
    }
    let text = std::fs::read_to_string(root().join("scenarios/factory.ron")).unwrap();
    let path = dir.path().join("lib.ron");
    std::fs::write(&path, not_utf8(&text, 3, 1)).unwrap();
    let e = shopfloor_core::scenario::Scenario::from_path(&path).unwrap_err();
    assert!(e.to_string().contains("lib.ron:3:1: not UTF-8"), "{e}");
}

/// The largest seed range an experiment may have (10 million seeds, found by
/// `eval_experiment` as a 5 s hang): it loads without checking a range for duplicates.
#[test]
fn largest_seed_range_loads() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("big.ron");
    std::fs::write(
        &path,
        "(seeds: Range(start: 0, end: 10000000), arms: [(name: \"scripted\")])",
    )
    .unwrap();
    let t = std::time::Instant::now();
    let prepared = shopfloor_eval::load_experiment(
        &path,
        &shopfloor::standard_plugins(),
        &shopfloor_eval::BuiltinPolicies,
    )
    .unwrap();
    eprintln!("loaded in {:?}", t.elapsed());
    assert_eq!(prepared.plan.arms[0].seeds.len(), 10_000_000);
}

/// A wheel of radius 1e-300 m (positive, so valid) saturates the encoder's tick count, and the
/// tick difference overflowed (found by `scenario_struct`: a panic in debug builds).
#[test]
fn tiny_wheel_radius_runs() {
    let mut s = shopfloor_core::scenario::Scenario::bundled("corridor").unwrap();
    s.robot.wheel_radius = 1e-300;
    assert!(shopfloor_core::scenario::validate(&s).is_empty());
    let mut env = shopfloor::standard_plugins().build(s).unwrap();
    env.reset(Some(0));
    let n = env.scenario().actions.len();
    for a in [43 % n, 2 % n, 0, 1 % n] {
        let step = env.step(a).unwrap();
        assert!(step.reward.is_finite());
        assert!(step.observation.vector.iter().all(|x| x.is_finite()));
        if step.terminated || step.truncated {
            break;
        }
    }
}

/// `procedural.ron` with `robot.axle_length` = 1e-300 (found by `scenario_struct` with seed
/// 1798100748058673187: observation `vector[3]`, the due gate's distance, was NaN by the second
/// step, the pose having gone NaN through the drive's yaw rate): validation now refuses a wheel
/// track under a centimetre, naming the field and the range. And every other number of the
/// bundled distributions set to that value either fails validation naming a field or runs
/// with finite observations.
#[test]
fn a_vanishing_axle_is_refused_and_tiny_numbers_run_finite() {
    use shopfloor_core::scenario::{Scenario, validate};
    let mut s = Scenario::bundled("procedural").unwrap();
    s.robot.axle_length = 1e-300;
    let issues = validate(&s);
    assert!(
        issues
            .iter()
            .any(|i| i.field == "robot.axle_length" && i.message.contains("allowed [0.01, 10]")),
        "{issues:?}"
    );
    assert!(numbers_of(&Scenario::bundled("procedural").unwrap()).len() > 100);
    every_number_runs_finite(&Scenario::bundled("procedural").unwrap(), 1e-300, 4);
}

/// The JSON pointers of every number in `s`'s serde tree.
fn numbers_of(s: &shopfloor_core::scenario::Scenario) -> Vec<String> {
    fn leaves(v: &Value, path: String, out: &mut Vec<String>) {
        match v {
            Value::Number(_) => out.push(path),
            Value::Array(a) => {
                for (i, x) in a.iter().enumerate() {
                    leaves(x, format!("{path}/{i}"), out)
                }
            }
            Value::Object(o) => {
                for (k, x) in o {
                    leaves(x, format!("{path}/{k}"), out)
                }
            }
            _ => {}
        }
    }
    let mut paths = Vec::new();
    leaves(&serde_json::to_value(s).unwrap(), String::new(), &mut paths);
    paths
}

/// Sets every number of `base` in turn to `value`: the scenario is refused by the schema or by
/// validation, or fails to build naming a model parameter, or runs `steps` steps with finite
/// observations and rewards.
fn every_number_runs_finite(base: &shopfloor_core::scenario::Scenario, value: f64, steps: usize) {
    use shopfloor_core::scenario::{Scenario, validate};
    let tree = serde_json::to_value(base).unwrap();
    for p in numbers_of(base) {
        let mut t = tree.clone();
        *t.pointer_mut(&p).unwrap() = serde_json::json!(value);
        let Ok(s) = serde_json::from_value::<Scenario>(t) else {
            continue;
        };
        if !validate(&s).is_empty() {
            continue;
        }
        let seed = s.seed;
        let n = s.actions.len();
        let mut env = match shopfloor::standard_plugins().build(s) {
            Ok(env) => env,
            Err(e) => {
                assert!(e.to_string().contains("people.params."), "{p}: {e}");
                continue;
            }
        };
        let (obs, _) = env.reset(Some(seed));
        assert!(obs.vector.iter().all(|x| x.is_finite()), "{p}: after reset");
        for step in 1..=steps {
            let st = env.step(step % n).unwrap();
            assert!(
                st.observation.vector.iter().all(|x| x.is_finite()) && st.reward.is_finite(),
                "{} {p} = {value}: non-finite at step {step}",
                base.name
            );
            if st.terminated || st.truncated {
                break;
            }
        }
    }
}

/// `warehouse.ron` with `sensors.gps.bias.0` = 1e300 (found by `scenario_struct` with seed
/// 1798126996039089136: the reward of the first step was NaN, the estimate having gone to
/// 1e300 m): validation refuses a bias beyond 1000 m, naming the field. And every number of
/// the warehouse distribution and of a suite scenario (authored people) set to 1e300 either
/// fails validation or runs with finite observations and rewards.
#[test]
fn a_huge_gps_bias_is_refused_and_huge_numbers_run_finite() {
    use shopfloor_core::scenario::{Scenario, validate};
    let mut s = Scenario::bundled("warehouse").unwrap();
    s.sensors.gps.bias = (1e300, 0.0);
    let issues = validate(&s);
    assert!(
        issues
            .iter()
            .any(|i| i.field == "sensors.gps.bias.0" && i.message.contains("allowed [-1000, 1000]")),
        "{issues:?}"
    );
    let suite = root().join("scenarios/benchmark/group_crossing.ron");
    every_number_runs_finite(&Scenario::bundled("warehouse").unwrap(), 1e300, 3);
    every_number_runs_finite(&Scenario::from_path(&suite).unwrap(), 1e300, 3);
}

/// 1426 people on factory_people's floor (found by `scenario_struct` as a 5 s hang: the spawn
/// took 5.5 s in a debug build and left people on top of each other, the first problem of
/// issue 17). The people-capacity validation and the bounded spawn make it an error naming the
/// field or a spawn without overlaps.
#[test]
fn crowded_floor_is_an_error_or_spawns_without_overlaps() {
    let mut s = shopfloor_core::scenario::Scenario::bundled("factory_people").unwrap();
    s.people.count = 1426;
    let issues = shopfloor_core::scenario::validate(&s);
    if !issues.is_empty() {
        assert!(
            issues.iter().any(|i| i.field.starts_with("people")),
            "{issues:?}"
        );
        return;
    }
    let mut env = shopfloor::standard_plugins().build(s).unwrap();
    env.reset(Some(1));
    let people = env.people();
    for (i, a) in people.iter().enumerate() {
        for b in &people[i + 1..] {
            let d = (a.position - b.position).norm();
            assert!(
                d >= a.radius + b.radius - 1e-9,
                "people {} and {} overlap",
                a.index,
                b.index
            );
        }
    }
}

/// A floor of 5 by 4 km (found by `overrides_json` as a 5 s hang: the people's and the gate
/// follower's planning grids had 0.1 m cells, 2 * 10^9 of them). Floor-wide grids are now capped
/// at `MAX_GRID_CELLS` cells, coarser on huge floors.
#[test]
fn a_huge_floor_builds_bounded_planning_grids() {
    use shopfloor_core::planning::{MAX_GRID_CELLS, PLANNER_RESOLUTION, grid_resolution};
    let size = shopfloor_core::geometry::Vec2::new(5000.0, 4000.0);
    let h = grid_resolution(size);
    assert!((size.x / h).ceil() * (size.y / h).ceil() <= MAX_GRID_CELLS * 1.01);
    let factory = shopfloor_core::geometry::Vec2::new(20.0, 14.0);
    assert_eq!(grid_resolution(factory), PLANNER_RESOLUTION);
    let mut s = shopfloor_core::scenario::Scenario::bundled("factory_people").unwrap();
    s.floor.size = (5000.0, 4000.0);
    let mut env = shopfloor::standard_plugins().build(s).unwrap();
    env.reset(Some(0));
    let mut policy = shopfloor_core::policy::ScriptedPolicy::default();
    use shopfloor_core::policy::Policy;
    let ctx = shopfloor_core::policy::PolicyContext::from_env(&env);
    policy.reset(&ctx);
    let a = policy.act(env.observation(), &ctx);
    assert!(env.step(a).is_ok());
}

/// A gate post at x = 1e300 (found by `overrides_json` as a hang on factory_map: the route
/// check walked the 1e300 m opening in grid steps). The post is reported off the floor and the
/// route check waits for an otherwise sound world.
#[test]
fn a_post_far_off_the_floor_is_reported_without_a_route_search() {
    for name in ["factory", "factory_map"] {
        let path = format!("{}/scenarios/{name}.ron", env!("CARGO_MANIFEST_DIR"));
        let mut s = shopfloor_core::scenario::Scenario::from_path(path).unwrap();
        s.gates[3].posts.0.0 = 1e300;
        let issues = shopfloor_core::scenario::validate(&s);
        assert!(
            issues.iter().any(|i| i.field.starts_with("gates[3].posts")),
            "{name}: {issues:?}"
        );
    }
}

/// Twelve ORCA people in factory_people (found by hand, before the `crowds` fuzz target): the
/// solver's 3-D fallback began on an obstacle line and sliced the agent lines backwards, a
/// panic. The episode now runs to its end.
#[test]
fn a_crowd_of_orca_people_squeezed_between_solids_does_not_panic() {
    let mut s = shopfloor_core::scenario::Scenario::bundled("factory_people").unwrap();
    s.people.model = "orca".into();
    s.people.count = 12;
    let mut env = shopfloor::standard_plugins().build(s).unwrap();
    let mut policy = shopfloor_core::policy::ScriptedPolicy::default();
    let result =
        shopfloor_core::episode::run_episode(&mut env, &mut policy, 2, 0, false, &mut ()).unwrap();
    assert!(result.steps > 0);
}

/// `procedural_people.ron` with 515 people and other edits (found by `scenario_struct` with
/// seed 1798191045602265483): validation let the count through (under the jamming coverage of
/// random placement, 0.547) and the first episode could not place the last person. The check
/// now keeps a margin (0.47; at 0.547 on this floor 572 people validated and 532 spawned): the largest count that validates spawns on the world validation
/// drew.
#[test]
fn the_largest_count_that_validates_spawns() {
    use shopfloor_core::scenario::{Scenario, validate};
    let base = Scenario::from_path(root().join("scenarios/procedural_people.ron")).unwrap();
    let with = |count: u32| {
        let mut s = base.clone();
        s.people.count = count;
        s
    };
    let refused = |count: u32| {
        validate(&with(count))
            .iter()
            .any(|i| i.field == "people.count")
    };
    let mut hi = 64;
    while !refused(hi) {
        hi *= 2;
    }
    let mut lo = 1;
    while hi - lo > 1 {
        let mid = (lo + hi) / 2;
        if refused(mid) { hi = mid } else { lo = mid }
    }
    let s = with(lo);
    let seed = s.seed;
    let mut env = shopfloor::standard_plugins().build(s).unwrap();
    env.try_reset(Some(seed))
        .unwrap_or_else(|e| panic!("{lo} people validate but do not spawn: {e}"));
}
