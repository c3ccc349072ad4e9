//! Semantic validation: rejects impossible worlds with messages that name the field and the
//! allowed range (a post inside a wall, a spawn region inside an obstacle, a gate narrower than
//! the robot, negative or NaN sizes, an empty gate list, a ROS map off the floor, ...), and
//! worlds that cannot be realised: more people than fit ([`capacity`]), gates no route reaches
//! ([`route`]), crossing gates, a camera inside the body, sub-steps too long ([`sweep`]); the
//! sensors', people's and safety rules' numbers are checked in [`sensors`], [`people`] and
//! [`safety`].

mod capacity;
mod drivable;
mod people;
mod people_flows;
mod people_routes;
mod raster;
mod route;
mod safety;
mod sensors;
mod sweep;

use std::fmt::Display;

use crate::floor_map::{FloorMap, Solid, SolidKind};
use crate::geometry::{Vec2, v2};
use crate::scenario::{Issue, MapConfig, Scenario, Shape, Start, StepLimit};

/// The issue of `field` when `v` is not a finite value in `[lo, hi]`, worded as every range
/// check of the scenario is (`3.5 is out of range: allowed [0, 1]`): for plugins' sections
/// (`shopfloor_core::sections::ScenarioSection::validate`).
pub fn range_issue(field: impl Display, v: f64, lo: f64, hi: f64) -> Option<Issue> {
    (!v.is_finite() || v < lo || v > hi).then(|| Issue {
        field: field.to_string(),
        message: format!("{v} is out of range: allowed {}", fmt_range(lo, hi)),
    })
}

struct Checker {
    issues: Vec<Issue>,
}

impl Checker {
    fn push(&mut self, field: impl Into<String>, message: impl Into<String>) {
        self.issues.push(Issue {
            field: field.into(),
            message: message.into(),
        });
    }

    // The checks take the field's name as `impl Display` (a `&str`, or `format_args!` for a
    // composed path) and write it out only for an issue: a drawn world runs some two hundred
    // of them per draw, nearly all passing.

    /// A finite value in `[lo, hi]`.
    fn range(&mut self, field: impl Display, v: f64, lo: f64, hi: f64) -> bool {
        match range_issue(field, v, lo, hi) {
            Some(issue) => {
                self.issues.push(issue);
                false
            }
            None => true,
        }
    }

    /// A finite value strictly above zero and at most `hi`.
    fn positive(&mut self, field: impl Display, v: f64, hi: f64) -> bool {
        if !v.is_finite() || v <= 0.0 || v > hi {
            self.push(
                field.to_string(),
                format!("{v} is out of range: allowed (0, {hi}], must be positive"),
            );
            false
        } else {
            true
        }
    }

    /// A list of at most `max` entries (`{n} {what} is too many: allowed at most {max}`).
    fn at_most(&mut self, field: impl Display, n: usize, max: usize, what: &str) -> bool {
        if n > max {
            self.push(
                field.to_string(),
                format!("{n} {what} is too many: allowed at most {max}"),
            );
            false
        } else {
            true
        }
    }

    /// A whole number of `unit` in `[lo, hi]`.
    fn count_in(&mut self, field: impl Display, v: u32, (lo, hi): (u32, u32), unit: &str) -> bool {
        if (lo..=hi).contains(&v) {
            true
        } else {
            self.push(
                field.to_string(),
                format!("{v} is out of range: allowed [{lo}, {hi}] {unit}"),
            );
            false
        }
    }

    fn finite(&mut self, field: impl Display, v: f64) -> bool {
        if !v.is_finite() {
            self.push(field.to_string(), format!("{v} is not a finite number"));
            false
        } else {
            true
        }
    }

    fn point(&mut self, field: impl Display, p: (f64, f64)) -> bool {
        let a = self.finite(format_args!("{field}.0"), p.0);
        let b = self.finite(format_args!("{field}.1"), p.1);
        a && b
    }

