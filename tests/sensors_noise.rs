//! Sensor noise models: the statistics of GPS, IMU and encoder errors match their configuration,
//! fixes are held between updates and lost in outages, and each sensor's noise comes from its
//! own stream (turning GPS noise on changes nothing else in an episode).

use shopfloor::core::people::Person;
use shopfloor::core::prelude::*;
use shopfloor::core::rng::derive_rng;
use shopfloor::core::scenario::{EncoderConfig, GpsConfig, GpsDropout, ImuConfig};
use shopfloor_sensors::encoders::EncoderModel;
use shopfloor_sensors::gps::GpsModel;
use shopfloor_sensors::imu::ImuModel;
use shopfloor_sensors::{SensorReadings, SensorsPlugin};

fn mean_std(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let m = xs.iter().sum::<f64>() / n;
    let v = xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
    (m, v.sqrt())
}

fn within(value: f64, target: f64, rel: f64) -> bool {
    (value - target).abs() <= rel * target.abs()
}

#[test]
fn gps_error_statistics_match_the_configuration() {
    let cfg = GpsConfig {
        noise_std: 0.5,
        bias: (0.8, -0.6),
        rate_hz: 10.0,
        ..GpsConfig::default()
    };
    let mut gps = GpsModel::new(&cfg, derive_rng(1, 0, "sensors.gps"), (0.0, 0.0));
    let (mut ex, mut ey) = (Vec::new(), Vec::new());
    for k in 0..40_000 {
        let t = k as f64 * 0.1;
        let truth = (0.3 * t, 2.0 * (0.1 * t).sin());
        let fix = gps.sample(t, truth);
        assert!(fix.fresh && fix.valid && fix.available);
        ex.push(fix.x - truth.0);
        ey.push(fix.y - truth.1);
    }
    let (mx, sx) = mean_std(&ex);
    let (my, sy) = mean_std(&ey);
    assert!(
        within(mx, 0.8, 0.05) && within(my, -0.6, 0.05),
        "mean ({mx}, {my})"
    );
    assert!(
        within(sx, 0.5, 0.05) && within(sy, 0.5, 0.05),
        "std ({sx}, {sy})"
    );
}

#[test]
fn gps_in_the_environment_follows_its_configuration() {
    let mut s = Scenario::bundled("factory").unwrap();
    s.sensors.gps.noise_std = 0.4;
    s.sensors.gps.bias = (1.0, -0.7);
    s.sensors.gps.rate_hz = 10.0;
    s.sensors.camera.enabled = false;
    s.observation.image = false;
    let mut sim = SimBuilder::new(s);
    sim.add_plugin(SensorsPlugin);
    let mut env = sim.build().unwrap();
    let (mut ex, mut ey) = (Vec::new(), Vec::new());
    for episode in 0..12 {
        env.reset_episode(3, episode);
        for k in 0..300 {
            if env.is_done() {
                break;
            }
            env.step([0, 1, 0, 2][k % 4]).unwrap();
            let truth = env.truth().pose;
            let r = readings(&mut env);
            assert!(r.gps.fresh, "a 10 Hz receiver has a fix every 0.1 s step");
            ex.push(r.gps.x - truth.x);
            ey.push(r.gps.y - truth.y);
        }
    }
    assert!(ex.len() > 2000, "{} samples", ex.len());
    let (mx, sx) = mean_std(&ex);
    let (my, sy) = mean_std(&ey);
    assert!(
        within(mx, 1.0, 0.05) && within(my, -0.7, 0.05),
        "mean ({mx}, {my})"
    );
    assert!(
        within(sx, 0.4, 0.05) && within(sy, 0.4, 0.05),
        "std ({sx}, {sy})"
    );
}

fn readings(env: &mut Env) -> SensorReadings {
    *env.world_mut()
        .query_filtered::<&SensorReadings, With<Robot>>()
        .single(env.world())
        .unwrap()
}

use bevy_ecs::prelude::With;

#[test]
fn gps_holds_its_fix_between_updates() {
    let cfg = GpsConfig {
        rate_hz: 2.0,
        ..GpsConfig::default()
    };
    let mut gps = GpsModel::new(&cfg, derive_rng(2, 0, "sensors.gps"), (0.0, 0.0));
    let mut last = gps.sample(0.0, (0.0, 0.0));
    assert!(last.fresh && last.time == 0.0);
    for k in 1..=40 {
        let t = k as f64 * 0.1;
        let fix = gps.sample(t, (t, 0.0));
        if k % 5 == 0 {
            assert!(fix.fresh, "a fix every 0.5 s (step {k})");
            assert!((fix.time - t).abs() < 1e-9);
        } else {
            assert!(!fix.fresh);
            assert_eq!((fix.x, fix.y, fix.time), (last.x, last.y, last.time));
        }
        last = fix;
    }
}

