//! The model's parameters: read from the scenario's `people.params` map, with defaults, units
//! and sources listed once in [`PARAMS`] (the docs table and the error message that lists the
//! known names both come from it).

use shopfloor_core::scenario::PeopleConfig;
use shopfloor_crowd::orca::OrcaParams;

/// A parameter that is unknown or out of range (the walker kit's, shared by every model).
pub use shopfloor_core::people::kit::ParamError;

/// One parameter of the model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParamSpec {
    /// Name under `people.params`.
    pub name: &'static str,
    /// Unit.
    pub unit: &'static str,
    /// Default value.
    pub default: f64,
    /// What it does.
    pub meaning: &'static str,
}

/// Every parameter, in the order of [`OrcaModelParams`]' fields.
pub const PARAMS: &[ParamSpec] = &[
    ParamSpec {
        name: "neighbor_dist",
        unit: "m",
        default: 10.0,
        meaning: "people closer than this (centre to centre) are neighbours",
    },
    ParamSpec {
        name: "max_neighbors",
        unit: "count",
        default: 10.0,
        meaning: "at most this many neighbours, the nearest, shape a person's velocity",
    },
    ParamSpec {
        name: "time_horizon",
        unit: "s",
        default: 5.0,
        meaning: "velocities are chosen to be collision-free with other people for this long",
    },
    ParamSpec {
        name: "time_horizon_obst",
        unit: "s",
        default: 5.0,
        meaning: "velocities are chosen to be collision-free with walls, obstacles and posts for this long",
    },
    ParamSpec {
        name: "robot_visible",
        unit: "0/1",
        default: 0.0,
        meaning: "1: people avoid the robot, an agent moving at its current velocity that does not reciprocate; 0: they ignore it",
    },
    ParamSpec {
        name: "give_way_m",
        unit: "m",
        default: 0.0,
        meaning: "surface gap below which a person who sees the robot ahead stands still (as in random_walk); 0: never",
    },
    ParamSpec {
        name: "give_way_fov_deg",
        unit: "deg",
        default: 120.0,
        meaning: "field of view, centred on the walking direction, for give_way_m",
    },
    ParamSpec {
        name: "replan_after_s",
        unit: "s",
        default: 2.0,
        meaning: "time without 0.1 m of progress toward the next waypoint after which a person picks a new goal",
    },
    ParamSpec {
        name: "waypoint_radius",
        unit: "m",
        default: 0.3,
        meaning: "distance at which a waypoint (or the goal) counts as reached",
    },
];

/// The `orca` model's parameters (see [`PARAMS`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrcaModelParams {
    /// The algorithm's own parameters.
    pub orca: OrcaParams,
    /// Whether people avoid the robot.
    pub robot_visible: bool,
    /// Gap at which a person who sees the robot ahead stands still, m (0: never).
    pub give_way_m: f64,
    /// Field of view for `give_way_m`, degrees.
    pub give_way_fov_deg: f64,
    /// Seconds without progress before re-planning.
    pub replan_after_s: f64,
    /// Waypoint arrival distance, m.
    pub waypoint_radius: f64,
}

fn default_of(name: &str) -> f64 {
    PARAMS
        .iter()
        .find(|p| p.name == name)
        .map(|p| p.default)
        .expect("every field has a spec")
}

impl Default for OrcaModelParams {
    fn default() -> Self {
        let cfg = PeopleConfig::default();
        Self::read(&cfg, &default_of)
    }
}

impl OrcaModelParams {
    fn read(cfg: &PeopleConfig, fallback: &dyn Fn(&str) -> f64) -> Self {
        let get = |name: &str| {
            cfg.params
                .get(name)
                .copied()
                .unwrap_or_else(|| fallback(name))
        };
        Self {
            orca: OrcaParams {
                neighbor_dist: get("neighbor_dist"),
                max_neighbors: get("max_neighbors").max(0.0) as usize,
                time_horizon: get("time_horizon"),
                time_horizon_obst: get("time_horizon_obst"),
            },
            robot_visible: get("robot_visible") == 1.0,
            give_way_m: get("give_way_m"),
            give_way_fov_deg: get("give_way_fov_deg"),
            replan_after_s: get("replan_after_s"),
            waypoint_radius: get("waypoint_radius"),
        }
    }

