//! The procedural floor generator: a factory-like hall drawn anew for every episode.
//!
//! A draw picks the hall's size, a start region, the stations one after another (each at least
//! `station_spacing` from the start and from every other station, within `bend_deg` of the
//! previous station's forward axis, its opening turned at most `turn_deg` from the direction it
//! is approached from, its colour from the `palette`, repeats allowed), then machines at `obstacle_density` per square metre and interior wall segments
//! (aisles), none of them inside a keep-out around the start and each station's approach. The
//! drawn world then goes through the scenario validation (routes through every gate in order
//! with the robot's clearance) and is redrawn when it fails ([`super::distribution`]).

pub(crate) mod warehouse;

use rand::RngExt;
use serde::{Deserialize, Serialize};

use super::{Gate, Issue, Obstacle, Rgb, Scenario, Shape, Start, Wall};
use crate::geometry::Vec2;
use crate::rng::SimRng;
use warehouse::{Warehouse, validate_warehouse};

/// A procedural hall (the `generator` section of a scenario file). The file's `floor` keeps its
/// colour and perimeter; its size, walls, obstacles, gates and the robot's start are drawn.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Generator {
    /// Hall width (x) and depth (y) ranges, metres (default (14, 24) and (10, 16)).
    #[serde(default = "default_hall")]
    pub hall: ((f64, f64), (f64, f64)),
    /// Number of stations, inclusive range (default 2 to 6).
    #[serde(default = "default_stations")]
    pub stations: (u32, u32),
    /// Distance between a station's post centres, metres (default 1.5 to 1.8).
    #[serde(default = "default_gate_width")]
    pub gate_width: (f64, f64),
    /// Post colours, drawn with repeats (default the paper's green, white and black).
    #[serde(default = "default_palette")]
    pub palette: Vec<Rgb>,
    /// Least distance between two stations' midpoints, and between a station and the start,
    /// metres (default 3.5).
    #[serde(default = "default_spacing")]
    pub station_spacing: f64,
    /// A station's forward axis is within this angle of the direction from the previous
    /// station (or the start), degrees (default 60).
    #[serde(default = "default_turn")]
    pub turn_deg: f64,
    /// Each station after the first lies within this angle of the previous station's forward
    /// axis, seen from that station, so the route runs on through a gate rather than doubling
    /// back past its posts, degrees (default 90).
    #[serde(default = "default_bend")]
    pub bend_deg: f64,
    /// Machines per square metre of hall (default 0.03).
    #[serde(default = "default_density")]
    pub obstacle_density: f64,
    /// Footprint extent range of a machine, metres (default 0.5 to 2.4).
    #[serde(default = "default_obstacle_size")]
    pub obstacle_size: (f64, f64),
    /// Height range of a machine, metres (default 0.4 to 2.4).
    #[serde(default = "default_obstacle_height")]
    pub obstacle_height: (f64, f64),
    /// Interior wall segments (aisles), inclusive count range (default 0 to 2).
    #[serde(default = "default_walls")]
    pub walls: (u32, u32),
    /// Length range of an interior wall, metres (default 3 to 7).
    #[serde(default = "default_wall_length")]
    pub wall_length: (f64, f64),
    /// Draws tried before the distribution is declared unsatisfiable (default 100).
    #[serde(default = "default_budget")]
    pub budget: u32,
    /// Draw a warehouse (rack rows, aisles, cross aisles, an open area) instead of a hall;
    /// left out of the RON when absent ([`Warehouse`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub warehouse: Option<Warehouse>,
    /// A mixture: each episode draws one of these generators by weight (from the `layout`
    /// stream), then its world; the other fields of a generator with a mix are unused and must
    /// be left out. Left out of the RON when empty.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub mix: Vec<Mixed>,
}

/// One generator of a mixture and its weight.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mixed {
    /// Relative weight (positive).
    pub weight: f64,
    /// The generator.
    pub generator: Generator,
}

