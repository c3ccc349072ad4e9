//! GPS: position fixes with Gaussian noise, a constant bias, a fix rate (the last fix is held
//! between fixes), scheduled outages and random dropouts.
//!
//! Fix opportunities come at `t_k = k / rate_hz` seconds of episode time. At each one the
//! receiver draws, from the `sensors.gps` stream and always in this order, two standard
//! normals (the noise of x and y) and two uniforms (whether a random outage starts, and its
//! length), so the noise of every fix is the same whether dropouts are configured or not.
//! An opportunity inside a scheduled outage `(start, end)` or a random outage gives no fix;
//! otherwise a random outage starts with probability `1 - exp(-rate_per_s / rate_hz)` (a
//! Poisson process of `rate_per_s` starts per second of fix time), and that opportunity is
//! lost too. A fix is `truth + bias + noise_std * N(0, I)`.

use bevy_ecs::prelude::*;
use serde::{Deserialize, Serialize};
use shopfloor_core::prelude::*;
use shopfloor_core::rng::SimRng;
use shopfloor_core::scenario::{GpsConfig, Start};

use crate::noise::{normal, uniform};
use crate::sets::SensorSystems;
use crate::{SensorReadings, ensure_robot_component, set_metric};

/// The latest GPS reading.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct GpsFix {
    /// Held fix, metres (before the first fix: the centre of the start region).
    pub x: f64,
    /// Held fix, metres.
    pub y: f64,
    /// Episode time of the held fix, seconds (negative before the first fix).
    pub time: f64,
    /// A new fix arrived during this control step.
    pub fresh: bool,
    /// At least one fix has arrived in this episode.
    pub valid: bool,
    /// The receiver is not in an outage now.
    pub available: bool,
}

/// The GPS receiver model, usable outside the ECS.
#[derive(Debug, Clone)]
pub struct GpsModel {
    cfg: GpsConfig,
    rng: SimRng,
    /// Index of the next fix opportunity.
    next: u64,
    /// End of the current random outage, seconds.
    outage_until: f64,
    fix: GpsFix,
}

impl GpsModel {
    /// A receiver with no fix yet; `prior` is reported until the first fix.
    pub fn new(cfg: &GpsConfig, rng: SimRng, prior: (f64, f64)) -> Self {
        Self {
            cfg: cfg.clone(),
            rng,
            next: 0,
            outage_until: f64::NEG_INFINITY,
            fix: GpsFix {
                x: prior.0,
                y: prior.1,
                time: -1.0,
                fresh: false,
                valid: false,
                available: true,
            },
        }
    }

    /// Seconds between fix opportunities.
    pub fn period(&self) -> f64 {
        1.0 / self.cfg.rate_hz
    }

    fn scheduled_outage(&self, t: f64) -> bool {
        self.cfg.outages.iter().any(|&(a, b)| t >= a && t < b)
    }

    /// Whether the receiver is in an outage at time `t`.
    pub fn in_outage(&self, t: f64) -> bool {
        t < self.outage_until || self.scheduled_outage(t)
    }

    /// Advances to episode time `time` with the robot at `truth` and returns the reading.
    pub fn sample(&mut self, time: f64, truth: (f64, f64)) -> GpsFix {
        // Opportunities due up to now (a little slack for accumulated float error).
        let slack = 1e-9 * (1.0 + time.abs());
        self.fix.fresh = false;
        loop {
            let t = self.next as f64 / self.cfg.rate_hz;
            if t > time + slack {
                break;
            }
            self.next += 1;
            let nx = normal(&mut self.rng);
            let ny = normal(&mut self.rng);
            let u_start = uniform(&mut self.rng);
            let u_len = uniform(&mut self.rng);
            if self.in_outage(t) {
                continue;
            }
            if let Some(d) = &self.cfg.dropout {
                let p = 1.0 - (-d.rate_per_s / self.cfg.rate_hz).exp();
                if u_start < p {
                    self.outage_until =
                        t + d.duration_s.0 + u_len * (d.duration_s.1 - d.duration_s.0);
                    continue;
                }
            }
            self.fix = GpsFix {
                x: truth.0 + self.cfg.bias.0 + self.cfg.noise_std * nx,
                y: truth.1 + self.cfg.bias.1 + self.cfg.noise_std * ny,
                time: t,
                fresh: true,
                valid: true,
                available: true,
            };
        }
        self.fix.available = !self.in_outage(time);
        self.fix
    }

    /// The current reading.
    pub fn fix(&self) -> GpsFix {
        self.fix
    }
}

/// The GPS receiver on the robot, with the running error of its held fix.
#[derive(Component, Debug, Clone)]
pub struct GpsSensor {
    /// The receiver.
    pub model: GpsModel,
    sum_sq: f64,
    samples: u64,
}

impl GpsSensor {
    fn new(model: GpsModel) -> Self {
        Self {
            model,
            sum_sq: 0.0,
            samples: 0,
        }
    }
}

/// The centre of the robot's start pose or region: what the GPS reports before its first fix.
pub fn nominal_start(s: &Scenario) -> (f64, f64) {
    match &s.robot.start {
        Start::Pose { position, .. } => *position,
        Start::Region { min, max, .. } => ((min.0 + max.0) * 0.5, (min.1 + max.1) * 0.5),
    }
}

/// Adds the GPS receiver (`sensors.gps`) and its `gps.rmse` metric: the root mean square
/// distance between the held fix and the true position over the episode's control steps.
#[derive(Debug, Clone, Copy, Default)]
pub struct GpsPlugin;

impl Plugin for GpsPlugin {
    fn build(&self, sim: &mut SimBuilder) {
        let s = sim.scenario_arc();
        let model = GpsModel::new(
            &s.sensors.gps,
            shopfloor_core::rng::derive_rng(0, 0, "sensors.gps"),
            nominal_start(&s),
        );
        ensure_robot_component(sim, SensorReadings::default());
        ensure_robot_component(sim, GpsSensor::new(model));
        sim.add_reset_systems(ResetSystems::Init, reset_gps)
            .add_perceive_systems(|| SensorSystems::Gps.configure(gps_system));
    }
}

fn reset_gps(
    scenario: Res<ScenarioConfig>,
    streams: Res<RngStreams>,
    mut q: Query<&mut GpsSensor, With<Robot>>,
) {
    let s = &scenario.0;
    for mut gps in &mut q {
        *gps = GpsSensor::new(GpsModel::new(
            &s.sensors.gps,
            streams.stream("sensors.gps"),
            nominal_start(s),
        ));
    }
}

fn gps_system(
    clock: Res<SimClock>,
    mut metrics: ResMut<EpisodeMetrics>,
    mut q: Query<(&Pose2, &mut GpsSensor, &mut SensorReadings), With<Robot>>,
) {
    for (pose, mut gps, mut readings) in &mut q {
        let fix = gps.model.sample(clock.time, (pose.x, pose.y));
        readings.gps = fix;
        if fix.valid {
            let e2 = (fix.x - pose.x).powi(2) + (fix.y - pose.y).powi(2);
            gps.sum_sq += e2;
            gps.samples += 1;
            set_metric(
                &mut metrics,
                "gps.rmse",
                (gps.sum_sq / gps.samples as f64).sqrt(),
            );
        }
    }
}
