//! `shopfloor snapshot`: what the robot sees. Drives the scripted route of one episode and, at
//! a few poses along it, writes the camera's RGB, depth and label images and the policy's image
//! stack as PNGs, plus every sensor reading as JSON (`readings.json`).

use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Args;
use serde::Serialize;
use shopfloor_core::components::Robot;
use shopfloor_core::env::Env;
use shopfloor_core::external::bevy_ecs::prelude::With;
use shopfloor_core::observation::ObservationLayout;
use shopfloor_core::policy::{Policy, PolicyContext, ScriptedPolicy};
use shopfloor_core::prelude::Pose2;
use shopfloor_sensors::camera::{CameraFrame, PixelLabel};
use shopfloor_sensors::{PoseEstimate, SensorReadings};

use crate::BadInput;
use crate::Setup;

/// Arguments of `shopfloor snapshot`.
#[derive(Debug, Args)]
pub struct SnapshotArgs {
    /// Scenario file or bundled name (factory, factory_people, corridor); default factory.
    pub scenario: Option<String>,
    /// Seed of the episode (default: the scenario's seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Directory to write the images and `readings.json` into (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Number of snapshots along the route (the first at reset).
    #[arg(long, default_value_t = 6)]
    pub count: usize,
    /// Control steps between snapshots.
    #[arg(long, default_value_t = 40)]
    pub every: u32,
    /// Pixel magnification of the written images.
    #[arg(long, default_value_t = 4)]
    pub scale: u32,
}

#[derive(Debug, Serialize)]
struct Shot {
    step: u32,
    time: f64,
    truth: Pose2,
    readings: Option<SensorReadings>,
    estimate: Option<PoseEstimate>,
    vector_names: Vec<String>,
    vector: Vec<f32>,
    images: Vec<String>,
}

#[derive(Debug, Serialize)]
struct Readings {
    scenario: String,
    seed: u64,
    episode: u64,
    snapshots: Vec<Shot>,
}

/// Runs the command.
pub fn run(args: SnapshotArgs, setup: &Setup) -> anyhow::Result<()> {
    if args.count == 0 || args.every == 0 || !(1..=64).contains(&args.scale) {
        return Err(BadInput(
            "--count and --every must be at least 1 and --scale between 1 and 64".into(),
        )
        .into());
    }
    let scenario = super::load_scenario(args.scenario.as_deref())?;
    let seed = args.seed.unwrap_or(scenario.seed);
    let name = scenario.name.clone();
    let mut env = (setup.plugins)().build(scenario)?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    env.reset(Some(seed));
    let mut policy = ScriptedPolicy::default();
    policy.reset(&PolicyContext::from_env(&env));
    let mut shots = Vec::new();
    loop {
        let step = env.info().step;
        let last = env.is_done();
        if step.is_multiple_of(args.every) || last {
            shots.push(shoot(&mut env, &args.out, args.scale)?);
        }
        if last || shots.len() >= args.count {
            break;
        }
        let a = policy.act(env.observation(), &PolicyContext::from_env(&env));
        env.step(a)?;
    }
    let report = Readings {
        scenario: name,
        seed,
        episode: 0,
        snapshots: shots,
    };
    let path = args.out.join("readings.json");
    let text = serde_json::to_string_pretty(&report)?;
    std::fs::write(&path, text + "\n").with_context(|| format!("writing {}", path.display()))?;
    let images: usize = report.snapshots.iter().map(|s| s.images.len()).sum();
    println!(
        "{} snapshots ({images} images) and readings.json in {}",
        report.snapshots.len(),
        args.out.display()
    );
    Ok(())
}

fn shoot(env: &mut Env, out: &Path, scale: u32) -> anyhow::Result<Shot> {
    let step = env.info().step;
    let time = env.info().time;
    let truth = env.truth().pose;
    let world = env.world_mut();
    let (readings, estimate, frame) = world
        .query_filtered::<(
            Option<&SensorReadings>,
            Option<&PoseEstimate>,
            Option<&CameraFrame>,
        ), With<Robot>>()
        .single(world)
        .map(|(r, e, f)| (r.copied(), e.copied(), f.cloned()))
        .context("the environment has no robot")?;
    let layout = env.world().resource::<ObservationLayout>().clone();
    let obs = env.observation().clone();
    let mut images = Vec::new();
    let mut save = |kind: &str, w: u32, h: u32, rgb: Vec<u8>| -> anyhow::Result<()> {
        let file = format!("step_{step:04}_{kind}.png");
        let (w, h, px) = magnify(w, h, &rgb, scale);
        image::save_buffer(out.join(&file), &px, w, h, image::ExtendedColorType::Rgb8)
            .with_context(|| format!("writing {}", out.join(&file).display()))?;
        images.push(file);
        Ok(())
    };
    if let Some(f) = &frame {
        let max_range = env.scenario().sensors.camera.max_range as f32;
        save("rgb", f.width, f.height, f.rgb.clone())?;
        let depth = f
            .depth
            .iter()
            .flat_map(|&d| {
                let g = if d > 0.0 {
                    (40.0 + 215.0 * (1.0 - d / max_range).clamp(0.0, 1.0)) as u8
                } else {
                    0
                };
                [g, g, g]
            })
            .collect();
        save("depth", f.width, f.height, depth)?;
        let label = f
            .label
            .iter()
            .flat_map(|&c| {
                PixelLabel::from_u8(c)
                    .unwrap_or(PixelLabel::Nothing)
                    .palette()
            })
            .collect();
        save("label", f.width, f.height, label)?;
    }
    if let Some([n, h, w]) = layout.image_shape {
        // The stack side by side, newest on the left.
        let mut rgb = vec![0u8; 3 * n * h * w];
        for k in 0..n {
            for v in 0..h {
                for u in 0..w {
                    let g = (obs.image[(k * h + v) * w + u].clamp(0.0, 1.0) * 255.0).round() as u8;
                    let i = 3 * (v * n * w + k * w + u);
                    rgb[i..i + 3].copy_from_slice(&[g, g, g]);
                }
            }
        }
        save("stack", (n * w) as u32, h as u32, rgb)?;
    }
    Ok(Shot {
        step,
        time,
        truth,
        readings,
        estimate,
        vector_names: layout.vector_names,
        vector: obs.vector,
        images,
    })
}

/// Nearest-neighbour magnification of an RGB image.
fn magnify(w: u32, h: u32, rgb: &[u8], k: u32) -> (u32, u32, Vec<u8>) {
    let (w, h, k) = (w as usize, h as usize, k as usize);
    let mut out = vec![0u8; 3 * w * h * k * k];
    for y in 0..h * k {
        for x in 0..w * k {
            let src = 3 * ((y / k) * w + x / k);
            let dst = 3 * (y * w * k + x);
            out[dst..dst + 3].copy_from_slice(&rgb[src..src + 3]);
        }
    }
    ((w * k) as u32, (h * k) as u32, out)
}
