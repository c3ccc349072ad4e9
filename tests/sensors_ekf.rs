//! The EKF pose estimator: well below raw GPS error on the scripted route with default noise,
//! bounded through GPS outages, consistent with its own covariance, and able to learn the gyro
//! bias while the robot stands still.

use bevy_ecs::prelude::With;
use shopfloor::core::episode::run_episode;
use shopfloor::core::policy::{Policy, PolicyContext, ScriptedPolicy};
use shopfloor::core::prelude::*;
use shopfloor::core::scenario::{ActionSpec, GpsDropout};
use shopfloor_sensors::{PoseEstimate, SensorReadings, SensorsPlugin};

fn env_for(s: Scenario) -> Env {
    let mut sim = SimBuilder::new(s);
    sim.add_plugin(SensorsPlugin);
    sim.build().unwrap()
}

fn no_camera(mut s: Scenario) -> Scenario {
    s.sensors.camera.enabled = false;
    s.observation.image = false;
    s
}

fn estimate(env: &mut Env) -> (PoseEstimate, SensorReadings) {
    let (e, r) = env
        .world_mut()
        .query_filtered::<(&PoseEstimate, &SensorReadings), With<Robot>>()
        .single(env.world())
        .unwrap();
    (*e, *r)
}

#[test]
fn ekf_is_well_below_raw_gps_error_on_the_scripted_route() {
    let mut env = env_for(no_camera(Scenario::bundled("factory").unwrap()));
    let mut policy = ScriptedPolicy::default();
    let (mut ekf, mut gps) = (Vec::new(), Vec::new());
    for episode in 0..4 {
        let r = run_episode(&mut env, &mut policy, 0, episode, false, &mut ()).unwrap();
        assert!(r.success(), "the scripted route succeeds: {:?}", r.outcome);
        ekf.push(r.metrics["localization.rmse"]);
        gps.push(r.metrics["gps.rmse"]);
        assert!(r.metrics["localization.final_error"] < 0.3);
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (e, g) = (mean(&ekf), mean(&gps));
    eprintln!("default noise, 4 scripted episodes: EKF RMSE {e:.3} m, raw GPS RMSE {g:.3} m");
    assert!(e < 0.6 * g, "EKF {e} vs GPS {g}");
}

#[test]
fn ekf_stays_bounded_through_a_gps_outage() {
    let mut s = no_camera(Scenario::bundled("factory").unwrap());
    s.sensors.gps.outages = vec![(8.0, 20.0)];
    let mut env = env_for(s);
    env.reset(Some(2));
    let mut policy = ScriptedPolicy::default();
    policy.reset(&PolicyContext::from_env(&env));
    let (mut worst_ekf, mut worst_gps, mut sigma_before, mut sigma_end) = (0f64, 0f64, 0f64, 0f64);
    let mut after = Vec::new();
    while !env.is_done() && env.info().time < 30.0 {
        let a = policy.act(env.observation(), &PolicyContext::from_env(&env));
        env.step(a).unwrap();
        let t = env.info().time;
        let truth = env.truth().pose;
        let (e, r) = estimate(&mut env);
        let err = ((e.x - truth.x).powi(2) + (e.y - truth.y).powi(2)).sqrt();
        let sigma = (e.covariance[0][0] + e.covariance[1][1]).sqrt();
        if (8.0..20.0).contains(&t) {
            assert!(
                !r.gps.fresh && !r.gps.available,
                "no fix in the outage at t = {t}"
            );
            worst_ekf = worst_ekf.max(err);
            let gps_err = ((r.gps.x - truth.x).powi(2) + (r.gps.y - truth.y).powi(2)).sqrt();
            worst_gps = worst_gps.max(gps_err);
        }
        if (7.9..8.0).contains(&t) {
            sigma_before = sigma;
        }
        if (19.9..20.0).contains(&t) {
            sigma_end = sigma;
        }
        if t > 25.0 {
            after.push(err);
        }
    }
    eprintln!(
        "12 s outage: EKF error up to {worst_ekf:.3} m, held GPS fix up to {worst_gps:.2} m, \
         position sigma {sigma_before:.3} -> {sigma_end:.3} m"
    );
    assert!(
        worst_gps > 3.0,
        "the robot moved metres while the fix was held"
    );
    assert!(worst_ekf < 0.5, "dead reckoning stays bounded: {worst_ekf}");
    assert!(
        sigma_end > 1.5 * sigma_before,
        "the filter knows it is less sure"
    );
    assert!(
        !after.is_empty() && after.iter().all(|&e| e < 0.3),
        "recovers after the outage"
    );
}

#[test]
fn ekf_stays_bounded_through_random_gps_dropouts() {
    // An outage of 2 to 6 s starting about every 5 s of fix time: nearly half the episode
    // without fixes.
    let mut s = no_camera(Scenario::bundled("factory").unwrap());
    s.sensors.gps.dropout = Some(GpsDropout {
        rate_per_s: 0.2,
        duration_s: (2.0, 6.0),
    });
    let mut env = env_for(s);
    let mut policy = ScriptedPolicy::default();
    let (mut steps, mut without_fix, mut worst, mut worst_gps) = (0usize, 0usize, 0f64, 0f64);
    for episode in 0..3 {
        env.reset_episode(7, episode);
        policy.reset(&PolicyContext::from_env(&env));
        while !env.is_done() {
            let a = policy.act(env.observation(), &PolicyContext::from_env(&env));
            env.step(a).unwrap();
            let truth = env.truth().pose;
            let (e, r) = estimate(&mut env);
            steps += 1;
            if !r.gps.available {
                without_fix += 1;
            }
            worst = worst.max((e.x - truth.x).hypot(e.y - truth.y));
            worst_gps = worst_gps.max((r.gps.x - truth.x).hypot(r.gps.y - truth.y));
        }
        let m = &env.info().metrics;
        assert!(
            m["localization.rmse"] < 0.6 * m["gps.rmse"],
            "episode {episode}: {m:?}"
        );
    }
    let share = without_fix as f64 / steps as f64;
    eprintln!(
        "random dropouts: {:.0}% of {steps} steps without GPS, EKF error up to {worst:.3} m, \
         held GPS fix up to {worst_gps:.2} m",
        100.0 * share
    );
    assert!(share > 0.15, "dropouts happened: {share}");
    assert!(worst_gps > 1.5, "the held fix went stale");
    assert!(worst < 0.75, "the estimate stays bounded: {worst}");
}

#[test]
fn ekf_errors_are_consistent_with_its_covariance() {
    let mut env = env_for(no_camera(Scenario::bundled("factory").unwrap()));
    let mut policy = ScriptedPolicy::default();
    let mut nees = Vec::new();
    for episode in 0..3 {
        env.reset_episode(5, episode);
        policy.reset(&PolicyContext::from_env(&env));
        while !env.is_done() {
            let a = policy.act(env.observation(), &PolicyContext::from_env(&env));
            env.step(a).unwrap();
            let truth = env.truth().pose;
            let (e, _) = estimate(&mut env);
            let (dx, dy) = (e.x - truth.x, e.y - truth.y);
            let c = e.covariance;
            let det = c[0][0] * c[1][1] - c[0][1] * c[1][0];
            nees.push((c[1][1] * dx * dx - 2.0 * c[0][1] * dx * dy + c[0][0] * dy * dy) / det);
        }
    }
    let mean = nees.iter().sum::<f64>() / nees.len() as f64;
    eprintln!(
        "mean position NEES over {} steps: {mean:.2} (2 is ideal)",
        nees.len()
    );
    assert!((0.5..6.0).contains(&mean), "NEES {mean}");
}

#[test]
fn ekf_learns_the_gyro_bias_while_standing_still() {
    let mut s = no_camera(Scenario::bundled("factory").unwrap());
    s.actions.push(ActionSpec {
        name: "stop".into(),
        v: 0.0,
        w: 0.0,
    });
    s.sensors.imu.gyro_bias = 0.03;
    s.sensors.imu.gyro_bias_walk = 0.0;
    let stop = s.actions.len() - 1;
    let mut env = env_for(s);
    env.reset(Some(4));
    let theta0 = env.truth().pose.theta;
    for _ in 0..100 {
        env.step(stop).unwrap();
    }
    let (e, r) = estimate(&mut env);
    let raw_drift = shopfloor::core::geometry::wrap_angle(r.imu.heading - theta0).abs();
    let ekf_drift = shopfloor::core::geometry::wrap_angle(e.theta - theta0).abs();
    eprintln!(
        "10 s still: bias estimate {:.4} (true 0.03), heading drift gyro {raw_drift:.3} rad, EKF {ekf_drift:.4} rad",
        e.gyro_bias
    );
    assert!((e.gyro_bias - 0.03).abs() < 0.003, "bias {}", e.gyro_bias);
    assert!(raw_drift > 0.25, "the raw gyro heading drifts");
    assert!(ekf_drift < 0.05, "the EKF heading does not");
}
