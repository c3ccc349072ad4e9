//! The lidar's confirmation of a camera brake (`safety.lidar_check`): the detector fires on
//! what looks like a person; the lidar tracker ([`crate::tracking`]) says whether something
//! the static map does not explain stands within the near distance in the camera's view. A
//! person the camera sees near is such a thing; a post, a machine or a person beyond the near
//! distance is not, so requiring both removes the camera's false alarms on mapped objects and
//! its range errors at the boundary.
//!
//! With `safety.lidar_check.way_horizon_s`, only a track **in the robot's way** confirms
//! ([`RobotWay`]): one the robot would come near driving the policy's command, the person
//! walking straight on. People walking away or crossing ahead then no longer hold the robot.

use shopfloor_core::components::Pose2;
use shopfloor_core::perception::{PerceivedPeople, Track};
use shopfloor_sensors::camera::ColumnCamera;

use crate::evasion::arc_step;

/// Step of the way's roll-out, seconds.
const WAY_DT: f64 = 0.1;

/// The robot's way over the next seconds: the command it would drive, for how long, and how
/// near a track must come to be in it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotWay {
    /// The command the robot would drive, `(v, w)`.
    pub command: (f64, f64),
    /// How long it drives it, seconds.
    pub horizon_s: f64,
    /// Centre-to-centre distance under which a track is in the way (footprint radius plus the
    /// tracker's person radius plus the clearance), metres.
    pub reach_m: f64,
}

impl RobotWay {
    /// Whether `track`, walking straight on at its velocity, comes within `reach_m` of the
    /// robot driving `command` from `pose`, at any step of the horizon (now included).
    pub fn blocked_by(&self, pose: Pose2, track: &Track) -> bool {
        let steps = (self.horizon_s / WAY_DT).ceil() as usize;
        let (mut x, mut y, mut th) = (pose.x, pose.y, pose.theta);
        let (v, w) = self.command;
        for k in 0..=steps {
            let q = track.position + track.velocity * (k as f64 * WAY_DT);
            if (q.x - x).hypot(q.y - y) < self.reach_m {
                return true;
            }
            (x, y, th) = arc_step((x, y, th), (v, w), WAY_DT);
        }
        false
    }
}

