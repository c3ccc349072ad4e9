//! The mission: gates passed in order, misses, reward (paper Eq. 4), termination and the one
//! place truncation is decided (the episode limit).
//!
//! A gate is passed when the robot's centre crosses the segment between its two post centres
//! in the gate's forward direction. Crossing its line forward within `mission.miss_margin`
//! beyond a post is a miss; crossing a later gate's segment first is an out-of-order miss.
//! Both end the episode with `reward.miss`. Re-crossing a gate already passed does nothing.

use bevy_ecs::prelude::*;
use serde::{Deserialize, Serialize};

use crate::components::{Collision, CollisionKind, EpisodeLimit, SimClock, TickPath};
use crate::floor_map::{FloorMap, GateGeometry};
use crate::geometry::{Vec2, segment_crossing};
use crate::scenario::{MissionConfig, ProgressMeasure, RewardConfig};

/// Why a gate was missed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum MissReason {
    /// Crossed the gate's line beside the posts.
    Outside,
    /// Passed a later gate before this one.
    OutOfOrder,
}

/// How an episode ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Outcome {
    /// All gates passed in order (termination).
    Success,
    /// Hit something (termination).
    Collision(CollisionKind),
    /// Missed gate `gate` (termination).
    MissedGate {
        /// The gate that was due.
        gate: usize,
        /// How it was missed.
        reason: MissReason,
    },
    /// Reached the episode limit (truncation).
    TimeLimit,
}

impl Outcome {
    /// Whether the outcome terminates (as opposed to truncating) the episode.
    pub fn is_termination(self) -> bool {
        !matches!(self, Outcome::TimeLimit)
    }

    /// Short machine-readable label: `success`, `collision_wall`, `miss_outside`, `timeout`, ...
    pub fn label(self) -> String {
        match self {
            Outcome::Success => "success".into(),
            Outcome::Collision(k) => format!("collision_{}", k.name()),
            Outcome::MissedGate {
                reason: MissReason::Outside,
                ..
            } => "miss_outside".into(),
            Outcome::MissedGate {
                reason: MissReason::OutOfOrder,
                ..
            } => "miss_out_of_order".into(),
            Outcome::TimeLimit => "timeout".into(),
        }
    }
}

/// Mission progress of the current episode.
#[derive(Debug, Clone, PartialEq, Resource)]
pub struct MissionState {
    /// Index of the next gate; equals the number of gates once all are passed.
    pub next_gate: usize,
    /// Distance from the robot to the next gate's midpoint at the end of the last tick.
    pub prev_distance: f64,
    /// Reward of the last tick.
    pub step_reward: f64,
    /// Sum of rewards in this episode.
    pub total_reward: f64,
    /// How the episode ended, once it has.
    pub outcome: Option<Outcome>,
    /// Times (s) at which each gate was passed.
    pub gate_times: Vec<f64>,
}

impl MissionState {
    /// A fresh mission with the robot at `start`.
    pub fn new(map: &FloorMap, start: Vec2) -> Self {
        Self {
            next_gate: 0,
            prev_distance: map.gates.first().map_or(0.0, |g| (g.mid - start).norm()),
            step_reward: 0.0,
            total_reward: 0.0,
            outcome: None,
            gate_times: Vec::new(),
        }
    }

    /// Whether the episode terminated (success, collision, miss).
    pub fn terminated(&self) -> bool {
        self.outcome.is_some_and(Outcome::is_termination)
    }

    /// Whether the episode was truncated by the time limit.
    pub fn truncated(&self) -> bool {
        self.outcome == Some(Outcome::TimeLimit)
    }

    /// Gates passed so far.
    pub fn gates_passed(&self) -> usize {
        self.next_gate
    }
}

/// What a path segment did at one gate.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Crossing {
    /// Between the posts, forward, at fraction `t` of the segment.
    Pass(f64),
    /// Forward beside the posts within the miss margin.
    Beside(f64),
}

/// How the segment `p0 -> p1` crosses a gate's line, if it crosses it forward.
fn classify(gate: &GateGeometry, margin: f64, p0: Vec2, p1: Vec2) -> Option<Crossing> {
    let d = p1 - p0;
    if d.dot(&gate.forward) <= 0.0 {
        return None;
    }
    let across = gate.across();
    let width = (gate.right - gate.left).norm();
    let a = gate.left - across * margin;
    let b = gate.right + across * margin;
    let (t, u) = segment_crossing(p0, p1, a, b)?;
    let along = u * (width + 2.0 * margin) - margin;
    if (0.0..=width).contains(&along) {
        Some(Crossing::Pass(t))
    } else {
        Some(Crossing::Beside(t))
    }
}

/// Result of checking one tick's path against the gates.
#[derive(Debug, Clone, PartialEq)]
pub struct GateEvents {
    /// Gates passed this tick, with the crossing point.
    pub passed: Vec<(usize, Vec2)>,
    /// A miss, with the point where it happened.
    pub missed: Option<(usize, MissReason, Vec2)>,
}

