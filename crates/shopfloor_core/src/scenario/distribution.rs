//! Scenario distributions: a file that describes many worlds, one drawn per episode.
//!
//! A scenario with a `variation` section jitters what the file already holds (obstacle centres,
//! sizes and yaws, obstacles left out with a probability, gate positions and orientations, the
//! start region, the people count); one with a `generator` section builds a whole floor
//! procedurally ([`Generator`](super::Generator)). Either way the world of episode `e` under seed `s` is drawn from
//! the ChaCha stream `layout` of `(s, e)` ([`Scenario::draw_world`]), so it is reproducible from
//! the file, the seed and the episode index alone, and it is checked with the same validation
//! as a hand-written file (routes through every gate with the robot's clearance included). A
//! draw that fails validation is redrawn, up to the distribution's `budget`; a distribution that
//! gives no valid world within it is an error that names the fields and the most common reason.

use std::collections::BTreeMap;

use rand::RngExt;
use serde::{Deserialize, Serialize};

use super::generator::generate;
use super::{Issue, Scenario, Shape, validate};
use crate::rng::{SimRng, derive_rng};

/// The stream the worlds of a distribution are drawn from.
pub const LAYOUT_STREAM: &str = "layout";

/// Jitter and ranges applied to a hand-written world each episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Variation {
    /// How the obstacles vary.
    #[serde(default)]
    pub obstacles: ObstacleJitter,
    /// How the gates vary.
    #[serde(default)]
    pub gates: GateJitter,
    /// The start region (or pose) is shifted by up to this much along x and y, metres
    /// (default 0).
    #[serde(default)]
    pub start_shift_m: f64,
    /// When set, the people count is drawn uniformly from this inclusive range.
    #[serde(default)]
    pub people: Option<(u32, u32)>,
    /// When set, every flow's `people.flows[..].per_minute` is scaled by one factor drawn
    /// uniformly from this range each episode (a quiet or a busy shift), in (0, 100].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flow_rate: Option<(f64, f64)>,
    /// Draws tried before the distribution is declared unsatisfiable (default 50).
    #[serde(default = "default_budget")]
    pub budget: u32,
}

/// How the obstacles of a file vary; every offset is uniform in `[-x, x]`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleJitter {
    /// Centre shift along x and y, metres.
    #[serde(default)]
    pub shift_m: f64,
    /// Relative size change: each extent (or radius) is scaled by `1 + u`, `u` in
    /// `[-resize, resize]`; in `[0, 0.9]`.
    #[serde(default)]
    pub resize: f64,
    /// Yaw change of boxes, degrees.
    #[serde(default)]
    pub yaw_deg: f64,
    /// Probability that each obstacle is left out of a world, in `[0, 1]`.
    #[serde(default)]
    pub drop: f64,
}

/// How the gates of a file vary; every offset is uniform in `[-x, x]`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GateJitter {
    /// Shift of the gate's midpoint along x and y, metres.
    #[serde(default)]
    pub shift_m: f64,
    /// Rotation of the gate about its midpoint, degrees.
    #[serde(default)]
    pub yaw_deg: f64,
}

fn default_budget() -> u32 {
    50
}

/// Why no world could be drawn.
#[derive(Debug, Clone, PartialEq)]
pub struct DrawError {
    /// What to report, first the summary, then the most common reasons.
    pub issues: Vec<Issue>,
}

impl std::fmt::Display for DrawError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (k, issue) in self.issues.iter().enumerate() {
            if k > 0 {
                f.write_str("; ")?;
            }
            write!(f, "{issue}")?;
        }
        Ok(())
    }
}

impl std::error::Error for DrawError {}

/// The section prefixes whose problems a redraw may cure; any other problem is in the fixed
/// part of the file and fails at once.
const DRAWN_SECTIONS: [&str; 8] = [
    "floor",
    "walls",
    "obstacles",
    "gates",
    "robot.start",
    "people",
    "map",
    "generator",
];

fn is_drawn_field(field: &str) -> bool {
    DRAWN_SECTIONS.iter().any(|p| {
        field
            .strip_prefix(p)
            .is_some_and(|rest| rest.is_empty() || rest.starts_with(['.', '[']))
    })
}

impl Scenario {
    /// Whether this scenario describes a distribution of worlds (`variation` or `generator`).
    pub fn is_distribution(&self) -> bool {
        self.variation.is_some() || self.generator.is_some()
    }

