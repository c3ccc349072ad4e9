//! Observation assembly: the skipframe image stack, the vector from the chosen pose source,
//! values in their documented ranges, and invalid specs rejected with the field named.

use bevy_ecs::prelude::With;
use shopfloor::core::prelude::*;
use shopfloor::core::scenario::{PoseSource, ScenarioError, VectorField};
use shopfloor_sensors::camera::CameraFrame;
use shopfloor_sensors::{PoseEstimate, SensorReadings, SensorsPlugin};

fn env_for(s: Scenario) -> Env {
    let mut sim = SimBuilder::new(s);
    sim.add_plugin(SensorsPlugin);
    sim.build().unwrap()
}

fn frame(env: &mut Env) -> CameraFrame {
    env.world_mut()
        .query_filtered::<&CameraFrame, With<Robot>>()
        .single(env.world())
        .unwrap()
        .clone()
}

fn gray(f: &CameraFrame) -> Vec<f32> {
    let mut g = vec![0.0; f.len()];
    f.luminance_into(&mut g);
    g
}

#[test]
fn image_is_a_skipframe_stack_of_depth_shaded_gray() {
    let s = Scenario::bundled("factory").unwrap();
    let (stack, skip) = (
        s.sensors.camera.stack as usize,
        s.sensors.camera.skip as usize,
    );
    assert_eq!((stack, skip), (3, 2));
    let mut env = env_for(s);
    assert_eq!(
        env.world().resource::<ObservationLayout>().image_shape,
        Some([3, 64, 64])
    );
    let (obs, _) = env.reset(Some(0));
    let n = 64 * 64;
    assert_eq!(obs.image.len(), 3 * n);
    let first = obs.image[..n].to_vec();
    assert_eq!(
        &obs.image[n..2 * n],
        &first[..],
        "filled with the first frame at reset"
    );
    assert_eq!(&obs.image[2 * n..], &first[..]);
    let mut grays = vec![gray(&frame(&mut env))];
    assert_eq!(grays[0], first);
    for k in 0..12 {
        env.step([0, 1, 0, 2][k % 4]).unwrap();
        grays.push(gray(&frame(&mut env)));
        let img = env.observation().image.clone();
        let t = grays.len() - 1;
        for f in 0..stack {
            let back = t.saturating_sub(f * skip);
            assert_eq!(
                &img[f * n..(f + 1) * n],
                &grays[back][..],
                "frame {f} at step {t}"
            );
        }
        assert!(img.iter().all(|v| (0.0..=1.0).contains(v)));
        // Nothing-pixels are black and seen pixels are shaded colour.
        let fr = frame(&mut env);
        for (label, g) in fr.label.iter().zip(&img[..n]) {
            if *label == 0 {
                assert_eq!(*g, 0.0);
            }
        }
    }
    assert_ne!(grays[0], grays[12], "the view changes as the robot moves");
}

#[test]
fn vector_follows_the_pose_source() {
    for source in [PoseSource::Truth, PoseSource::Gps, PoseSource::Estimate] {
        let mut s = Scenario::bundled("factory").unwrap();
        s.observation.pose_source = source;
        s.observation.vector = vec![VectorField::Position, VectorField::Heading];
        s.sensors.gps.noise_std = 0.5;
        let (w, d) = s.floor.size;
        let mut env = env_for(s);
        env.reset(Some(1));
        for _ in 0..20 {
            env.step(0).unwrap();
        }
        let truth = env.truth().pose;
        let (e, r) = *env
            .world_mut()
            .query_filtered::<(&PoseEstimate, &SensorReadings), With<Robot>>()
            .single(env.world())
            .map(|(e, r)| (*e, *r))
            .as_ref()
            .unwrap();
        let pose = match source {
            PoseSource::Truth => truth,
            PoseSource::Gps => Pose2 {
                x: r.gps.x,
                y: r.gps.y,
                theta: r.imu.heading,
            },
            PoseSource::Estimate => e.pose(),
        };
        let v = &env.observation().vector;
        let expect = [
            (pose.x / w) as f32,
            (pose.y / d) as f32,
            pose.theta.sin() as f32,
            pose.theta.cos() as f32,
        ];
        assert_eq!(v.len(), 4);
        for (a, b) in v.iter().zip(expect) {
            assert!((a - b).abs() < 1e-6, "{source:?}: {v:?} vs {expect:?}");
        }
    }
}

