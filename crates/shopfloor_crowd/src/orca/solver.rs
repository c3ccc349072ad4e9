//! One ORCA step for a set of agents: for each responsive agent, the obstacle half-planes of
//! the static obstacles within `time_horizon_obst * max_speed + radius` (nearest first), the
//! agent half-planes of at most `max_neighbors` other agents within `neighbor_dist` (nearest
//! first, ties by index), then the linear programs. Every agent's new velocity is computed
//! from the positions and velocities at the start of the step, so the result does not depend
//! on the order agents are visited in, and neighbour lists are sorted by a total order, so
//! the same inputs give bit-identical outputs.

use super::lines::{Me, agent_line, obstacle_lines};
use super::lp::{Line, solve};
use super::obstacles::{Near, Obstacles};
use shopfloor_core::geometry::Vec2;
use shopfloor_core::neighbour_grid::NeighbourGrid;

/// The algorithm's parameters (RVO2's agent defaults, in metres and seconds).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrcaParams {
    /// Only agents closer than this (centre to centre) are neighbours, metres.
    pub neighbor_dist: f64,
    /// At most this many neighbours (the nearest) are considered.
    pub max_neighbors: usize,
    /// Horizon of the agent half-planes: velocities safe for this long, seconds.
    pub time_horizon: f64,
    /// Horizon of the obstacle half-planes, seconds.
    pub time_horizon_obst: f64,
}

impl Default for OrcaParams {
    /// The values CrowdNav (Chen et al. 2019) runs RVO2 with for people and robots:
    /// 10 m, 10 neighbours, 5 s, 5 s.
    fn default() -> Self {
        Self {
            neighbor_dist: 10.0,
            max_neighbors: 10,
            time_horizon: 5.0,
            time_horizon_obst: 5.0,
        }
    }
}

/// One agent as ORCA sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Agent {
    /// Position, metres.
    pub position: Vec2,
    /// Current velocity, m/s.
    pub velocity: Vec2,
    /// Preferred velocity (toward its goal), m/s.
    pub preferred: Vec2,
    /// Body radius, metres.
    pub radius: f64,
    /// Speed limit, m/s.
    pub max_speed: f64,
    /// Whether it avoids the others. A non-responsive agent keeps its velocity, and everyone
    /// else takes the whole avoidance on themselves (instead of half).
    pub responsive: bool,
}

/// The solver with its buffers (reused from call to call).
#[derive(Debug, Clone, Default)]
pub struct OrcaSolver {
    /// Parameters.
    pub params: OrcaParams,
    grid: NeighbourGrid,
    positions: Vec<Vec2>,
    candidates: Vec<(f64, usize)>,
    near: Vec<(f64, Near)>,
    lines: Vec<Line>,
    scratch: Vec<Line>,
}

impl OrcaSolver {
    /// A solver with these parameters.
    pub fn new(params: OrcaParams) -> Self {
        Self {
            params,
            ..Self::default()
        }
    }

    /// The new velocity of every agent after one step of `dt` seconds (written to `out`, in
    /// the agents' order); non-responsive agents keep their velocity. Neighbours are found
    /// through a uniform grid, so the cost grows with the neighbours, not with the crowd.
    pub fn step(&mut self, agents: &[Agent], obstacles: &Obstacles, dt: f64, out: &mut Vec<Vec2>) {
        out.clear();
        self.positions.clear();
        self.positions.extend(agents.iter().map(|a| a.position));
        let mut grid = std::mem::take(&mut self.grid);
        grid.fit(&self.positions, self.params.neighbor_dist);
        for (i, a) in agents.iter().enumerate() {
            if !a.responsive {
                out.push(a.velocity);
                continue;
            }
            self.candidates.clear();
            let range_sq = self.params.neighbor_dist * self.params.neighbor_dist;
            grid.for_each_near(a.position, |j| {
                let d = (agents[j].position - a.position).norm_squared();
                if j != i && d < range_sq {
                    self.candidates.push((d, j));
                }
            });
            out.push(self.solve_agent(i, agents, obstacles, dt));
        }
        self.grid = grid;
    }

    /// The new velocity of agent `i` alone (all others by a linear scan): the same value
    /// [`Self::step`] gives it.
    pub fn velocity_of(
        &mut self,
        i: usize,
        agents: &[Agent],
        obstacles: &Obstacles,
        dt: f64,
    ) -> Vec2 {
        let a = agents[i];
        if !a.responsive {
            return a.velocity;
        }
        let range_sq = self.params.neighbor_dist * self.params.neighbor_dist;
        self.candidates.clear();
        for (j, b) in agents.iter().enumerate() {
            let d = (b.position - a.position).norm_squared();
            if j != i && d < range_sq {
                self.candidates.push((d, j));
            }
        }
        self.solve_agent(i, agents, obstacles, dt)
    }

    /// Half-planes and linear programs for agent `i`, with its neighbour candidates in
    /// `self.candidates`.
    fn solve_agent(&mut self, i: usize, agents: &[Agent], obstacles: &Obstacles, dt: f64) -> Vec2 {
        let a = agents[i];
        let p = self.params;
        let me = Me {
            position: a.position,
            velocity: a.velocity,
            radius: a.radius,
        };
        self.lines.clear();
        self.near.clear();
        let reach = p.time_horizon_obst * a.max_speed + a.radius;
        obstacles.near(a.position, reach, &mut self.near);
        self.near
            .sort_unstable_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
        obstacle_lines(
            &me,
            obstacles,
            &self.near,
            p.time_horizon_obst,
            dt,
            &mut self.lines,
        );
        let obstacle_count = self.lines.len();
        let order = |x: &(f64, usize), y: &(f64, usize)| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1));
        if self.candidates.len() > p.max_neighbors {
            if p.max_neighbors == 0 {
                self.candidates.clear();
            } else {
                self.candidates
                    .select_nth_unstable_by(p.max_neighbors - 1, order);
                self.candidates.truncate(p.max_neighbors);
            }
        }
        self.candidates.sort_unstable_by(order);
        for &(_, j) in &self.candidates {
            let b = &agents[j];
            let share = if b.responsive { 0.5 } else { 1.0 };
            self.lines.push(agent_line(
                &me,
                b.position,
                b.velocity,
                b.radius,
                share,
                p.time_horizon,
                dt,
            ));
        }
        solve(
            &self.lines,
            obstacle_count,
            a.max_speed,
            a.preferred,
            &mut self.scratch,
        )
    }
}
