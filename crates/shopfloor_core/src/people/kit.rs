//! The walker kit: what every pedestrian model's plugin needs besides its own steering, in one
//! place, used by `shopfloor_social_force`, `shopfloor_orca` and outside models alike. A model
//! registers its name and reads its parameters with [`set_up_model`] (which fails the build
//! with the parameter's error), tags the people with its per-person state with
//! [`attach_to_people`], and reports a bad `people.params` entry as a [`ParamError`] (the
//! unknown-name check is [`reject_unknown`]). [`follow_waypoints`] is the walking both models
//! share before they steer: a pause counted down, a goal given up after `replan_after_s`
//! without 0.1 m of progress toward the next waypoint ([`WaypointProgress`]), a waypoint passed
//! within `waypoint_radius` or as soon as the one after it is in sight, a pause at the goal
//! from `people.pause_s`, and without a goal a new one drawn from the person's stream and a
//! path planned to it on the [`PeopleGrid`] (as `random_walk` does).

use std::fmt::Display;
use std::sync::Arc;

use bevy_ecs::prelude::*;

use crate::components::Person;
use crate::floor_map::FloorMap;
use crate::geometry::Vec2;
use crate::scenario::{PeopleConfig, Scenario};
use crate::schedule::SimBuilder;

use super::{PeopleGrid, PersonRng, Walk, arrival_pause, plan_next_leg};

/// Progress needed toward the next waypoint to count as not stuck, metres.
const PROGRESS_STEP: f64 = 0.1;
/// Extra clearance over the body radius that planned paths keep, metres (as `random_walk`).
const PLAN_MARGIN: f64 = 0.05;
/// Cost-free clearance beyond the margin that the planner prefers, metres (as `random_walk`).
const PLAN_COMFORT: f64 = 0.3;

/// A pedestrian model's parameter that is unknown or out of range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    /// A name the model does not know.
    #[error(
        "people.params.{name}: unknown parameter of pedestrian model `{model}` (known: {known})"
    )]
    Unknown {
        /// The model (`people.model`).
        model: &'static str,
        /// The name given.
        name: String,
        /// The known names, comma-separated.
        known: String,
    },
    /// A value outside its range.
    #[error("people.params.{name}: {value} is out of range: {allowed}")]
    OutOfRange {
        /// The parameter.
        name: &'static str,
        /// The value given.
        value: f64,
        /// What is allowed.
        allowed: &'static str,
    },
}

/// The first name of `cfg.params` (in name order) that `model` does not know, as an error
/// listing the `known` ones.
pub fn reject_unknown(
    cfg: &PeopleConfig,
    model: &'static str,
    known: &[&str],
) -> Result<(), ParamError> {
    match cfg.params.keys().find(|k| !known.contains(&k.as_str())) {
        Some(name) => Err(ParamError::Unknown {
            model,
            name: name.clone(),
            known: known.join(", "),
        }),
        None => Ok(()),
    }
}

/// What a model's plugin builds its systems from, for a scenario whose people it walks.
#[derive(Debug, Clone)]
pub struct ModelSetup<P> {
    /// The scenario being built.
    pub scenario: Arc<Scenario>,
    /// The model's parameters, read from `people.params`.
    pub params: P,
    /// The floor map the core plugin inserted.
    pub map: FloorMap,
}

/// Registers the pedestrian model `model`, and when the scenario walks at least one person
/// with it, reads its parameters with `params`. `None` when the scenario does not use the
/// model, or when `params` fails (the build then fails with its message).
pub fn set_up_model<P, E: Display>(
    sim: &mut SimBuilder,
    model: &str,
    params: impl FnOnce(&PeopleConfig) -> Result<P, E>,
) -> Option<ModelSetup<P>> {
    sim.register_pedestrian_model(model);
    let scenario = sim.scenario_arc();
    let cfg = &scenario.people;
    if cfg.model != model || cfg.total() == 0 {
        return None;
    }
    let params = match params(cfg) {
        Ok(p) => p,
        Err(e) => {
            sim.fail(e.to_string());
            return None;
        }
    };
    let map = sim
        .world()
        .get_resource::<FloorMap>()
        .expect("the core plugin inserts the floor map")
        .clone();
    Some(ModelSetup {
        scenario,
        params,
        map,
    })
}

/// Gives every entity that is a [`Person`] when the plugin builds a `C::default()`: the
/// model's per-person state.
pub fn attach_to_people<C: Component + Default>(sim: &mut SimBuilder) {
    let world = sim.world_mut();
    let people: Vec<Entity> = world
        .query_filtered::<Entity, With<Person>>()
        .iter(world)
        .collect();
    for e in people {
        world.entity_mut(e).insert(C::default());
    }
}

