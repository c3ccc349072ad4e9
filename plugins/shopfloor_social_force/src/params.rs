//! The model's parameters: read from the scenario's `people.params` map, with published
//! defaults, units and sources listed once in [`PARAMS`] (the docs table and the error message
//! that lists the known names both come from it).

use shopfloor_core::scenario::PeopleConfig;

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
    /// Where the default comes from.
    pub source: &'static str,
}

/// Every parameter, in the order of [`SocialForceParams`]' fields.
pub const PARAMS: &[ParamSpec] = &[
    ParamSpec {
        name: "tau",
        unit: "s",
        default: 0.5,
        meaning: "relaxation time: how fast a person returns to the desired velocity",
        source: "Helbing & Molnar 1995 (tau = 0.5 s)",
    },
    ParamSpec {
        name: "a",
        unit: "m^2/s^2",
        default: 2.1,
        meaning: "strength V0 of the repulsive potential between people (force a/b = 7 m/s^2 at b = 0)",
        source: "Helbing & Molnar 1995 (V0 = 2.1 m^2/s^2)",
    },
    ParamSpec {
        name: "b",
        unit: "m",
        default: 0.3,
        meaning: "range sigma of the repulsive potential between people",
        source: "Helbing & Molnar 1995 (sigma = 0.3 m)",
    },
    ParamSpec {
        name: "step_time",
        unit: "s",
        default: 2.0,
        meaning: "how far ahead another person's potential reaches: its equipotentials are ellipses stretched by the step v * step_time",
        source: "Helbing & Molnar 1995 (Delta t = 2 s)",
    },
    ParamSpec {
        name: "a_wall",
        unit: "m^2/s^2",
        default: 10.0,
        meaning: "strength U0 of the repulsive potential of walls, obstacles, posts and the floor's edge",
        source: "Helbing & Molnar 1995 (U0 = 10 m^2/s^2)",
    },
    ParamSpec {
        name: "b_wall",
        unit: "m",
        default: 0.2,
        meaning: "range R of the repulsive potential of walls and obstacles",
        source: "Helbing & Molnar 1995 (R = 0.2 m)",
    },
    ParamSpec {
        name: "lambda",
        unit: "1",
        default: 0.5,
        meaning: "anisotropy: weight of a person straight behind (1 = isotropic)",
        source: "Helbing & Molnar 1995 (c = 0.5 out of sight), in the cosine form of Helbing & Johansson 2009",
    },
    ParamSpec {
        name: "max_speed_factor",
        unit: "1",
        default: 1.3,
        meaning: "speed limit as a multiple of the desired speed",
        source: "Helbing & Molnar 1995 (v_max = 1.3 v0)",
    },
    ParamSpec {
        name: "cutoff",
        unit: "m",
        default: 2.0,
        meaning: "distance (b for people, centre distance for solids) beyond which nothing exerts a force: below 1e-2 m/s^2 with the defaults; sets the neighbour grid's cell",
        source: "numerical choice",
    },
    ParamSpec {
        name: "side_bias",
        unit: "1",
        default: 0.3,
        meaning: "share of the repulsion from a person ahead turned into a sidestep to the right, so exactly head-on encounters resolve",
        source: "extension (right-side preference observed by Moussaid et al. 2009); 0 gives the original model",
    },
    ParamSpec {
        name: "robot_avoidance",
        unit: "1",
        default: 0.0,
        meaning: "weight of the robot as a repelling body (0: people ignore the robot and may walk into it, the paper's setting; 1: like a person)",
        source: "paper setting",
    },
    ParamSpec {
        name: "give_way_m",
        unit: "m",
        default: 0.0,
        meaning: "surface gap below which a person who sees the robot ahead stands still (and re-plans after replan_after_s), as in random_walk; 0: never",
        source: "extension (people on a shop floor let a robot pass); 0 is the paper's setting",
    },
    ParamSpec {
        name: "give_way_fov_deg",
        unit: "deg",
        default: 120.0,
        meaning: "field of view, centred on the walking direction, in which a person sees the robot for give_way_m",
        source: "numerical choice",
    },
    ParamSpec {
        name: "replan_after_s",
        unit: "s",
        default: 2.0,
        meaning: "time without 0.1 m of progress toward the next waypoint after which a person picks a new goal",
        source: "numerical choice",
    },
    ParamSpec {
        name: "waypoint_radius",
        unit: "m",
        default: 0.3,
        meaning: "distance at which a waypoint (or the goal) counts as reached",
        source: "numerical choice",
    },
];

