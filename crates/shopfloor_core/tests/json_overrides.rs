//! The JSON front end of scenario overrides (`shopfloor.make(name, **overrides)`): the three key forms agree, enums
//! take serde's external tagging, every bundled scenario survives the JSON round trip, and bad
//! keys, types and values are errors that name them.

use serde_json::json;
use shopfloor_core::scenario::Scenario;
use shopfloor_core::scenario::overrides::{OverrideError, apply_json_overrides as apply};

fn factory() -> Scenario {
    Scenario::bundled("factory").unwrap()
}

#[test]
fn no_overrides_round_trip_every_bundled_scenario() {
    for (name, _) in shopfloor_core::scenario::BUNDLED {
        let s = Scenario::bundled(name).unwrap();
        let back = apply(&s, &json!({"seed": s.seed}), name).unwrap();
        assert_eq!(back, s, "{name}");
        assert_eq!(back.content_hash(), s.content_hash());
    }
}

#[test]
fn dotted_dunder_and_section_forms_agree() {
    let s = factory();
    let a = apply(&s, &json!({"timing.max_steps": 77}), "f").unwrap();
    let b = apply(&s, &json!({"timing__max_steps": 77}), "f").unwrap();
    let c = apply(&s, &json!({"timing": {"max_steps": 77}}), "f").unwrap();
    assert_eq!(a.timing.max_steps, 77);
    assert_eq!(a, b);
    assert_eq!(a, c);
    // Merging a section keeps the fields it does not name.
    assert_eq!(c.timing.control_period, s.timing.control_period);
}

#[test]
fn enums_use_external_tagging() {
    let s = factory();
    let o = apply(&s, &json!({"safety": {"mode": "Oracle"}}), "f").unwrap();
    assert_eq!(o.safety.mode, shopfloor_core::scenario::SafetyMode::Oracle);
    let d = apply(
        &s,
        &json!({"safety.mode": {"Detector": "d.safetensors"}}),
        "f",
    )
    .unwrap();
    assert_eq!(
        d.safety.mode,
        shopfloor_core::scenario::SafetyMode::Detector("d.safetensors".into())
    );
}

#[test]
fn errors_name_the_key_and_the_fields() {
    let s = factory();
    let e = apply(&s, &json!({"timing.max_stpes": 5}), "f").unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("`timing.max_stpes`") && msg.contains("max_steps"),
        "{msg}"
    );
    let e = apply(&s, &json!({"nope": 1}), "f").unwrap_err().to_string();
    assert!(e.contains("no field `nope` in the scenario"), "{e}");
    let e = apply(&s, &json!({"timing": {"bogus": 1}}), "f")
        .unwrap_err()
        .to_string();
    assert!(e.contains("no field `bogus` in `timing`"), "{e}");
    let e = apply(&s, &json!({"seed.x": 1}), "f")
        .unwrap_err()
        .to_string();
    assert!(e.contains("`seed` is a number"), "{e}");
    let e = apply(&s, &json!({"timing.": 1}), "f")
        .unwrap_err()
        .to_string();
    assert!(e.contains("empty field name"), "{e}");
    let e = apply(&s, &json!([1]), "f").unwrap_err().to_string();
    assert!(e.contains("mapping"), "{e}");
}

#[test]
fn schema_and_semantic_errors_are_reported() {
    let s = factory();
    let e = apply(&s, &json!({"timing.max_steps": "many"}), "factory").unwrap_err();
    assert!(matches!(e, OverrideError::Schema { .. }), "{e}");
    assert!(e.to_string().starts_with("factory with overrides: "), "{e}");
    // The wrong type names the override it came from, among several.
    let e = apply(
        &s,
        &json!({"seed": 3, "robot__max_speed": [1, 2], "timing.max_steps": 10}),
        "factory",
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("override `robot__max_speed`: robot.max_speed: invalid type"),
        "{e}"
    );
    let e = apply(&s, &json!({"timing.physics_substeps": 0}), "factory").unwrap_err();
    match &e {
        OverrideError::Invalid { issues, .. } => {
            assert!(
                issues.iter().any(|i| i.field.contains("physics_substeps")),
                "{e}"
            )
        }
        other => panic!("expected Invalid, got {other:?}"),
    }
}

#[test]
fn list_elements_are_addressed_by_index() {
    let s = factory();
    let a = apply(&s, &json!({"gates[1].colour": [1.0, 0.0, 0.0]}), "f").unwrap();
    let b = apply(&s, &json!({"gates__1__colour": [1.0, 0.0, 0.0]}), "f").unwrap();
    let c = apply(&s, &json!({"gates.1": {"colour": [1.0, 0.0, 0.0]}}), "f").unwrap();
    assert_eq!(a.gates[1].colour.to_array(), [1.0, 0.0, 0.0]);
    assert_eq!(a.gates[0], s.gates[0]);
    assert_eq!(a, b);
    assert_eq!(a, c);
    let n = s.gates.len();
    let e = apply(&s, &json!({"gates[9].colour": [1, 1, 1]}), "f").unwrap_err();
    assert!(
        matches!(&e, OverrideError::Path { path, message }
            if path == "gates[9].colour" && message.contains(&format!("a list of {n}"))),
        "{e}"
    );
    let e = apply(&s, &json!({"gates.x": 1}), "f")
        .unwrap_err()
        .to_string();
    assert!(e.contains(&format!("`gates` is a list of {n}")), "{e}");
}

#[test]
fn optional_sections_left_out_of_the_ron_can_be_overridden() {
    let s = factory();
    assert!(s.sensors.lidar.is_none() && s.map.is_none());
    let with = apply(&s, &json!({"sensors__lidar": {"beams": 90}}), "f").unwrap();
    let lidar = with
        .sensors
        .lidar
        .as_ref()
        .expect("lidar set by the override");
    assert_eq!(lidar.beams, 90);
    let back = apply(&with, &json!({"sensors.lidar": null}), "f").unwrap();
    assert_eq!(back, s);
    assert_eq!(back.content_hash(), s.content_hash());
    let e = apply(&s, &json!({"sensors.lidar.beams": 90}), "f")
        .unwrap_err()
        .to_string();
    assert!(e.contains("`sensors.lidar` is None"), "{e}");
    let with = apply(
        &s,
        &json!({"sensors.lidar": {}, "safety.separation": {"warning_m": 2.0}}),
        "f",
    )
    .unwrap();
    let separation = with
        .safety
        .separation
        .as_ref()
        .expect("set by the override");
    assert_eq!(separation.warning_m, 2.0);
    assert_eq!(
        separation.protective_m, 0.3,
        "the other fields keep their defaults"
    );
    let e = apply(&s, &json!({"map": {"yaml": "relative/hall.yaml"}}), "f")
        .unwrap_err()
        .to_string();
    assert!(e.contains("map.yaml"), "{e}");
}
