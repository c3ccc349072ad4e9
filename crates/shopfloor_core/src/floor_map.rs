//! The static floor map derived from a scenario: every wall, obstacle, box of a ROS map's
//! occupied cells and post as a solid with a footprint, a height, a colour and a kind, plus the
//! gates' geometry. Physics, the camera,
//! planning, spawning, validation and plots all read the world through this one description.

use bevy_ecs::prelude::Resource;

use crate::geometry::{Footprint, PreparedFootprint, Vec2, v2};
use crate::scenario::{Rgb, Scenario, Shape};

/// What a solid (or a moving body) is; the camera labels and collision kinds derive from it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum SolidKind {
    /// `walls[i]` of the scenario; perimeter walls follow the listed ones.
    Wall(usize),
    /// `obstacles[i]`.
    Obstacle(usize),
    /// Box `i` of the scenario's ROS map (its occupied cells merged into boxes); seen and hit
    /// as a wall.
    Map(usize),
    /// Post `side` (0 left, 1 right) of `gates[gate]`.
    Post {
        /// Gate index.
        gate: usize,
        /// 0 for the left post, 1 for the right.
        side: usize,
    },
    /// Person `i`.
    Person(usize),
    /// The robot.
    Robot,
}

impl SolidKind {
    /// Packs the kind into rapier's collider `user_data`.
    pub fn to_user_data(self) -> u128 {
        let (tag, a, b) = match self {
            SolidKind::Wall(i) => (1u128, i as u128, 0u128),
            SolidKind::Obstacle(i) => (2, i as u128, 0),
            SolidKind::Post { gate, side } => (3, gate as u128, side as u128),
            SolidKind::Person(i) => (4, i as u128, 0),
            SolidKind::Robot => (5, 0, 0),
            SolidKind::Map(i) => (6, i as u128, 0),
        };
        tag | (a << 8) | (b << 72)
    }

    /// Unpacks [`SolidKind::to_user_data`].
    pub fn from_user_data(data: u128) -> Option<Self> {
        let a = ((data >> 8) & u64::MAX as u128) as usize;
        let b = (data >> 72) as usize;
        Some(match data & 0xff {
            1 => SolidKind::Wall(a),
            2 => SolidKind::Obstacle(a),
            3 => SolidKind::Post { gate: a, side: b },
            4 => SolidKind::Person(a),
            5 => SolidKind::Robot,
            6 => SolidKind::Map(a),
            _ => return None,
        })
    }
}

/// A static vertical prism on the floor.
#[derive(Debug, Clone, PartialEq)]
pub struct Solid {
    /// Footprint on the floor.
    pub footprint: Footprint,
    /// Height above the floor, metres.
    pub height: f64,
    /// Surface colour.
    pub colour: Rgb,
    /// What it is.
    pub kind: SolidKind,
}

/// The geometry of one gate.
#[derive(Debug, Clone, PartialEq)]
pub struct GateGeometry {
    /// Left post centre.
    pub left: Vec2,
    /// Right post centre.
    pub right: Vec2,
    /// Midpoint between the posts: the target of the progress reward.
    pub mid: Vec2,
    /// Unit vector of the direction the robot must pass in.
    pub forward: Vec2,
    /// Post radius.
    pub post_radius: f64,
    /// Free opening between the posts' surfaces.
    pub opening: f64,
}

impl GateGeometry {
    /// Unit vector from the left post to the right post.
    pub fn across(&self) -> Vec2 {
        (self.right - self.left).normalize()
    }
}

/// A map's solids prepared for distance queries ([`FloorMap::distances`]): each prepared
/// footprint with the radius of a disc about its centre that holds it.
#[derive(Debug, Clone)]
pub struct SolidDistances(Vec<(PreparedFootprint, f64)>);

