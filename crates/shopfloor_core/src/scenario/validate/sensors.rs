//! The sensors' numbers (GPS, IMU, encoders, camera, estimator, lidar) and an observation the
//! sensors can give (something observed, the image only with the camera on, a pose from the
//! estimator only when it runs, the lidar field only with a lidar).

use crate::scenario::{LIDAR_FIELD, LidarConfig, PoseSource, Scenario, VectorField};

use super::Checker;

/// `sensors`: the GPS, IMU, encoders, camera and estimator numbers, and an observation the
/// sensors can give.
pub(super) fn validate_sensors(c: &mut Checker, s: &Scenario) {
    motion_sensors(c, s);
    camera(c, s);
    estimator(c, s);
    observation(c, s);
}

/// `sensors.gps`, `sensors.imu`, `sensors.encoders`.
fn motion_sensors(c: &mut Checker, s: &Scenario) {
    let g = &s.sensors.gps;
    c.range("sensors.gps.noise_std", g.noise_std, 0.0, 1000.0);
    // As large as the noise may be: a bias of 1e300 m made the estimate's rewards NaN (fuzzing).
    c.range("sensors.gps.bias.0", g.bias.0, -1000.0, 1000.0);
    c.range("sensors.gps.bias.1", g.bias.1, -1000.0, 1000.0);
    c.positive("sensors.gps.rate_hz", g.rate_hz, 10_000.0);
    if let Some(d) = &g.dropout {
        c.range("sensors.gps.dropout.rate_per_s", d.rate_per_s, 0.0, 1000.0);
        c.ordered("sensors.gps.dropout.duration_s", d.duration_s, 0.0, 1e6);
    }
    for (i, o) in g.outages.iter().enumerate() {
        c.ordered(format_args!("sensors.gps.outages[{i}]"), *o, 0.0, 1e9);
    }
    let imu = &s.sensors.imu;
    c.range("sensors.imu.gyro_noise_std", imu.gyro_noise_std, 0.0, 100.0);
    c.range("sensors.imu.gyro_bias", imu.gyro_bias, -100.0, 100.0);
    c.range("sensors.imu.gyro_bias_walk", imu.gyro_bias_walk, 0.0, 100.0);
    c.range(
        "sensors.imu.accel_noise_std",
        imu.accel_noise_std,
        0.0,
        1000.0,
    );
    let e = &s.sensors.encoders;
    if !(1..=1_000_000).contains(&e.ticks_per_rev) {
        c.push(
            "sensors.encoders.ticks_per_rev",
            format!("{} is out of range: allowed [1, 1000000]", e.ticks_per_rev),
        );
    }
    c.range("sensors.encoders.slip_std", e.slip_std, 0.0, 1.0);
}

/// `sensors.camera`.
fn camera(c: &mut Checker, s: &Scenario) {
    let cam = &s.sensors.camera;
    for (name, v) in [("width", cam.width), ("height", cam.height)] {
        if !(1..=1024).contains(&v) {
            c.push(
                format!("sensors.camera.{name}"),
                format!("{v} is out of range: allowed [1, 1024]"),
            );
        }
    }
    c.range("sensors.camera.hfov_deg", cam.hfov_deg, 1.0, 170.0);
    c.point("sensors.camera.mount", (cam.mount.0, cam.mount.1));
    c.positive("sensors.camera.mount.2", cam.mount.2, 100.0);
    c.positive("sensors.camera.max_range", cam.max_range, 10_000.0);
    if !(1..=16).contains(&cam.stack) {
        c.push(
            "sensors.camera.stack",
            format!("{} is out of range: allowed [1, 16]", cam.stack),
        );
    }
    if !(1..=1000).contains(&cam.skip) {
        c.push(
            "sensors.camera.skip",
            format!("{} is out of range: allowed [1, 1000]", cam.skip),
        );
    }
}

/// `sensors.estimator`.
fn estimator(c: &mut Checker, s: &Scenario) {
    let est = &s.sensors.estimator;
    c.range(
        "sensors.estimator.odometry_noise",
        est.odometry_noise,
        0.0,
        10.0,
    );
    c.range(
        "sensors.estimator.heading_noise",
        est.heading_noise,
        0.0,
        10.0,
    );
    c.positive(
        "sensors.estimator.outlier_gate_sigma",
        est.outlier_gate_sigma,
        1e6,
    );
}

/// `observation`: something observed, by sensors that are on, each field once.
fn observation(c: &mut Checker, s: &Scenario) {
    let cam = &s.sensors.camera;
    let est = &s.sensors.estimator;
    let o = &s.observation;
    if !o.image && o.vector.is_empty() {
        c.push(
            "observation",
            "observes nothing: set `image: true` or list at least one vector field",
        );
    }
    if o.image && !cam.enabled {
        c.push(
            "observation.image",
            "the image is observed but sensors.camera.enabled is false",
        );
    }
    for (i, f) in o.vector.iter().enumerate() {
        if o.vector[..i].contains(f) {
            c.push(
                format!("observation.vector[{i}]"),
                format!("{f} is listed twice"),
            );
        }
    }
    let uses_pose = o
        .vector
        .iter()
        .any(|f| VectorField::POSE_DERIVED.contains(f));
    if uses_pose && o.pose_source == PoseSource::Estimate && !est.enabled {
        c.push(
            "observation.pose_source",
            "Estimate needs sensors.estimator.enabled: true",
        );
    }
}

/// Most beams a lidar may have.
const MAX_LIDAR_BEAMS: u32 = 4096;

/// `sensors.lidar`, and an observed `Lidar` field without it.
pub(super) fn validate_lidar(c: &mut Checker, s: &Scenario) {
    if let Some(l) = &s.sensors.lidar {
        lidar_numbers(c, l);
    }
    for (i, f) in s.observation.vector.iter().enumerate() {
        if *f == LIDAR_FIELD && s.sensors.lidar.is_none() {
            c.push(
                format!("observation.vector[{i}]"),
                "Lidar is observed but sensors.lidar is None: add `lidar: Some(())` \
                 (or `Some((beams: 360, ..))`) to the sensors section",
            );
        }
    }
}

fn lidar_numbers(c: &mut Checker, l: &LidarConfig) {
    if !(1..=MAX_LIDAR_BEAMS).contains(&l.beams) {
        c.push(
            "sensors.lidar.beams",
            format!(
                "{} is out of range: allowed [1, {MAX_LIDAR_BEAMS}]",
                l.beams
            ),
        );
    }
    c.positive("sensors.lidar.fov_deg", l.fov_deg, 360.0);
    let range_ok = c.positive("sensors.lidar.range", l.range, 1000.0);
    if c.positive("sensors.lidar.min_range", l.min_range, 1000.0)
        && range_ok
        && l.min_range >= l.range
    {
        c.push(
            "sensors.lidar.min_range",
            format!(
                "{} is out of range: allowed (0, {}), below sensors.lidar.range",
                l.min_range, l.range
            ),
        );
    }
    c.range("sensors.lidar.noise_std", l.noise_std, 0.0, 10.0);
    if let Some(r) = l.rate_hz {
        c.positive("sensors.lidar.rate_hz", r, 10_000.0);
    }
    c.range("sensors.lidar.mount.0", l.mount.0, -10.0, 10.0);
    c.range("sensors.lidar.mount.1", l.mount.1, -10.0, 10.0);
    c.positive("sensors.lidar.mount.2", l.mount.2, 10.0);
}
