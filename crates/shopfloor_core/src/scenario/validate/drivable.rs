//! Whether the scripted follower can drive the world: on the inflated cost grid of
//! [`crate::navigation`] (cells closer than `robot.footprint_radius +
//! navigation.route.safety_margin` to a solid are lethal), every gate has a passage (a straight
//! run into and out of its opening), the start region is one piece, and from the start each
//! gate's approach point is reached in order, from the last gate's exit, without crossing the
//! due gate's line beside its posts or a later gate's opening. This is what the follower's
//! route needs, so a world validation accepts is a world the follower has a route through; a
//! refused one names the gate (or the start) and the nearest place the route gets to.

use crate::floor_map::FloorMap;
use crate::geometry::{Vec2, v2};
use crate::navigation::route::{SNAP, leg_blocks};
use crate::navigation::search::Reach;
use crate::navigation::{Navigator, describe_passage_error};
use crate::scenario::{Scenario, Start};

use super::Checker;

/// Checks the follower's routes through every gate in order.
pub(super) fn follower_routes(c: &mut Checker, s: &Scenario, map: &FloorMap) {
    let nav = match Navigator::new(map, s) {
        Ok(nav) => nav,
        Err(e) => {
            let (field, message) = split_field(&describe_passage_error(&e));
            c.push(field, message);
            return;
        }
    };
    let grid = nav.grid();
    let lethal = grid.inflation().lethal_radius;
    let starts = start_points(s, map);
    let Some(&first) = starts.first() else {
        return; // `robot_start` already says the start has no room.
    };
    let clearance = format!(
        "robot.footprint_radius + navigation.route.safety_margin = {lethal:.2} m from every solid"
    );
    let mut from = first;
    for (gate, passage) in nav.passages().iter().enumerate() {
        let blocks = leg_blocks(&map.gates, gate, s.mission.miss_margin);
        let reach = Reach::flood(grid, from, &blocks, SNAP);
        if gate == 0
            && let Some(p) = starts.iter().find(|p| !reach.reaches(grid, **p, SNAP))
        {
            c.push(
                "robot.start",
                format!(
                    "the start region is split for the scripted follower's route (which keeps \
                     {clearance}): it cannot drive from ({:.2}, {:.2}) to ({:.2}, {:.2})",
                    first.x, first.y, p.x, p.y
                ),
            );
            return;
        }
        if !reach.reaches(grid, passage.approach, 0.0) {
            let near = reach
                .nearest(grid, passage.approach)
                .map(|n| {
                    format!(
                        "; the closest it gets is ({:.2}, {:.2}), {:.2} m from the approach point \
                         ({:.2}, {:.2})",
                        n.x,
                        n.y,
                        (n - passage.approach).norm(),
                        passage.approach.x,
                        passage.approach.y
                    )
                })
                .unwrap_or_default();
            let origin = if gate == 0 {
                format!("the start ({:.2}, {:.2})", from.x, from.y)
            } else {
                format!("gates[{}]'s exit ({:.2}, {:.2})", gate - 1, from.x, from.y)
            };
            c.push(
                format!("gates[{gate}]"),
                format!(
                    "the scripted follower's route cannot reach this gate from {origin}: no way \
                     through keeps {clearance} without crossing this gate's line beside its \
                     posts or a later gate's opening{near}"
                ),
            );
            return;
        }
        from = passage.exit;
    }
}

/// `gates[3]: message` as (`gates[3]`, `message`).
fn split_field(text: &str) -> (String, String) {
    match text.split_once(": ") {
        Some((field, message)) => (field.to_string(), message.to_string()),
        None => ("gates".to_string(), text.to_string()),
    }
}

/// Where the robot may start: its pose, or the free spots of a 4 x 4 grid over its region.
fn start_points(s: &Scenario, map: &FloorMap) -> Vec<Vec2> {
    let r = s.robot.footprint_radius;
    match &s.robot.start {
        Start::Pose { position, .. } => vec![v2(*position)],
        Start::Region { min, max, .. } => {
            const N: usize = 4;
            let (lo, hi) = (v2(*min), v2(*max));
            (0..N * N)
                .map(|k| {
                    let f = |n: usize| (n as f64 + 0.5) / N as f64;
                    lo + (hi - lo).component_mul(&Vec2::new(f(k % N), f(k / N)))
                })
                .filter(|p| map.is_free(*p, r))
                .collect()
        }
    }
}