    /// The world of episode `episode` under `seed`: for a plain scenario, a copy of itself; for
    /// a distribution, a plain scenario (no `variation`, no `generator`) drawn from the stream
    /// [`LAYOUT_STREAM`] of `(seed, episode)` that passes [`validate`]. The same arguments give
    /// the same world, bit for bit.
    pub fn draw_world(&self, seed: u64, episode: u64) -> Result<Scenario, DrawError> {
        if !self.is_distribution() {
            return Ok(self.clone());
        }
        let mut rng = derive_rng(seed, episode, LAYOUT_STREAM);
        // A mixture's generator is picked once per episode (a plain one draws nothing here).
        let generator = self.generator.as_ref().map(|g| g.pick(&mut rng));
        let budget = generator.map_or_else(|| self.draw_budget(), |g| g.budget);
        // The station count is drawn once: redrawing it with the layout would favour the
        // counts that fit most easily.
        let stations =
            generator.map(|g| rng.random_range(g.stations.0..=g.stations.1.max(g.stations.0)));
        let mut reasons: BTreeMap<String, (u32, Issue)> = BTreeMap::new();
        let mut stations = stations;
        let mut draws = 0;
        loop {
            for _ in 0..budget {
                draws += 1;
                let (world, issues) = match self.draw_candidate(&mut rng, generator, stations) {
                    Ok(world) => {
                        let issues = validate(&world);
                        (world, issues)
                    }
                    Err(issue) => (self.clone(), vec![issue]),
                };
                if issues.is_empty() {
                    return Ok(world);
                }
                if let Some(fixed) = issues.iter().find(|i| !is_drawn_field(&i.field)) {
                    return Err(DrawError {
                        issues: vec![fixed.clone()],
                    });
                }
                for issue in issues {
                    let key = reason_key(&issue);
                    reasons.entry(key).or_insert((0, issue)).0 += 1;
                }
            }
            // A station count whose stations found no room in a whole budget of halls (rare
            // draws of the largest counts on the smallest halls: about one episode in 40,000 of
            // procedural.ron) is drawn again with one station fewer, down to the range's least,
            // so that no episode of a satisfiable distribution is lost.
            match (stations, generator) {
                (Some(n), Some(g))
                    if n > g.stations.0 && reasons.keys().all(|k| k == PLACEMENT_REASON) =>
                {
                    stations = Some(n - 1);
                }
                _ => break,
            }
        }
        let mut common: Vec<(u32, Issue)> = reasons.into_values().collect();
        common.sort_by(|a, b| b.0.cmp(&a.0).then_with(|| a.1.field.cmp(&b.1.field)));
        let section = if self.generator.is_some() {
            "generator"
        } else {
            "variation"
        };
        let mut issues = vec![Issue {
            field: format!("{section}.budget"),
            message: format!(
                "no valid world in {draws} draws (seed {seed}, episode {episode}); the most \
                 common reasons follow: loosen the {section}'s ranges or raise its budget"
            ),
        }];
        issues.extend(common.into_iter().take(3).map(|(n, i)| Issue {
            field: i.field,
            message: format!("{} (in {n} of {draws} draws)", i.message),
        }));
        Err(DrawError { issues })
    }

    fn draw_budget(&self) -> u32 {
        match (&self.generator, &self.variation) {
            (Some(g), _) => g.budget,
            (None, Some(v)) => v.budget,
            (None, None) => 1,
        }
    }

    /// One unchecked draw, from `generator` (the file's, or the one a mixture picked).
    fn draw_candidate(
        &self,
        rng: &mut SimRng,
        generator: Option<&super::Generator>,
        stations: Option<u32>,
    ) -> Result<Scenario, Issue> {
        let mut world = self.clone();
        world.variation = None;
        world.generator = None;
        if let Some(g) = generator {
            generate(g, stations.unwrap_or(g.stations.0), &mut world, rng)?;
        }
        if let Some(v) = &self.variation {
            apply_variation(v, &mut world, rng);
        }
        Ok(world)
    }
}

/// Groups issues that differ only by an index (`gates[2]` and `gates[3]` alike).
/// The reason key of a draw whose stations could not be placed.
const PLACEMENT_REASON: &str = "generator.station_spacing";

fn reason_key(issue: &Issue) -> String {
    let mut key = String::new();
    let mut in_index = false;
    for ch in issue.field.chars() {
        match ch {
            '[' => {
                in_index = true;
                key.push_str("[]");
            }
            ']' => in_index = false,
            _ if in_index => {}
            _ => key.push(ch),
        }
    }
    key
}