    fn ordered(&mut self, field: impl Display, r: (f64, f64), lo: f64, hi: f64) -> bool {
        let a = self.range(format_args!("{field}.0"), r.0, lo, hi);
        let b = self.range(format_args!("{field}.1"), r.1, lo, hi);
        if a && b && r.0 > r.1 {
            self.push(
                field.to_string(),
                format!("range ({}, {}) is reversed: min must be <= max", r.0, r.1),
            );
            return false;
        }
        a && b
    }
}

/// `name[index]`, written out only when an issue names it.
struct Indexed<'a>(&'a str, usize);

impl Display for Indexed<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}[{}]", self.0, self.1)
    }
}

fn fmt_range(lo: f64, hi: f64) -> String {
    let f = |v: f64| {
        if v == f64::INFINITY {
            "inf".to_string()
        } else if v == f64::NEG_INFINITY {
            "-inf".to_string()
        } else {
            format!("{v}")
        }
    };
    format!("[{}, {}]", f(lo), f(hi))
}

fn describe(solid: &Solid) -> String {
    match solid.kind {
        SolidKind::Map(_) => {
            let (lo, hi) = solid.footprint.aabb();
            format!(
                "the map's occupied cells (map.yaml) in [{:.3}, {:.3}] x [{:.3}, {:.3}]",
                lo.x, hi.x, lo.y, hi.y
            )
        }
        SolidKind::Wall(i) => format!("walls[{i}] (or a perimeter wall)"),
        SolidKind::Obstacle(i) => format!("obstacles[{i}]"),
        SolidKind::Post { gate, side } => format!("gates[{gate}].posts.{side}"),
        SolidKind::Person(i) => format!("person {i}"),
        SolidKind::Robot => "the robot".into(),
    }
}

const BIG: f64 = 10_000.0;

/// Checks a parsed scenario; an empty list means it is valid.
///
/// A distribution ([`Scenario::is_distribution`]) is checked by its own ranges and by drawing
/// the world of its seed's first episode, whose problems (or the reasons no world could be
/// drawn) are reported.
pub fn validate(s: &Scenario) -> Vec<Issue> {
    if s.is_distribution() {
        let mut issues = Vec::new();
        super::distribution::validate_distribution(s, &mut issues);
        if issues.is_empty()
            && let Err(e) = s.draw_world(s.seed, 0)
        {
            issues = e.issues;
        }
        return issues;
    }
    let mut c = Checker { issues: Vec::new() };
    // Sizes first, so the geometric checks at the end see sane numbers.
    let mut geometry_ok = static_geometry(&mut c, s);
    let robot_ok = robot_body(&mut c, s);
    if robot_ok {
        sweep::wheels_inside_footprint(&mut c, s);
        sweep::camera_outside_body(&mut c, s);
        sweep::physics_step_short(&mut c, s);
    }
    geometry_ok &= gates(&mut c, s);
    reward_and_timing(&mut c, s);
    actions(&mut c, s, robot_ok);
    sensors::validate_sensors(&mut c, s);
    sensors::validate_lidar(&mut c, s);
    people::validate_people(&mut c, s);
    safety::validate_safety(&mut c, s);
    safety::validate_metrics(&mut c, s);
    if geometry_ok && robot_ok {
        placement(&mut c, s);
    }
    c.issues
}

