//! The warehouse generator: a warehouse-scale floor drawn anew for every episode (the
//! `generator.warehouse` section), with rows of racks and the aisles between them, cross aisles
//! that split the rows, rows that run to the back wall (dead-end aisles) or stop short of it
//! (a back aisle), an open area at the front with pillars, pallets and sometimes a wall with
//! doors, and stations at aisle mouths, at rack faces inside wide aisles, across cross aisles
//! and in the open area, drawn in any order, so the straight line to the next gate is often
//! blocked by a rack.
//!
//! The floor is laid out in its own frame `(u, v)`: racks run along `u`, rows are stacked along
//! `v`, the open area is at small `u`; the frame is laid along x or y at random. Every drawn
//! world goes through the scenario validation (routes the scripted follower can drive through
//! every gate in order) and is redrawn when it fails ([`super::distribution`]).

use rand::RngExt;
use serde::{Deserialize, Serialize};

use super::Generator;
use crate::geometry::Vec2;
use crate::rng::SimRng;
use crate::scenario::{Gate, Issue, Obstacle, Rgb, Scenario, Shape, Start, Wall};

/// The `generator.warehouse` section: a warehouse instead of a hall. The generator's shared
/// fields (`stations`, `gate_width`, `palette`, `station_spacing`, `budget`) apply; the
/// hall's own (`hall`, `obstacle_*`, `walls`, `wall_length`, `turn_deg`, `bend_deg`) do not.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Warehouse {
    /// Floor extent ranges along x and y, metres (default 20 to 60 by 20 to 100).
    #[serde(default = "default_size")]
    pub size: ((f64, f64), (f64, f64)),
    /// Width of the aisles between rack rows, metres (default 1.8 to 5; one width per floor,
    /// each aisle within 0.2 m of it).
    #[serde(default = "default_aisle_width")]
    pub aisle_width: (f64, f64),
    /// Depth of one rack, metres (default 0.9 to 1.2; most rows are two racks back to back).
    #[serde(default = "default_rack_depth")]
    pub rack_depth: (f64, f64),
    /// Rack height, metres (default 2 to 6).
    #[serde(default = "default_rack_height")]
    pub rack_height: (f64, f64),
    /// Cross aisles splitting every row, inclusive count range (default 0 to 2).
    #[serde(default = "default_cross_aisles")]
    pub cross_aisles: (u32, u32),
    /// Width of a cross aisle, metres (default 2 to 3.5).
    #[serde(default = "default_cross_aisle_width")]
    pub cross_aisle_width: (f64, f64),
    /// Depth of the open area in front of the racks (docks, staging), metres (default 5 to 12).
    #[serde(default = "default_open_area")]
    pub open_area: (f64, f64),
    /// Probability that the rows stop short of the back wall, leaving a back aisle (else
    /// every aisle is a dead end; default 0.5).
    #[serde(default = "default_half")]
    pub back_aisle: f64,
    /// Distance between the pillars of the open area's grid, metres (default 8 to 12).
    #[serde(default = "default_pillar_spacing")]
    pub pillar_spacing: (f64, f64),
    /// Probability that a wall with doors separates the open area's docks from its staging
    /// part (default 0.3).
    #[serde(default = "default_wall_doors")]
    pub wall_doors: f64,
    /// Pallets per square metre of open area (default 0.01).
    #[serde(default = "default_pallets")]
    pub pallets: f64,
}

fn default_size() -> ((f64, f64), (f64, f64)) {
    ((20.0, 60.0), (20.0, 100.0))
}
fn default_aisle_width() -> (f64, f64) {
    (1.8, 5.0)
}
fn default_rack_depth() -> (f64, f64) {
    (0.9, 1.2)
}
fn default_rack_height() -> (f64, f64) {
    (2.0, 6.0)
}
fn default_cross_aisles() -> (u32, u32) {
    (0, 2)
}
fn default_cross_aisle_width() -> (f64, f64) {
    (2.0, 3.5)
}
fn default_open_area() -> (f64, f64) {
    (5.0, 12.0)
}
fn default_half() -> f64 {
    0.5
}
fn default_pillar_spacing() -> (f64, f64) {
    (8.0, 12.0)
}
fn default_wall_doors() -> f64 {
    0.3
}
fn default_pallets() -> f64 {
    0.01
}