fn symmetric(rng: &mut SimRng, half: f64) -> f64 {
    if half > 0.0 {
        rng.random_range(-half..=half)
    } else {
        0.0
    }
}

fn apply_variation(v: &Variation, world: &mut Scenario, rng: &mut SimRng) {
    let o = &v.obstacles;
    let mut kept = Vec::with_capacity(world.obstacles.len());
    for mut obstacle in std::mem::take(&mut world.obstacles) {
        // Every obstacle consumes the same draws whether kept or not, so dropping one never
        // moves another.
        let keep = rng.random::<f64>() >= o.drop;
        let (dx, dy) = (symmetric(rng, o.shift_m), symmetric(rng, o.shift_m));
        let scale = 1.0 + symmetric(rng, o.resize);
        let scale_y = 1.0 + symmetric(rng, o.resize);
        let dyaw = symmetric(rng, o.yaw_deg);
        match &mut obstacle.shape {
            Shape::Box {
                center,
                size,
                yaw_deg,
            } => {
                *center = (center.0 + dx, center.1 + dy);
                *size = (size.0 * scale, size.1 * scale_y);
                *yaw_deg += dyaw;
            }
            Shape::Cylinder { center, radius } => {
                *center = (center.0 + dx, center.1 + dy);
                *radius *= scale;
            }
        }
        if keep {
            kept.push(obstacle);
        }
    }
    world.obstacles = kept;
    let g = &v.gates;
    for gate in &mut world.gates {
        let (dx, dy) = (symmetric(rng, g.shift_m), symmetric(rng, g.shift_m));
        let turn = symmetric(rng, g.yaw_deg).to_radians();
        let (a, b) = gate.posts;
        let mid = ((a.0 + b.0) * 0.5 + dx, (a.1 + b.1) * 0.5 + dy);
        let rotate = |p: (f64, f64)| {
            let (x, y) = (p.0 - (a.0 + b.0) * 0.5, p.1 - (a.1 + b.1) * 0.5);
            let (s, c) = turn.sin_cos();
            (mid.0 + c * x - s * y, mid.1 + s * x + c * y)
        };
        gate.posts = (rotate(a), rotate(b));
    }
    let (dx, dy) = (
        symmetric(rng, v.start_shift_m),
        symmetric(rng, v.start_shift_m),
    );
    match &mut world.robot.start {
        super::Start::Pose { position, .. } => *position = (position.0 + dx, position.1 + dy),
        super::Start::Region { min, max, .. } => {
            *min = (min.0 + dx, min.1 + dy);
            *max = (max.0 + dx, max.1 + dy);
        }
    }
    if let Some((lo, hi)) = v.people {
        world.people.count = rng.random_range(lo..=hi.max(lo));
    }
    if let Some(range) = v.flow_rate {
        let factor = crate::rng::draw_range(rng, range);
        for flow in &mut world.people.flows {
            flow.per_minute *= factor;
        }
    }
}

