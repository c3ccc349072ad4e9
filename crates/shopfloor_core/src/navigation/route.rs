//! Routes through the gates: for each gate a passage (an approach point before its opening,
//! its midpoint, an exit point after it, on the gate's forward axis), and legs planned on the
//! cost grid from wherever the robot is (or the last exit) to the next approach point, then
//! straight through the opening. A leg's search may not cross the due gate's line beside its
//! posts (a miss) nor a later gate's opening (passing it out of order): those are virtual walls
//! ([`leg_blocks`]), so a route never misses or skips a gate.
//!
//! A [`Route`] is the polyline of consecutive legs with the arc length at every point and where
//! each gate's midpoint lies along it.

use super::costmap::CostGrid;
use super::search::{Blocks, SearchCosts, plan};
use crate::floor_map::GateGeometry;
use crate::geometry::Vec2;

/// How routes pass gates and weigh costs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RouteRules {
    /// Distance of the approach point before a gate's midpoint, metres (shortened where a
    /// solid stands closer).
    pub approach: f64,
    /// Distance of the exit point after a gate's midpoint, metres (shortened likewise).
    pub exit: f64,
    /// How far beyond each post a gate's line counts for a miss (`mission.miss_margin`), m.
    pub miss_margin: f64,
    /// How the search weighs inflated costs.
    pub costs: SearchCosts,
    /// Room to turn kept around the approach and exit points beyond the lethal radius,
    /// metres: the robot turns there (toward the gate, toward the next one), and a drive that
    /// cannot stand still sweeps its turning circle.
    pub turn_room: f64,
}

/// How a route passes one gate: approach point, midpoint, exit point on its forward axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Passage {
    /// Gate index.
    pub gate: usize,
    /// Before the opening, metres.
    pub approach: Vec2,
    /// The opening's midpoint.
    pub mid: Vec2,
    /// After the opening.
    pub exit: Vec2,
}

/// Why a gate cannot be passed on the cost grid.
#[derive(Debug, Clone, PartialEq)]
pub enum PassageError {
    /// The opening's midpoint is lethal: the opening is narrower than twice the lethal radius.
    Narrow {
        /// Gate index.
        gate: usize,
    },
    /// No open straight run through the opening on the side `before` (true) or after.
    Blocked {
        /// Gate index.
        gate: usize,
        /// True when the run before the gate is blocked, false after it.
        before: bool,
    },
}

/// The fractions of the asked approach and exit distances tried, longest first: no shorter
/// than half, so the robot has room to line up before a gate and to turn round after it (a
/// drive that cannot stand still sweeps its turning circle, then lines up again).
const SHORTER: [f64; 3] = [1.0, 0.75, 0.5];

/// The passage of each gate: the longest approach and exit (of the asked distances shortened
/// by `SHORTER`) whose straight run to the midpoint crosses no lethal cell and whose end
/// keeps the rules' turning room beyond the lethal radius. The last gate ends the mission as
/// it is crossed, so its exit is only as long as fits (down to the midpoint itself).
pub fn passages(
    grid: &CostGrid,
    gates: &[GateGeometry],
    rules: &RouteRules,
) -> Result<Vec<Passage>, PassageError> {
    gates
        .iter()
        .enumerate()
        .map(|(gate, g)| {
            if grid.cell(g.mid).is_none_or(|c| grid.is_lethal(c)) {
                return Err(PassageError::Narrow { gate });
            }
            let room = grid.inflation().lethal_radius + rules.turn_room;
            let clear = |to: Vec2| {
                grid.cell(to).is_some_and(|c| grid.clearance(c) >= room)
                    && grid.line_cells(g.mid, to, |c| !grid.is_lethal(c))
            };
            let run = |length: f64, sign: f64| {
                SHORTER
                    .iter()
                    .map(|f| g.mid + g.forward * (sign * length * f))
                    .find(|&p| clear(p))
            };
            let approach =
                run(rules.approach, -1.0).ok_or(PassageError::Blocked { gate, before: true })?;
            let last = gate + 1 == gates.len();
            let exit = match run(rules.exit, 1.0) {
                Some(p) => p,
                None if last => [0.3, 0.15, 0.0]
                    .iter()
                    .map(|f| g.mid + g.forward * (rules.exit * f))
                    .find(|&p| {
                        grid.cell(p).is_some_and(|c| !grid.is_lethal(c))
                            && grid.line_cells(g.mid, p, |c| !grid.is_lethal(c))
                    })
                    .unwrap_or(g.mid),
                None => {
                    return Err(PassageError::Blocked {
                        gate,
                        before: false,
                    });
                }
            };
            Ok(Passage {
                gate,
                approach,
                mid: g.mid,
                exit,
            })
        })
        .collect()
}

