//! The trajectory plots' episodes: which ones each arm's plot shows (the first
//! `plots.trajectories` of the arm among the results, in plan order) and the robot positions
//! recorded of them.
//!
//! The batch records them while it runs the episodes the first time; only those it did not run
//! now (a resumed run's earlier episodes, a merge's shards) are re-run, by the batch, so the
//! report never runs an episode and draws the same plots however the results came about.

use std::collections::BTreeMap;

use shopfloor_core::episode::EpisodeResult;
use shopfloor_core::floor_map::FloorMap;

use crate::plan::{Plan, Unit};
use crate::results::Row;

/// One plotted episode: the robot's positions after reset and after every step, and whether it
/// succeeded.
#[derive(Debug, Clone, PartialEq)]
pub struct PlottedEpisode {
    /// Robot positions, metres.
    pub points: Vec<(f64, f64)>,
    /// Whether every gate was passed in order.
    pub success: bool,
    /// Seed of the episode (a scenario distribution's plot redraws its world from it).
    pub seed: u64,
    /// Episode index within the seed.
    pub episode: u64,
}

/// The plotted episodes of every arm, by plan position, with what was recorded of them so far.
#[derive(Debug, Clone, Default)]
pub struct TrajectoryPlots {
    /// Per arm, the plotted positions in plan order.
    by_arm: Vec<Vec<usize>>,
    /// The recording of each plotted position, once there is one.
    recorded: BTreeMap<usize, Option<PlottedEpisode>>,
}

impl TrajectoryPlots {
    /// The first `plan.plots.trajectories` episodes of each arm among `positions` (positions in
    /// [`Plan::episodes`], in any order).
    pub fn select(plan: &Plan, positions: impl IntoIterator<Item = usize>) -> Self {
        let episodes = plan.episodes();
        let k = plan.plots.trajectories;
        let mut sorted: Vec<usize> = positions.into_iter().collect();
        sorted.sort_unstable();
        let mut by_arm = vec![Vec::new(); plan.arms.len()];
        let mut recorded = BTreeMap::new();
        for pos in sorted {
            let chosen: &mut Vec<usize> = &mut by_arm[episodes[pos].arm];
            if chosen.len() < k {
                chosen.push(pos);
                recorded.insert(pos, None);
            }
        }
        Self { by_arm, recorded }
    }

    /// The plotted episodes among `rows` (rows not in the plan are ignored).
    pub fn select_rows(plan: &Plan, rows: &[Row]) -> Self {
        let positions = rows.iter().filter_map(|r| {
            let arm = plan.arm_index(&r.key.arm)?;
            plan.position(arm, r.key.seed, r.key.episode)
        });
        Self::select(plan, positions)
    }

    /// Whether `unit` holds a plotted episode (so its trajectories must be recorded).
    pub fn wants(&self, unit: &Unit) -> bool {
        self.recorded
            .range(unit.start..unit.start + unit.len)
            .next()
            .is_some()
    }

    /// Whether `unit` holds a plotted episode with no recording yet.
    pub fn lacks(&self, unit: &Unit) -> bool {
        self.recorded
            .range(unit.start..unit.start + unit.len)
            .any(|(_, r)| r.is_none())
    }

    /// Keeps the trajectory of the episode at `position` if it is plotted (`result` must have
    /// been run with trajectories on).
    pub fn record(&mut self, position: usize, result: &EpisodeResult) {
        if let Some(slot) = self.recorded.get_mut(&position) {
            *slot = Some(PlottedEpisode {
                points: result.trajectory.clone().unwrap_or_default(),
                success: result.success(),
                seed: result.seed,
                episode: result.episode,
            });
        }
    }

    /// Plotted positions with no recording yet, in plan order.
    pub fn missing(&self) -> Vec<usize> {
        self.recorded
            .iter()
            .filter(|(_, r)| r.is_none())
            .map(|(&p, _)| p)
            .collect()
    }

    /// The recorded episodes of arm `arm`'s plot, in plan order.
    pub fn arm(&self, arm: usize) -> Vec<&PlottedEpisode> {
        self.by_arm
            .get(arm)
            .into_iter()
            .flatten()
            .filter_map(|p| self.recorded[p].as_ref())
            .collect()
    }
}

/// What the report's plots are drawn from: each arm's floor map and the plotted episodes.
pub struct PlotData<'a> {
    /// Floor maps, one per plan arm.
    pub maps: Vec<&'a FloorMap>,
    /// Scenarios, one per plan arm: a distribution's episodes are drawn each on its own world.
    pub scenarios: Vec<&'a shopfloor_core::scenario::Scenario>,
    /// The plotted episodes.
    pub trajectories: TrajectoryPlots,
}