impl SolidDistances {
    /// Whether some solid lies within `d` of `p` (`clearance(p) <= d`), stopping at the first;
    /// a solid whose bounding disc is farther than `d` is passed over without its distance.
    pub fn within(&self, p: Vec2, d: f64) -> bool {
        self.0.iter().any(|(f, r)| {
            let reach = d + r + 1e-9;
            (p - f.center()).norm_squared() <= reach * reach && f.distance(p) <= d
        })
    }
}

/// All static solids and gates of a scenario.
#[derive(Debug, Clone, PartialEq, Resource)]
pub struct FloorMap {
    /// The floor's lower-left corner (`floor.origin`).
    pub origin: Vec2,
    /// Floor extent (x, y) from the origin.
    pub size: Vec2,
    /// Floor colour.
    pub floor_colour: Rgb,
    /// Walls (listed and perimeter), obstacles, map boxes and posts, in that order.
    pub solids: Vec<Solid>,
    /// Gate geometry in mission order.
    pub gates: Vec<GateGeometry>,
}

impl FloorMap {
    /// Derives the map from a scenario (which should have passed validation).
    pub fn from_scenario(s: &Scenario) -> Self {
        let mut solids = Vec::new();
        let mut wall_index = 0;
        for w in &s.walls {
            solids.push(Solid {
                footprint: Footprint::wall(v2(w.from), v2(w.to), w.thickness),
                height: w.height,
                colour: w.colour,
                kind: SolidKind::Wall(wall_index),
            });
            wall_index += 1;
        }
        if let Some(p) = &s.floor.perimeter {
            let ((x0, y0), (x1, y1)) = s.floor.bounds();
            let h = p.thickness * 0.5;
            let corners = [
                (x0 - h, y0 - h),
                (x1 + h, y0 - h),
                (x1 + h, y1 + h),
                (x0 - h, y1 + h),
            ];
            for i in 0..4 {
                let a = corners[i];
                let b = corners[(i + 1) % 4];
                solids.push(Solid {
                    footprint: Footprint::wall(v2(a), v2(b), p.thickness),
                    height: p.height,
                    colour: p.colour,
                    kind: SolidKind::Wall(wall_index),
                });
                wall_index += 1;
            }
        }
        for (i, o) in s.obstacles.iter().enumerate() {
            solids.push(Solid {
                footprint: obstacle_footprint(&o.shape),
                height: o.height,
                colour: o.colour,
                kind: SolidKind::Obstacle(i),
            });
        }
        if let Some(m) = &s.map
            && let Some(grid) = m.grid()
        {
            for (i, rect) in grid.rects.iter().enumerate() {
                let (lo, hi) = grid.rect_bounds(rect);
                solids.push(Solid {
                    footprint: Footprint::Rect {
                        center: Vec2::new((lo.0 + hi.0) * 0.5, (lo.1 + hi.1) * 0.5),
                        half: Vec2::new((hi.0 - lo.0) * 0.5, (hi.1 - lo.1) * 0.5),
                        yaw: 0.0,
                    },
                    height: m.height,
                    colour: m.colour,
                    kind: SolidKind::Map(i),
                });
            }
        }
        let mut gates = Vec::new();
        for (g, gate) in s.gates.iter().enumerate() {
            let left = v2(gate.posts.0);
            let right = v2(gate.posts.1);
            for (side, c) in [left, right].into_iter().enumerate() {
                solids.push(Solid {
                    footprint: Footprint::Circle {
                        center: c,
                        radius: gate.post_radius,
                    },
                    height: gate.post_height,
                    colour: gate.colour,
                    kind: SolidKind::Post { gate: g, side },
                });
            }
            let across = right - left;
            let len = across.norm();
            let forward = if len > 0.0 {
                Vec2::new(-across.y, across.x) / len
            } else {
                Vec2::new(1.0, 0.0)
            };
            gates.push(GateGeometry {
                left,
                right,
                mid: (left + right) * 0.5,
                forward,
                post_radius: gate.post_radius,
                opening: len - 2.0 * gate.post_radius,
            });
        }
        FloorMap {
            origin: v2(s.floor.origin),
            size: v2(s.floor.size),
            floor_colour: s.floor.colour,
            solids,
            gates,
        }
    }

