//! People as the robot's sensors perceive them, no ground truth: [`PerceivedPeople`], the
//! tracks a tracker keeps on the robot (the lidar tracker of `shopfloor_safety::tracking` in
//! the bundled plugins), and the association that continues tracks from one set of position
//! estimates to the next: greedy nearest neighbour within [`ASSOCIATION_GATE`], velocity from
//! consecutive positions, exponentially smoothed; a track no estimate matches is dropped.
//!
//! Safety rules read the tracks (the evasive rule), and so may policies, through
//! [`PolicyContext::perceived_people`](crate::policy::PolicyContext::perceived_people) (the
//! `orca:perceived` baseline).

use bevy_ecs::prelude::*;

use crate::geometry::Vec2;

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
    /// The person radius the tracker assumes, metres (what a planner should keep clear of).
    pub person_radius: f64,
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