/// Floor, walls and obstacles: finite, positive sizes. True when all are usable.
fn static_geometry(c: &mut Checker, s: &Scenario) -> bool {
    if s.floor.size == (0.0, 0.0) {
        c.push(
            "floor.size",
            "missing: write `floor: (size: (x, y))` in metres (only a `generator` draws it, and \
             a `map` gives its own rectangle)",
        );
        return false;
    }
    let floor_ok = c.positive("floor.size.0", s.floor.size.0, BIG)
        & c.positive("floor.size.1", s.floor.size.1, BIG)
        & c.range("floor.origin.0", s.floor.origin.0, -BIG, BIG)
        & c.range("floor.origin.1", s.floor.origin.1, -BIG, BIG);
    if let Some(p) = &s.floor.perimeter {
        c.positive("floor.perimeter.thickness", p.thickness, 10.0);
        c.positive("floor.perimeter.height", p.height, 100.0);
    }
    let mut geometry_ok = floor_ok;
    if let Some(m) = &s.map {
        geometry_ok &= map_on_floor(c, s, m, floor_ok);
    }
    for (i, w) in s.walls.iter().enumerate() {
        let f = Indexed("walls", i);
        geometry_ok &= c.point(format_args!("{f}.from"), w.from);
        geometry_ok &= c.point(format_args!("{f}.to"), w.to);
        geometry_ok &= c.positive(format_args!("{f}.thickness"), w.thickness, 10.0);
        geometry_ok &= c.positive(format_args!("{f}.height"), w.height, 100.0);
        if w.from == w.to {
            c.push(
                f.to_string(),
                "wall has zero length: `from` and `to` are the same point",
            );
            geometry_ok = false;
        }
    }
    for (i, o) in s.obstacles.iter().enumerate() {
        let f = Indexed("obstacles", i);
        geometry_ok &= c.positive(format_args!("{f}.height"), o.height, 100.0);
        match &o.shape {
            Shape::Box {
                center,
                size,
                yaw_deg,
            } => {
                geometry_ok &= c.point(format_args!("{f}.shape.center"), *center);
                geometry_ok &= c.positive(format_args!("{f}.shape.size.0"), size.0, BIG);
                geometry_ok &= c.positive(format_args!("{f}.shape.size.1"), size.1, BIG);
                geometry_ok &= c.finite(format_args!("{f}.shape.yaw_deg"), *yaw_deg);
            }
            Shape::Cylinder { center, radius } => {
                geometry_ok &= c.point(format_args!("{f}.shape.center"), *center);
                geometry_ok &= c.positive(format_args!("{f}.shape.radius"), *radius, BIG);
            }
        }
    }
    geometry_ok
}

/// The floor rectangle as messages write it: `[x0, x1] x [y0, y1]` (to a micrometre, so a
/// map's rectangle reads as its YAML does).
fn describe_floor(s: &Scenario) -> String {
    let ((x0, y0), (x1, y1)) = s.floor.bounds();
    let r = |v: f64| (v * 1e6).round() / 1e6;
    format!("[{}, {}] x [{}, {}]", r(x0), r(x1), r(y0), r(y1))
}

/// A ROS map: loaded, a usable height and colour, and inside the floor. True when usable.
fn map_on_floor(c: &mut Checker, s: &Scenario, m: &MapConfig, floor_ok: bool) -> bool {
    let mut ok = c.positive("map.height", m.height, 100.0);
    for (k, v) in m.colour.to_array().iter().enumerate() {
        ok &= c.range(format_args!("map.colour.{k}"), *v as f64, 0.0, 1.0);
    }
    let Some(grid) = m.grid() else {
        c.push(
            "map",
            format!(
                "the map `{}` is not loaded: load the scenario with Scenario::from_path or \
                 Scenario::from_ron_str, or call Scenario::load_map",
                m.yaml
            ),
        );
        return false;
    };
    let ((x0, y0), (x1, y1)) = grid.extent();
    let ((f0, g0), (f1, g1)) = s.floor.bounds();
    const EPS: f64 = 1e-9;
    if floor_ok && (x0 < f0 - EPS || y0 < g0 - EPS || x1 > f1 + EPS || y1 > g1 + EPS) {
        let field = if x0 < f0 - EPS || y0 < g0 - EPS {
            "floor.origin"
        } else {
            "floor.size"
        };
        c.push(
            field,
            format!(
                "the map {} ({} x {} cells of {} m) spans [{x0}, {x1}] x [{y0}, {y1}], beyond the \
                 floor {}: leave `floor.size` and `floor.origin` out to take the map's rectangle \
                 as the floor, or make the floor cover it",
                grid.yaml_path.display(),
                grid.width,
                grid.height,
                grid.resolution,
                describe_floor(s)
            ),
        );
        ok = false;
    }
    ok
}