/// The social-force parameters (see [`PARAMS`] for units, defaults and sources).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SocialForceParams {
    /// Relaxation time, s.
    pub tau: f64,
    /// Person potential strength V0, m^2/s^2.
    pub a: f64,
    /// Person potential range sigma, m.
    pub b: f64,
    /// Step time of the elliptical potential, s.
    pub step_time: f64,
    /// Wall potential strength U0, m^2/s^2.
    pub a_wall: f64,
    /// Wall potential range R, m.
    pub b_wall: f64,
    /// Anisotropy: weight of interactions from straight behind.
    pub lambda: f64,
    /// Speed limit over desired speed.
    pub max_speed_factor: f64,
    /// Interaction cutoff (gap), m.
    pub cutoff: f64,
    /// Sidestep share of the frontal repulsion.
    pub side_bias: f64,
    /// Weight of the robot as a repelling body.
    pub robot_avoidance: f64,
    /// Gap at which a person who sees the robot ahead stands still, m (0: never).
    pub give_way_m: f64,
    /// Field of view for `give_way_m`, degrees.
    pub give_way_fov_deg: f64,
    /// Seconds without progress before re-planning.
    pub replan_after_s: f64,
    /// Waypoint arrival distance, m.
    pub waypoint_radius: f64,
}

impl Default for SocialForceParams {
    fn default() -> Self {
        let d = |name: &str| {
            PARAMS
                .iter()
                .find(|p| p.name == name)
                .map(|p| p.default)
                .expect("every field has a spec")
        };
        Self {
            tau: d("tau"),
            a: d("a"),
            b: d("b"),
            step_time: d("step_time"),
            a_wall: d("a_wall"),
            b_wall: d("b_wall"),
            lambda: d("lambda"),
            max_speed_factor: d("max_speed_factor"),
            cutoff: d("cutoff"),
            side_bias: d("side_bias"),
            robot_avoidance: d("robot_avoidance"),
            give_way_m: d("give_way_m"),
            give_way_fov_deg: d("give_way_fov_deg"),
            replan_after_s: d("replan_after_s"),
            waypoint_radius: d("waypoint_radius"),
        }
    }
}

impl SocialForceParams {
    /// Reads `people.params` over the published defaults; the first unknown name (in name
    /// order) or out-of-range value is an error.
    pub fn from_config(cfg: &PeopleConfig) -> Result<Self, ParamError> {
        Self::default().with_config(cfg)
    }

    /// Reads `people.params` over these values, checked like [`Self::from_config`].
    pub fn with_config(&self, cfg: &PeopleConfig) -> Result<Self, ParamError> {
        self.check()?;
        let known = PARAMS.iter().map(|p| p.name).collect::<Vec<_>>();
        shopfloor_core::people::kit::reject_unknown(cfg, crate::MODEL_NAME, &known)?;
        let get = |name: &str, fallback: f64| cfg.params.get(name).copied().unwrap_or(fallback);
        let d = *self;
        let p = Self {
            tau: get("tau", d.tau),
            a: get("a", d.a),
            b: get("b", d.b),
            step_time: get("step_time", d.step_time),
            a_wall: get("a_wall", d.a_wall),
            b_wall: get("b_wall", d.b_wall),
            lambda: get("lambda", d.lambda),
            max_speed_factor: get("max_speed_factor", d.max_speed_factor),
            cutoff: get("cutoff", d.cutoff),
            side_bias: get("side_bias", d.side_bias),
            robot_avoidance: get("robot_avoidance", d.robot_avoidance),
            give_way_m: get("give_way_m", d.give_way_m),
            give_way_fov_deg: get("give_way_fov_deg", d.give_way_fov_deg),
            replan_after_s: get("replan_after_s", d.replan_after_s),
            waypoint_radius: get("waypoint_radius", d.waypoint_radius),
        };
        p.check()?;
        Ok(p)
    }