impl Generator {
    /// The generator an episode draws from: this one, or for a mixture one of its generators
    /// picked by weight from `rng` (a plain generator draws nothing from it).
    pub fn pick(&self, rng: &mut SimRng) -> &Generator {
        if self.mix.is_empty() {
            return self;
        }
        let total: f64 = self.mix.iter().map(|m| m.weight).sum();
        let mut x = rng.random::<f64>() * total;
        for m in &self.mix {
            if x < m.weight {
                return &m.generator;
            }
            x -= m.weight;
        }
        &self.mix[self.mix.len() - 1].generator
    }

    /// The least and most stations any world of this generator has.
    pub fn station_range(&self) -> (u32, u32) {
        if self.mix.is_empty() {
            return self.stations;
        }
        self.mix
            .iter()
            .map(|m| m.generator.station_range())
            .fold((u32::MAX, 0), |(lo, hi), (a, b)| (lo.min(a), hi.max(b)))
    }
}

fn default_hall() -> ((f64, f64), (f64, f64)) {
    ((14.0, 24.0), (10.0, 16.0))
}
fn default_stations() -> (u32, u32) {
    (2, 6)
}
fn default_gate_width() -> (f64, f64) {
    (1.5, 1.8)
}
fn default_palette() -> Vec<Rgb> {
    vec![
        Rgb(0.1, 0.75, 0.2),
        Rgb(0.95, 0.95, 0.95),
        Rgb(0.05, 0.05, 0.05),
    ]
}
fn default_spacing() -> f64 {
    3.5
}
fn default_turn() -> f64 {
    60.0
}
fn default_bend() -> f64 {
    90.0
}
fn default_density() -> f64 {
    0.03
}
fn default_obstacle_size() -> (f64, f64) {
    (0.5, 2.4)
}
fn default_obstacle_height() -> (f64, f64) {
    (0.4, 2.4)
}
fn default_walls() -> (u32, u32) {
    (0, 2)
}
fn default_wall_length() -> (f64, f64) {
    (3.0, 7.0)
}
fn default_budget() -> u32 {
    100
}

impl Default for Generator {
    fn default() -> Self {
        Self {
            hall: default_hall(),
            stations: default_stations(),
            gate_width: default_gate_width(),
            palette: default_palette(),
            station_spacing: default_spacing(),
            turn_deg: default_turn(),
            bend_deg: default_bend(),
            obstacle_density: default_density(),
            obstacle_size: default_obstacle_size(),
            obstacle_height: default_obstacle_height(),
            walls: default_walls(),
            wall_length: default_wall_length(),
            budget: default_budget(),
            warehouse: None,
            mix: Vec::new(),
        }
    }
}

/// Machine colours: greys, blues, greens and the orange of racks.
const MACHINE_COLOURS: [Rgb; 5] = [
    Rgb(0.45, 0.45, 0.5),
    Rgb(0.25, 0.35, 0.6),
    Rgb(0.3, 0.5, 0.35),
    Rgb(0.7, 0.45, 0.2),
    Rgb(0.6, 0.6, 0.62),
];

/// Distance kept between a station's midpoint and the hall's edge, metres.
const EDGE_MARGIN: f64 = 2.0;
/// Half length of the keep-out along a station's forward axis, metres.
const APPROACH_HALF_LENGTH: f64 = 1.6;
/// Free space kept beside a station's posts, metres.
const APPROACH_SIDE_MARGIN: f64 = 0.5;
/// Radius of the keep-out around the start region's centre, metres.
const START_KEEP_OUT: f64 = 1.6;
/// Tries to place one station or machine before giving up on it.
const PLACEMENT_TRIES: usize = 40;

/// An area nothing may be placed in: the start, and each station's approach.
enum KeepOut {
    Disc {
        centre: Vec2,
        radius: f64,
    },
    Lane {
        mid: Vec2,
        forward: Vec2,
        half_length: f64,
        half_width: f64,
    },
}