/// Walks a tick's path and reports passes and misses, starting with gate `next`.
pub fn check_gates(
    gates: &[GateGeometry],
    mission: &MissionConfig,
    mut next: usize,
    path: &[Vec2],
) -> GateEvents {
    let mut events = GateEvents {
        passed: Vec::new(),
        missed: None,
    };
    for seg in path.windows(2) {
        let (p0, p1) = (seg[0], seg[1]);
        // Several gates could lie on one segment: handle them in the order they are met.
        let mut from = p0;
        loop {
            if next >= gates.len() {
                return events;
            }
            let mut first: Option<(f64, usize, Crossing)> = None;
            for (g, gate) in gates.iter().enumerate().skip(next) {
                let c = classify(gate, mission.miss_margin, from, p1);
                let c = match (g == next, c) {
                    (_, None) => continue,
                    (true, Some(c)) => c,
                    (false, Some(Crossing::Pass(t))) => Crossing::Pass(t),
                    (false, Some(Crossing::Beside(_))) => continue,
                };
                let t = match c {
                    Crossing::Pass(t) | Crossing::Beside(t) => t,
                };
                if first.is_none_or(|(ft, _, _)| t < ft) {
                    first = Some((t, g, c));
                }
            }
            let Some((t, g, c)) = first else { break };
            let at = from + (p1 - from) * t;
            match c {
                Crossing::Pass(_) if g == next => {
                    events.passed.push((g, at));
                    next += 1;
                    // Continue just past the crossing point so the same gate is not found again.
                    from = at + (p1 - from) * 1e-9;
                }
                Crossing::Pass(_) => {
                    events.missed = Some((next, MissReason::OutOfOrder, at));
                    return events;
                }
                Crossing::Beside(_) => {
                    events.missed = Some((next, MissReason::Outside, at));
                    return events;
                }
            }
        }
    }
    events
}

/// Per-tick reward for a path (positions), given the gate events along it (paper Eq. 4):
/// progress toward the due gate's midpoint, piecewise across passes, `+gate` per pass,
/// and the `step` term. Collision and miss penalties are added by [`mission_system`].
pub fn progress_reward(
    gates: &[GateGeometry],
    reward: &RewardConfig,
    start_gate: usize,
    prev_distance: f64,
    end: Vec2,
    passed: &[(usize, Vec2)],
) -> (f64, f64) {
    progress_reward_by(
        gates,
        reward,
        start_gate,
        prev_distance,
        end,
        passed,
        |g, p| (gates[g].mid - p).norm(),
    )
}

/// [`progress_reward`] with the distance to gate `g` from a point measured by `distance`
/// (straight, or along the robot's route).
pub fn progress_reward_by(
    gates: &[GateGeometry],
    reward: &RewardConfig,
    start_gate: usize,
    prev_distance: f64,
    end: Vec2,
    passed: &[(usize, Vec2)],
    distance: impl Fn(usize, Vec2) -> f64,
) -> (f64, f64) {
    let mut r = reward.step;
    let mut d_prev = prev_distance;
    let mut gate = start_gate;
    for &(g, at) in passed {
        let d_at = distance(g, at);
        r += reward.progress_scale * (d_prev - d_at) + reward.gate;
        gate = g + 1;
        d_prev = if gate < gates.len() {
            distance(gate, at)
        } else {
            0.0
        };
    }
    let d_end = if gate < gates.len() {
        distance(gate, end)
    } else {
        0.0
    };
    if gate < gates.len() {
        r += reward.progress_scale * (d_prev - d_end);
    }
    (r, d_end)
}