/// The robot's body and drive. True when its sizes are usable.
fn robot_body(c: &mut Checker, s: &Scenario) -> bool {
    let r = &s.robot;
    let robot_ok = c.positive("robot.wheel_radius", r.wheel_radius, 5.0)
        // A wheel track under a centimetre turns the drive's small wheel-speed differences
        // into yaw rates that float arithmetic cannot carry (1e-300 m gave NaN poses).
        & c.range("robot.axle_length", r.axle_length, 0.01, 10.0)
        & c.positive("robot.max_speed", r.max_speed, 20.0)
        & c.positive("robot.footprint_radius", r.footprint_radius, 10.0)
        & c.positive("robot.height", r.height, 10.0);
    if let Some(a) = r.max_linear_accel {
        c.positive("robot.max_linear_accel", a, 1000.0);
    }
    if let Some(a) = r.max_angular_accel {
        c.positive("robot.max_angular_accel", a, 1000.0);
    }
    robot_ok
}

/// The gate list and each gate's numbers. True when the posts are usable.
fn gates(c: &mut Checker, s: &Scenario) -> bool {
    if s.gates.is_empty() {
        c.push(
            "gates",
            "the gate list is empty: a mission needs at least one gate",
        );
    }
    let mut geometry_ok = true;
    for (i, g) in s.gates.iter().enumerate() {
        let f = Indexed("gates", i);
        geometry_ok &= c.point(format_args!("{f}.posts.0"), g.posts.0);
        geometry_ok &= c.point(format_args!("{f}.posts.1"), g.posts.1);
        geometry_ok &= c.positive(format_args!("{f}.post_radius"), g.post_radius, 10.0);
        geometry_ok &= c.positive(format_args!("{f}.post_height"), g.post_height, 100.0);
        for (k, v) in g.colour.to_array().iter().enumerate() {
            c.range(format_args!("{f}.colour.{k}"), *v as f64, 0.0, 1.0);
        }
    }
    c.positive("mission.miss_margin", s.mission.miss_margin, BIG);
    geometry_ok
}

/// Reward scales (any finite value) and timing.
fn reward_and_timing(c: &mut Checker, s: &Scenario) {
    let rw = &s.reward;
    for (name, v) in [
        ("progress_scale", rw.progress_scale),
        ("collision", rw.collision),
        ("gate", rw.gate),
        ("miss", rw.miss),
        ("success", rw.success),
        ("step", rw.step),
    ] {
        c.finite(format_args!("reward.{name}"), v);
    }
    c.range("timing.control_period", s.timing.control_period, 1e-4, 10.0);
    if s.timing.control_period <= 0.0 {
        c.push("timing.control_period", "must be positive");
    }
    if !(1..=1000).contains(&s.timing.physics_substeps) {
        c.push(
            "timing.physics_substeps",
            format!(
                "{} is out of range: allowed [1, 1000]",
                s.timing.physics_substeps
            ),
        );
    }
    match s.timing.max_steps {
        StepLimit::Steps(0) => c.push(
            "timing.max_steps",
            "0 is out of range: allowed [1, 4294967295]",
        ),
        StepLimit::Steps(_) => {}
        StepLimit::Auto(a) => {
            c.positive("timing.max_steps.slack", a.slack, 1000.0);
            if a.min_steps == 0 {
                c.push(
                    "timing.max_steps.min_steps",
                    "0 is out of range: allowed [1, 4294967295]",
                );
            }
            if let Some(v) = a.speed {
                c.positive("timing.max_steps.speed", v, 100.0);
            } else if !s.actions.iter().any(|a| a.v > 0.0) {
                c.push(
                    "timing.max_steps",
                    "Auto times the route at the fastest action's speed, but no action drives \
                     forward: give Auto(speed: ...)",
                );
            }
        }
    }
}

/// The action table: not empty, and every action reachable by the wheels.
fn actions(c: &mut Checker, s: &Scenario, robot_ok: bool) {
    let r = &s.robot;
    if s.actions.is_empty() {
        c.push(
            "actions",
            "the action table is empty: at least one action is needed",
        );
    }
    for (i, a) in s.actions.iter().enumerate() {
        let f = Indexed("actions", i);
        let ok = c.finite(format_args!("{f}.v"), a.v) & c.finite(format_args!("{f}.w"), a.w);
        if ok && robot_ok {
            let rim = a.v.abs() + a.w.abs() * r.axle_length * 0.5;
            if rim > r.max_speed + 1e-9 {
                c.push(
                    f.to_string(),
                    format!(
                        "needs a wheel rim speed of {rim:.3} m/s (|v| + |w| * axle_length / 2), \
                         above robot.max_speed = {}",
                        r.max_speed
                    ),
                );
            }
        }
    }
}

