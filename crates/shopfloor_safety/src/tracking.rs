//! People perceived by the lidar and the static map, no ground truth: the hits of a scan that
//! no solid of the map explains are split into clusters (consecutive beams whose points lie
//! within [`CLUSTER_GAP`] of each other), each cluster becomes a person estimate (a circle of the
//! assumed person radius fitted to its points by Gauss-Newton, started from the centroid
//! pushed away from the sensor by `2 r / pi`, where the centroid of a disc's visible half
//! lies), and estimates are tracked from scan to scan by greedy nearest-neighbour
//! association within [`ASSOCIATION_GATE`], the velocity from consecutive positions
//! (exponentially smoothed). A track is dropped when no estimate matches it.
//!
//! Used by the evasive rule ([`crate::evasion`]); the robot's [`PerceivedPeople`] holds the
//! tracks for recorders and tests. `tests/safety_evasion.rs` measures the estimates against
//! the ground truth.

use bevy_ecs::prelude::*;
use shopfloor_core::components::Pose2;
use shopfloor_core::floor_map::FloorMap;
use shopfloor_core::geometry::Vec2;
use shopfloor_sensors::LidarScan;
use shopfloor_sensors::lidar::Lidar;

/// Points of one person lie within this of their neighbours, metres.
pub const CLUSTER_GAP: f64 = 0.3;
/// An estimate continues a track when it lies within this of the track, metres.
pub const ASSOCIATION_GATE: f64 = 0.6;
/// Weight of the newest velocity in the smoothed one.
const VELOCITY_WEIGHT: f64 = 0.5;

/// One tracked person.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Track {
    /// Estimated centre, world frame, metres.
    pub position: Vec2,
    /// Estimated velocity, world frame, m/s (zero until seen twice).
    pub velocity: Vec2,
    /// Scans this track has been seen in.
    pub seen: u32,
}

/// The tracks of the people the lidar sees, on the robot.
#[derive(Component, Debug, Clone, Default, PartialEq)]
pub struct PerceivedPeople {
    /// Current tracks.
    pub tracks: Vec<Track>,
    /// Time of the scan they come from, seconds.
    pub time: f64,
}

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
    for (k, (&range, &hit)) in scan.ranges.iter().zip(&scan.hits).enumerate() {
        if !hit {
            continue;
        }
        let d = lidar.beam_direction(pose, k);
        let p = sensor + Vec2::new(d[0], d[1]) * f64::from(range);
        if map.clearance(p) <= map_tolerance {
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

impl PerceivedPeople {
    /// Forgets every track.
    pub fn clear(&mut self) {
        self.tracks.clear();
        self.time = 0.0;
    }

    /// Continues the tracks with the estimates of a scan taken at `time`.
    pub fn update(&mut self, estimates: &[Vec2], time: f64) {
        let dt = time - self.time;
        let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
        for (t, track) in self.tracks.iter().enumerate() {
            for (e, p) in estimates.iter().enumerate() {
                let d = (p - track.position).norm();
                if d <= ASSOCIATION_GATE {
                    pairs.push((d, t, e));
                }
            }
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
        let mut track_used = vec![false; self.tracks.len()];
        let mut estimate_used = vec![false; estimates.len()];
        let mut next = Vec::with_capacity(estimates.len());
        for (_, t, e) in pairs {
            if track_used[t] || estimate_used[e] {
                continue;
            }
            track_used[t] = true;
            estimate_used[e] = true;
            let old = self.tracks[t];
            let measured = if dt > 0.0 {
                (estimates[e] - old.position) / dt
            } else {
                old.velocity
            };
            let velocity = if old.seen == 1 {
                measured
            } else {
                old.velocity * (1.0 - VELOCITY_WEIGHT) + measured * VELOCITY_WEIGHT
            };
            next.push(Track {
                position: estimates[e],
                velocity,
                seen: old.seen + 1,
            });
        }
        for (e, p) in estimates.iter().enumerate() {
            if !estimate_used[e] {
                next.push(Track {
                    position: *p,
                    velocity: Vec2::zeros(),
                    seen: 1,
                });
            }
        }
        self.tracks = next;
        self.time = time;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tracks_follow_estimates_and_learn_their_velocity() {
        let mut people = PerceivedPeople::default();
        people.update(&[Vec2::new(1.0, 0.0), Vec2::new(5.0, 5.0)], 0.0);
        assert_eq!(people.tracks.len(), 2);
        assert!(people.tracks.iter().all(|t| t.seen == 1));
        people.update(&[Vec2::new(5.0, 5.1), Vec2::new(1.1, 0.0)], 0.1);
        let near = people
            .tracks
            .iter()
            .find(|t| t.position.x < 2.0)
            .expect("tracked");
        assert_eq!(near.seen, 2);
        assert!((near.velocity - Vec2::new(1.0, 0.0)).norm() < 1e-9);
        // Too far from every track: a new one; the unmatched old one is dropped.
        people.update(&[Vec2::new(1.2, 0.0), Vec2::new(9.0, 1.0)], 0.2);
        assert_eq!(people.tracks.len(), 2);
        assert!(people.tracks.iter().any(|t| t.seen == 3));
        assert!(
            people
                .tracks
                .iter()
                .any(|t| t.seen == 1 && t.position.x == 9.0)
        );
    }
}
