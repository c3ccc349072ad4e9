//! Following a route: the [`Navigator`] holds what is fixed for a world (the cost grid, the
//! gates' passages, the rules), and a [`RouteTracker`] holds one robot's route through its due
//! gate and the next, where the robot is along it, and when to plan it anew: when the robot is
//! farther than `off_route_m` from it, or has not advanced along it for `blocked_s` (then the
//! people its sensors track are gone round), and leg by leg as gates are passed.

use std::sync::Arc;

use super::costmap::{CostGrid, Inflation};
use super::route::{Passage, PassageError, Route, RouteRules, passages, plan_leg};
use super::search::{Blocks, SearchCosts};
use crate::floor_map::{FloorMap, GateGeometry};
use crate::geometry::{Vec2, cross};
use crate::scenario::{ReplanConfig, Scenario};

/// How many legs a tracker keeps planned: the due gate's and the next one's, so that the
/// route reaches on past the gate being approached.
pub const HORIZON: usize = 2;

/// What a metre off the route counts for in [`RouteTracker::distance_to_gate`], in metres
/// along it.
pub const OFF_ROUTE_WEIGHT: f64 = 2.0;

/// How far behind its last place along the route the robot is looked for, metres.
const BEHIND: f64 = 1.0;
/// How far ahead of its last place the robot is looked for, metres (a tick moves it ~0.1 m):
/// short, so a route that doubles back on itself (out of a gate and back past it) is not
/// taken for the stretch the robot is on.
const AHEAD: f64 = 1.5;

/// What is fixed for one world: the cost grid, the gates and their passages, and the rules.
#[derive(Debug, Clone)]
pub struct Navigator {
    map: FloorMap,
    grid: Arc<CostGrid>,
    gates: Vec<GateGeometry>,
    passages: Vec<Passage>,
    rules: RouteRules,
    replan: ReplanConfig,
}

impl Navigator {
    /// The navigator of a world, with the scenario's `navigation.route` settings; an error
    /// when a gate cannot be passed on the grid.
    pub fn new(map: &FloorMap, scenario: &Scenario) -> Result<Self, PassageError> {
        let config = &scenario.navigation.route;
        let grid = Arc::new(CostGrid::new(map, Self::inflation(scenario)));
        let rules = Self::rules(scenario);
        let passages = passages(&grid, &map.gates, &rules)?;
        Ok(Self {
            map: map.clone(),
            grid,
            gates: map.gates.clone(),
            passages,
            rules,
            replan: config.replan.clone(),
        })
    }

    /// The cost grid's inflation for a scenario's robot and settings.
    pub fn inflation(scenario: &Scenario) -> Inflation {
        let config = &scenario.navigation.route;
        Inflation {
            resolution: config.resolution,
            lethal_radius: scenario.robot.footprint_radius + config.safety_margin,
            inflation_radius: config.inflation_radius,
            cost_scaling: config.cost_scaling,
        }
    }

    /// The route rules of a scenario.
    pub fn rules(scenario: &Scenario) -> RouteRules {
        let config = &scenario.navigation.route;
        RouteRules {
            approach: config.approach_m,
            exit: config.exit_m,
            miss_margin: scenario.mission.miss_margin,
            costs: SearchCosts {
                weight: config.cost_weight,
            },
            turn_room: config.turn_room,
        }
    }

    /// The floor map it was made for.
    pub fn map(&self) -> &FloorMap {
        &self.map
    }

    /// Whether it was made for this map with this scenario's navigation settings.
    pub fn is_for(&self, map: &FloorMap, scenario: &Scenario) -> bool {
        self.map == *map
            && *self.grid.inflation() == Self::inflation(scenario)
            && self.rules == Self::rules(scenario)
            && self.replan == scenario.navigation.route.replan
    }

    /// The cost grid.
    pub fn grid(&self) -> &CostGrid {
        &self.grid
    }

    /// The gates' passages, in mission order.
    pub fn passages(&self) -> &[Passage] {
        &self.passages
    }

    /// The leg to `gate` from `from`, round `extra`; the straight way into the gate when no
    /// route is found (the robot's estimate can sit in a solid's lethal zone).
    fn leg(&self, gate: usize, from: Vec2, extra: &Blocks) -> (Vec<Vec2>, bool) {
        let p = &self.passages[gate];
        match plan_leg(&self.grid, &self.gates, p, from, extra, &self.rules) {
            Some(points) => (points, true),
            None => (vec![from, p.approach, p.mid, p.exit], false),
        }
    }