/// Geometric consistency on the derived floor map: posts, the start and people's spawn regions
/// must lie in free space.
fn placement(c: &mut Checker, s: &Scenario) {
    solids_on_floor(c, s);
    sweep::regions_on_floor(c, s);
    let map = FloorMap::from_scenario(s);
    gate_posts(c, s, &map);
    sweep::gates_apart(c, &map);
    sweep::work_spots_free(c, s, &map);
    // Routes are judged only on a world that is otherwise sound: a post 1e300 m away would
    // otherwise be walked along in grid steps for ever (found by fuzzing).
    if robot_start(c, s, &map) && c.issues.is_empty() {
        route::gate_routes(c, s, &map);
        if c.issues.is_empty() {
            drivable::follower_routes(c, s, &map);
        }
    }
    let mut regions_ok = true;
    for (i, region) in s.people.spawn_regions.iter().enumerate() {
        let f = Indexed("people.spawn_regions", i);
        if c.point(format_args!("{f}.min"), region.min)
            & c.point(format_args!("{f}.max"), region.max)
        {
            if region.min.0 > region.max.0 || region.min.1 > region.max.1 {
                c.push(
                    f.to_string(),
                    "region is reversed: min must be <= max on both axes",
                );
                regions_ok = false;
            } else if !has_free_spot(&map, v2(region.min), v2(region.max), s.people.radius) {
                c.push(f.to_string(), "spawn region has no free space for a person");
            }
        } else {
            regions_ok = false;
        }
    }
    let p = &s.people;
    if regions_ok && c.issues.is_empty() {
        people_routes::route_geometry(c, s, &map);
        people_flows::flow_geometry(c, s, &map);
    }
    let people_ok = p.radius.is_finite()
        && p.radius > 0.0
        && p.radius <= 10.0
        && p.start_clearance.is_finite()
        && p.count <= 10_000;
    if regions_ok && people_ok {
        capacity::people_capacity(c, s, &map);
    }
}

/// How far `p` lies outside the floor rectangle (0 on it).
fn distance_off_floor(s: &Scenario, p: (f64, f64)) -> f64 {
    let ((x0, y0), (x1, y1)) = s.floor.bounds();
    let dx = (x0 - p.0).max(p.0 - x1).max(0.0);
    let dy = (y0 - p.1).max(p.1 - y1).max(0.0);
    dx.hypot(dy)
}

/// Obstacles stand on the floor (their centre on it) and walls run on it (each end on it, give
/// or take half the wall's thickness): a solid off the floor is a typo, never a world.
fn solids_on_floor(c: &mut Checker, s: &Scenario) {
    let floor = format!("the floor is {}", describe_floor(s));
    for (i, o) in s.obstacles.iter().enumerate() {
        let center = match &o.shape {
            Shape::Box { center, .. } | Shape::Cylinder { center, .. } => *center,
        };
        let off = distance_off_floor(s, center);
        if off > 0.0 {
            c.push(
                format!("obstacles[{i}].shape.center"),
                format!(
                    "({}, {}) lies {off:.3} m outside the floor ({floor}); obstacles must stand on it",
                    center.0, center.1
                ),
            );
        }
    }
    for (i, w) in s.walls.iter().enumerate() {
        for (end, p) in [("from", w.from), ("to", w.to)] {
            let off = distance_off_floor(s, p);
            if off > w.thickness / 2.0 + 1e-9 {
                c.push(
                    format!("walls[{i}].{end}"),
                    format!(
                        "({}, {}) lies {off:.3} m outside the floor ({floor}); a wall may reach \
                         past the edge by at most half its thickness",
                        p.0, p.1
                    ),
                );
            }
        }
    }
}