impl KeepOut {
    /// Distance from `p` to the area (0 inside).
    fn distance(&self, p: Vec2) -> f64 {
        match self {
            KeepOut::Disc { centre, radius } => ((p - centre).norm() - radius).max(0.0),
            KeepOut::Lane {
                mid,
                forward,
                half_length,
                half_width,
            } => {
                let d = p - mid;
                let across = Vec2::new(forward.y, -forward.x);
                let a = (d.dot(forward).abs() - half_length).max(0.0);
                let b = (d.dot(&across).abs() - half_width).max(0.0);
                a.hypot(b)
            }
        }
    }
}

fn uniform(rng: &mut SimRng, range: (f64, f64)) -> f64 {
    if range.1 > range.0 {
        rng.random_range(range.0..=range.1)
    } else {
        range.0
    }
}

fn pick<T: Copy>(rng: &mut SimRng, items: &[T]) -> T {
    items[rng.random_range(0..items.len())]
}

/// Draws one world of `stations` stations into `world` (whose other sections stay as the file
/// wrote them): a warehouse when the generator has one, else a hall. An error names what could
/// not be placed; validation judges everything else.
pub(super) fn generate(
    g: &Generator,
    stations: u32,
    world: &mut Scenario,
    rng: &mut SimRng,
) -> Result<(), Issue> {
    match &g.warehouse {
        Some(w) => warehouse::generate(g, w, stations, world, rng),
        None => hall(g, stations, world, rng),
    }
}

/// Draws one factory-like hall.
fn hall(g: &Generator, stations: u32, world: &mut Scenario, rng: &mut SimRng) -> Result<(), Issue> {
    let size = (uniform(rng, g.hall.0), uniform(rng, g.hall.1));
    world.floor.size = size;
    let inner = |rng: &mut SimRng, margin: f64| {
        Vec2::new(
            rng.random_range(margin..=size.0 - margin),
            rng.random_range(margin..=size.1 - margin),
        )
    };
    let start = inner(rng, 1.5);
    let mut keep_out = vec![KeepOut::Disc {
        centre: start,
        radius: START_KEEP_OUT,
    }];
    let mut gates = Vec::with_capacity(stations as usize);
    let mut mids: Vec<Vec2> = Vec::new();
    let mut from = start;
    let mut previous_forward: Option<Vec2> = None;
    let bend = g.bend_deg.to_radians().cos();
    for k in 0..stations {
        let placed = (0..PLACEMENT_TRIES).find_map(|_| {
            let mid = inner(rng, EDGE_MARGIN);
            let far = (mid - start).norm() >= g.station_spacing
                && mids.iter().all(|m| (mid - m).norm() >= g.station_spacing);
            let ahead =
                previous_forward.is_none_or(|f| (mid - from).normalize().dot(&f) >= bend - 1e-12);
            (far && ahead).then_some(mid)
        });
        let Some(mid) = placed else {
            return Err(Issue {
                field: "generator.station_spacing".into(),
                message: format!(
                    "cannot place {stations} stations {} m apart on a {:.1} x {:.1} m hall",
                    g.station_spacing, size.0, size.1
                ),
            });
        };
        let approach = (mid - from).y.atan2((mid - from).x);
        let axis = approach + uniform(rng, (-g.turn_deg, g.turn_deg)).to_radians();
        let forward = Vec2::new(axis.cos(), axis.sin());
        let across = Vec2::new(forward.y, -forward.x);
        let width = uniform(rng, g.gate_width);
        let (left, right) = (mid - across * (width / 2.0), mid + across * (width / 2.0));
        gates.push(Gate {
            name: format!("station {}", k + 1),
            posts: ((left.x, left.y), (right.x, right.y)),
            post_radius: 0.1,
            post_height: 1.0,
            colour: pick(rng, &g.palette),
        });
        keep_out.push(KeepOut::Lane {
            mid,
            forward,
            half_length: APPROACH_HALF_LENGTH,
            half_width: width / 2.0 + 0.1 + APPROACH_SIDE_MARGIN,
        });
        mids.push(mid);
        from = mid;
        previous_forward = Some(forward);
    }
    let first = mids[0] - start;
    let heading = first.y.atan2(first.x).to_degrees();
    world.robot.start = Start::Region {
        min: (start.x - 0.5, start.y - 0.5),
        max: (start.x + 0.5, start.y + 0.5),
        heading_deg: (heading - 30.0, heading + 30.0),
    };
    world.gates = gates;
    world.obstacles = machines(g, size, &keep_out, rng);
    world.walls = aisles(g, size, &keep_out, rng);
    Ok(())
}

