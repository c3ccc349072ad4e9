//! A short episode recorded to an `.rrd` file reads back with rerun's own decoder, with the
//! documented entity paths and timelines, and recording leaves the episode unchanged.
#![cfg(feature = "sdk")]

use std::collections::{BTreeMap, BTreeSet};

use rerun::external::re_chunk_store::external::re_chunk::Chunk;
use rerun::external::re_log_encoding::DecoderApp;
use rerun::external::re_log_types::LogMsg;
use shopfloor_core::episode::run_episode;
use shopfloor_core::prelude::*;
use shopfloor_rerun::{RerunRecorder, paths};

/// Entity path -> (rows, timelines) of every chunk in a recording.
fn read_back(path: &std::path::Path) -> BTreeMap<String, (usize, BTreeSet<String>)> {
    let file = std::io::BufReader::new(std::fs::File::open(path).unwrap());
    let mut out: BTreeMap<String, (usize, BTreeSet<String>)> = BTreeMap::new();
    let mut store_infos = 0;
    for msg in DecoderApp::decode_lazy(file) {
        match msg.expect("the recording decodes") {
            LogMsg::SetStoreInfo(_) => store_infos += 1,
            LogMsg::ArrowMsg(_, arrow) => {
                let chunk = Chunk::from_arrow_msg(&arrow).expect("a chunk");
                let e = out
                    .entry(
                        chunk
                            .entity_path()
                            .to_string()
                            .trim_start_matches('/')
                            .to_string(),
                    )
                    .or_default();
                e.0 += chunk.num_rows();
                e.1.extend(chunk.timelines().keys().map(|t| t.to_string()));
            }
            LogMsg::BlueprintActivationCommand(_) => {}
        }
    }
    assert_eq!(store_infos, 1);
    out
}

#[test]
fn short_episode_records_the_documented_entities() {
    let scenario = Scenario::bundled("factory_people").unwrap();
    let plugins = PluginSet::new().with(TruthObservationPlugin);
    let mut env = plugins.build(scenario.clone()).unwrap();
    let plain = run_episode(
        &mut env,
        &mut ScriptedPolicy::default(),
        3,
        0,
        false,
        &mut (),
    )
    .expect("the episode runs");

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("episode.rrd");
    let mut recorder = RerunRecorder::save(&path, "shopfloor_test").unwrap();
    let mut env = plugins.build(scenario).unwrap();
    let recorded = run_episode(
        &mut env,
        &mut ScriptedPolicy::default(),
        3,
        0,
        false,
        &mut recorder,
    )
    .expect("the episode runs");
    recorder.finish().unwrap();
    assert_eq!(recorded, plain, "recording must not change the episode");

    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(&bytes[..4], b"RRF2", "an .rrd file");
    let entities = read_back(&path);
    let mut expected = vec![
        paths::WORLD.to_string(),
        paths::FLOOR.into(),
        paths::WALLS.into(),
        paths::OBSTACLES.into(),
        paths::ROUND_OBSTACLES.into(),
        paths::ROBOT.into(),
        paths::HEADING.into(),
        paths::TRAJECTORY.into(),
        paths::PEOPLE.into(),
        paths::REWARD.into(),
        paths::EPISODE_REWARD.into(),
        paths::INTERVENTION.into(),
    ];
    expected.extend((0..4).map(|k| format!("{}/{k}", paths::GATES)));
    for e in &expected {
        assert!(
            entities.contains_key(e),
            "missing {e}; recorded: {:?}",
            entities.keys()
        );
    }
    let steps = recorded.steps as usize;
    let (robot_rows, timelines) = &entities[paths::ROBOT];
    assert_eq!(
        *robot_rows,
        steps + 1,
        "one robot pose after reset and after every step"
    );
    assert!(
        timelines.contains("sim_time") && timelines.contains("step"),
        "{timelines:?}"
    );
    assert_eq!(entities[paths::REWARD].0, steps);
    assert!(entities[paths::WALLS].1.is_empty(), "the map is static");
}