    /// The leg to `gate` from `from`, or `None` when the grid has no route for it.
    pub fn plan_leg(&self, gate: usize, from: Vec2) -> Option<Vec<Vec2>> {
        let p = self.passages.get(gate)?;
        plan_leg(
            &self.grid,
            &self.gates,
            p,
            from,
            &Blocks::none(),
            &self.rules,
        )
    }

    /// The length of the route from `from` through every gate in order (the straight way
    /// for a leg the grid has no route for).
    pub fn route_length(&self, from: Vec2) -> f64 {
        let mut at = from;
        let mut length = 0.0;
        for gate in 0..self.passages.len() {
            let (leg, _) = self.leg(gate, at, &Blocks::none());
            length += leg.windows(2).map(|w| (w[1] - w[0]).norm()).sum::<f64>();
            at = *leg.last().expect("a leg has points");
        }
        length
    }

    /// The gates, in mission order.
    pub fn gates(&self) -> &[GateGeometry] {
        &self.gates
    }
}

/// One robot's route and its place along it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RouteTracker {
    first: usize,
    legs: Vec<Vec<Vec2>>,
    route: Route,
    s: f64,
    distance: f64,
    mark: (f64, f64),
    /// Plans made since the episode began (the first included).
    pub plans: u32,
    /// Plans that found no route on the grid (the straight way was taken instead).
    pub failed_plans: u32,
}

impl RouteTracker {
    /// Plans the route from `pose` through gate `next_gate` and the one after.
    pub fn start(nav: &Navigator, pose: Vec2, next_gate: usize, time: f64) -> Self {
        let mut t = Self {
            first: next_gate,
            ..Self::default()
        };
        t.plan_from(nav, pose, &Blocks::none());
        t.mark = (t.s, time);
        t
    }

    /// Follows the robot to `pose` at `time` with gate `next_gate` due, planning anew where
    /// needed; `people` are the discs (centre, radius) the robot's sensors track, gone round
    /// when the robot is held up. Returns whether the route was planned anew.
    pub fn update(
        &mut self,
        nav: &Navigator,
        pose: Vec2,
        next_gate: usize,
        time: f64,
        people: &[(Vec2, f64)],
    ) -> bool {
        if next_gate > self.first {
            self.advance(nav, next_gate, pose);
        }
        let (s, d) = self
            .route
            .project(pose, self.s - BEHIND, self.window_end(next_gate));
        (self.s, self.distance) = (s, d);
        if next_gate >= nav.passages.len() {
            return false;
        }
        if d > nav.replan.off_route_m {
            self.plan_from(nav, pose, &Blocks::none());
            self.mark = (self.s, time);
            return true;
        }
        if self.s >= self.mark.0 + nav.replan.progress_m {
            self.mark = (self.s, time);
        } else if time - self.mark.1 >= nav.replan.blocked_s {
            let blocks = Blocks {
                segments: Vec::new(),
                tolls: Vec::new(),
                discs: people
                    .iter()
                    .map(|&(c, r)| (c, r + nav.grid.inflation().lethal_radius))
                    .collect(),
            };
            self.plan_from(nav, pose, &blocks);
            self.mark = (self.s, time);
            return true;
        }
        false
    }

    /// Where the search for the robot's place ends: [`AHEAD`] beyond its last place, but never
    /// past the due gate's midpoint, which the robot reaches only by passing the gate.
    fn window_end(&self, next_gate: usize) -> f64 {
        let end = self.s + AHEAD;
        self.route.gate_s(next_gate).map_or(end, |g| end.min(g))
    }

    /// Drops the legs of passed gates and plans on to keep [`HORIZON`] legs (from `pose`
    /// when every planned leg was passed at once). The run out of the last passed gate (its
    /// midpoint to its exit) stays at the head of the route, so the robot leaves the gate
    /// straight ahead before it turns for the next one.
    fn advance(&mut self, nav: &Navigator, next_gate: usize, pose: Vec2) {
        let passed = next_gate - self.first;
        if passed >= self.legs.len() {
            self.first = next_gate;
            self.plan_from(nav, pose, &Blocks::none());
            return;
        }
        let last = &nav.passages[next_gate - 1];
        let shift = self.route.gate_s(next_gate - 1).unwrap_or(0.0);
        self.legs.drain(..passed);
        self.legs[0].splice(0..0, [last.mid, last.exit]);
        self.first = next_gate;
        self.extend(nav);
        self.rebuild();
        self.s = (self.s - shift).max(0.0);
    }

