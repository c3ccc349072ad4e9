//! `shopfloor scenario check|sample|gallery FILE`: validate a scenario file without running it,
//! write one drawn world of a scenario distribution as a plain scenario file, and draw a
//! picture of a dozen drawn worlds (`walk`, in `scenario_walk`, draws people's paths).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use clap::{Args, Subcommand};
use shopfloor_core::floor_map::FloorMap;
use shopfloor_core::scenario::Scenario;

use crate::{BadInput, Setup};

/// Arguments of `shopfloor scenario`.
#[derive(Debug, Args)]
pub struct ScenarioArgs {
    #[command(subcommand)]
    action: Action,
}

#[derive(Debug, Subcommand)]
enum Action {
    /// Validate a scenario file and build its environment; for a distribution, also draw and
    /// validate `--worlds` of its worlds.
    Check {
        /// Scenario file or bundled name.
        file: String,
        /// Worlds of a distribution to draw (episodes 0.. of the seed).
        #[arg(long, default_value_t = 100)]
        worlds: u64,
        /// Seed the worlds are drawn under (default: the scenario's).
        #[arg(long)]
        seed: Option<u64>,
    },
    /// Write the world a distribution draws for one seed and episode as a plain scenario file.
    Sample {
        /// Scenario file or bundled name.
        file: String,
        /// Seed (default: the scenario's).
        #[arg(long)]
        seed: Option<u64>,
        /// Episode index.
        #[arg(long, default_value_t = 0)]
        episode: u64,
        /// Where to write the world (RON).
        #[arg(long)]
        out: PathBuf,
    },
    /// Draw the floor maps of a distribution's first worlds into one PNG.
    Gallery {
        /// Scenario file or bundled name.
        file: String,
        /// Seed (default: the scenario's).
        #[arg(long)]
        seed: Option<u64>,
        /// Number of worlds (episodes 0..).
        #[arg(long, default_value_t = 12)]
        count: u64,
        /// Panels per row.
        #[arg(long, default_value_t = 4)]
        columns: usize,
        /// The PNG to write.
        #[arg(long)]
        out: PathBuf,
    },
    /// Drive one episode of each plain scenario with a policy and draw the robot's and every
    /// person's path, one panel per scenario, into one PNG.
    Walk {
        /// Scenario files or bundled names.
        #[arg(required = true)]
        files: Vec<String>,
        /// The robot's policy (as `shopfloor run --policy`).
        #[arg(long, default_value = "scripted")]
        policy: crate::policies::CliPolicy,
        /// Seed of the episode (default: each scenario's).
        #[arg(long)]
        seed: Option<u64>,
        /// Most control steps to draw (the episode may end sooner).
        #[arg(long, default_value_t = 600)]
        steps: u32,
        /// Panels per row.
        #[arg(long, default_value_t = 4)]
        columns: usize,
        /// The PNG to write.
        #[arg(long)]
        out: PathBuf,
    },
}

/// Runs the command.
pub fn run(args: ScenarioArgs, setup: &Setup) -> anyhow::Result<()> {
    match args.action {
        Action::Check { file, worlds, seed } => check(&file, worlds, seed, setup),
        Action::Sample {
            file,
            seed,
            episode,
            out,
        } => sample(&file, seed, episode, &out),
        Action::Gallery {
            file,
            seed,
            count,
            columns,
            out,
        } => gallery(&file, seed, count, columns, &out),
        Action::Walk {
            files,
            policy,
            seed,
            steps,
            columns,
            out,
        } => super::scenario_walk::run(&files, &policy, seed, steps, columns, &out, setup),
    }
}

fn draw(s: &Scenario, seed: u64, episode: u64) -> anyhow::Result<Scenario> {
    s.draw_world(seed, episode).map_err(|e| {
        let lines: Vec<String> = e.issues.iter().map(|i| format!("  - {i}")).collect();
        BadInput(format!(
            "{}: no world for seed {seed}, episode {episode}:\n{}",
            s.name,
            lines.join("\n")
        ))
        .into()
    })
}

fn check(file: &str, worlds: u64, seed: Option<u64>, setup: &Setup) -> anyhow::Result<()> {
    let s = super::load_scenario(Some(file))?;
    (setup.plugins)()
        .build(s.clone())
        .map_err(|e| BadInput(format!("{file}: {e}")))?;
    if !s.is_distribution() {
        println!(
            "{file}: valid; the environment builds ({} gates)",
            s.gates.len()
        );
        return Ok(());
    }
    let seed = seed.unwrap_or(s.seed);
    let started = Instant::now();
    let mut gates = Vec::new();
    for e in 0..worlds {
        gates.push(draw(&s, seed, e)?.gates.len());
    }
    let per_world = started.elapsed().as_secs_f64() * 1e3 / worlds.max(1) as f64;
    let (lo, hi) = (
        gates.iter().min().copied().unwrap_or(0),
        gates.iter().max().copied().unwrap_or(0),
    );
    println!(
        "{file}: a valid distribution; {worlds} worlds of seed {seed} drawn and validated \
         ({lo} to {hi} gates, {per_world:.2} ms a world); the environment builds"
    );
    Ok(())
}

fn sample(
    file: &str,
    seed: Option<u64>,
    episode: u64,
    out: &std::path::Path,
) -> anyhow::Result<()> {
    let s = super::load_scenario(Some(file))?;
    let seed = seed.unwrap_or(s.seed);
    let world = draw(&s, seed, episode)?;
    let text = format!(
        "// The world {file} (content hash {}) draws for seed {seed}, episode {episode}:\n\
         // `shopfloor scenario sample {file} --seed {seed} --episode {episode}`.\n{}\n",
        s.content_hash(),
        world.to_ron()
    );
    shopfloor_core::io::write_atomic(out, text.as_bytes())
        .with_context(|| format!("writing {}", out.display()))?;
    println!(
        "wrote {} ({} gates, {} obstacles, {:.1} x {:.1} m)",
        out.display(),
        world.gates.len(),
        world.obstacles.len(),
        world.floor.size.0,
        world.floor.size.1
    );
    Ok(())
}

fn gallery(
    file: &str,
    seed: Option<u64>,
    count: u64,
    columns: usize,
    out: &std::path::Path,
) -> anyhow::Result<()> {
    let s = super::load_scenario(Some(file))?;
    let seed = seed.unwrap_or(s.seed);
    let mut maps = Vec::new();
    for e in 0..count.max(1) {
        let world = draw(&s, seed, e)?;
        let caption = format!(
            "episode {e}: {} stations, {:.0} x {:.0} m",
            world.gates.len(),
            world.floor.size.0,
            world.floor.size.1
        );
        maps.push((caption, FloorMap::from_scenario(&world), Vec::new()));
    }
    let title = format!("{}: worlds of seed {seed}", s.name);
    shopfloor_report::plot::floor_gallery(out, &title, &maps, columns)?;
    println!("wrote {}", out.display());
    Ok(())
}