fn clear_of(keep_out: &[KeepOut], p: Vec2, r: f64) -> bool {
    keep_out.iter().all(|k| k.distance(p) > r)
}

fn machines(
    g: &Generator,
    size: (f64, f64),
    keep_out: &[KeepOut],
    rng: &mut SimRng,
) -> Vec<Obstacle> {
    let count = (g.obstacle_density * size.0 * size.1).round() as usize;
    let mut out = Vec::with_capacity(count);
    for k in 0..count {
        let cylinder = rng.random::<f64>() < 0.25;
        let (a, b) = (uniform(rng, g.obstacle_size), uniform(rng, g.obstacle_size));
        let yaw = if rng.random::<f64>() < 0.5 {
            0.0
        } else {
            rng.random_range(0.0..180.0)
        };
        let height = uniform(rng, g.obstacle_height);
        let colour = pick(rng, &MACHINE_COLOURS);
        let bound = if cylinder { a / 2.0 } else { a.hypot(b) / 2.0 };
        let margin = bound + 0.1;
        if size.0 <= 2.0 * margin || size.1 <= 2.0 * margin {
            continue;
        }
        let spot = (0..PLACEMENT_TRIES).find_map(|_| {
            let c = Vec2::new(
                rng.random_range(margin..=size.0 - margin),
                rng.random_range(margin..=size.1 - margin),
            );
            clear_of(keep_out, c, bound).then_some(c)
        });
        let Some(c) = spot else { continue };
        let shape = if cylinder {
            Shape::Cylinder {
                center: (c.x, c.y),
                radius: a / 2.0,
            }
        } else {
            Shape::Box {
                center: (c.x, c.y),
                size: (a, b),
                yaw_deg: yaw,
            }
        };
        out.push(Obstacle {
            name: format!("machine {}", k + 1),
            shape,
            height,
            colour,
        });
    }
    out
}

fn aisles(g: &Generator, size: (f64, f64), keep_out: &[KeepOut], rng: &mut SimRng) -> Vec<Wall> {
    let count = rng.random_range(g.walls.0..=g.walls.1.max(g.walls.0));
    let mut out = Vec::new();
    for _ in 0..count {
        let spot = (0..PLACEMENT_TRIES).find_map(|_| {
            let length = uniform(rng, g.wall_length);
            let horizontal = rng.random::<bool>();
            let (span, other) = if horizontal {
                (size.0, size.1)
            } else {
                (size.1, size.0)
            };
            if span <= length + 1.0 || other <= 2.0 {
                return None;
            }
            let s0 = rng.random_range(0.5..=span - length - 0.5);
            let o = rng.random_range(1.0..=other - 1.0);
            let (a, b) = if horizontal {
                (Vec2::new(s0, o), Vec2::new(s0 + length, o))
            } else {
                (Vec2::new(o, s0), Vec2::new(o, s0 + length))
            };
            let steps = (length / 0.25).ceil() as usize;
            let clear = (0..=steps).all(|i| {
                let p = a + (b - a) * (i as f64 / steps as f64);
                clear_of(keep_out, p, 0.4)
            });
            clear.then_some((a, b))
        });
        if let Some((a, b)) = spot {
            out.push(Wall {
                from: (a.x, a.y),
                to: (b.x, b.y),
                thickness: 0.2,
                height: 2.5,
                colour: super::schema::default_wall_colour(),
            });
        }
    }
    out
}