impl Default for Warehouse {
    fn default() -> Self {
        Self {
            size: default_size(),
            aisle_width: default_aisle_width(),
            rack_depth: default_rack_depth(),
            rack_height: default_rack_height(),
            cross_aisles: default_cross_aisles(),
            cross_aisle_width: default_cross_aisle_width(),
            open_area: default_open_area(),
            back_aisle: default_half(),
            pillar_spacing: default_pillar_spacing(),
            wall_doors: default_wall_doors(),
            pallets: default_pallets(),
        }
    }
}

/// Rack colours: the orange and blue of pallet racking, and galvanised grey.
const RACK_COLOURS: [Rgb; 3] = [
    Rgb(0.8, 0.45, 0.1),
    Rgb(0.15, 0.3, 0.65),
    Rgb(0.6, 0.62, 0.64),
];
/// Pallet colours: wood and shrink-wrap.
const PALLET_COLOURS: [Rgb; 2] = [Rgb(0.6, 0.45, 0.25), Rgb(0.85, 0.85, 0.8)];
/// Clear space kept between a post and a rack, metres.
const POST_CLEARANCE: f64 = 0.45;
/// Radius of a station's posts, metres.
const POST_RADIUS: f64 = 0.1;
/// The widest gap beside a post that still counts as closed (narrower than a robot), metres.
const CLOSED_GAP: f64 = 0.6;
/// The narrowest gap beside a post that counts as a lane (a robot passes with room), metres.
const LANE_GAP: f64 = 1.1;
/// How far in front of the racks an aisle mouth's station stands: its posts leave a lane.
const MOUTH_SETBACK: f64 = LANE_GAP + POST_RADIUS + 0.1;
/// Side length of a pillar, metres.
const PILLAR: f64 = 0.5;
/// Tries to place one station or pallet before giving up on it.
const TRIES: usize = 60;

fn uniform(rng: &mut SimRng, range: (f64, f64)) -> f64 {
    if range.1 > range.0 {
        rng.random_range(range.0..=range.1)
    } else {
        range.0
    }
}

/// A rectangle of the local frame: `u` along the racks, `v` across them.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Rect {
    u0: f64,
    u1: f64,
    v0: f64,
    v1: f64,
}

impl Rect {
    fn contains(&self, u: f64, v: f64, margin: f64) -> bool {
        u > self.u0 - margin && u < self.u1 + margin && v > self.v0 - margin && v < self.v1 + margin
    }
}

/// The layout of one floor in its local frame.
struct Layout {
    width: f64,
    front: f64,
    racks: Vec<Rect>,
    /// Aisles along the racks: `(v centre, width)`.
    aisles: Vec<(f64, f64)>,
    /// Cross aisles: `(u centre, width)`.
    cross: Vec<(f64, f64)>,
    /// Rows: `(v0, v1)`.
    rows: Vec<(f64, f64)>,
    /// Where the racks end at the back.
    back: f64,
}

/// A station in the local frame: midpoint, forward direction, width.
#[derive(Debug, Clone, Copy)]
struct Station {
    mid: (f64, f64),
    forward: (f64, f64),
    width: f64,
}

/// Maps the local frame onto the floor: `u` along x, or along y (a mirror, which turns gates
/// round: their posts are swapped back).
#[derive(Debug, Clone, Copy)]
struct Frame {
    along_x: bool,
}

impl Frame {
    fn world(self, u: f64, v: f64) -> (f64, f64) {
        if self.along_x { (u, v) } else { (v, u) }
    }
}

/// What stands in the open area: the wall with doors (its `u` and the doors) and the pillars.
struct OpenArea {
    wall: Option<f64>,
    doors: Vec<Rect>,
    pillars: Vec<(f64, f64)>,
}

