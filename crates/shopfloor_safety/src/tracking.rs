//! People perceived by the lidar and the static map, no ground truth: the hits of a scan that
//! no solid of the map explains are split into clusters (consecutive beams whose points lie
//! within [`CLUSTER_GAP`] of each other), each cluster becomes a person estimate (a circle of the
//! assumed person radius fitted to its points by Gauss-Newton, started from the centroid
//! pushed away from the sensor by `2 r / pi`, where the centroid of a disc's visible half
//! lies), and estimates are tracked from scan to scan by greedy nearest-neighbour
//! association within [`ASSOCIATION_GATE`], the velocity from consecutive positions
//! (exponentially smoothed). A track is dropped when no estimate matches it.
//!
//! [`PeopleTrackingPlugin`] runs the tracker on every robot with a lidar, after each scan (in
//! `SimSystems::Perceive`, so a policy acting on the new observation sees the tracks of the same
//! scan), into the robot's [`PerceivedPeople`]. The evasive rule ([`crate::evasion`]) and the
//! `orca:perceived` baseline policy read them; `tests/safety_evasion.rs` measures them against
//! the ground truth.

use bevy_ecs::prelude::*;
use shopfloor_core::components::{Pose2, Robot};
use shopfloor_core::floor_map::FloorMap;
use shopfloor_core::geometry::Vec2;
use shopfloor_core::scenario::EvasionConfig;
use shopfloor_core::schedule::{Plugin, ResetSystems, SimBuilder};
use shopfloor_sensors::LidarScan;
use shopfloor_sensors::SensorSystems;
use shopfloor_sensors::lidar::{Lidar, LidarSensor};

pub use shopfloor_core::perception::{ASSOCIATION_GATE, PerceivedPeople, Track};

/// Tracks the people the lidar sees (see the module docs) whenever the robot has a lidar; the
/// map tolerance and person radius are `safety.evasion`'s (its defaults when it is not set).
/// Add it after `shopfloor_sensors::SensorsPlugin`.
#[derive(Debug, Clone, Copy, Default)]
pub struct PeopleTrackingPlugin;

/// What the tracker assumes.
#[derive(Resource, Debug, Clone, Copy)]
struct TrackerSettings {
    map_tolerance: f64,
    person_radius: f64,
}

impl Plugin for PeopleTrackingPlugin {
    fn build(&self, sim: &mut SimBuilder) {
        let cfg = sim.scenario().safety.evasion.clone().unwrap_or_default();
        let robot = crate::tracking::robot_with_lidar(sim.world_mut());
        let world = sim.world_mut();
        let Some(robot) = robot else {
            return;
        };
        let settings = settings(&cfg);
        world.entity_mut(robot).insert(PerceivedPeople {
            person_radius: settings.person_radius,
            ..PerceivedPeople::default()
        });
        sim.insert_resource(settings)
            .add_reset_systems(ResetSystems::Init, clear_tracks)
            .add_perceive_systems(|| {
                track_people
                    .after(SensorSystems::Lidar)
                    .before(SensorSystems::Assemble)
            });
    }

    fn name(&self) -> &str {
        "people_tracking"
    }
}

/// The robot entity when it carries a lidar (what the lidar rules and the tracker need).
pub(crate) fn robot_with_lidar(world: &mut World) -> Option<Entity> {
    world
        .query_filtered::<Entity, (With<Robot>, With<LidarScan>)>()
        .iter(world)
        .next()
}

fn settings(cfg: &EvasionConfig) -> TrackerSettings {
    TrackerSettings {
        map_tolerance: cfg.map_tolerance_m,
        person_radius: cfg.person_radius_m,
    }
}

fn clear_tracks(mut q: Query<&mut PerceivedPeople, With<Robot>>) {
    for mut people in &mut q {
        people.clear();
    }
}

