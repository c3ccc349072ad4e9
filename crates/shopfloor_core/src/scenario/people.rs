//! Scenario sections for people walking on the floor (models in `shopfloor_core::people`
//! and in outside plugins such as `shopfloor_social_force`).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::{Appearance, Rgb, Xy};

/// People walking on the floor: `count` people walking where their model sends them, plus
/// the authored people of `routes` and the people `flows` bring onto the floor and take off it
/// (see docs/people.md "Authored people" and "Flows").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PeopleConfig {
    /// How many people (default 0).
    #[serde(default)]
    pub count: u32,
    /// Motion model by name: `random_walk` (default), `worker`, or one a plugin registers
    /// (`social_force` from `shopfloor_social_force`).
    #[serde(default = "default_model")]
    pub model: String,
    /// Rectangles people spawn in; empty means anywhere in free space.
    #[serde(default)]
    pub spawn_regions: Vec<Region>,
    /// Walking speed range, m/s (default 0.4 to 1.2).
    #[serde(default = "default_speed")]
    pub speed: (f64, f64),
    /// Pause range at each waypoint, seconds (default 0 to 2).
    #[serde(default = "default_pause")]
    pub pause_s: (f64, f64),
    /// Body radius, metres (default 0.25).
    #[serde(default = "default_radius")]
    pub radius: f64,
    /// Body height, metres (default 1.75).
    #[serde(default = "default_height")]
    pub height: f64,
    /// Colour of `Cylinder` bodies seen by the camera (`appearance.body: Human` draws clothing
    /// from `appearance.clothing` instead).
    #[serde(default = "default_colour")]
    pub colour: Rgb,
    /// How the camera sees people: plain cylinders (default) or human silhouettes with drawn
    /// sizes and colours (skipped when default, so scenarios without it serialise and hash as
    /// before it existed).
    #[serde(default, skip_serializing_if = "Appearance::is_default")]
    pub appearance: Appearance,
    /// People never spawn closer than this to the robot's start, metres (default 2).
    #[serde(default = "default_clearance")]
    pub start_clearance: f64,
    /// Model parameters by name; each model documents its own and their defaults.
    #[serde(default)]
    pub params: BTreeMap<String, f64>,
    /// Authored people: each route is walked by one person or a group (besides the `count`
    /// people the model sends to random goals). Skipped when empty, so scenarios without it
    /// serialise and hash as before it existed.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub routes: Vec<PersonRoute>,
    /// Named rectangles a route's waypoint can draw its point from (`In("door")`).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub regions: BTreeMap<String, Region>,
    /// Flows: people who enter the floor in a source region at a seeded rate, walk to a sink
    /// region and leave the floor there. Skipped when empty, so scenarios without it
    /// serialise and hash as before it existed.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub flows: Vec<PersonFlow>,
}

impl PeopleConfig {
    /// How many people the floor can hold at once: the `count` random walkers, every
    /// authored route's group and every flow's `cap` (person indices run in that order).
    pub fn total(&self) -> u32 {
        self.count
            .saturating_add(
                self.routes
                    .iter()
                    .map(|r| r.group)
                    .fold(0u32, u32::saturating_add),
            )
            .saturating_add(
                self.flows
                    .iter()
                    .map(|f| f.cap)
                    .fold(0u32, u32::saturating_add),
            )
    }

    /// The fastest walking speed any person may draw, m/s.
    pub fn top_speed(&self) -> f64 {
        self.routes
            .iter()
            .filter_map(|r| r.speed)
            .chain(self.flows.iter().filter_map(|f| f.speed))
            .fold(self.speed.0.max(self.speed.1), |m, (a, b)| m.max(a).max(b))
    }

    /// The route a person of flow `k` walks: a free point of its source region, its `via`
    /// waypoints, then a free point of its sink region, once, with the flow's speeds, pauses
    /// and group.
    pub fn flow_route(&self, k: usize) -> PersonRoute {
        let f = &self.flows[k];
        let waypoints = std::iter::once(Waypoint::In(f.from.clone()))
            .chain(f.via.iter().cloned())
            .chain(std::iter::once(Waypoint::In(f.to.clone())))
            .collect();
        PersonRoute {
            waypoints,
            mode: RouteMode::Once,
            group: f.group,
            speed: f.speed,
            pause_s: Some(f.pause_s),
            start_s: zero_range(),
            jitter_m: 0.0,
        }
    }
}

