//! The route observation fields, registered by the [`NavigationPlugin`](super::NavigationPlugin)
//! through the observation-field registry. Both mean the same on every floor, whatever its
//! size or shape, so a policy that reads them runs on floors it never saw:
//!
//! | field | elements | range |
//! |---|---|---|
//! | `RouteAhead` | for each look-ahead `L` of [`LOOKAHEADS`] (0.5, 1, 2, 4 and 8 m along the route): `route_ahead.{L}m.sin`, `.cos` (bearing of the route's point `L` ahead, relative to the heading), `.reach` (its straight distance / `L`: 1 on a straight route, less round corners) | `[-1, 1]`, `[0, 1]` |
//! | `RouteProgress` | `route_progress.to_gate` (route length to the due gate's midpoint / [`GATE_AHEAD_RANGE`]), `.offset` (signed distance from the route, left positive, / [`ROUTE_OFFSET_SCALE`]), `.heading_sin`, `.heading_cos` (the route's direction relative to the heading) | `[0, 1]`, `[-1, 1]` |
//!
//! Both are zeros once every gate is passed, and until a route exists.

use bevy_ecs::prelude::*;

use super::state::{NavigationSystems, RobotRoute};
use crate::components::Robot;
use crate::geometry::{Vec2, wrap_angle};
use crate::observation::{FieldElement, Observation, ObservationField, VectorReadings};
use crate::scenario::{GATE_AHEAD_RANGE, Scenario, VectorField};

/// 15 values: the route's points 0.5, 1, 2, 4 and 8 m ahead in the robot's frame.
pub const ROUTE_AHEAD: VectorField = VectorField::named("RouteAhead");
/// 4 values: route length to the due gate, offset from the route, heading error.
pub const ROUTE_PROGRESS: VectorField = VectorField::named("RouteProgress");
/// The route fields.
pub const ROUTE_FIELDS: [VectorField; 2] = [ROUTE_AHEAD, ROUTE_PROGRESS];

/// The look-ahead distances of `RouteAhead`, metres.
pub const LOOKAHEADS: [f64; 5] = [0.5, 1.0, 2.0, 4.0, 8.0];
/// The offset from the route that `RouteProgress` scales by, metres.
pub const ROUTE_OFFSET_SCALE: f64 = 1.0;

/// The two route fields.
pub fn route_fields() -> Vec<ObservationField> {
    vec![
        ObservationField::new(
            ROUTE_AHEAD,
            |_: &Scenario| {
                LOOKAHEADS
                    .iter()
                    .flat_map(|l| {
                        [
                            FieldElement::new(format!("{l}m.sin"), -1.0, 1.0),
                            FieldElement::new(format!("{l}m.cos"), -1.0, 1.0),
                            FieldElement::new(format!("{l}m.reach"), 0.0, 1.0),
                        ]
                    })
                    .collect()
            },
            |slot| {
                (move |readings: Res<VectorReadings>,
                       robots: Query<&RobotRoute, With<Robot>>,
                       mut obs: ResMut<Observation>| {
                    let out = slot.values_mut(&mut obs);
                    route_ahead(robots.iter().next(), &readings, out);
                })
                .after(NavigationSystems::Route)
            },
        ),
        ObservationField::new(
            ROUTE_PROGRESS,
            |_: &Scenario| {
                vec![
                    FieldElement::new("to_gate", 0.0, 1.0),
                    FieldElement::new("offset", -1.0, 1.0),
                    FieldElement::new("heading_sin", -1.0, 1.0),
                    FieldElement::new("heading_cos", -1.0, 1.0),
                ]
            },
            |slot| {
                (move |readings: Res<VectorReadings>,
                       robots: Query<&RobotRoute, With<Robot>>,
                       mut obs: ResMut<Observation>| {
                    let out = slot.values_mut(&mut obs);
                    route_progress(robots.iter().next(), &readings, out);
                })
                .after(NavigationSystems::Route)
            },
        ),
    ]
}

/// The robot's tracker while a gate is due.
fn active<'a>(
    route: Option<&'a RobotRoute>,
    readings: &VectorReadings,
) -> Option<&'a super::RouteTracker> {
    let t = route?.tracker.as_ref()?;
    t.route().gate_s(readings.next_gate)?;
    Some(t)
}

/// A finite value clamped to `[lo, hi]` (0 for NaN).
fn bounded(v: f64, lo: f64, hi: f64) -> f32 {
    if v.is_nan() {
        0.0
    } else {
        v.clamp(lo, hi) as f32
    }
}

fn route_ahead(route: Option<&RobotRoute>, readings: &VectorReadings, out: &mut [f32]) {
    let Some(t) = active(route, readings) else {
        out.fill(0.0);
        return;
    };
    let pose = readings.pose;
    let here = pose.position();
    for (k, &l) in LOOKAHEADS.iter().enumerate() {
        let d: Vec2 = t.ahead(l) - here;
        let bearing = wrap_angle(d.y.atan2(d.x) - pose.theta);
        out[3 * k] = bounded(bearing.sin(), -1.0, 1.0);
        out[3 * k + 1] = bounded(bearing.cos(), -1.0, 1.0);
        out[3 * k + 2] = bounded(d.norm() / l, 0.0, 1.0);
    }
}

fn route_progress(route: Option<&RobotRoute>, readings: &VectorReadings, out: &mut [f32]) {
    let Some(t) = active(route, readings) else {
        out.fill(0.0);
        return;
    };
    let pose = readings.pose;
    let to_gate = t.to_gate(readings.next_gate).unwrap_or(0.0);
    let dir = t.direction();
    let heading = wrap_angle(dir.y.atan2(dir.x) - pose.theta);
    out[0] = bounded(to_gate / GATE_AHEAD_RANGE, 0.0, 1.0);
    out[1] = bounded(t.offset(pose.position()) / ROUTE_OFFSET_SCALE, -1.0, 1.0);
    out[2] = bounded(heading.sin(), -1.0, 1.0);
    out[3] = bounded(heading.cos(), -1.0, 1.0);
}