/// Draws one warehouse of `stations` stations into `world`.
pub(super) fn generate(
    g: &Generator,
    w: &Warehouse,
    stations: u32,
    world: &mut Scenario,
    rng: &mut SimRng,
) -> Result<(), Issue> {
    let size = (uniform(rng, w.size.0), uniform(rng, w.size.1));
    world.floor.size = size;
    world.floor.origin = (0.0, 0.0);
    // Racks along the floor's longer side more often than not.
    let along_x = if size.0 >= size.1 {
        rng.random::<f64>() < 0.7
    } else {
        rng.random::<f64>() < 0.3
    };
    let frame = Frame { along_x };
    let (length, width) = if along_x { size } else { (size.1, size.0) };
    let layout = lay_out(w, length, width, rng);
    let mut obstacles = racks(w, &layout, frame, rng);
    let (open, walls) = open_area(w, &layout, frame, rng);
    obstacles.extend(
        open.pillars
            .iter()
            .enumerate()
            .map(|(k, &(u, v))| Obstacle {
                name: format!("pillar {}", k + 1),
                shape: Shape::Box {
                    center: frame.world(u, v),
                    size: (PILLAR, PILLAR),
                    yaw_deg: 0.0,
                },
                height: 4.0,
                colour: Rgb(0.55, 0.55, 0.58),
            }),
    );
    // The start keeps room to turn from pillars and the wall with doors.
    let (start, start_heading) = (0..TRIES)
        .map(|_| start_point(&layout, rng))
        .find(|((u, v), _)| {
            open.pillars
                .iter()
                .all(|p| (p.0 - u).hypot(p.1 - v) > 1.5 + PILLAR / 2.0)
                && open.wall.is_none_or(|wu| (wu - u).abs() > 1.5)
        })
        .ok_or_else(|| Issue {
            field: "generator.warehouse.open_area".into(),
            message: "no room for the robot's start clear of the pillars and the wall".into(),
        })?;
    let placed = place_stations(g, &layout, &open, start, stations, size, rng)?;
    obstacles.extend(pallets(w, &layout, &open, start, &placed, frame, rng));
    world.gates = gates(g, &placed, frame, rng);
    world.robot.start = start_region(start, start_heading, &placed, frame);
    world.obstacles = obstacles;
    world.walls = walls;
    Ok(())
}

/// The rack segments as obstacles, one height and colour for the floor.
fn racks(w: &Warehouse, layout: &Layout, frame: Frame, rng: &mut SimRng) -> Vec<Obstacle> {
    let height = uniform(rng, w.rack_height);
    let colour = RACK_COLOURS[rng.random_range(0..RACK_COLOURS.len())];
    layout
        .racks
        .iter()
        .enumerate()
        .map(|(k, r)| Obstacle {
            name: format!("rack {}", k + 1),
            shape: Shape::Box {
                center: frame.world((r.u0 + r.u1) / 2.0, (r.v0 + r.v1) / 2.0),
                size: frame.world(r.u1 - r.u0, r.v1 - r.v0),
                yaw_deg: 0.0,
            },
            height,
            colour,
        })
        .collect()
}

/// The open area's wall with doors (sometimes) and the pillars on a grid clear of the doors.
fn open_area(
    w: &Warehouse,
    layout: &Layout,
    frame: Frame,
    rng: &mut SimRng,
) -> (OpenArea, Vec<Wall>) {
    let width = layout.width;
    let mut walls = Vec::new();
    let mut doors: Vec<Rect> = Vec::new();
    let mut wall = None;
    if rng.random::<f64>() < w.wall_doors && layout.front >= 6.0 {
        let u = layout.front * uniform(rng, (0.4, 0.6));
        wall = Some(u);
        let count = rng.random_range(1..=3usize);
        let mut spans = vec![(0.0, width)];
        for _ in 0..count {
            let door = uniform(rng, (2.0, 4.0));
            let c = uniform(rng, (door / 2.0 + 0.5, width - door / 2.0 - 0.5));
            doors.push(Rect {
                u0: u - 0.5,
                u1: u + 0.5,
                v0: c - door / 2.0,
                v1: c + door / 2.0,
            });
            let (d0, d1) = (c - door / 2.0, c + door / 2.0);
            spans = spans
                .into_iter()
                .flat_map(|(a, b): (f64, f64)| {
                    if d1 <= a || d0 >= b {
                        vec![(a, b)]
                    } else {
                        [(a, d0), (d1, b)]
                            .into_iter()
                            .filter(|(x, y)| y - x > 0.3)
                            .collect()
                    }
                })
                .collect();
        }
        walls = spans
            .into_iter()
            .map(|(a, b)| Wall {
                from: frame.world(u, a),
                to: frame.world(u, b),
                thickness: 0.2,
                height: 3.0,
                colour: crate::scenario::schema::default_wall_colour(),
            })
            .collect();
    }
    let spacing = uniform(rng, w.pillar_spacing);
    let mut pillars = Vec::new();
    if layout.front >= 4.0 {
        let u = layout.front / 2.0;
        let mut v = spacing / 2.0 + uniform(rng, (0.0, spacing / 2.0));
        while v < width - 1.5 {
            let clear = doors.iter().all(|d| !d.contains(u, v, 1.0));
            if clear && rng.random::<f64>() < 0.8 {
                pillars.push((u, v));
            }
            v += spacing;
        }
    }
    (
        OpenArea {
            wall,
            doors,
            pillars,
        },
        walls,
    )
}

