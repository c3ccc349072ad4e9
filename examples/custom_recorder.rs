//! A new recorder: a `StepObserver` is called after reset and after every step of an episode
//! (by `run_episode`, `shopfloor eval`'s replays and `shopfloor replay`), reads the world and
//! writes what it wants. This one writes a CSV trace of the robot's pose, the reward and the
//! people's positions; the rerun recorder (`plugins/shopfloor_rerun`, `--record FILE.rrd`) is
//! built the same way. Observers only read, so a recorded episode is the same episode.
//!
//! Run it with `cargo run --example custom_recorder` (the trace goes to the system's temp folder).

use std::io::Write;

use shopfloor::core::components::{Person, SimClock};
use shopfloor::core::episode::{StepObserver, run_episode};
use shopfloor::core::prelude::*;

/// Writes one CSV line per step.
struct CsvTrace<W: Write> {
    out: W,
    lines: usize,
}

impl<W: Write> StepObserver for CsvTrace<W> {
    fn observe(&mut self, env: &Env, reward: f64) {
        let world = env.world();
        let clock = world.resource::<SimClock>();
        if clock.step == 0 {
            let _ = writeln!(self.out, "step,time,x,y,theta,reward,people");
        }
        let pose = env.truth().pose;
        let people: Vec<String> = world
            .try_query::<(&Person, &Pose2)>()
            .map(|mut q| {
                q.iter(world)
                    .map(|(_, p)| format!("{:.2} {:.2}", p.x, p.y))
                    .collect()
            })
            .unwrap_or_default();
        let _ = writeln!(
            self.out,
            "{},{:.1},{:.3},{:.3},{:.3},{reward:.4},{}",
            clock.step,
            clock.time,
            pose.x,
            pose.y,
            pose.theta,
            people.join(";")
        );
        self.lines += 1;
    }
}

fn main() -> std::io::Result<()> {
    let scenario = Scenario::bundled("factory_people").expect("bundled");
    let mut env = PluginSet::new()
        .with(TruthObservationPlugin)
        .build(scenario)
        .expect("a world");
    let path = std::env::temp_dir().join("shopfloor_trace.csv");
    let mut trace = CsvTrace {
        out: std::io::BufWriter::new(std::fs::File::create(&path)?),
        lines: 0,
    };
    let r = run_episode(
        &mut env,
        &mut ScriptedPolicy::default(),
        1,
        0,
        false,
        &mut trace,
    )
    .expect("the episode runs");
    trace.out.flush()?;
    println!(
        "{} after {} steps; {} lines of trace in {}",
        r.outcome.label(),
        r.steps,
        trace.lines,
        path.display()
    );
    Ok(())
}