/// What a leg pays to cross the due gate's opening backward (on its way round to the approach
/// side), metres: that crossing is allowed, but a way round that is up to this much longer is
/// taken instead, since coming back through a gate just crossed means turning round in front of
/// its posts.
pub const BACKWARD_TOLL: f64 = 15.0;

/// The virtual walls of the leg to gate `due`: its line beside each post out to the miss
/// margin, and the opening of every later gate; and its own opening at [`BACKWARD_TOLL`].
pub fn leg_blocks(gates: &[GateGeometry], due: usize, miss_margin: f64) -> Blocks {
    let mut segments = Vec::new();
    let mut tolls = Vec::new();
    if let Some(g) = gates.get(due) {
        let a = g.across();
        segments.push((g.left - a * miss_margin, g.left));
        segments.push((g.right, g.right + a * miss_margin));
        tolls.push((g.left, g.right, BACKWARD_TOLL));
    }
    for g in gates.iter().skip(due + 1) {
        segments.push((g.left, g.right));
    }
    Blocks {
        segments,
        discs: Vec::new(),
        tolls,
    }
}

/// How far a start or goal may be moved to the nearest open cell, metres.
pub const SNAP: f64 = 1.5;

/// The leg to gate `passage.gate` from `from`: the planned path to the approach point, then
/// the midpoint and the exit. `extra` blocks more cells (people in the way). `None` when no
/// route reaches the approach point.
pub fn plan_leg(
    grid: &CostGrid,
    gates: &[GateGeometry],
    passage: &Passage,
    from: Vec2,
    extra: &Blocks,
    rules: &RouteRules,
) -> Option<Vec<Vec2>> {
    let mut blocks = leg_blocks(gates, passage.gate, rules.miss_margin);
    blocks.segments.extend_from_slice(&extra.segments);
    blocks.discs.extend_from_slice(&extra.discs);
    blocks.tolls.extend_from_slice(&extra.tolls);
    // Already lined up on the run through the opening: straight on.
    let g = &gates[passage.gate];
    let along = (from - passage.mid).dot(&g.forward);
    let lateral = (from - passage.mid).dot(&g.across()).abs();
    let mut points = if along < 0.0
        && along >= (passage.approach - passage.mid).dot(&g.forward) - 0.05
        && lateral < 0.1
    {
        vec![from]
    } else {
        plan(grid, from, passage.approach, &blocks, rules.costs, SNAP)?.points
    };
    points.push(passage.mid);
    points.push(passage.exit);
    Some(points)
}

/// Where a gate lies along a route.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GateMark {
    /// Gate index.
    pub gate: usize,
    /// Arc length of its midpoint along the route, metres.
    pub s: f64,
}

/// A polyline of consecutive legs, with arc lengths and the gates' places along it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Route {
    points: Vec<Vec2>,
    lengths: Vec<f64>,
    gates: Vec<GateMark>,
}

