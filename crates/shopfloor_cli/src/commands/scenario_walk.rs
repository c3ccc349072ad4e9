//! `shopfloor scenario walk FILE...`: one episode of each scenario driven by a policy (the
//! scripted follower unless `--policy` names another), drawn as a gallery of floor maps with the robot's path and every person's, so a
//! user sees what the people of a scenario do (the benchmark suite's picture in
//! docs/benchmark.md is drawn this way).

use std::collections::BTreeMap;
use std::path::Path;

use shopfloor_core::components::{Person, Pose2, Robot};
use shopfloor_core::env::Env;
use shopfloor_core::external::bevy_ecs::prelude::{With, Without};
use shopfloor_core::floor_map::FloorMap;
use shopfloor_core::policy::{Policy, PolicyContext};
use shopfloor_report::plot::{PALETTE, Panel, Trajectory, floor_gallery};

use crate::policies::CliPolicy;
use crate::{BadInput, Setup};

/// The robot's and each person's positions, after reset and after every step: one path per
/// visit to the floor (a flow's person that leaves and enters again walks a new path).
struct Walked {
    robot: Vec<(f64, f64)>,
    /// Each visit's person index and path, in the order visits began.
    people: Vec<(usize, Vec<(f64, f64)>)>,
    /// The visit each person on the floor is walking, by person index.
    open: BTreeMap<usize, usize>,
    success: bool,
}

impl Walked {
    /// Adds one step's positions: a person seen for the first time, or again after being off
    /// the floor, begins a new visit.
    fn record(&mut self, robot: Point, people: Vec<(usize, Point)>) {
        self.robot.push(robot);
        let mut open = BTreeMap::new();
        for (index, p) in people {
            let visit = match self.open.get(&index) {
                Some(&v) => v,
                None => {
                    self.people.push((index, Vec::new()));
                    self.people.len() - 1
                }
            };
            self.people[visit].1.push(p);
            open.insert(index, visit);
        }
        self.open = open;
    }
}

/// A point on the floor, metres.
type Point = (f64, f64);

/// The robot's position and each person's (by index, in index order).
fn positions(env: &mut Env) -> (Point, Vec<(usize, Point)>) {
    let world = env.world_mut();
    let robot = world
        .query_filtered::<&Pose2, With<Robot>>()
        .single(world)
        .map(|p| (p.x, p.y))
        .unwrap_or_default();
    let mut people: Vec<(usize, Point)> = world
        .query_filtered::<(&Person, &Pose2), Without<Robot>>()
        .iter(world)
        .map(|(p, pose)| (p.index, (pose.x, pose.y)))
        .collect();
    people.sort_by_key(|(i, _)| *i);
    (robot, people)
}

fn walk(env: &mut Env, policy: &mut dyn Policy, seed: u64, steps: u32) -> anyhow::Result<Walked> {
    env.reset(Some(seed));
    policy.reset(&PolicyContext::from_env(env));
    let mut walked = Walked {
        robot: Vec::new(),
        people: Vec::new(),
        open: BTreeMap::new(),
        success: false,
    };
    let record = |env: &mut Env, w: &mut Walked| {
        let (robot, people) = positions(env);
        w.record(robot, people);
    };
    record(env, &mut walked);
    while !env.is_done() && env.info().step < steps {
        let a = policy.act(env.observation(), &PolicyContext::from_env(env));
        env.step(a)?;
        record(env, &mut walked);
    }
    walked.success = env.info().gates_passed == env.scenario().gates.len();
    Ok(walked)
}

/// Runs the command.
#[allow(clippy::too_many_arguments)]
pub fn run(
    files: &[String],
    policy: &CliPolicy,
    seed: Option<u64>,
    steps: u32,
    columns: usize,
    out: &Path,
    setup: &Setup,
) -> anyhow::Result<()> {
    if files.is_empty() {
        return Err(BadInput("scenario walk needs at least one scenario file".into()).into());
    }
    let mut panels: Vec<Panel> = Vec::new();
    for file in files {
        let s = super::load_scenario(Some(file))?;
        if s.is_distribution() {
            return Err(BadInput(format!(
                "{file}: scenario walk draws plain scenarios; write a drawn world with \
                 `shopfloor scenario sample` first"
            ))
            .into());
        }
        let seed = seed.unwrap_or(s.seed);
        let name = s.name.clone();
        let map = FloorMap::from_scenario(&s);
        let mut s = s;
        policy.adopt_observation(&mut s, setup)?;
        let mut env = (setup.plugins)().build(s)?;
        let mut driver = policy.load_for(&env, setup)?;
        let w = walk(&mut env, driver.as_mut(), seed, steps)?;
        let mut lines: Vec<Trajectory> = w
            .people
            .into_iter()
            .enumerate()
            .map(|(k, (_, points))| Trajectory {
                points,
                colour: PALETTE[2 + k % (PALETTE.len() - 2)],
                failed: false,
            })
            .collect();
        lines.push(Trajectory {
            points: w.robot,
            colour: PALETTE[0],
            failed: !w.success,
        });
        let caption = format!("{name} (seed {seed}, {} people)", lines.len() - 1);
        panels.push((caption, map, lines));
    }
    let title =
        format!("people's paths (colours) and the robot's (blue, {policy}), one episode each");
    floor_gallery(out, &title, &panels, columns)?;
    println!("wrote {}", out.display());
    Ok(())
}
