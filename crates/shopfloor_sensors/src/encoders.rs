//! Wheel encoders: quantised tick counts with slip noise, and the wheel rim speeds derived
//! from the ticks.
//!
//! Per control step and wheel, the true rotation `dphi` (from the physics step's wheel
//! angles) is measured as `dphi * (1 + slip_std * n)` with `n` a standard normal from the
//! `sensors.encoders` stream (left first, then right), and accumulated. The tick count is the
//! measured angle quantised to `ticks_per_rev` per revolution (rounded toward minus infinity),
//! and the wheel speed is the tick change over the step times the rim length of one tick,
//! divided by the step's length. A wheel that does not turn reads exactly zero.

use std::f64::consts::TAU;

use bevy_ecs::prelude::*;
use serde::{Deserialize, Serialize};
use shopfloor_core::prelude::*;
use shopfloor_core::rng::SimRng;
use shopfloor_core::scenario::EncoderConfig;

use crate::noise::normal;
use crate::sets::SensorSystems;
use crate::{SensorReadings, ensure_robot_component};

/// The latest encoder reading.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct EncoderReading {
    /// Tick counts `(left, right)` since the episode began.
    pub ticks: (i64, i64),
    /// Tick changes over the last control step.
    pub delta_ticks: (i64, i64),
    /// Wheel rim speeds `(left, right)` derived from the ticks, m/s.
    pub wheel_speeds: (f64, f64),
}

/// The encoder pair model, usable outside the ECS.
#[derive(Debug, Clone)]
pub struct EncoderModel {
    cfg: EncoderConfig,
    wheel_radius: f64,
    rng: SimRng,
    /// True wheel angles at the previous sample.
    prev_true: Option<(f64, f64)>,
    /// Measured (slipping) wheel angles.
    measured: (f64, f64),
    reading: EncoderReading,
}

impl EncoderModel {
    /// Encoders on wheels of `wheel_radius` metres, at zero.
    pub fn new(cfg: &EncoderConfig, wheel_radius: f64, rng: SimRng) -> Self {
        Self {
            cfg: cfg.clone(),
            wheel_radius,
            rng,
            prev_true: None,
            measured: (0.0, 0.0),
            reading: EncoderReading::default(),
        }
    }

    /// Rim distance of one tick, metres.
    pub fn metres_per_tick(&self) -> f64 {
        TAU * self.wheel_radius / self.cfg.ticks_per_rev as f64
    }

    fn ticks_of(&self, angle: f64) -> i64 {
        (angle / TAU * self.cfg.ticks_per_rev as f64).floor() as i64
    }

    /// Takes a sample of the true wheel angles `(left, right)` in radians, `dt` seconds after
    /// the previous sample (the first sample only sets the zero).
    pub fn sample(&mut self, dt: f64, angles: (f64, f64)) -> EncoderReading {
        let n_l = normal(&mut self.rng);
        let n_r = normal(&mut self.rng);
        let prev = self.prev_true.unwrap_or(angles);
        let slip = self.cfg.slip_std;
        self.measured.0 += (angles.0 - prev.0) * (1.0 + slip * n_l);
        self.measured.1 += (angles.1 - prev.1) * (1.0 + slip * n_r);
        self.prev_true = Some(angles);
        let ticks = (
            self.ticks_of(self.measured.0),
            self.ticks_of(self.measured.1),
        );
        // The counters wrap like a hardware counter's (the same as before for any count that
        // fits; a wheel of radius 1e-300 m saturates the i64 count and overflowed here).
        let delta = (
            ticks.0.wrapping_sub(self.reading.ticks.0),
            ticks.1.wrapping_sub(self.reading.ticks.1),
        );
        let per_tick = self.metres_per_tick();
        let speeds = if dt > 0.0 {
            (
                delta.0 as f64 * per_tick / dt,
                delta.1 as f64 * per_tick / dt,
            )
        } else {
            (0.0, 0.0)
        };
        self.reading = EncoderReading {
            ticks,
            delta_ticks: delta,
            wheel_speeds: speeds,
        };
        self.reading
    }

    /// The current reading.
    pub fn reading(&self) -> EncoderReading {
        self.reading
    }
}

/// The wheel encoders on the robot.
#[derive(Component, Debug, Clone)]
pub struct EncoderSensor(pub EncoderModel);

/// Adds the wheel encoders (`sensors.encoders`).
#[derive(Debug, Clone, Copy, Default)]
pub struct EncoderPlugin;

impl Plugin for EncoderPlugin {
    fn build(&self, sim: &mut SimBuilder) {
        let s = sim.scenario_arc();
        ensure_robot_component(sim, SensorReadings::default());
        ensure_robot_component(
            sim,
            EncoderSensor(EncoderModel::new(
                &s.sensors.encoders,
                s.robot.wheel_radius,
                shopfloor_core::rng::derive_rng(0, 0, "sensors.encoders"),
            )),
        );
        sim.add_reset_systems(ResetSystems::Init, reset_encoders)
            .add_perceive_systems(|| SensorSystems::Encoders.configure(encoder_system));
    }
}

fn reset_encoders(
    scenario: Res<ScenarioConfig>,
    streams: Res<RngStreams>,
    mut q: Query<&mut EncoderSensor, With<Robot>>,
) {
    let s = &scenario.0;
    for mut enc in &mut q {
        enc.0 = EncoderModel::new(
            &s.sensors.encoders,
            s.robot.wheel_radius,
            streams.stream("sensors.encoders"),
        );
    }
}

fn encoder_system(
    clock: Res<SimClock>,
    mut q: Query<(&Wheels, &mut EncoderSensor, &mut SensorReadings), With<Robot>>,
) {
    let dt = if clock.step == 0 {
        0.0
    } else {
        clock.control_period
    };
    for (wheels, mut enc, mut readings) in &mut q {
        readings.encoders = enc.0.sample(dt, (wheels.left_angle, wheels.right_angle));
    }
}
