//! Plugin sections (`plugins: {"name": (..)}`): a plugin reads its own section of the scenario
//! file, typed and checked when the environment is built; errors name the file, line and column
//! or the field; a section no plugin reads is an error; sections round-trip through `to_ron`,
//! hash by value (not layout), and are set by overrides as a whole.

use serde::{Deserialize, Serialize};
use shopfloor::core::external::bevy_ecs::prelude::*;
use shopfloor::core::prelude::*;
use shopfloor::core::scenario::overrides::{apply_json_overrides, apply_ron_overrides};
use shopfloor::core::scenario::{Issue, range_issue};

/// A plugin's settings: a beacon's range and the names of its channels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Beacon {
    range_m: f64,
    #[serde(default)]
    channels: Vec<String>,
}

impl Default for Beacon {
    fn default() -> Self {
        Self {
            range_m: 5.0,
            channels: Vec::new(),
        }
    }
}

impl ScenarioSection for Beacon {
    const NAME: &'static str = "beacon";
    fn validate(&self) -> Vec<Issue> {
        range_issue("range_m", self.range_m, 0.0, 100.0)
            .into_iter()
            .collect()
    }
}

/// What the plugin made of its section.
#[derive(Debug, Clone, Resource)]
struct BeaconSettings(Beacon);

struct BeaconPlugin;

impl Plugin for BeaconPlugin {
    fn build(&self, sim: &mut SimBuilder) {
        let settings: Beacon = sim.section();
        sim.insert_resource(BeaconSettings(settings));
    }
    fn name(&self) -> &str {
        "beacon"
    }
}

fn build(s: Scenario) -> Result<Env, EnvError> {
    PluginSet::new()
        .with(TruthObservationPlugin)
        .with(BeaconPlugin)
        .build(s)
}

fn settings(s: Scenario) -> Beacon {
    build(s)
        .unwrap()
        .world()
        .resource::<BeaconSettings>()
        .0
        .clone()
}

/// A small scenario file with `section` as its `beacon` section, the section on line 5.
fn file_text(section: &str) -> String {
    format!(
        "(\n    name: \"sections\",\n    floor: (size: (8.0, 6.0)),\n    gates: [(posts: ((6.0, 4.0), (6.0, 2.0)), colour: (0.0, 1.0, 0.0))],\n    plugins: {{\"beacon\": {section}}},\n    robot: (start: Pose(position: (1.0, 3.0), heading_deg: 0.0)),\n)\n"
    )
}

fn load(dir: &std::path::Path, name: &str, section: &str) -> Scenario {
    let path = dir.join(name);
    std::fs::write(&path, file_text(section)).unwrap();
    Scenario::from_path(&path).unwrap()
}

#[test]
fn two_files_set_the_same_plugin_up_differently_and_a_file_without_it_gets_the_default() {
    let dir = tempfile::tempdir().unwrap();
    let a = load(dir.path(), "a.ron", "(range_m: 2.5, channels: [\"red\"])");
    let b = load(dir.path(), "b.ron", "(range_m: 9.0)");
    assert_eq!(
        settings(a),
        Beacon {
            range_m: 2.5,
            channels: vec!["red".into()]
        }
    );
    assert_eq!(settings(b).range_m, 9.0);
    assert_eq!(
        settings(Scenario::bundled("factory").unwrap()),
        Beacon::default()
    );
}

#[test]
fn a_typo_in_a_section_points_at_its_file_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let s = load(dir.path(), "typo.ron", "(range_m: 2.5, chanels: [])");
    let e = build(s).err().unwrap().to_string();
    let at = format!("{}:5:", dir.path().join("typo.ron").display());
    assert!(e.contains(&at), "{e}");
    assert!(
        e.contains("plugins.beacon: ") && e.contains("chanels"),
        "{e}"
    );
    // A wrong type names the field, at a column inside the section (past its start).
    let s = load(dir.path(), "type.ron", "(range_m: \"far\")");
    let e = build(s).err().unwrap().to_string();
    let line = file_text("(range_m: \"far\")")
        .lines()
        .nth(4)
        .unwrap()
        .to_string();
    let (start, end) = (
        line.find("(range_m").unwrap() + 1,
        line.find("\")}").unwrap() + 1,
    );
    let col: usize = e
        .split("type.ron:5:")
        .nth(1)
        .unwrap()
        .split(':')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(
        col > start && col <= end,
        "column {col} outside {start}..{end}: {e}"
    );
    assert!(e.contains("for field `range_m`"), "{e}");
}