/// `SimSystems::Mission`: gate crossings, reward, termination and truncation.
pub fn mission_system(
    (map, scenario): (Res<FloorMap>, Res<crate::components::ScenarioConfig>),
    (clock, limit): (Res<SimClock>, Res<EpisodeLimit>),
    mut state: ResMut<MissionState>,
    mut collisions: MessageReader<Collision>,
    paths: Query<&TickPath>,
    people: Query<(&crate::components::Person, &crate::components::Pose2)>,
    routes: Query<&crate::navigation::RobotRoute>,
) {
    if state.outcome.is_some() {
        collisions.clear();
        return;
    }
    let s = &scenario.0;
    let Ok(path) = paths.single() else { return };
    let points: Vec<Vec2> = path.poses.iter().map(|p| p.position()).collect();
    let Some(&end) = points.last() else { return };
    let events = check_gates(&map.gates, &s.mission, state.next_gate, &points);
    let tracker = routes.iter().next().and_then(|r| r.tracker.as_ref());
    let (mut reward, d_end) = match tracker {
        // Along the route as it stands this tick: both ends of the tick measured on the same
        // route, so a replan between ticks is neither rewarded nor punished.
        Some(t) if s.reward.progress == ProgressMeasure::Route => {
            let distance = |g: usize, p: Vec2| {
                t.distance_to_gate(g, p)
                    .unwrap_or_else(|| (map.gates[g].mid - p).norm())
            };
            let d_start = distance(state.next_gate, points[0]);
            progress_reward_by(
                &map.gates,
                &s.reward,
                state.next_gate,
                d_start,
                end,
                &events.passed,
                distance,
            )
        }
        _ => progress_reward(
            &map.gates,
            &s.reward,
            state.next_gate,
            state.prev_distance,
            end,
            &events.passed,
        ),
    };
    for _ in &events.passed {
        state.gate_times.push(clock.time);
    }
    state.next_gate += events.passed.len();
    state.prev_distance = d_end;

    if s.reward.person_intrusion != 0.0 {
        let robot = s.robot.footprint_radius;
        let intruded = people.iter().any(|(p, pose)| {
            (pose.position() - end).norm() - p.radius - robot < s.reward.personal_space_m
        });
        if intruded {
            reward += s.reward.person_intrusion;
        }
    }

    let collision = collisions.read().next().copied();
    collisions.clear();
    if let Some(c) = collision {
        reward += s.reward.collision;
        state.outcome = Some(Outcome::Collision(c.kind));
    } else if let Some((gate, reason, _)) = events.missed {
        reward += s.reward.miss;
        state.outcome = Some(Outcome::MissedGate { gate, reason });
    } else if state.next_gate >= map.gates.len() {
        reward += s.reward.success;
        state.outcome = Some(Outcome::Success);
    } else if clock.step >= limit.0 {
        state.outcome = Some(Outcome::TimeLimit);
    }
    state.step_reward = reward;
    state.total_reward += reward;
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gate(left: (f64, f64), right: (f64, f64)) -> GateGeometry {
        let l = Vec2::new(left.0, left.1);
        let r = Vec2::new(right.0, right.1);
        let a = r - l;
        GateGeometry {
            left: l,
            right: r,
            mid: (l + r) * 0.5,
            forward: Vec2::new(-a.y, a.x) / a.norm(),
            post_radius: 0.1,
            opening: a.norm() - 0.2,
        }
    }

    fn cfg() -> MissionConfig {
        MissionConfig { miss_margin: 1.0 }
    }

    #[test]
    fn pass_between_posts_forward() {
        let gates = [gate((2.0, 1.0), (2.0, -1.0))]; // forward +x
        let path = [Vec2::new(1.5, 0.2), Vec2::new(2.5, 0.2)];
        let e = check_gates(&gates, &cfg(), 0, &path);
        assert_eq!(e.passed.len(), 1);
        assert!((e.passed[0].1 - Vec2::new(2.0, 0.2)).norm() < 1e-12);
        assert!(e.missed.is_none());
    }

    #[test]
    fn backwards_is_ignored() {
        let gates = [gate((2.0, 1.0), (2.0, -1.0))];
        let path = [Vec2::new(2.5, 0.2), Vec2::new(1.5, 0.2)];
        let e = check_gates(&gates, &cfg(), 0, &path);
        assert!(e.passed.is_empty() && e.missed.is_none());
    }

    #[test]
    fn beside_the_posts_is_a_miss() {
        let gates = [gate((2.0, 1.0), (2.0, -1.0))];
        let path = [Vec2::new(1.5, 1.5), Vec2::new(2.5, 1.5)];
        let e = check_gates(&gates, &cfg(), 0, &path);
        assert_eq!(e.missed.map(|m| m.1), Some(MissReason::Outside));
        // Beyond the margin: nothing.
        let path = [Vec2::new(1.5, 2.5), Vec2::new(2.5, 2.5)];
        assert!(check_gates(&gates, &cfg(), 0, &path).missed.is_none());
    }

    #[test]
    fn out_of_order_is_a_miss() {
        let gates = [gate((2.0, 1.0), (2.0, -1.0)), gate((2.0, 6.0), (2.0, 4.0))];
        let path = [Vec2::new(1.5, 5.0), Vec2::new(2.5, 5.0)];
        let e = check_gates(&gates, &cfg(), 0, &path);
        assert_eq!(
            e.missed,
            Some((0, MissReason::OutOfOrder, Vec2::new(2.0, 5.0)))
        );
    }

    #[test]
    fn two_gates_on_one_segment_in_order() {
        let gates = [gate((2.0, 1.0), (2.0, -1.0)), gate((3.0, 1.0), (3.0, -1.0))];
        let path = [Vec2::new(1.5, 0.0), Vec2::new(3.5, 0.0)];
        let e = check_gates(&gates, &cfg(), 0, &path);
        assert_eq!(e.passed.len(), 2);
        assert!(e.missed.is_none());
    }

    #[test]
    fn progress_reward_is_piecewise_across_a_pass() {
        let gates = [gate((2.0, 1.0), (2.0, -1.0)), gate((4.0, 1.0), (4.0, -1.0))];
        let r = RewardConfig::default();
        // From x=1.0 (1 m before gate 0) to x=2.5 (1.5 m before gate 1).
        let (rew, d_end) = progress_reward(
            &gates,
            &r,
            0,
            1.0,
            Vec2::new(2.5, 0.0),
            &[(0, Vec2::new(2.0, 0.0))],
        );
        // 1.0 progress to gate 0, +1 gate, then 2.0 - 1.5 = 0.5 progress to gate 1.
        assert!((rew - 2.5).abs() < 1e-12);
        assert!((d_end - 1.5).abs() < 1e-12);
    }
}
