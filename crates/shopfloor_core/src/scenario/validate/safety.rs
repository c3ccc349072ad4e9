//! The safety rules' numbers (the detector's thresholds, the lidar check, separation fields,
//! the evasive rule, and the lidar each of them needs) and the metric suite's.

use crate::scenario::Scenario;

use super::{BIG, Checker};

pub(super) fn validate_metrics(c: &mut Checker, s: &Scenario) {
    let m = &s.metrics;
    c.range("metrics.stall_speed", m.stall_speed, 0.0, 100.0);
    c.positive("metrics.progress_window_s", m.progress_window_s, 100_000.0);
    c.positive("metrics.progress_distance", m.progress_distance, BIG);
}

pub(super) fn validate_safety(c: &mut Checker, s: &Scenario) {
    let sf = &s.safety;
    c.range("safety.threshold", sf.threshold as f64, 0.0, 1.0);
    c.range(
        "safety.confirm_frames",
        sf.confirm_frames as f64,
        1.0,
        100.0,
    );
    if let Some(r) = sf.release_threshold
        && c.range("safety.release_threshold", r as f64, 0.0, 1.0)
        && r > sf.threshold
    {
        c.push(
            "safety.release_threshold",
            format!(
                "{r} is above safety.threshold = {}: release must be at or below the brake threshold",
                sf.threshold
            ),
        );
    }
    c.positive("safety.near_distance", sf.near_distance, 1e4);
    validate_lidar_check(c, s);
    if let Some(sep) = &sf.separation {
        c.range(
            "safety.separation.protective_m",
            sep.protective_m,
            0.0,
            100.0,
        );
        c.range("safety.separation.warning_m", sep.warning_m, 0.0, 100.0);
        c.range(
            "safety.separation.stopping_time_s",
            sep.stopping_time_s,
            0.0,
            60.0,
        );
        c.range(
            "safety.separation.width_margin_m",
            sep.width_margin_m,
            0.0,
            10.0,
        );
        c.range(
            "safety.separation.min_speed_scale",
            sep.min_speed_scale,
            0.0,
            1.0,
        );
        c.range(
            "safety.separation.map_tolerance_m",
            sep.map_tolerance_m,
            0.0,
            10.0,
        );
        if s.sensors.lidar.is_none() {
            c.push(
                "safety.separation",
                "the separation fields read the lidar, but sensors.lidar is None; add \
                 `lidar: Some(())` to the sensors section",
            );
        }
    }
    if let Some(ev) = &sf.evasion {
        c.positive("safety.evasion.horizon_s", ev.horizon_s, 60.0);
        c.range("safety.evasion.margin_m", ev.margin_m, 0.0, 10.0);
        c.range(
            "safety.evasion.min_person_speed",
            ev.min_person_speed,
            0.0,
            100.0,
        );
        c.positive("safety.evasion.person_radius_m", ev.person_radius_m, 10.0);
        c.range("safety.evasion.map_margin_m", ev.map_margin_m, 0.0, 10.0);
        c.range("safety.evasion.escape_speed", ev.escape_speed, 0.4, 1.0);
        if let Some(enough) = ev.enough_clearance_m {
            c.range("safety.evasion.enough_clearance_m", enough, 0.0, 2.0);
        }
        c.range(
            "safety.evasion.map_tolerance_m",
            ev.map_tolerance_m,
            0.0,
            10.0,
        );
        if s.sensors.lidar.is_none() {
            c.push(
                "safety.evasion",
                "the evasive rule tracks people with the lidar, but sensors.lidar is None; add \
                 `lidar: Some(())` to the sensors section",
            );
        }
    }
}

/// `safety.lidar_check`: its margins and way, and the lidar it reads.
fn validate_lidar_check(c: &mut Checker, s: &Scenario) {
    let Some(check) = &s.safety.lidar_check else {
        return;
    };
    c.range("safety.lidar_check.margin_m", check.margin_m, -1.0, 10.0);
    if let Some(h) = check.way_horizon_s {
        c.range("safety.lidar_check.way_horizon_s", h, 0.1, 10.0);
    }
    c.range(
        "safety.lidar_check.way_clearance_m",
        check.way_clearance_m,
        0.0,
        2.0,
    );
    if s.sensors.lidar.is_none() {
        c.push(
            "safety.lidar_check",
            "the lidar check reads the lidar's tracks, but sensors.lidar is None; add \
             `lidar: Some(())` to the sensors section",
        );
    }
}