#[test]
fn observations_stay_in_their_space_and_vector_fields_are_the_noisy_readings() {
    let s = Scenario::bundled("factory_people").unwrap();
    let mut env = env_for(s.clone());
    let space = env.observation_space().clone();
    let names = env
        .world()
        .resource::<ObservationLayout>()
        .vector_names
        .clone();
    let idx = |n: &str| names.iter().position(|x| x == n).unwrap();
    env.reset(Some(9));
    for k in 0..200 {
        if env.is_done() {
            break;
        }
        env.step([0, 0, 1, 0, 2][k % 5]).unwrap();
        assert!(space.contains(&env.observation_value()), "step {k}");
        let r = *env
            .world_mut()
            .query_filtered::<&SensorReadings, With<Robot>>()
            .single(env.world())
            .unwrap();
        let v = &env.observation().vector;
        let max_speed = s.robot.max_speed;
        let max_yaw = 2.0 * max_speed / s.robot.axle_length;
        assert!(
            (v[idx("wheel_speeds.left")] - (r.encoders.wheel_speeds.0 / max_speed) as f32).abs()
                < 1e-6
        );
        assert!(
            (v[idx("yaw_rate")] - (r.imu.yaw_rate / max_yaw).clamp(-1.0, 1.0) as f32).abs() < 1e-6
        );
    }
}

#[test]
fn sensors_can_be_switched_off() {
    let mut s = Scenario::bundled("factory").unwrap();
    s.sensors.camera.enabled = false;
    s.sensors.estimator.enabled = false;
    s.observation.image = false;
    let mut env = env_for(s);
    assert_eq!(
        env.world().resource::<ObservationLayout>().image_shape,
        None
    );
    env.reset(Some(0));
    env.step(0).unwrap();
    assert!(env.observation().image.is_empty());
    let m = &env.info().metrics;
    assert!(m.contains_key("gps.rmse") && !m.contains_key("localization.rmse"));
    let mut q = env
        .world_mut()
        .query_filtered::<&CameraFrame, With<Robot>>();
    assert!(q.iter(env.world()).next().is_none(), "no camera, no frame");
}

fn invalid(text: &str) -> Vec<String> {
    match Scenario::from_ron_str(text, "test") {
        Err(ScenarioError::Invalid { issues, .. }) => {
            issues.iter().map(|i| i.field.clone()).collect()
        }
        other => panic!("expected validation errors, got {other:?}"),
    }
}

#[test]
fn invalid_sensor_and_observation_specs_name_the_field() {
    let with = |extra: &str| {
        format!(
            r#"(floor: (size: (6.0, 4.0)), gates: [(posts: ((4.0, 3.0), (4.0, 1.5)), colour: (0.0, 1.0, 0.0))], {extra})"#
        )
    };
    let cases = [
        (
            "sensors: (estimator: (enabled: false)), observation: (pose_source: Estimate)",
            "observation.pose_source",
        ),
        ("sensors: (camera: (enabled: false))", "observation.image"),
        ("sensors: (camera: (width: 0))", "sensors.camera.width"),
        ("sensors: (camera: (stack: 0))", "sensors.camera.stack"),
        ("sensors: (gps: (rate_hz: 0.0))", "sensors.gps.rate_hz"),
        ("sensors: (gps: (noise_std: -1.0))", "sensors.gps.noise_std"),
        (
            "sensors: (encoders: (ticks_per_rev: 0))",
            "sensors.encoders.ticks_per_rev",
        ),
        ("observation: (image: false, vector: [])", "observation"),
        (
            "observation: (vector: [Position, Position])",
            "observation.vector[1]",
        ),
    ];
    for (extra, field) in cases {
        let fields = invalid(&with(extra));
        assert!(fields.iter().any(|f| f == field), "{extra}: {fields:?}");
    }
}
