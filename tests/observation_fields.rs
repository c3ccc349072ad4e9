//! Observation fields as a registry: a plugin's field takes its place in the layout, the space
//! and the vector; a scenario naming an unregistered field fails to build with the field's path;
//! the built-in layout and the scenario format are what they were before the registry.

use shopfloor::core::external::bevy_ecs::prelude::*;
use shopfloor::core::observation::{
    FieldElement, ObservationField, ObservationSystems, VectorReadings,
};
use shopfloor::core::prelude::*;
use shopfloor::core::scenario::{ObservationSpec, VectorField};
use shopfloor_sensors::SensorsPlugin;

const CLEARANCE: VectorField = VectorField::named("Clearance");

/// A field of two values: the clearance at the observed pose / 2 m, clamped to `[0, 1]`, and
/// the step count / 1000 in `[0, 10]`.
struct ClearancePlugin;

impl Plugin for ClearancePlugin {
    fn build(&self, sim: &mut SimBuilder) {
        sim.register_observation_field(ObservationField::new(
            CLEARANCE,
            |_: &Scenario| {
                vec![
                    FieldElement::new("metres", 0.0, 1.0),
                    FieldElement::new("steps", 0.0, 10.0),
                ]
            },
            |slot| {
                move |map: Res<FloorMap>,
                      clock: Res<SimClock>,
                      readings: Res<VectorReadings>,
                      mut obs: ResMut<Observation>| {
                    let values = slot.values_mut(&mut obs);
                    values[0] =
                        (map.clearance(readings.pose.position()) / 2.0).clamp(0.0, 1.0) as f32;
                    values[1] = clock.step as f32 / 1000.0;
                }
            },
        ));
    }
}

fn factory_with(vector: Vec<VectorField>) -> Scenario {
    let mut s = Scenario::bundled("factory").unwrap();
    s.observation.vector = vector;
    s
}

fn build(s: Scenario, plugins: PluginSet) -> Result<Env, EnvError> {
    plugins.build(s)
}

#[test]
fn a_plugin_field_appears_in_the_layout_space_and_vector() {
    let s = factory_with(vec![VectorField::Heading, CLEARANCE, VectorField::YawRate]);
    // The plugin may come before or after the assembler: the layout is resolved at build.
    for plugins in [
        PluginSet::new().with(ClearancePlugin).with(SensorsPlugin),
        PluginSet::new().with(SensorsPlugin).with(ClearancePlugin),
    ] {
        let mut env = build(s.clone(), plugins).unwrap();
        let layout = env.world().resource::<ObservationLayout>().clone();
        assert_eq!(
            layout.vector_names,
            [
                "heading.sin",
                "heading.cos",
                "clearance.metres",
                "clearance.steps",
                "yaw_rate"
            ]
        );
        assert_eq!(layout.vector_bounds[2..4], [(0.0, 1.0), (0.0, 10.0)]);
        let slot = *layout.field(CLEARANCE).unwrap();
        assert_eq!((slot.position, slot.offset, slot.width), (1, 2, 2));
        let Space::Dict(items) = env.observation_space().clone() else {
            panic!("a dict space")
        };
        let (_, Space::Box { low, high, shape }) = &items[1] else {
            panic!("a vector box")
        };
        assert_eq!((low[3], high[3], shape.as_slice()), (0.0, 10.0, &[5][..]));

        env.reset(Some(3));
        for step in 1..=5 {
            env.step(0).unwrap();
            let readings = *env.world().resource::<VectorReadings>();
            let map = env.world().resource::<FloorMap>();
            let expect = (map.clearance(readings.pose.position()) / 2.0).clamp(0.0, 1.0) as f32;
            let v = &env.observation().vector;
            assert_eq!(v.len(), 5);
            assert_eq!(v[2], expect);
            assert_eq!(v[3], step as f32 / 1000.0);
            assert_eq!(
                v[0],
                readings.pose.theta.sin() as f32,
                "built-ins around it"
            );
            assert!(env.observation_space().contains(&env.observation_value()));
        }
    }
}

#[test]
fn a_scenario_naming_an_unregistered_field_fails_to_build_with_its_path() {
    let s = factory_with(vec![
        VectorField::Position,
        VectorField::Heading,
        VectorField::YawRate,
        VectorField::parse("foo").unwrap(),
    ]);
    let err = build(s, PluginSet::new().with(SensorsPlugin))
        .err()
        .expect("an unknown field fails the build")
        .to_string();
    assert!(
        err.contains(
            "observation.vector[3]: unknown field `foo` (known: GateAfter, GateAhead, GateFrame, \
             GateRange, GatesLeft, Heading, NextGate, Position, RangeFan, RangeSectors, RouteAhead, \
             RouteProgress, WheelSpeeds, YawRate)"
        ),
        "{err}"
    );
    // The same name parses from a file (a plugin may provide it) and fails only at build.
    let text = r#"(floor: (size: (6.0, 4.0)), gates: [(posts: ((4.0, 3.0), (4.0, 1.5)), colour: (0.0, 1.0, 0.0))],
        sensors: (camera: (enabled: false)), observation: (image: false, vector: [Heading, Clearance]))"#;
    let s = Scenario::from_ron_str(text, "test").unwrap();
    let err = build(s.clone(), PluginSet::new().with(TruthObservationPlugin))
        .err()
        .unwrap()
        .to_string();
    assert!(
        err.contains("observation.vector[1]: unknown field `Clearance`"),
        "{err}"
    );
    let plugins = PluginSet::new()
        .with(TruthObservationPlugin)
        .with(ClearancePlugin);
    assert!(build(s, plugins).is_ok());
}