/// Posts on the floor, outside every other solid, and openings wider than the robot.
fn gate_posts(c: &mut Checker, s: &Scenario, map: &FloorMap) {
    let r = &s.robot;
    let (lo, hi) = (map.origin, map.upper());
    let inside = |p: Vec2| p.x >= lo.x && p.y >= lo.y && p.x <= hi.x && p.y <= hi.y;
    for (i, g) in s.gates.iter().enumerate() {
        let geo = &map.gates[i];
        for (side, p) in [g.posts.0, g.posts.1].into_iter().enumerate() {
            let field = format!("gates[{i}].posts.{side}");
            if !inside(v2(p)) {
                c.push(
                    &field,
                    format!(
                        "post at ({}, {}) lies outside the floor {}",
                        p.0,
                        p.1,
                        describe_floor(s)
                    ),
                );
            }
            for solid in &map.solids {
                if matches!(solid.kind, SolidKind::Post { gate, .. } if gate == i) {
                    continue;
                }
                if solid.footprint.overlaps_circle(v2(p), g.post_radius) {
                    c.push(
                        &field,
                        format!("post at ({}, {}) lies inside {}", p.0, p.1, describe(solid)),
                    );
                }
            }
        }
        let need = 2.0 * r.footprint_radius;
        if geo.opening <= need {
            c.push(
                format!("gates[{i}].posts"),
                format!(
                    "gate opening between the posts is {:.3} m, narrower than the robot \
                     (2 * robot.footprint_radius = {need:.3} m)",
                    geo.opening.max(0.0)
                ),
            );
        }
    }
}

/// The robot's start pose or region must leave room for its footprint. True when it does.
fn robot_start(c: &mut Checker, s: &Scenario, map: &FloorMap) -> bool {
    let r = &s.robot;
    let before = c.issues.len();
    match &r.start {
        Start::Pose {
            position,
            heading_deg,
        } => {
            if c.point("robot.start.position", *position)
                & c.finite("robot.start.heading_deg", *heading_deg)
            {
                let p = v2(*position);
                if !map.is_free(p, r.footprint_radius) {
                    let what = map
                        .first_overlap(p, r.footprint_radius)
                        .map(|s| format!("overlaps {}", describe(s)))
                        .unwrap_or_else(|| "is not inside the floor".into());
                    c.push(
                        "robot.start.position",
                        format!(
                            "the robot's footprint at ({}, {}) {what}",
                            position.0, position.1
                        ),
                    );
                }
            }
        }
        Start::Region {
            min,
            max,
            heading_deg,
        } => {
            let ok = c.point("robot.start.min", *min)
                & c.point("robot.start.max", *max)
                & c.ordered("robot.start.heading_deg", *heading_deg, -3600.0, 3600.0);
            if ok {
                if min.0 > max.0 || min.1 > max.1 {
                    c.push(
                        "robot.start",
                        "region is reversed: min must be <= max on both axes",
                    );
                } else if !has_free_spot(map, v2(*min), v2(*max), r.footprint_radius) {
                    let centre = (v2(*min) + v2(*max)) * 0.5;
                    let what = map
                        .first_overlap(centre, r.footprint_radius)
                        .map(|s| format!(": it lies inside {}", describe(s)))
                        .unwrap_or_default();
                    c.push(
                        "robot.start",
                        format!("spawn region has no free space for the robot{what}"),
                    );
                }
            }
        }
    }
    c.issues.len() == before
}

/// Whether a disc of radius `r` is free at any point of a 16 x 16 grid of sample points in the
/// rectangle (stops at the first).
fn has_free_spot(map: &FloorMap, min: Vec2, max: Vec2, r: f64) -> bool {
    first_free_spot(map, min, max, r).is_some()
}

/// The first point of a 16 x 16 grid of sample points in the rectangle where a disc of radius
/// `r` is free.
fn first_free_spot(map: &FloorMap, min: Vec2, max: Vec2, r: f64) -> Option<Vec2> {
    const N: usize = 16;
    (0..N * N).find_map(|k| {
        let fx = ((k / N) as f64 + 0.5) / N as f64;
        let fy = ((k % N) as f64 + 0.5) / N as f64;
        let p = Vec2::new(min.x + fx * (max.x - min.x), min.y + fy * (max.y - min.y));
        map.is_free(p, r).then_some(p)
    })
}