impl Route {
    /// A route of legs, each ending with a gate's midpoint and exit (as [`plan_leg`] gives
    /// them), for gates `first`, `first + 1`, ...
    pub fn from_legs<'a>(first: usize, legs: impl IntoIterator<Item = &'a [Vec2]>) -> Self {
        let mut route = Self::default();
        for (k, leg) in legs.into_iter().enumerate() {
            for &p in leg {
                if route.points.last() == Some(&p) {
                    continue;
                }
                let s = match (route.points.last(), route.lengths.last()) {
                    (Some(&q), Some(&s)) => s + (p - q).norm(),
                    _ => 0.0,
                };
                route.points.push(p);
                route.lengths.push(s);
            }
            if leg.len() >= 2 {
                // The midpoint is the second point from the end of a leg.
                let mid = leg[leg.len() - 2];
                let s = route
                    .points
                    .iter()
                    .rposition(|&p| p == mid)
                    .map_or(0.0, |i| route.lengths[i]);
                route.gates.push(GateMark { gate: first + k, s });
            }
        }
        route
    }

    /// The points, metres.
    pub fn points(&self) -> &[Vec2] {
        &self.points
    }

    /// Arc length of point `k`, metres.
    pub fn arc_length(&self, k: usize) -> f64 {
        self.lengths[k]
    }

    /// Total length, metres.
    pub fn length(&self) -> f64 {
        self.lengths.last().copied().unwrap_or(0.0)
    }

    /// The gates along the route, in order.
    pub fn gates(&self) -> &[GateMark] {
        &self.gates
    }

    /// Arc length of gate `gate`'s midpoint, if the route passes it.
    pub fn gate_s(&self, gate: usize) -> Option<f64> {
        self.gates.iter().find(|m| m.gate == gate).map(|m| m.s)
    }

    /// Whether the route has no segment.
    pub fn is_empty(&self) -> bool {
        self.points.len() < 2
    }

    /// The segment holding arc length `s` (clamped).
    fn segment_at(&self, s: f64) -> usize {
        let n = self.points.len();
        if n < 2 {
            return 0;
        }
        let k = self.lengths.partition_point(|&l| l <= s);
        k.clamp(1, n - 1) - 1
    }

    /// The point at arc length `s` (clamped to the route).
    pub fn point_at(&self, s: f64) -> Vec2 {
        match self.points.len() {
            0 => Vec2::zeros(),
            1 => self.points[0],
            _ => {
                let k = self.segment_at(s);
                let (a, b) = (self.points[k], self.points[k + 1]);
                let len = self.lengths[k + 1] - self.lengths[k];
                let t = if len > 0.0 {
                    ((s - self.lengths[k]) / len).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                a + (b - a) * t
            }
        }
    }

    /// The unit direction of the route at arc length `s` (+x on an empty route).
    pub fn direction_at(&self, s: f64) -> Vec2 {
        if self.points.len() < 2 {
            return Vec2::new(1.0, 0.0);
        }
        let k = self.segment_at(s);
        let d = self.points[k + 1] - self.points[k];
        let n = d.norm();
        if n > 0.0 { d / n } else { Vec2::new(1.0, 0.0) }
    }

    /// The point of the route between arc lengths `lo` and `hi` nearest to `p`: its arc length
    /// and its distance from `p` (the first of equally near ones).
    pub fn project(&self, p: Vec2, lo: f64, hi: f64) -> (f64, f64) {
        match self.points.len() {
            0 => (0.0, f64::INFINITY),
            1 => (0.0, (self.points[0] - p).norm()),
            _ => {
                let (k0, k1) = (self.segment_at(lo), self.segment_at(hi));
                let mut best = (lo.max(0.0), f64::INFINITY);
                for k in k0..=k1 {
                    let (a, b) = (self.points[k], self.points[k + 1]);
                    let ab = b - a;
                    let len2 = ab.norm_squared();
                    let t = if len2 > 0.0 {
                        ((p - a).dot(&ab) / len2).clamp(0.0, 1.0)
                    } else {
                        0.0
                    };
                    let s = (self.lengths[k] + t * (self.lengths[k + 1] - self.lengths[k]))
                        .clamp(lo, hi.max(lo));
                    let d = (self.point_at(s) - p).norm();
                    if d < best.1 {
                        best = (s, d);
                    }
                }
                best
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::floor_map::FloorMap;
    use crate::navigation::costmap::Inflation;
    use crate::scenario::Scenario;

    fn world(text: &str) -> (CostGrid, FloorMap) {
        grid_of(&Scenario::from_ron_str(text, "test").unwrap())
    }

    /// A world as written, not validated (validation refuses what a test wants refused here).
    fn unchecked(text: &str) -> (CostGrid, FloorMap) {
        grid_of(&ron::from_str(text).unwrap())
    }

    fn grid_of(s: &Scenario) -> (CostGrid, FloorMap) {
        let map = FloorMap::from_scenario(s);
        let grid = CostGrid::new(
            &map,
            Inflation {
                resolution: 0.1,
                lethal_radius: 0.34,
                inflation_radius: 1.0,
                cost_scaling: 3.0,
            },
        );
        (grid, map)
    }

    fn rules() -> RouteRules {
        RouteRules {
            approach: 1.0,
            exit: 1.0,
            miss_margin: 1.5,
            costs: SearchCosts { weight: 3.0 },
            turn_room: 0.3,
        }
    }

    /// A route to a gate facing away from the robot goes round it and crosses its opening
    /// forward, never its line beside the posts, and never a later gate's opening.
    #[test]
    fn a_route_crosses_each_opening_forward_and_nothing_else() {
        // Gate 0 at x = 5 faces -x (posts listed so that forward is -x): the robot at x = 1
        // must go round to x > 5 and come back through. Gate 1 stands on the direct way.
        let (grid, map) = world(
            r#"(floor: (size: (12.0, 10.0)),
                gates: [
                    (posts: ((5.0, 4.0), (5.0, 6.0)), colour: (0.0, 1.0, 0.0)),
                    (posts: ((3.0, 6.0), (3.0, 4.0)), colour: (0.0, 1.0, 0.0)),
                ],
                robot: (start: Pose(position: (1.0, 5.0), heading_deg: 0.0)))"#,
        );
        assert!((map.gates[0].forward - Vec2::new(-1.0, 0.0)).norm() < 1e-12);
        let ps = passages(&grid, &map.gates, &rules()).unwrap();
        let leg = plan_leg(
            &grid,
            &map.gates,
            &ps[0],
            Vec2::new(1.0, 5.0),
            &Blocks::none(),
            &rules(),
        )
        .unwrap();
        let route = Route::from_legs(0, [leg.as_slice()]);
        let events = crate::mission::check_gates(
            &map.gates,
            &crate::scenario::MissionConfig { miss_margin: 1.5 },
            0,
            route.points(),
        );
        assert!(events.missed.is_none(), "misses: {:?}", route.points());
        assert_eq!(events.passed.len(), 1, "{:?}", route.points());
        assert_eq!(events.passed[0].0, 0);
        assert!(route.length() > 2.0 * 4.0);
        assert_eq!(route.gate_s(0), Some(route.length() - 1.0));
        // A gate whose exit would stand right before a wall gets a shorter exit run.
        let (grid, map) = unchecked(
            r#"(floor: (size: (12.0, 10.0)),
                walls: [(from: (7.4, 1.0), to: (7.4, 9.0))],
                gates: [(posts: ((6.0, 4.0), (6.0, 6.0)), colour: (0.0, 1.0, 0.0))],
                robot: (start: Pose(position: (1.0, 5.0), heading_deg: 0.0)))"#,
        );
        let ps = passages(&grid, &map.gates, &rules()).unwrap();
        // Forward is -x here; the wall's face stands 1.3 m behind the opening, at x = 7.3: an
        // approach of 1.0 or 0.75 m leaves less than 0.34 + 0.3 m to it, 0.5 m enough.
        assert!((ps[0].approach.x - 6.5).abs() < 1e-9, "{:?}", ps[0]);
        assert!((ps[0].exit.x - 5.0).abs() < 1e-9);
        // Closer, no approach fits: the gate is refused.
        let (grid, map) = unchecked(
            r#"(floor: (size: (12.0, 10.0)),
                walls: [(from: (6.9, 1.0), to: (6.9, 9.0))],
                gates: [(posts: ((6.0, 4.0), (6.0, 6.0)), colour: (0.0, 1.0, 0.0))],
                robot: (start: Pose(position: (1.0, 5.0), heading_deg: 0.0)))"#,
        );
        assert_eq!(
            passages(&grid, &map.gates, &rules()),
            Err(PassageError::Blocked {
                gate: 0,
                before: true
            })
        );
    }

    /// Arc lengths, points and projections along a route.
    #[test]
    fn routes_measure_arc_length() {
        let route = Route::from_legs(
            2,
            [
                [
                    Vec2::new(0.0, 0.0),
                    Vec2::new(3.0, 0.0),
                    Vec2::new(3.0, 4.0),
                    Vec2::new(3.0, 5.0),
                ]
                .as_slice(),
                [
                    Vec2::new(3.0, 5.0),
                    Vec2::new(0.0, 5.0),
                    Vec2::new(-1.0, 5.0),
                ]
                .as_slice(),
            ],
        );
        assert_eq!(route.length(), 3.0 + 5.0 + 4.0);
        assert_eq!(
            route.gates(),
            &[GateMark { gate: 2, s: 7.0 }, GateMark { gate: 3, s: 11.0 }]
        );
        assert_eq!(route.point_at(4.0), Vec2::new(3.0, 1.0));
        assert_eq!(route.point_at(-1.0), Vec2::new(0.0, 0.0));
        assert_eq!(route.point_at(99.0), Vec2::new(-1.0, 5.0));
        assert_eq!(route.direction_at(9.0), Vec2::new(-1.0, 0.0));
        let (s, d) = route.project(Vec2::new(2.0, 1.0), 0.0, 12.0);
        assert_eq!((s, d), (2.0, 1.0));
        // Within a window only.
        let (s, d) = route.project(Vec2::new(1.0, 4.0), 0.0, 3.0);
        assert_eq!(s, 1.0);
        assert!((d - 4.0).abs() < 1e-12);
        let (s, _) = route.project(Vec2::new(1.0, 4.0), 0.0, 12.0);
        assert_eq!(s, 10.0);
    }
}