#[test]
fn a_field_registered_twice_fails_to_build() {
    let plugins = PluginSet::new()
        .with(TruthObservationPlugin)
        .with(ClearancePlugin)
        .with(ClearancePlugin);
    let err = build(factory_with(vec![CLEARANCE]), plugins)
        .err()
        .unwrap()
        .to_string();
    assert!(
        err.contains("observation field `Clearance` is registered twice"),
        "{err}"
    );
}

#[test]
fn the_builtin_layout_of_the_default_vector_is_unchanged() {
    let s = Scenario::bundled("factory").unwrap();
    assert_eq!(s.observation, ObservationSpec::default());
    let env = build(s, PluginSet::new().with(SensorsPlugin)).unwrap();
    let layout = env.world().resource::<ObservationLayout>();
    let names = [
        "position.x",
        "position.y",
        "heading.sin",
        "heading.cos",
        "yaw_rate",
        "wheel_speeds.left",
        "wheel_speeds.right",
        "next_gate.0",
        "next_gate.1",
        "next_gate.2",
        "next_gate.3",
        "next_gate.4",
        "gate_range.distance",
        "gate_range.bearing_sin",
        "gate_range.bearing_cos",
    ];
    assert_eq!(layout.vector_names, names);
    let unit = (0.0, 1.0);
    let signed = (-1.0, 1.0);
    let mut bounds = vec![unit, unit, signed, signed, signed, signed, signed];
    bounds.extend([unit; 5]);
    bounds.extend([unit, signed, signed]);
    assert_eq!(layout.vector_bounds, bounds);
    assert_eq!(layout.image_shape, Some([3, 64, 64]));

    let mut s = Scenario::bundled("factory").unwrap();
    s.observation.vector = vec![VectorField::GateFrame];
    let env = build(s, PluginSet::new().with(TruthObservationPlugin)).unwrap();
    let layout = env.world().resource::<ObservationLayout>();
    assert_eq!(
        layout.vector_names,
        [
            "gate_frame.along",
            "gate_frame.across",
            "gate_frame.heading_sin",
            "gate_frame.heading_cos"
        ]
    );
    assert_eq!(layout.vector_bounds, vec![(-1.0, 1.0); 4]);
    assert_eq!(layout.image_shape, None);
}

#[test]
fn field_names_serialise_as_the_enum_did() {
    let spec: ObservationSpec =
        ron::from_str("(vector: [Position, GateRange, Clearance], pose_source: Truth)").unwrap();
    assert_eq!(spec.vector[2], CLEARANCE);
    assert_eq!(
        ron::to_string(&spec).unwrap(),
        "(image:true,vector:[Position,GateRange,Clearance],pose_source:Truth)"
    );
    let json = serde_json::to_string(&spec).unwrap();
    assert_eq!(
        json,
        r#"{"image":true,"vector":["Position","GateRange","Clearance"],"pose_source":"Truth"}"#
    );
    assert_eq!(
        serde_json::from_str::<ObservationSpec>(&json).unwrap(),
        spec
    );
    let err = serde_json::from_str::<ObservationSpec>(r#"{"vector":["not a name"]}"#)
        .unwrap_err()
        .to_string();
    assert!(err.contains("`not a name` is not a field name"), "{err}");
    // A syntax error keeps its line and column.
    let text =
        "(floor: (size: (6.0, 4.0)), gates: [], observation: (vector: [Position,, Heading]))";
    let err = Scenario::from_ron_str(text, "test.ron")
        .unwrap_err()
        .to_string();
    assert!(err.starts_with("test.ron:1:"), "{err}");
    assert_eq!(VectorField::GateRange.key(), "gate_range");
    assert_eq!(format!("{:?}", VectorField::YawRate), "YawRate");
}

#[test]
fn fields_fill_after_the_readings() {
    // A second reader of the readings, ordered after the set, sees this step's values.
    #[derive(Resource, Default)]
    struct Seen(Pose2);
    struct Spy;
    impl Plugin for Spy {
        fn build(&self, sim: &mut SimBuilder) {
            sim.init_resource::<Seen>();
            sim.add_perceive_systems(|| {
                (|r: Res<VectorReadings>, mut seen: ResMut<Seen>| seen.0 = r.pose)
                    .after(ObservationSystems::Readings)
            });
        }
    }
    let s = factory_with(vec![VectorField::Position]);
    let mut env = build(s, PluginSet::new().with(TruthObservationPlugin).with(Spy)).unwrap();
    env.reset(Some(1));
    env.step(0).unwrap();
    assert_eq!(env.world().resource::<Seen>().0, env.truth().pose);
}