/// Range checks of the generator's numbers (each of a mixture's generators in turn).
pub(super) fn validate_generator(g: &Generator, issues: &mut Vec<Issue>) {
    if g.mix.is_empty() {
        validate_one(g, "generator", issues);
        return;
    }
    let rest = Generator {
        mix: Vec::new(),
        ..g.clone()
    };
    if rest != Generator::default() {
        issues.push(Issue {
            field: "generator".into(),
            message: "a mix draws from its generators' own settings: leave the other fields of \
                      `generator` out (write them inside each `mix[i].generator`)"
                .into(),
        });
    }
    for (i, m) in g.mix.iter().enumerate() {
        if !m.weight.is_finite() || m.weight <= 0.0 || m.weight > 1e6 {
            issues.push(Issue {
                field: format!("generator.mix[{i}].weight"),
                message: format!("{} is out of range: allowed (0, 1000000]", m.weight),
            });
        }
        if !m.generator.mix.is_empty() {
            issues.push(Issue {
                field: format!("generator.mix[{i}].generator.mix"),
                message: "a mix's generators cannot be mixes themselves: list every generator \
                          in the one mix"
                    .into(),
            });
            continue;
        }
        let prefix = format!("generator.mix[{i}].generator");
        validate_one(&m.generator, &prefix, issues);
    }
}

/// Range checks of one (unmixed) generator, its fields named under `prefix`.
fn validate_one(g: &Generator, prefix: &str, issues: &mut Vec<Issue>) {
    if let Some(w) = &g.warehouse {
        let mut inner = Vec::new();
        validate_warehouse(w, &mut inner);
        issues.extend(inner.into_iter().map(|i| Issue {
            field: i.field.replacen("generator", prefix, 1),
            message: i.message,
        }));
    }
    let mut range = |field: &str, r: (f64, f64), lo: f64, hi: f64| {
        let ok = r.0.is_finite() && r.1.is_finite() && lo <= r.0 && r.0 <= r.1 && r.1 <= hi;
        if !ok {
            issues.push(Issue {
                field: format!("{prefix}.{field}"),
                message: format!(
                    "({}, {}) is not a range within {lo} to {hi}: write (low, high)",
                    r.0, r.1
                ),
            });
        }
    };
    range("hall.0", g.hall.0, 4.0, 500.0);
    range("hall.1", g.hall.1, 4.0, 500.0);
    range(
        "stations",
        (g.stations.0 as f64, g.stations.1 as f64),
        1.0,
        64.0,
    );
    range("gate_width", g.gate_width, 0.5, 10.0);
    range(
        "station_spacing",
        (g.station_spacing, g.station_spacing),
        0.5,
        100.0,
    );
    range("turn_deg", (g.turn_deg, g.turn_deg), 0.0, 180.0);
    range("bend_deg", (g.bend_deg, g.bend_deg), 0.0, 180.0);
    range(
        "obstacle_density",
        (g.obstacle_density, g.obstacle_density),
        0.0,
        0.5,
    );
    range("obstacle_size", g.obstacle_size, 0.05, 20.0);
    range("obstacle_height", g.obstacle_height, 0.05, 20.0);
    range("walls", (g.walls.0 as f64, g.walls.1 as f64), 0.0, 64.0);
    range("wall_length", g.wall_length, 0.5, 100.0);
    range("budget", (g.budget as f64, g.budget as f64), 1.0, 10_000.0);
    if g.palette.is_empty() {
        issues.push(Issue {
            field: format!("{prefix}.palette"),
            message: "the palette is empty: list at least one post colour".into(),
        });
    }
    for (i, c) in g.palette.iter().enumerate() {
        if c.to_array().iter().any(|v| !(0.0..=1.0).contains(v)) {
            issues.push(Issue {
                field: format!("{prefix}.palette[{i}]"),
                message: "each channel must be in 0 to 1".into(),
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lanes_measure_distance_outside_their_rectangle() {
        let lane = KeepOut::Lane {
            mid: Vec2::new(5.0, 5.0),
            forward: Vec2::new(1.0, 0.0),
            half_length: 1.0,
            half_width: 0.5,
        };
        assert_eq!(lane.distance(Vec2::new(5.5, 5.2)), 0.0);
        assert!((lane.distance(Vec2::new(7.0, 5.0)) - 1.0).abs() < 1e-12);
        assert!((lane.distance(Vec2::new(5.0, 6.5)) - 1.0).abs() < 1e-12);
    }
}