    /// Reads `people.params` over the defaults of [`PARAMS`]; the first unknown name (in name
    /// order) or out-of-range value (in [`PARAMS`] order) is an error.
    pub fn from_config(cfg: &PeopleConfig) -> Result<Self, ParamError> {
        let known = PARAMS.iter().map(|p| p.name).collect::<Vec<_>>();
        shopfloor_core::people::kit::reject_unknown(cfg, crate::MODEL_NAME, &known)?;
        let get = |name: &str| cfg.params.get(name).copied().unwrap_or(default_of(name));
        let whole = |v: f64| v.fract() == 0.0;
        let rules: [(&'static str, bool, &'static str); 9] = [
            (
                "neighbor_dist",
                get("neighbor_dist") > 0.0 && get("neighbor_dist") <= 100.0,
                "allowed (0, 100] metres",
            ),
            (
                "max_neighbors",
                (0.0..=1000.0).contains(&get("max_neighbors")) && whole(get("max_neighbors")),
                "allowed a whole number in [0, 1000]",
            ),
            (
                "time_horizon",
                get("time_horizon") > 0.0 && get("time_horizon") <= 100.0,
                "allowed (0, 100] seconds",
            ),
            (
                "time_horizon_obst",
                get("time_horizon_obst") > 0.0 && get("time_horizon_obst") <= 100.0,
                "allowed (0, 100] seconds",
            ),
            (
                "robot_visible",
                get("robot_visible") == 0.0 || get("robot_visible") == 1.0,
                "allowed 0 (people ignore the robot) or 1 (they avoid it)",
            ),
            (
                "give_way_m",
                get("give_way_m") >= 0.0 && get("give_way_m").is_finite(),
                "must be 0 (blind walkers) or more metres",
            ),
            (
                "give_way_fov_deg",
                get("give_way_fov_deg") > 0.0 && get("give_way_fov_deg") <= 360.0,
                "allowed (0, 360] degrees",
            ),
            (
                "replan_after_s",
                get("replan_after_s") > 0.0,
                "must be above 0 seconds",
            ),
            (
                "waypoint_radius",
                get("waypoint_radius") > 0.0,
                "must be above 0 metres",
            ),
        ];
        if let Some((name, _, allowed)) = rules.into_iter().find(|r| !r.1) {
            return Err(ParamError::OutOfRange {
                name,
                value: get(name),
                allowed,
            });
        }
        Ok(Self::read(cfg, &default_of))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg(params: &[(&str, f64)]) -> PeopleConfig {
        PeopleConfig {
            count: 1,
            model: "orca".into(),
            params: params.iter().map(|(k, v)| (k.to_string(), *v)).collect(),
            ..Default::default()
        }
    }

    #[test]
    fn defaults_and_overrides() {
        let p = OrcaModelParams::from_config(&cfg(&[])).unwrap();
        assert_eq!(p, OrcaModelParams::default());
        assert_eq!(p.orca, OrcaParams::default());
        assert!(!p.robot_visible);
        let p =
            OrcaModelParams::from_config(&cfg(&[("robot_visible", 1.0), ("max_neighbors", 4.0)]))
                .unwrap();
        assert!(p.robot_visible);
        assert_eq!(p.orca.max_neighbors, 4);
        assert_eq!(PARAMS.len(), 9, "one spec per field");
    }

    #[test]
    fn unknown_and_out_of_range_names_the_field() {
        let e = OrcaModelParams::from_config(&cfg(&[("tau", 0.5)])).unwrap_err();
        assert_eq!(
            e.to_string(),
            "people.params.tau: unknown parameter of pedestrian model `orca` (known: \
             neighbor_dist, max_neighbors, time_horizon, time_horizon_obst, robot_visible, \
             give_way_m, give_way_fov_deg, replan_after_s, waypoint_radius)"
        );
        let e = OrcaModelParams::from_config(&cfg(&[("time_horizon", 0.0)])).unwrap_err();
        assert_eq!(
            e.to_string(),
            "people.params.time_horizon: 0 is out of range: allowed (0, 100] seconds"
        );
        let e = OrcaModelParams::from_config(&cfg(&[("max_neighbors", 2.5)])).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("people.params.max_neighbors: 2.5"),
            "{e}"
        );
        let e = OrcaModelParams::from_config(&cfg(&[("robot_visible", 0.5)])).unwrap_err();
        assert!(
            e.to_string()
                .contains("allowed 0 (people ignore the robot)"),
            "{e}"
        );
    }
}