    /// Plans the due leg from `from` (round `extra`) and the ones after it.
    fn plan_from(&mut self, nav: &Navigator, from: Vec2, extra: &Blocks) {
        self.legs.clear();
        if self.first < nav.passages.len() {
            let (leg, found) = nav.leg(self.first, from, extra);
            self.count(found);
            self.legs.push(leg);
        }
        self.extend(nav);
        self.rebuild();
        let (s, d) = self.route.project(from, 0.0, AHEAD);
        (self.s, self.distance) = (s, d);
    }

    fn extend(&mut self, nav: &Navigator) {
        while self.legs.len() < HORIZON && self.first + self.legs.len() < nav.passages.len() {
            let gate = self.first + self.legs.len();
            let from = match self.legs.last() {
                Some(leg) => *leg.last().expect("a leg has points"),
                None => break,
            };
            let (leg, found) = nav.leg(gate, from, &Blocks::none());
            self.count(found);
            self.legs.push(leg);
        }
    }

    fn count(&mut self, found: bool) {
        self.plans += 1;
        if !found {
            self.failed_plans += 1;
        }
    }

    fn rebuild(&mut self) {
        self.route = Route::from_legs(self.first, self.legs.iter().map(Vec::as_slice));
    }

    /// The route.
    pub fn route(&self) -> &Route {
        &self.route
    }

    /// Arc length of the robot's place along the route, metres.
    pub fn s(&self) -> f64 {
        self.s
    }

    /// The robot's distance from its route, metres.
    pub fn distance(&self) -> f64 {
        self.distance
    }

    /// The point `ahead` metres further along the route than the robot.
    pub fn ahead(&self, ahead: f64) -> Vec2 {
        self.route.point_at(self.s + ahead)
    }

    /// The point to pursue `ahead` metres along the route, or the first corner before it
    /// where the route turns by more than `corner` radians (more than `reached` metres ahead:
    /// a corner the robot is at no longer holds it), so that pursuit does not cut corners.
    pub fn pursuit_point(&self, ahead: f64, corner: f64, reached: f64) -> Vec2 {
        let (pts, s) = (self.route.points(), self.s);
        for k in 1..pts.len().saturating_sub(1) {
            let at = self.route.arc_length(k);
            if at <= s + reached {
                continue;
            }
            if at >= s + ahead {
                break;
            }
            let (a, b) = (pts[k] - pts[k - 1], pts[k + 1] - pts[k]);
            let turn = cross(a, b).atan2(a.dot(&b)).abs();
            if turn > corner {
                return pts[k];
            }
        }
        self.ahead(ahead)
    }

    /// The route's direction at the robot's place.
    pub fn direction(&self) -> Vec2 {
        self.route.direction_at(self.s)
    }

    /// The robot's signed distance from its route: positive left of it.
    pub fn offset(&self, pose: Vec2) -> f64 {
        let d = self.direction();
        let foot = self.route.point_at(self.s);
        let side = cross(d, pose - foot);
        if side < 0.0 {
            -self.distance
        } else {
            self.distance
        }
    }

    /// The route length from the robot's place to gate `gate`'s midpoint (0 once past it);
    /// `None` when the route does not reach that gate.
    pub fn to_gate(&self, gate: usize) -> Option<f64> {
        self.route.gate_s(gate).map(|g| (g - self.s).max(0.0))
    }