#[test]
fn gps_outages_drop_fixes_and_dropouts_keep_the_noise_sequence() {
    let base = GpsConfig {
        rate_hz: 10.0,
        outages: vec![(2.0, 3.5)],
        ..GpsConfig::default()
    };
    let mut gps = GpsModel::new(&base, derive_rng(4, 0, "sensors.gps"), (5.0, 5.0));
    for k in 0..60 {
        let t = k as f64 * 0.1 + 1e-12;
        let fix = gps.sample(t, (1.0, 1.0));
        let out = (2.0..3.5).contains(&(k as f64 * 0.1));
        assert_eq!(fix.fresh, !out, "t = {t}");
        assert_eq!(fix.available, !out, "t = {t}");
        assert!(fix.valid);
    }

    // Random dropouts: the fraction of time lost matches the renewal-process expectation
    // (rate * mean duration / (1 + rate * mean duration)).
    let cfg = GpsConfig {
        rate_hz: 10.0,
        dropout: Some(GpsDropout {
            rate_per_s: 0.5,
            duration_s: (1.0, 2.0),
        }),
        ..GpsConfig::default()
    };
    let mut with = GpsModel::new(&cfg, derive_rng(5, 0, "sensors.gps"), (0.0, 0.0));
    let mut without = GpsModel::new(
        &GpsConfig {
            rate_hz: 10.0,
            ..GpsConfig::default()
        },
        derive_rng(5, 0, "sensors.gps"),
        (0.0, 0.0),
    );
    let n = 200_000;
    let mut lost = 0;
    for k in 0..n {
        let t = k as f64 * 0.1;
        let a = with.sample(t, (0.0, 0.0));
        let b = without.sample(t, (0.0, 0.0));
        if a.fresh {
            // The same opportunity gives the same noise with and without dropouts.
            assert_eq!((a.x, a.y), (b.x, b.y));
        } else {
            lost += 1;
        }
    }
    let frac = lost as f64 / n as f64;
    let expected = 0.5 * 1.5 / (1.0 + 0.5 * 1.5);
    assert!(
        (frac - expected).abs() < 0.02,
        "lost {frac}, expected {expected}"
    );
}

#[test]
fn imu_error_statistics_match_the_configuration() {
    let cfg = ImuConfig {
        gyro_noise_std: 0.02,
        gyro_bias: 0.01,
        gyro_bias_walk: 0.0,
        accel_noise_std: 0.1,
    };
    let mut imu = ImuModel::new(&cfg, derive_rng(6, 0, "sensors.imu"));
    let dt = 0.1;
    let (mut ew, mut ef, mut el) = (Vec::new(), Vec::new(), Vec::new());
    let (mut theta, mut v) = (0.3f64, 0.0f64);
    imu.sample(0.0, theta, v);
    for k in 1..40_000 {
        let w = 0.8 * (k as f64 * 0.01).sin();
        let v_new = 0.5 + 0.3 * (k as f64 * 0.02).cos();
        let a = (v_new - v) / dt;
        theta = shopfloor::core::geometry::wrap_angle(theta + w * dt);
        v = v_new;
        let r = imu.sample(dt, theta, v);
        ew.push(r.yaw_rate - w);
        ef.push(r.accel.0 - a);
        el.push(r.accel.1 - v * w);
    }
    let (mw, sw) = mean_std(&ew);
    let (mf, sf) = mean_std(&ef);
    let (ml, sl) = mean_std(&el);
    assert!(within(mw, 0.01, 0.05), "gyro bias {mw}");
    assert!(within(sw, 0.02, 0.05), "gyro std {sw}");
    assert!(
        mf.abs() < 0.05 * 0.1 && ml.abs() < 0.05 * 0.1,
        "accel mean ({mf}, {ml})"
    );
    assert!(
        within(sf, 0.1, 0.05) && within(sl, 0.1, 0.05),
        "accel std ({sf}, {sl})"
    );
}

#[test]
fn gyro_bias_walks_at_the_configured_rate_and_a_clean_gyro_integrates_exactly() {
    let cfg = ImuConfig {
        gyro_noise_std: 0.0,
        gyro_bias: 0.0,
        gyro_bias_walk: 0.01,
        accel_noise_std: 0.0,
    };
    let dt = 0.1;
    let mut imu = ImuModel::new(&cfg, derive_rng(7, 0, "sensors.imu"));
    imu.sample(0.0, 0.0, 0.0);
    let mut steps = Vec::new();
    let mut prev = imu.bias();
    for _ in 0..40_000 {
        imu.sample(dt, 0.0, 0.0);
        steps.push(imu.bias() - prev);
        prev = imu.bias();
    }
    let (_, s) = mean_std(&steps);
    assert!(within(s, 0.01 * dt.sqrt(), 0.05), "bias walk step std {s}");

    let clean = ImuConfig {
        gyro_bias_walk: 0.0,
        ..cfg
    };
    let mut imu = ImuModel::new(&clean, derive_rng(8, 0, "sensors.imu"));
    let mut theta = 1.0f64;
    imu.sample(0.0, theta, 0.0);
    for k in 0..1000 {
        theta = shopfloor::core::geometry::wrap_angle(theta + 0.09 * (k as f64 * 0.05).cos());
        let r = imu.sample(dt, theta, 0.4);
        assert!(shopfloor::core::geometry::wrap_angle(r.heading - theta).abs() < 1e-9);
    }
}

