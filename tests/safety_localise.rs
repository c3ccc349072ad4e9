//! The camera's estimate of where the detected person is (`shopfloor_safety::localise`: the
//! shipped detector, occlusion attribution, the nearest surface in the strips it fires on)
//! against the pixel labels' ground truth: the nearest pixel labelled Person within 2 m, its
//! bearing and horizontal range. Frames from episodes of the scripted follower on factory_people
//! (human silhouettes in drawn clothing, seed 9: scenes the detector's dataset never drew),
//! every frame in which a person is near and the detector's probability is above 0.9.
//! Measured when written (447 frames, all with an estimate): bearing error median 0.00°, p90
//! 5.00°, p95 9.32°; range error median 0.000 m, p90 0.022 m, p95 0.054 m. Held to: at most 5%
//! of frames without an estimate, median 0.5° and p90 8°, median 0.02 m and p90 0.1 m.

use bevy_ecs::prelude::With;
use shopfloor::core::policy::{Policy, PolicyContext, ScriptedPolicy};
use shopfloor::core::prelude::*;
use shopfloor_safety::detector::{CnnDetector, Detector};
use shopfloor_safety::localise::locate;
use shopfloor_sensors::{CameraFrame, ColumnCamera, PixelLabel};

fn percentile(mut v: Vec<f64>, q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// Bearing (left positive) and horizontal range of the nearest person pixel within 2 m.
fn truth(camera: &ColumnCamera, frame: &CameraFrame) -> Option<(f64, f64)> {
    let (w, fx) = (frame.width as usize, camera.focal_length());
    let person = PixelLabel::Person.to_u8();
    let mut best: Option<(f64, f64)> = None;
    for (i, (&l, &d)) in frame.label.iter().zip(&frame.depth).enumerate() {
        if l != person || d <= 0.0 || d > 2.0 {
            continue;
        }
        let x = ((i % w) as f64 + 0.5 - w as f64 * 0.5) / fx;
        let range = f64::from(d) * (1.0 + x * x).sqrt();
        if best.is_none_or(|(_, r)| range < r) {
            best = Some((-x.atan(), range));
        }
    }
    best
}

#[test]
fn the_camera_estimate_finds_the_near_person_within_the_stated_bounds() {
    let scenario = Scenario::bundled("factory_people").unwrap();
    let camera = ColumnCamera::from_scenario(&scenario);
    let asset =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/detector.safetensors");
    let mut detector = CnnDetector::load(&asset).unwrap();
    let mut env = shopfloor::standard_plugins().build(scenario).unwrap();
    let mut policy = ScriptedPolicy::default();
    let (mut bearing_errors, mut range_errors, mut missing) = (Vec::new(), Vec::new(), 0);
    for episode in 0..30 {
        env.reset_episode(9, episode);
        policy.reset(&PolicyContext::from_env(&env));
        loop {
            let action = policy.act(env.observation(), &PolicyContext::from_env(&env));
            let done = env
                .step(action)
                .map(|s| s.terminated || s.truncated)
                .unwrap();
            let world = env.world_mut();
            let mut q = world.query_filtered::<&CameraFrame, With<Robot>>();
            let frame = q.single(world).unwrap().clone();
            if let Some((bearing, range)) = truth(&camera, &frame)
                && detector.probability(&frame).unwrap() > 0.9
            {
                match locate(&mut detector, &camera, &frame).unwrap() {
                    Some(e) => {
                        bearing_errors.push((e.bearing - bearing).abs().to_degrees());
                        range_errors.push((e.range - range).abs());
                    }
                    None => missing += 1,
                }
            }
            if done {
                break;
            }
        }
    }
    let n = bearing_errors.len();
    assert!(
        n >= 100,
        "only {n} frames with a person near ({missing} without an estimate)"
    );
    let b = |q| percentile(bearing_errors.clone(), q);
    let r = |q| percentile(range_errors.clone(), q);
    eprintln!(
        "{n} frames ({missing} without an estimate): bearing error median {:.2} deg, p90 {:.2} \
         deg, p95 {:.2} deg; range error median {:.3} m, p90 {:.3} m, p95 {:.3} m",
        b(0.5),
        b(0.9),
        b(0.95),
        r(0.5),
        r(0.9),
        r(0.95)
    );
    assert!(
        missing * 20 <= n,
        "{missing} of {n} frames without an estimate"
    );
    assert!(
        b(0.5) <= 0.5 && b(0.9) <= 8.0,
        "bearing errors {} / {} deg",
        b(0.5),
        b(0.9)
    );
    assert!(
        r(0.5) <= 0.02 && r(0.9) <= 0.1,
        "range errors {} / {} m",
        r(0.5),
        r(0.9)
    );
}