/// The depth along the camera's optical axis of the nearest point of the nearest tracked person
/// inside the camera's horizontal field of view, metres; `None` when no track is in view. A
/// track counts as in view when any part of its disc (the tracker's person radius) is. With a
/// `way`, only tracks in it ([`RobotWay::blocked_by`]) count.
pub fn nearest_track_depth(
    camera: &ColumnCamera,
    pose: Pose2,
    people: &PerceivedPeople,
    way: Option<&RobotWay>,
) -> Option<f64> {
    let (centre, fwd, right) = camera.frame(pose);
    let half_tan = camera.half_fov_tan();
    let r = people.person_radius;
    people
        .tracks
        .iter()
        .filter_map(|t| {
            let dx = t.position.x - centre[0];
            let dy = t.position.y - centre[1];
            let forward = dx * fwd[0] + dy * fwd[1];
            let side = (dx * right[0] + dy * right[1]).abs();
            // The disc touches the view when its centre lies within r of the view's edge ray.
            let edge_distance = (side - forward * half_tan) / (1.0 + half_tan * half_tan).sqrt();
            // The way's roll-out only for tracks in view.
            (forward + r > 0.0 && edge_distance <= r && way.is_none_or(|w| w.blocked_by(pose, t)))
                .then_some((forward - r).max(0.0))
        })
        .reduce(f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;
    use shopfloor_core::geometry::Vec2;
    use shopfloor_core::perception::Track;
    use shopfloor_core::scenario::{CameraConfig, Rgb};

    fn people(points: &[(f64, f64)]) -> PerceivedPeople {
        PerceivedPeople {
            tracks: points
                .iter()
                .map(|&(x, y)| Track {
                    position: Vec2::new(x, y),
                    velocity: Vec2::zeros(),
                    seen: 3,
                })
                .collect(),
            time: 0.0,
            person_radius: 0.25,
        }
    }

    fn camera() -> ColumnCamera {
        ColumnCamera::new(&CameraConfig::default(), Rgb(0.5, 0.5, 0.5))
    }

    #[test]
    fn a_track_ahead_gives_its_near_surface_depth_and_one_behind_none() {
        let cam = camera();
        let pose = Pose2 {
            x: 0.0,
            y: 0.0,
            theta: 0.0,
        };
        let (c, _, _) = cam.frame(pose);
        let ahead = people(&[(c[0] + 1.5, c[1])]);
        let d = nearest_track_depth(&cam, pose, &ahead, None).expect("in view");
        assert!((d - 1.25).abs() < 1e-9, "{d}");
        assert_eq!(
            nearest_track_depth(&cam, pose, &people(&[(c[0] - 1.5, c[1])]), None),
            None
        );
        let both = people(&[(c[0] + 3.0, c[1]), (c[0] + 1.0, c[1] + 0.1)]);
        let d = nearest_track_depth(&cam, pose, &both, None).expect("in view");
        assert!((d - 0.75).abs() < 1e-9, "the nearest: {d}");
    }

    #[test]
    fn a_track_beside_the_view_is_out_and_one_grazing_its_edge_is_in() {
        let cam = camera();
        let pose = Pose2 {
            x: 2.0,
            y: -1.0,
            theta: 0.7,
        };
        let (c, fwd, right) = cam.frame(pose);
        let t = cam.half_fov_tan();
        // A point on the right edge ray at 2 m forward, pushed outward by 0.2 m or 0.3 m.
        let norm = (1.0 + t * t).sqrt();
        let out = [
            right[0] * 1.0 / norm - fwd[0] * t / norm,
            right[1] / norm - fwd[1] * t / norm,
        ];
        let at = |push: f64| {
            let x = c[0] + 2.0 * (fwd[0] + t * right[0]) + push * out[0];
            let y = c[1] + 2.0 * (fwd[1] + t * right[1]) + push * out[1];
            people(&[(x, y)])
        };
        assert!(
            nearest_track_depth(&cam, pose, &at(0.2), None).is_some(),
            "the disc overlaps the view"
        );
        assert_eq!(
            nearest_track_depth(&cam, pose, &at(0.3), None),
            None,
            "clear of the view"
        );
    }

    fn walker(p: (f64, f64), v: (f64, f64)) -> Track {
        Track {
            position: Vec2::new(p.0, p.1),
            velocity: Vec2::new(v.0, v.1),
            seen: 3,
        }
    }

    #[test]
    fn only_a_person_in_the_robots_way_confirms_when_the_way_is_asked_for() {
        let cam = camera();
        let pose = Pose2 {
            x: 0.0,
            y: 0.0,
            theta: 0.0,
        };
        let way = RobotWay {
            command: (0.5, 0.0),
            horizon_s: 2.0,
            reach_m: 0.26 + 0.25 + 0.3,
        };
        // Standing 1.5 m ahead: the robot would drive into them.
        assert!(way.blocked_by(pose, &walker((1.5, 0.0), (0.0, 0.0))));
        // Walking away ahead faster than the robot drives.
        assert!(!way.blocked_by(pose, &walker((1.5, 0.0), (1.0, 0.0))));
        // Crossing 1.8 m ahead, gone to the side before the robot gets there.
        assert!(!way.blocked_by(pose, &walker((1.8, -0.3), (0.0, 1.2))));
        // Crossing into the robot's path as it arrives.
        assert!(way.blocked_by(pose, &walker((1.4, -1.2), (0.0, 1.0))));
        // Standing still, the robot's way is where it stands.
        let standing = RobotWay {
            command: (0.0, 0.0),
            ..way
        };
        assert!(!standing.blocked_by(pose, &walker((1.5, 0.0), (0.0, 0.0))));
        let (c, _, _) = cam.frame(pose);
        let mut both = people(&[(c[0] + 1.5, c[1])]);
        both.tracks[0].velocity = Vec2::new(1.0, 0.0);
        assert!(nearest_track_depth(&cam, pose, &both, None).is_some());
        assert_eq!(nearest_track_depth(&cam, pose, &both, Some(&way)), None);
    }
}