/// Draws the stations one after another, each `station_spacing` from the start and the others
/// and clear of pillars and doors.
fn place_stations(
    g: &Generator,
    layout: &Layout,
    open: &OpenArea,
    start: (f64, f64),
    stations: u32,
    size: (f64, f64),
    rng: &mut SimRng,
) -> Result<Vec<Station>, Issue> {
    let mut placed: Vec<Station> = Vec::new();
    for _ in 0..stations {
        let station = (0..TRIES).find_map(|_| {
            let s = draw_station(g, layout, rng)?;
            let far = |p: (f64, f64)| ((p.0 - s.mid.0).powi(2) + (p.1 - s.mid.1).powi(2)).sqrt();
            let apart = far(start) >= g.station_spacing
                && placed.iter().all(|o| far(o.mid) >= g.station_spacing);
            let clear = open.pillars.iter().all(|&(u, v)| far((u, v)) > 1.5)
                && far(start) > 1.0
                && open
                    .doors
                    .iter()
                    .all(|d| !d.contains(s.mid.0, s.mid.1, 1.5));
            (apart && clear).then_some(s)
        });
        let Some(s) = station else {
            return Err(Issue {
                field: "generator.station_spacing".into(),
                message: format!(
                    "cannot place {stations} stations {} m apart in a {:.1} x {:.1} m warehouse",
                    g.station_spacing, size.0, size.1
                ),
            });
        };
        placed.push(s);
    }
    Ok(placed)
}

/// Pallets in the open area, clear of the stations' approaches, the start, pillars and doors.
fn pallets(
    w: &Warehouse,
    layout: &Layout,
    open: &OpenArea,
    start: (f64, f64),
    placed: &[Station],
    frame: Frame,
    rng: &mut SimRng,
) -> Vec<Obstacle> {
    let count = (w.pallets * layout.front * layout.width).round() as usize;
    let mut out = Vec::new();
    for k in 0..count {
        let spot = (0..TRIES).find_map(|_| {
            let (u, v) = (
                uniform(rng, (0.8, (layout.front - 0.8).max(0.8))),
                uniform(rng, (0.8, layout.width - 0.8)),
            );
            let near = |p: (f64, f64), r: f64| ((p.0 - u).powi(2) + (p.1 - v).powi(2)).sqrt() < r;
            let clear = !near(start, 3.0)
                && placed.iter().all(|s| !near(s.mid, 3.0))
                && open.pillars.iter().all(|&p| !near(p, 1.5))
                && open.doors.iter().all(|d| !d.contains(u, v, 1.5));
            clear.then_some((u, v))
        });
        let Some((u, v)) = spot else { continue };
        out.push(Obstacle {
            name: format!("pallet {}", k + 1),
            shape: Shape::Box {
                center: frame.world(u, v),
                size: (1.2, 1.0),
                yaw_deg: if rng.random::<bool>() { 0.0 } else { 90.0 },
            },
            // At least as tall as the range fan's beams (0.25 m), so every sensor sees them.
            height: uniform(rng, (0.3, 1.6)),
            colour: PALLET_COLOURS[rng.random_range(0..PALLET_COLOURS.len())],
        });
    }
    out
}

/// The stations as gates on the floor, posts left first for their forward direction.
fn gates(g: &Generator, placed: &[Station], frame: Frame, rng: &mut SimRng) -> Vec<Gate> {
    placed
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let f = Vec2::new(s.forward.0, s.forward.1);
            let across = Vec2::new(f.y, -f.x);
            let mid = Vec2::new(s.mid.0, s.mid.1);
            let (left, right) = (
                mid - across * (s.width / 2.0),
                mid + across * (s.width / 2.0),
            );
            let (left, right) = (frame.world(left.x, left.y), frame.world(right.x, right.y));
            Gate {
                name: format!("station {}", k + 1),
                // Swapping the axes mirrors the frame, which turns a gate round: swap back.
                posts: if frame.along_x {
                    (left, right)
                } else {
                    (right, left)
                },
                post_radius: POST_RADIUS,
                post_height: 1.0,
                colour: g.palette[rng.random_range(0..g.palette.len())],
            }
        })
        .collect()
}