    /// Distance from `p` to the nearest solid (0 inside one); infinity on an empty map.
    pub fn clearance(&self, p: Vec2) -> f64 {
        self.solids
            .iter()
            .map(|s| s.footprint.distance(p))
            .fold(f64::INFINITY, f64::min)
    }

    /// The solids' distances with their rotations worked out once, for many queries (a
    /// lidar scan's hits): the same answers as [`Self::clearance`], bit for bit.
    pub fn distances(&self) -> SolidDistances {
        SolidDistances(
            self.solids
                .iter()
                .map(|s| (s.footprint.prepared(), s.footprint.bounding_radius()))
                .collect(),
        )
    }

    /// The first solid a disc of radius `r` at `p` overlaps.
    pub fn first_overlap(&self, p: Vec2, r: f64) -> Option<&Solid> {
        self.solids
            .iter()
            .find(|s| s.footprint.overlaps_circle(p, r))
    }

    /// Whether a disc of radius `r` at `p` lies inside the floor's extent.
    pub fn contains_disc(&self, p: Vec2, r: f64) -> bool {
        let (lo, hi) = (self.origin, self.origin + self.size);
        p.x - r >= lo.x && p.y - r >= lo.y && p.x + r <= hi.x && p.y + r <= hi.y
    }

    /// The floor's upper-right corner.
    pub fn upper(&self) -> Vec2 {
        self.origin + self.size
    }

    /// The floor's centre.
    pub fn centre(&self) -> Vec2 {
        self.origin + self.size * 0.5
    }

    /// Whether a disc of radius `r` at `p` is inside the floor and touches no solid.
    pub fn is_free(&self, p: Vec2, r: f64) -> bool {
        self.contains_disc(p, r) && self.first_overlap(p, r).is_none()
    }

    /// The floor diagonal, used to normalise distances.
    pub fn diagonal(&self) -> f64 {
        self.size.norm()
    }
}

/// The footprint of an obstacle shape.
pub fn obstacle_footprint(shape: &Shape) -> Footprint {
    match *shape {
        Shape::Box {
            center,
            size,
            yaw_deg,
        } => Footprint::Rect {
            center: v2(center),
            half: Vec2::new(size.0 * 0.5, size.1 * 0.5),
            yaw: yaw_deg.to_radians(),
        },
        Shape::Cylinder { center, radius } => Footprint::Circle {
            center: v2(center),
            radius,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn user_data_round_trip() {
        for k in [
            SolidKind::Wall(7),
            SolidKind::Obstacle(0),
            SolidKind::Post { gate: 3, side: 1 },
            SolidKind::Person(12),
            SolidKind::Robot,
            SolidKind::Map(41),
        ] {
            assert_eq!(SolidKind::from_user_data(k.to_user_data()), Some(k));
        }
        assert_eq!(SolidKind::from_user_data(0), None);
    }

    #[test]
    fn prepared_distances_answer_as_clearance_does() {
        use rand::{RngExt, SeedableRng};
        let map = FloorMap::from_scenario(&Scenario::bundled("factory").unwrap());
        let turned = map
            .solids
            .iter()
            .filter(|s| matches!(s.footprint, Footprint::Rect { yaw, .. } if yaw != 0.0));
        assert!(turned.count() > 0, "factory has turned solids to check");
        let solids = map.distances();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for _ in 0..20_000 {
            let p = map.origin
                + Vec2::new(
                    rng.random_range(-1.0..map.size.x + 1.0),
                    rng.random_range(-1.0..map.size.y + 1.0),
                );
            let d = rng.random_range(0.0..0.5);
            assert_eq!(
                solids.within(p, d),
                map.clearance(p) <= d,
                "at {p:?} within {d}"
            );
            // On the edge of the tolerance too.
            let c = map.clearance(p);
            assert!(solids.within(p, c));
        }
    }
}