/// A flow of people: arrivals at a seeded rate (a Poisson process, `per_minute` on average)
/// enter the floor at free points of the `from` region, walk through `via` to a free point
/// of the `to` region and leave the floor there. An arrival that finds the flow at its `cap`,
/// or no free spot in its source (people or the robot in the way), waits and enters as soon
/// as there is room, so arrivals are delayed, never lost.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PersonFlow {
    /// Source: the name of the `people.regions` rectangle people enter in (a door, a dock).
    pub from: String,
    /// Sink: the name of the `people.regions` rectangle people walk to and leave the floor in.
    pub to: String,
    /// Waypoints walked between source and sink (default none).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub via: Vec<Waypoint>,
    /// Arrivals per minute on average, above 0 and at most 600.
    pub per_minute: f64,
    /// The most people of this flow on the floor at once, 1-256 (default 8).
    #[serde(default = "default_cap")]
    pub cap: u32,
    /// Seconds before the flow starts (default 0).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub start_s: f64,
    /// How many people the flow brings in an episode in all (default: no limit).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limit: Option<u32>,
    /// Walking speed range per leg, m/s (default `people.speed`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed: Option<(f64, f64)>,
    /// Pause at each `via` waypoint, seconds (default 0 to 0: people walk through).
    #[serde(default = "zero_range", skip_serializing_if = "is_zero_range")]
    pub pause_s: (f64, f64),
    /// How many people each arrival is, 1-5 (default 1): a group enters together and walks
    /// abreast to the sink, as a route's group does; `cap` counts people, so it holds at
    /// least one group.
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub group: u32,
    /// Arrivals already on the floor when the episode starts (default 0), spread along the
    /// route between source and sink and walking on to the sink, so an episode starts in the
    /// flow's steady state rather than on an empty floor. They count against `cap`, not
    /// against `limit`.
    #[serde(default, skip_serializing_if = "is_zero_u32")]
    pub initial: u32,
}

fn default_cap() -> u32 {
    8
}
fn is_one(n: &u32) -> bool {
    *n == 1
}
fn is_zero_u32(n: &u32) -> bool {
    *n == 0
}

/// A route walked by one person or a group of 2-5 walking abreast.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PersonRoute {
    /// Where to walk, in order; the first waypoint is where the route's people start. One
    /// waypoint makes a standing person or group.
    pub waypoints: Vec<Waypoint>,
    /// What happens after the last waypoint (default `Once`: stand there).
    #[serde(default)]
    pub mode: RouteMode,
    /// How many people walk the route together, 1-5 (default 1); they walk side by side,
    /// `people.radius * 2 + 0.3` m apart across the walking direction, with shared speeds and
    /// pauses, and a standing group stands in a ring around its waypoint.
    #[serde(default = "one")]
    pub group: u32,
    /// Walking speed range per leg, m/s (default `people.speed`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed: Option<(f64, f64)>,
    /// Pause at each waypoint reached, seconds (default `people.pause_s`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pause_s: Option<(f64, f64)>,
    /// Wait before walking the first leg, seconds (default 0 to 0).
    #[serde(default = "zero_range", skip_serializing_if = "is_zero_range")]
    pub start_s: (f64, f64),
    /// Every `At` waypoint moves by up to this much on each axis, drawn per episode, metres
    /// (default 0); a jittered point that is not free stays where it was written.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub jitter_m: f64,
}

/// A waypoint of a [`PersonRoute`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Waypoint {
    /// A point on the floor, metres: `At(4.0, 2.5)`.
    At(f64, f64),
    /// A free point drawn in the named region of `people.regions` each time the route
    /// heads there: `In("door")`.
    In(String),
}

/// What a route's people do after its last waypoint.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum RouteMode {
    /// Stand at the last waypoint for the rest of the episode.
    #[default]
    Once,
    /// Walk on to the first waypoint and round again.
    Loop,
    /// Walk the waypoints back in reverse order, and forth again.
    BackAndForth,
}

fn one() -> u32 {
    1
}
fn zero_range() -> (f64, f64) {
    (0.0, 0.0)
}
fn is_zero_range(r: &(f64, f64)) -> bool {
    *r == (0.0, 0.0)
}
fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

/// An axis-aligned rectangle on the floor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Region {
    /// Lower corner, metres.
    pub min: Xy,
    /// Upper corner, metres.
    pub max: Xy,
}

fn default_model() -> String {
    "random_walk".into()
}
fn default_speed() -> (f64, f64) {
    (0.4, 1.2)
}
fn default_pause() -> (f64, f64) {
    (0.0, 2.0)
}
fn default_radius() -> f64 {
    0.25
}
fn default_height() -> f64 {
    1.75
}
fn default_colour() -> Rgb {
    Rgb(0.95, 0.75, 0.2)
}
fn default_clearance() -> f64 {
    2.0
}

impl Default for PeopleConfig {
    fn default() -> Self {
        Self {
            count: 0,
            model: default_model(),
            spawn_regions: Vec::new(),
            speed: default_speed(),
            pause_s: default_pause(),
            radius: default_radius(),
            height: default_height(),
            colour: default_colour(),
            appearance: Appearance::default(),
            start_clearance: default_clearance(),
            params: BTreeMap::new(),
            routes: Vec::new(),
            regions: BTreeMap::new(),
            flows: Vec::new(),
        }
    }
}