/// The start region: in an aisle the robot faces along it on its middle line; in the open area
/// it faces the first station, give or take 30 degrees.
fn start_region(
    start: (f64, f64),
    heading: Option<f64>,
    placed: &[Station],
    frame: Frame,
) -> Start {
    let (du, dv, spread, half) = match heading {
        Some(a) => (a.cos(), a.sin(), 0.0, (0.5, 0.05)),
        None => {
            let first = placed.first().map_or((start.0 + 1.0, start.1), |s| s.mid);
            (first.0 - start.0, first.1 - start.1, 30.0, (0.5, 0.5))
        }
    };
    let (dx, dy) = frame.world(du, dv);
    let heading = dy.atan2(dx).to_degrees();
    let centre = frame.world(start.0, start.1);
    let (hx, hy) = frame.world(half.0, half.1);
    Start::Region {
        min: (centre.0 - hx, centre.1 - hy),
        max: (centre.0 + hx, centre.1 + hy),
        heading_deg: (heading - spread, heading + spread),
    }
}

/// The racks, aisles and cross aisles of a floor `length` long (along the racks) and `width`
/// wide.
fn lay_out(w: &Warehouse, length: f64, width: f64, rng: &mut SimRng) -> Layout {
    let front = uniform(rng, w.open_area).min(length * 0.4);
    let back = if rng.random::<f64>() < w.back_aisle {
        length - uniform(rng, w.aisle_width)
    } else {
        length
    };
    let aisle = uniform(rng, w.aisle_width);
    let count = rng.random_range(w.cross_aisles.0..=w.cross_aisles.1.max(w.cross_aisles.0));
    let mut cross: Vec<(f64, f64)> = Vec::new();
    let span = back - front;
    for k in 0..count {
        let cw = uniform(rng, w.cross_aisle_width);
        // Evenly spread, jittered.
        let c = front + span * (k as f64 + 1.0) / (count as f64 + 1.0) + uniform(rng, (-1.0, 1.0));
        if c - cw / 2.0 > front + 3.0 && c + cw / 2.0 < back - 3.0 {
            cross.push((c, cw));
        }
    }
    cross.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut segments = Vec::new();
    let mut at = front;
    for &(c, cw) in &cross {
        segments.push((at, c - cw / 2.0));
        at = c + cw / 2.0;
    }
    segments.push((at, back));
    // Rows across: a side aisle along the first wall (or the rack against it), then racks and
    // aisles in turn.
    let mut v = if rng.random::<bool>() { aisle } else { 0.0 };
    let mut racks = Vec::new();
    let mut aisles = Vec::new();
    let mut rows = Vec::new();
    if v > 0.0 {
        aisles.push((v / 2.0, v));
    }
    loop {
        let double = rng.random::<f64>() < 0.7;
        let depth = uniform(rng, w.rack_depth) * if double { 2.0 } else { 1.0 };
        if v + depth > width - 0.3 {
            break;
        }
        rows.push((v, v + depth));
        for &(a, b) in &segments {
            if b - a > 1.0 {
                racks.push(Rect {
                    u0: a,
                    u1: b,
                    v0: v,
                    v1: v + depth,
                });
            }
        }
        v += depth;
        let a = (aisle + uniform(rng, (-0.2, 0.2))).max(w.aisle_width.0);
        let room = width - v;
        aisles.push((v + a.min(room) / 2.0, a.min(room)));
        v += a;
        if v >= width - 0.3 {
            break;
        }
    }
    Layout {
        width,
        front,
        racks,
        aisles,
        cross,
        rows,
        back,
    }
}

/// Where the robot starts and which way it faces (radians in the local frame): in the open
/// area facing anywhere (the caller turns it toward the first station), or along a wide aisle.
fn start_point(l: &Layout, rng: &mut SimRng) -> ((f64, f64), Option<f64>) {
    let wide: Vec<&(f64, f64)> = l.aisles.iter().filter(|a| a.1 >= 2.4).collect();
    if !wide.is_empty() && rng.random::<f64>() < 0.3 {
        let (v, _) = *wide[rng.random_range(0..wide.len())];
        let u = uniform(rng, (l.front + 1.5, (l.back - 1.5).max(l.front + 1.5)));
        let heading = if rng.random::<bool>() {
            0.0
        } else {
            std::f64::consts::PI
        };
        ((u, v), Some(heading))
    } else {
        let u = uniform(rng, (2.0, (l.front - 2.0).max(2.0)));
        let v = uniform(rng, (2.0, l.width - 2.0));
        ((u, v), None)
    }
}