    fn check(&self) -> Result<(), ParamError> {
        let positive = "must be above 0";
        let non_negative = "must be 0 or more";
        let rules: [(&'static str, f64, bool, &'static str); 15] = [
            ("tau", self.tau, self.tau > 0.0, positive),
            ("a", self.a, self.a >= 0.0, non_negative),
            ("b", self.b, self.b > 0.0, positive),
            (
                "step_time",
                self.step_time,
                self.step_time >= 0.0,
                non_negative,
            ),
            ("a_wall", self.a_wall, self.a_wall >= 0.0, non_negative),
            ("b_wall", self.b_wall, self.b_wall > 0.0, positive),
            (
                "lambda",
                self.lambda,
                (0.0..=1.0).contains(&self.lambda),
                "allowed [0, 1]",
            ),
            (
                "max_speed_factor",
                self.max_speed_factor,
                self.max_speed_factor >= 1.0,
                "must be 1 or more (the desired speed must be reachable)",
            ),
            (
                "cutoff",
                self.cutoff,
                self.cutoff > 0.0 && self.cutoff <= 50.0,
                "allowed (0, 50] metres",
            ),
            (
                "side_bias",
                self.side_bias,
                self.side_bias >= 0.0,
                non_negative,
            ),
            (
                "robot_avoidance",
                self.robot_avoidance,
                self.robot_avoidance >= 0.0,
                non_negative,
            ),
            (
                "give_way_m",
                self.give_way_m,
                self.give_way_m >= 0.0 && self.give_way_m.is_finite(),
                non_negative,
            ),
            (
                "give_way_fov_deg",
                self.give_way_fov_deg,
                self.give_way_fov_deg > 0.0 && self.give_way_fov_deg <= 360.0,
                "allowed (0, 360] degrees",
            ),
            (
                "replan_after_s",
                self.replan_after_s,
                self.replan_after_s > 0.0,
                positive,
            ),
            (
                "waypoint_radius",
                self.waypoint_radius,
                self.waypoint_radius > 0.0,
                positive,
            ),
        ];
        match rules.into_iter().find(|r| !r.2) {
            Some((name, value, _, allowed)) => Err(ParamError::OutOfRange {
                name,
                value,
                allowed,
            }),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg(params: &[(&str, f64)]) -> PeopleConfig {
        PeopleConfig {
            count: 1,
            model: "social_force".into(),
            params: params.iter().map(|(k, v)| (k.to_string(), *v)).collect(),
            ..Default::default()
        }
    }

    #[test]
    fn defaults_and_overrides() {
        let p = SocialForceParams::from_config(&cfg(&[])).unwrap();
        assert_eq!(p, SocialForceParams::default());
        assert_eq!((p.tau, p.a, p.b, p.robot_avoidance), (0.5, 2.1, 0.3, 0.0));
        let p =
            SocialForceParams::from_config(&cfg(&[("robot_avoidance", 1.0), ("b", 0.5)])).unwrap();
        assert_eq!((p.robot_avoidance, p.b, p.a), (1.0, 0.5, 2.1));
        assert_eq!((p.give_way_m, p.give_way_fov_deg), (0.0, 120.0));
        let p = SocialForceParams::from_config(&cfg(&[("give_way_m", 0.5)])).unwrap();
        assert_eq!(p.give_way_m, 0.5);
        assert!(SocialForceParams::from_config(&cfg(&[("give_way_fov_deg", 0.0)])).is_err());
        assert_eq!(PARAMS.len(), 15, "one spec per field");
    }

    #[test]
    fn unknown_and_out_of_range_names_the_field() {
        let e = SocialForceParams::from_config(&cfg(&[("tua", 0.5)])).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.starts_with("people.params.tua: unknown parameter"),
            "{msg}"
        );
        assert!(msg.contains("tau, a, b, step_time, a_wall"), "{msg}");
        let e = SocialForceParams::from_config(&cfg(&[("tau", 0.0)])).unwrap_err();
        assert_eq!(
            e.to_string(),
            "people.params.tau: 0 is out of range: must be above 0"
        );
        let e = SocialForceParams::from_config(&cfg(&[("lambda", 1.5)])).unwrap_err();
        assert!(
            e.to_string().starts_with("people.params.lambda: 1.5"),
            "{e}"
        );
    }
}