/// Range checks of a distribution's own numbers (the drawn worlds get the full validation).
pub(super) fn validate_distribution(s: &Scenario, issues: &mut Vec<Issue>) {
    let mut push = |field: &str, message: String| {
        issues.push(Issue {
            field: field.into(),
            message,
        })
    };
    if s.variation.is_some() && s.generator.is_some() {
        push(
            "generator",
            "a scenario has a `variation` or a `generator`, not both: a generated floor is \
             already drawn anew each episode"
                .into(),
        );
    }
    if let Some(v) = &s.variation {
        let mut check = |field: &str, value: f64, lo: f64, hi: f64| {
            if !(value.is_finite() && (lo..=hi).contains(&value)) {
                push(
                    field,
                    format!("{value} is out of range: allowed {lo} to {hi}"),
                );
            }
        };
        check(
            "variation.obstacles.shift_m",
            v.obstacles.shift_m,
            0.0,
            100.0,
        );
        check("variation.obstacles.resize", v.obstacles.resize, 0.0, 0.9);
        check(
            "variation.obstacles.yaw_deg",
            v.obstacles.yaw_deg,
            0.0,
            180.0,
        );
        check("variation.obstacles.drop", v.obstacles.drop, 0.0, 1.0);
        check("variation.gates.shift_m", v.gates.shift_m, 0.0, 100.0);
        check("variation.gates.yaw_deg", v.gates.yaw_deg, 0.0, 180.0);
        check("variation.start_shift_m", v.start_shift_m, 0.0, 100.0);
        check("variation.budget", v.budget as f64, 1.0, 10_000.0);
        if let Some((lo, hi)) = v.flow_rate {
            check("variation.flow_rate.0", lo, 1e-6, 100.0);
            check("variation.flow_rate.1", hi, 1e-6, 100.0);
            if lo > hi {
                push(
                    "variation.flow_rate",
                    format!("({lo}, {hi}) is reversed: write (low, high)"),
                );
            }
        }
        if let Some((lo, hi)) = v.people
            && lo > hi
        {
            issues.push(Issue {
                field: "variation.people".into(),
                message: format!("({lo}, {hi}) is reversed: write (low, high)"),
            });
        }
    }
    if let Some(g) = &s.generator {
        super::generator::validate_generator(g, issues);
        let stations = g.station_range();
        if stations.0 != stations.1 && s.observation.vector.contains(&super::VectorField::NextGate)
        {
            issues.push(Issue {
                field: "observation.vector".into(),
                message: format!(
                    "NextGate has one value per gate and the generator draws {} to {} \
                     stations, so the observation would change size between worlds: use \
                     GatesLeft, GateAhead and GateAfter, which mean the same on every floor",
                    stations.0, stations.1
                ),
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reasons_group_by_field_without_indices() {
        let issue = |f: &str| Issue {
            field: f.into(),
            message: String::new(),
        };
        assert_eq!(reason_key(&issue("gates[3].posts.0")), "gates[].posts.0");
        assert_eq!(reason_key(&issue("robot.start")), "robot.start");
    }

    #[test]
    fn drawn_fields_are_the_geometric_sections() {
        assert!(is_drawn_field("gates[1]"));
        assert!(is_drawn_field("robot.start.min"));
        assert!(is_drawn_field("people"));
        assert!(!is_drawn_field("robot.axle_length"));
        assert!(!is_drawn_field("sensors.camera.fov_deg"));
        assert!(!is_drawn_field("peoplex"));
    }

    #[test]
    fn a_plain_scenario_draws_itself() {
        let s = Scenario::bundled("factory").unwrap();
        assert!(!s.is_distribution());
        assert_eq!(s.draw_world(3, 9).unwrap(), s);
    }

    #[test]
    fn variation_draws_are_reproducible_and_vary() {
        let mut s = Scenario::bundled("factory").unwrap();
        s.variation = Some(Variation {
            obstacles: ObstacleJitter {
                shift_m: 0.3,
                resize: 0.1,
                yaw_deg: 10.0,
                drop: 0.2,
            },
            gates: GateJitter {
                shift_m: 0.2,
                yaw_deg: 5.0,
            },
            start_shift_m: 0.3,
            people: Some((0, 3)),
            flow_rate: None,
            budget: 50,
        });
        let a = s.draw_world(1, 4).unwrap();
        assert_eq!(a, s.draw_world(1, 4).unwrap());
        assert_ne!(a, s.draw_world(1, 5).unwrap());
        assert!(a.variation.is_none() && !a.is_distribution());
        assert!(validate(&a).is_empty());
    }

    #[test]
    fn flow_rates_scale_by_one_drawn_factor_per_world() {
        let mut s = Scenario::bundled("shift_change_flows").unwrap();
        let written: Vec<f64> = s.people.flows.iter().map(|f| f.per_minute).collect();
        let plain = Variation {
            obstacles: ObstacleJitter::default(),
            gates: GateJitter::default(),
            start_shift_m: 0.0,
            people: None,
            flow_rate: None,
            budget: 50,
        };
        s.variation = Some(Variation {
            flow_rate: Some((0.5, 2.0)),
            ..plain.clone()
        });
        let factors: Vec<f64> = (0..20)
            .map(|e| {
                let w = s.draw_world(1, e).unwrap();
                let f = w.people.flows[0].per_minute / written[0];
                assert!((w.people.flows[1].per_minute / written[1] - f).abs() < 1e-12);
                assert!((0.5..=2.0).contains(&f));
                assert!(validate(&w).is_empty());
                f
            })
            .collect();
        assert!(factors.iter().any(|&f| f < 0.9) && factors.iter().any(|&f| f > 1.5));
        s.variation = Some(Variation {
            flow_rate: Some((2.0, 0.5)),
            ..plain
        });
        let mut issues = Vec::new();
        validate_distribution(&s, &mut issues);
        assert!(
            issues.iter().any(|i| i.field == "variation.flow_rate"),
            "{issues:?}"
        );
    }
}