/// After each fresh scan: its estimates continue the tracks.
fn track_people(
    settings: Res<TrackerSettings>,
    map: Res<FloorMap>,
    mut q: Query<(&Pose2, &LidarSensor, &LidarScan, &mut PerceivedPeople), With<Robot>>,
) {
    for (pose, sensor, scan, mut people) in &mut q {
        if !scan.fresh {
            continue;
        }
        let found = estimates(
            sensor.0.lidar(),
            scan,
            *pose,
            &map,
            settings.map_tolerance,
            settings.person_radius,
        );
        people.update(&found, scan.time);
    }
}

/// Points of one person lie within this of their neighbours, metres.
pub const CLUSTER_GAP: f64 = 0.3;

/// Person-centre estimates from a scan: the unmapped hits, clustered.
pub fn estimates(
    lidar: &Lidar,
    scan: &LidarScan,
    pose: Pose2,
    map: &FloorMap,
    map_tolerance: f64,
    person_radius: f64,
) -> Vec<Vec2> {
    let origin = lidar.origin(pose);
    let sensor = Vec2::new(origin[0], origin[1]);
    let mut clusters: Vec<(usize, usize, Vec2, Vec<Vec2>)> = Vec::new();
    let solids = map.distances();
    let beams = scan
        .ranges
        .iter()
        .zip(&scan.hits)
        .zip(lidar.beam_directions(pose));
    for (k, ((&range, &hit), d)) in beams.enumerate() {
        if !hit {
            continue;
        }
        let p = sensor + Vec2::new(d[0], d[1]) * f64::from(range);
        if solids.within(p, map_tolerance) {
            continue;
        }
        match clusters.last_mut() {
            Some((_, last, _, points))
                if *last + 1 == k && (points[points.len() - 1] - p).norm() <= CLUSTER_GAP =>
            {
                *last = k;
                points.push(p);
            }
            _ => clusters.push((k, k, p, vec![p])),
        }
    }
    // A full fan wraps: the first and the last cluster may be one person seen across beam 0.
    if clusters.len() > 1 {
        let n = scan.ranges.len();
        let (first, last) = (&clusters[0], &clusters[clusters.len() - 1]);
        if first.0 == 0
            && last.1 == n - 1
            && (first.3[0] - last.3[last.3.len() - 1]).norm() <= CLUSTER_GAP
        {
            let last = clusters.pop().expect("two clusters");
            clusters[0].3.extend(last.3);
        }
    }
    clusters
        .into_iter()
        .map(|(_, _, _, points)| fit_person(&points, sensor, person_radius))
        .collect()
}

/// The centre of a circle of radius `r` through `points` (seen from `sensor`), least squares.
fn fit_person(points: &[Vec2], sensor: Vec2, r: f64) -> Vec2 {
    let centroid = points.iter().fold(Vec2::zeros(), |a, p| a + p) / points.len() as f64;
    let away = centroid - sensor;
    let norm = away.norm();
    let start = if norm > 0.0 {
        centroid + away * (2.0 * r / std::f64::consts::PI / norm)
    } else {
        centroid
    };
    if points.len() < 3 {
        return start;
    }
    let mut c = start;
    for _ in 0..8 {
        let (mut a, mut b, mut d, mut gx, mut gy) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for p in points {
            let diff = c - p;
            let dist = diff.norm();
            if dist < 1e-9 {
                continue;
            }
            let u = diff / dist;
            let res = dist - r;
            a += u.x * u.x;
            b += u.x * u.y;
            d += u.y * u.y;
            gx += u.x * res;
            gy += u.y * res;
        }
        let det = a * d - b * b;
        if det.abs() < 1e-9 {
            break;
        }
        let step = Vec2::new((d * gx - b * gy) / det, (a * gy - b * gx) / det);
        c -= step;
        if step.norm() < 1e-6 {
            break;
        }
    }
    // A fit that wandered (points on a nearly straight arc) falls back to the first guess.
    if (c - start).norm() > r { start } else { c }
}