/// One station of a random kind: at an aisle mouth, at a rack face inside a wide aisle, across
/// a cross aisle, or in the open area; `None` when the drawn kind has no room.
fn draw_station(g: &Generator, l: &Layout, rng: &mut SimRng) -> Option<Station> {
    let width = uniform(rng, g.gate_width);
    let sign = if rng.random::<bool>() { 1.0 } else { -1.0 };
    let kind = rng.random::<f64>();
    // A station keeps its drawn width; it stands only where its posts keep their clearance,
    // and the gaps beside its posts are either closed or lanes: stations in real halls do not
    // leave robot-wide slots between a post and a rack.
    let fits = |room: f64| {
        let gap = (room - width) / 2.0 - POST_RADIUS;
        gap + POST_RADIUS >= POST_CLEARANCE && !(CLOSED_GAP..LANE_GAP).contains(&gap)
    };
    if kind < 0.35 {
        // An aisle mouth: just in front of the racks, facing into or out of the aisle.
        let &(v, _) = l.aisles.get(rng.random_range(0..l.aisles.len().max(1)))?;
        let u = l.front - MOUTH_SETBACK;
        (u > 1.0).then_some(Station {
            mid: (u, v),
            forward: (sign, 0.0),
            width,
        })
    } else if kind < 0.6 {
        // A rack face inside an aisle wide enough for the posts.
        let &(v, a) = l.aisles.get(rng.random_range(0..l.aisles.len().max(1)))?;
        let u = uniform(rng, (l.front + 2.0, l.back - 2.0));
        (fits(a) && l.back - l.front > 4.0).then_some(Station {
            mid: (u, v),
            forward: (sign, 0.0),
            width,
        })
    } else if kind < 0.75 {
        // Across a cross aisle, between two racks of a row.
        let &(u, cw) = l.cross.get(rng.random_range(0..l.cross.len().max(1)))?;
        let &(v0, v1) = l.rows.get(rng.random_range(0..l.rows.len().max(1)))?;
        fits(cw).then_some(Station {
            mid: (u, (v0 + v1) / 2.0),
            forward: (0.0, sign),
            width,
        })
    } else {
        // The open area, any way round.
        let (u, v) = (
            uniform(rng, (1.8, (l.front - 1.8).max(1.8))),
            uniform(rng, (1.8, l.width - 1.8)),
        );
        let a = rng.random_range(0.0..std::f64::consts::TAU);
        (l.front > 3.6).then_some(Station {
            mid: (u, v),
            forward: (a.cos(), a.sin()),
            width,
        })
    }
}

/// Range checks of the warehouse section's numbers.
pub(super) fn validate_warehouse(w: &Warehouse, issues: &mut Vec<Issue>) {
    let mut range = |field: &str, r: (f64, f64), lo: f64, hi: f64| {
        let ok = r.0.is_finite() && r.1.is_finite() && lo <= r.0 && r.0 <= r.1 && r.1 <= hi;
        if !ok {
            issues.push(Issue {
                field: format!("generator.warehouse.{field}"),
                message: format!(
                    "({}, {}) is not a range within {lo} to {hi}: write (low, high)",
                    r.0, r.1
                ),
            });
        }
    };
    range("size.0", w.size.0, 10.0, 500.0);
    range("size.1", w.size.1, 10.0, 500.0);
    range("aisle_width", w.aisle_width, 1.0, 20.0);
    range("rack_depth", w.rack_depth, 0.3, 5.0);
    range("rack_height", w.rack_height, 0.3, 30.0);
    range(
        "cross_aisles",
        (w.cross_aisles.0 as f64, w.cross_aisles.1 as f64),
        0.0,
        20.0,
    );
    range("cross_aisle_width", w.cross_aisle_width, 1.0, 20.0);
    range("open_area", w.open_area, 2.0, 100.0);
    range("back_aisle", (w.back_aisle, w.back_aisle), 0.0, 1.0);
    range("pillar_spacing", w.pillar_spacing, 2.0, 100.0);
    range("wall_doors", (w.wall_doors, w.wall_doors), 0.0, 1.0);
    range("pallets", (w.pallets, w.pallets), 0.0, 0.2);
}