#[test]
fn encoders_quantise_and_slip_as_configured() {
    use std::f64::consts::TAU;
    // Quantisation only: ticks are the floor of the angle in ticks.
    let exact = EncoderConfig {
        ticks_per_rev: 500,
        slip_std: 0.0,
    };
    let mut enc = EncoderModel::new(&exact, 0.1, derive_rng(9, 0, "sensors.encoders"));
    enc.sample(0.0, (0.0, 0.0));
    let r = enc.sample(0.1, (1.0, -0.3));
    assert_eq!(
        r.ticks,
        (
            (1.0 / TAU * 500.0) as i64,
            (-0.3 / TAU * 500.0f64).floor() as i64
        )
    );
    let per_tick = TAU * 0.1 / 500.0;
    assert!((r.wheel_speeds.0 - r.ticks.0 as f64 * per_tick / 0.1).abs() < 1e-12);
    let still = enc.sample(0.1, (1.0, -0.3));
    assert_eq!(
        still.wheel_speeds,
        (0.0, 0.0),
        "standing wheels read exactly zero"
    );

    // Slip: the measured rotation per step is off by slip_std relative (fine ticks so
    // quantisation does not matter).
    let slip = EncoderConfig {
        ticks_per_rev: 1_000_000,
        slip_std: 0.03,
    };
    let mut enc = EncoderModel::new(&slip, 0.1, derive_rng(10, 0, "sensors.encoders"));
    enc.sample(0.0, (0.0, 0.0));
    let mut rel = Vec::new();
    let dphi = 5.0;
    for k in 1..20_000 {
        let r = enc.sample(0.1, (k as f64 * dphi, -(k as f64) * dphi));
        let measured = r.delta_ticks.0 as f64 * TAU / 1e6;
        rel.push(measured / dphi - 1.0);
        let measured = -r.delta_ticks.1 as f64 * TAU / 1e6;
        rel.push(measured / dphi - 1.0);
    }
    let (m, s) = mean_std(&rel);
    assert!(m.abs() < 0.05 * 0.03, "slip mean {m}");
    assert!(within(s, 0.03, 0.05), "slip std {s}");
}

/// Robot and people positions under a fixed action sequence.
fn ground_truth(s: &Scenario) -> Vec<Vec<(f64, f64)>> {
    let mut sim = SimBuilder::new(s.clone());
    sim.add_plugin(SensorsPlugin);
    let mut env = sim.build().unwrap();
    env.reset(Some(21));
    let mut out = Vec::new();
    for k in 0..250 {
        if env.is_done() {
            break;
        }
        env.step([0, 0, 1, 0, 2, 0][k % 6]).unwrap();
        let mut row = vec![(env.truth().pose.x, env.truth().pose.y)];
        let mut people: Vec<(usize, Pose2)> = env
            .world_mut()
            .query::<(&Person, &Pose2)>()
            .iter(env.world())
            .map(|(p, pose)| (p.index, *pose))
            .collect();
        people.sort_by_key(|p| p.0);
        row.extend(people.iter().map(|(_, p)| (p.x, p.y)));
        out.push(row);
    }
    out
}

#[test]
fn sensor_noise_never_changes_the_world() {
    let mut quiet = Scenario::bundled("factory_people").unwrap();
    quiet.sensors.gps.noise_std = 0.0;
    quiet.sensors.imu.gyro_noise_std = 0.0;
    quiet.sensors.imu.gyro_bias_walk = 0.0;
    quiet.sensors.imu.accel_noise_std = 0.0;
    quiet.sensors.encoders.slip_std = 0.0;
    let mut noisy = quiet.clone();
    noisy.sensors.gps.noise_std = 1.5;
    noisy.sensors.gps.rate_hz = 20.0;
    noisy.sensors.gps.dropout = Some(GpsDropout {
        rate_per_s: 0.3,
        duration_s: (0.5, 2.0),
    });
    let mut all_noisy = noisy.clone();
    all_noisy.sensors.imu.gyro_noise_std = 0.05;
    all_noisy.sensors.encoders.slip_std = 0.1;
    let base = ground_truth(&quiet);
    assert!(
        base.len() > 100 && base[0].len() == 4,
        "robot and three people"
    );
    assert_eq!(base, ground_truth(&noisy), "GPS noise moved something");
    assert_eq!(
        base,
        ground_truth(&all_noisy),
        "sensor noise moved something"
    );
}