    /// The route distance from `p` to gate `gate`'s midpoint: along the route from `p`'s
    /// nearest place near the robot's, plus [`OFF_ROUTE_WEIGHT`] times `p`'s distance from it
    /// (so that progress measured by it rewards keeping to the route, not cutting its bends
    /// round posts and rack ends); `None` when the route does not reach that gate.
    pub fn distance_to_gate(&self, gate: usize, p: Vec2) -> Option<f64> {
        let g = self.route.gate_s(gate)?;
        let (s, d) = self
            .route
            .project(p, self.s - BEHIND - AHEAD, self.s + 2.0 * AHEAD);
        Some((g - s).abs() + OFF_ROUTE_WEIGHT * d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hall() -> (Scenario, FloorMap) {
        // A 12 m rack between the start and the first gate: the route goes round its end.
        let s = Scenario::from_ron_str(
            r#"(floor: (size: (20.0, 12.0)),
                obstacles: [(shape: Box(center: (8.0, 5.0), size: (1.2, 10.0)), height: 2.0)],
                gates: [
                    (posts: ((12.0, 6.0), (12.0, 4.0)), colour: (0.0, 1.0, 0.0)),
                    (posts: ((16.0, 9.0), (18.0, 9.0)), colour: (1.0, 1.0, 1.0)),
                    (posts: ((17.0, 2.0), (15.0, 2.0)), colour: (0.0, 0.0, 0.0)),
                ],
                robot: (start: Pose(position: (2.0, 5.0), heading_deg: 0.0)))"#,
            "test",
        )
        .unwrap();
        let map = FloorMap::from_scenario(&s);
        (s, map)
    }

    /// The route goes round the rack, reaches on through the next gate, and the tracker's
    /// place follows the robot along it; leaving it by more than the threshold replans.
    #[test]
    fn a_tracker_follows_the_robot_and_replans_when_it_strays() {
        let (s, map) = hall();
        let nav = Navigator::new(&map, &s).unwrap();
        let mut t = RouteTracker::start(&nav, Vec2::new(2.0, 5.0), 0, 0.0);
        assert_eq!(t.plans, 2);
        assert_eq!(t.failed_plans, 0);
        let r = t.route().clone();
        assert!(r.points().iter().any(|p| p.y > 10.0), "{:?}", r.points());
        assert_eq!(r.gates().len(), 2);
        let to_gate = t.to_gate(0).unwrap();
        assert!(to_gate > 16.0 && to_gate < 22.0, "{to_gate}");
        // Walk along the route: the place follows without replanning.
        let mut time = 0.0;
        for k in 1..=20 {
            let p = r.point_at(k as f64 * 0.2);
            time += 0.1;
            assert!(!t.update(&nav, p, 0, time, &[]));
            assert!((t.s() - k as f64 * 0.2).abs() < 1e-6);
        }
        // Stray 1.5 m to the left of the route: a new plan from there.
        let d = t.direction();
        let off = t.ahead(0.0) + Vec2::new(-d.y, d.x) * 1.5;
        assert!(t.update(&nav, off, 0, time + 0.1, &[]));
        assert!(t.distance() < 1e-9);
        assert_eq!(t.route().points()[0], off);
        assert_eq!(t.plans, 4);
    }

    /// Standing still for `blocked_s` replans round the tracked people; passing a gate drops
    /// its leg and plans the one after the next.
    #[test]
    fn a_held_up_robot_replans_and_passed_gates_advance_the_route() {
        let (s, map) = hall();
        let nav = Navigator::new(&map, &s).unwrap();
        let start = Vec2::new(2.0, 5.0);
        let mut t = RouteTracker::start(&nav, start, 0, 0.0);
        let ahead = t.ahead(1.5);
        let person = [(ahead, 0.3)];
        let mut replanned = None;
        for k in 1..=60 {
            if t.update(&nav, start, 0, k as f64 * 0.1, &person) {
                replanned = Some(k);
                break;
            }
        }
        assert_eq!(replanned, Some(40));
        let clear = t
            .route()
            .points()
            .windows(2)
            .all(|w| crate::planning::point_segment_distance(ahead, w[0], w[1]) > 0.5);
        assert!(clear, "{:?}", t.route().points());
        // At gate 0's exit with gate 1 due.
        let exit = nav.passages()[0].exit;
        t.update(&nav, exit, 1, 10.0, &[]);
        assert_eq!(
            t.route().gates().iter().map(|g| g.gate).collect::<Vec<_>>(),
            [1, 2]
        );
        // The run out of gate 0 heads the route: the robot at its exit is that run along.
        let run = (exit - nav.passages()[0].mid).norm();
        assert_eq!(t.route().points()[0], nav.passages()[0].mid);
        assert!((t.s() - run).abs() < 1e-9, "{} vs {run}", t.s());
        let d = t.to_gate(1).unwrap();
        assert!(d > 4.0 && d < 9.0, "{d}");
        let e = t.distance_to_gate(1, exit + Vec2::new(0.0, 0.5)).unwrap();
        assert!((e - (d + 0.5)).abs() < 0.7, "{e} vs {d}");
    }
}