#[test]
fn a_value_out_of_range_names_the_field_and_the_range() {
    let dir = tempfile::tempdir().unwrap();
    let s = load(dir.path(), "range.ron", "(range_m: -1.0)");
    let e = build(s).err().unwrap().to_string();
    assert!(
        e.contains("range.ron:5:")
            && e.contains("plugins.beacon.range_m: -1 is out of range: allowed [0, 100]"),
        "{e}"
    );
}

#[test]
fn a_section_no_loaded_plugin_reads_is_an_error_naming_what_is_loaded() {
    let dir = tempfile::tempdir().unwrap();
    let mut s = load(dir.path(), "a.ron", "(range_m: 2.5)");
    let e = PluginSet::new()
        .with(TruthObservationPlugin)
        .build(s.clone())
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("plugins.beacon: no loaded plugin reads a section named `beacon`"),
        "{e}"
    );
    assert!(e.contains("sections the loaded plugins read: none"), "{e}");
    // Plugins are named by their type's name, without its module path.
    assert!(
        e.contains("plugins loaded: CorePlugin, PeoplePlugin,"),
        "{e}"
    );
    assert!(e.contains(" TruthObservationPlugin,"), "{e}");
    // A misspelt section name, with the plugin loaded, lists the section it reads.
    let section = s.plugins.remove("beacon").unwrap();
    s.plugins.insert("becon".into(), section);
    let e = build(s).err().unwrap().to_string();
    assert!(e.contains("plugins.becon: no loaded plugin"), "{e}");
    assert!(
        e.contains("sections the loaded plugins read: beacon"),
        "{e}"
    );
    assert!(e.contains("beacon"), "{e}");
}

#[test]
fn sections_round_trip_and_hash_by_value_not_layout() {
    let dir = tempfile::tempdir().unwrap();
    let a = load(dir.path(), "a.ron", "(range_m: 2.5, channels: [\"red\"])");
    let b = load(
        dir.path(),
        "b.ron",
        "(\n        // metres\n        range_m: 2.5,\n        channels: [\"red\",],\n    )",
    );
    let c = load(dir.path(), "c.ron", "(range_m: 2.6, channels: [\"red\"])");
    assert_eq!(a.content_hash(), b.content_hash());
    assert_ne!(a.content_hash(), c.content_hash());
    let back = Scenario::from_ron_str(&a.to_ron(), "round trip").unwrap();
    assert_eq!(back.plugins, a.plugins);
    assert_eq!(back.content_hash(), a.content_hash());
    assert_eq!(settings(back), settings(a));
    // Files without sections write and hash as before: nothing is added.
    let plain = Scenario::bundled("factory").unwrap();
    assert!(!plain.to_ron().contains("plugins"));
}

#[test]
fn overrides_set_a_section_as_a_whole_and_refuse_a_path_inside_it() {
    let plain = Scenario::bundled("factory").unwrap();
    // Added by an override (the scenario has no such section), RON as experiment arms write.
    let added = apply_ron_overrides(
        &plain,
        &[("plugins.beacon".into(), "(range_m: 7.0)".into())],
    )
    .unwrap();
    assert_eq!(settings(added.clone()).range_m, 7.0);
    let replaced = apply_ron_overrides(
        &added,
        &[(
            "plugins.beacon".into(),
            "(range_m: 1.0, channels: [\"b\"])".into(),
        )],
    )
    .unwrap();
    assert_eq!(settings(replaced).channels, vec!["b".to_string()]);
    let e = apply_ron_overrides(&added, &[("plugins.beacon.range_m".into(), "3.0".into())])
        .unwrap_err()
        .to_string();
    assert!(e.contains("a plugin section is set as a whole"), "{e}");
    // From Python (JSON), the section's RON as a string.
    let json = serde_json::json!({"plugins.beacon": "(range_m: 4.0)"});
    let from_python = apply_json_overrides(&plain, &json, "factory").unwrap();
    assert_eq!(settings(from_python).range_m, 4.0);
    // An override that is not RON says so.
    let e = apply_ron_overrides(&plain, &[("plugins.beacon".into(), "(range_m: ".into())]);
    assert!(e.is_err());
}

#[test]
fn every_world_of_a_distribution_reads_the_section() {
    let mut s = Scenario::bundled("procedural").unwrap();
    s.plugins.insert(
        "beacon".into(),
        PluginSection::from_ron("(range_m: 3.0)").unwrap(),
    );
    let mut env = shopfloor::default_plugins()
        .with(BeaconPlugin)
        .build(s)
        .unwrap();
    for episode in 0..3 {
        env.reset_episode(1, episode);
        assert_eq!(env.world().resource::<BeaconSettings>().0.range_m, 3.0);
    }
}