/// Per-person progress toward the next waypoint, beside the core's [`Walk`] (path, leg speed,
/// pause): what [`follow_waypoints`] keeps between steps.
#[derive(Debug, Clone, Copy, Default, PartialEq, Component)]
pub struct WaypointProgress {
    /// The waypoint progress is measured toward.
    pub target: Option<Vec2>,
    /// Closest distance to `target` so far, metres.
    pub best: f64,
    /// Seconds since the distance to `target` last shrank by 0.1 m.
    pub since_progress: f64,
}

/// `ResetSystems::Clear`: forgets the last episode's progress.
pub fn reset_progress(mut walkers: Query<&mut WaypointProgress>) {
    for mut w in &mut walkers {
        *w = WaypointProgress::default();
    }
}

/// What every person's waypoint step reads this tick.
#[derive(Clone, Copy)]
pub struct FollowContext<'a> {
    /// The scenario's people section.
    pub cfg: &'a PeopleConfig,
    /// The floor.
    pub map: &'a FloorMap,
    /// The planning grid.
    pub grid: &'a PeopleGrid,
    /// Control period, seconds.
    pub dt: f64,
    /// Seconds without progress after which a goal is given up.
    pub replan_after_s: f64,
    /// Distance at which a waypoint (or the goal) counts as reached, metres.
    pub waypoint_radius: f64,
}

/// Where a person's waypoint step says to go.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Heading {
    /// Stand: pausing, just arrived, or with nowhere to go.
    Stand,
    /// Walk toward the path's first point; `last` when it is the path's last.
    Toward {
        /// The next waypoint.
        next: Vec2,
        /// Whether it is the last one (the goal).
        last: bool,
    },
}

/// One waypoint step for the person at `pos` (see the module docs): updates its walk and
/// progress, and says where it heads.
pub fn follow_waypoints(
    ctx: &FollowContext,
    person: &Person,
    pos: Vec2,
    rng: &mut PersonRng,
    walk: &mut Walk,
    progress: &mut WaypointProgress,
) -> Heading {
    if walk.pause_left > 0.0 {
        walk.pause_left -= ctx.dt;
        return Heading::Stand;
    }
    if let Some(&next) = walk.path.first() {
        let d = (next - pos).norm();
        if progress.target != Some(next) {
            *progress = WaypointProgress {
                target: Some(next),
                best: d,
                since_progress: 0.0,
            };
        } else if d < progress.best - PROGRESS_STEP {
            progress.best = d;
            progress.since_progress = 0.0;
        } else {
            progress.since_progress += ctx.dt;
            if progress.since_progress >= ctx.replan_after_s {
                walk.path.clear();
                *progress = WaypointProgress::default();
            }
        }
    }
    let clearance = person.radius + PLAN_MARGIN;
    let had_path = !walk.path.is_empty();
    while let Some(&next) = walk.path.first() {
        let reached = (next - pos).norm() < ctx.waypoint_radius;
        let skip = walk.path.len() >= 2 && ctx.grid.0.segment_free(pos, walk.path[1], clearance);
        if reached || skip {
            walk.path.remove(0);
        } else {
            break;
        }
    }
    if had_path && walk.path.is_empty() {
        walk.pause_left = arrival_pause(ctx.cfg, pos, ctx.waypoint_radius, &mut rng.0, walk);
        *progress = WaypointProgress::default();
        return Heading::Stand;
    }
    if walk.path.is_empty() {
        plan_next_leg(
            ctx.cfg,
            ctx.map,
            ctx.grid,
            pos,
            clearance,
            PLAN_COMFORT,
            &mut rng.0,
            walk,
        );
    }
    match walk.path.first() {
        Some(&next) => Heading::Toward {
            next,
            last: walk.path.len() == 1,
        },
        None => Heading::Stand,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_unknown_name_is_the_first_in_name_order_and_lists_the_known_ones() {
        let mut cfg = PeopleConfig::default();
        cfg.params.insert("zeta".into(), 1.0);
        cfg.params.insert("beta".into(), 1.0);
        cfg.params.insert("tau".into(), 1.0);
        let e = reject_unknown(&cfg, "mine", &["tau", "alpha"]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "people.params.beta: unknown parameter of pedestrian model `mine` (known: tau, alpha)"
        );
        cfg.params.remove("beta");
        cfg.params.remove("zeta");
        assert_eq!(reject_unknown(&cfg, "mine", &["tau", "alpha"]), Ok(()));
    }
}
