//! The subcommands, as functions the CLI (and later the daemon) call.

use std::path::Path;

use anyhow::{Context, Result};

use renderer::aov::Aov;

use crate::cli::{Command, JobArgs, RenderArgs};
use crate::{inspect, render, shot};

/// The bundled demo shot, embedded so `reel demo` works from any folder.
pub const DEMO_SHOT: &str = include_str!("../demo/shot.usda");

/// Runs one command.
pub fn run(command: Command) -> Result<()> {
    match command {
        Command::Flatten { shot, output, job } => flatten(&shot, &output, &job),
        Command::Inspect { shot, json, job } => {
            let scene = shot::load(&shot, &job, false)?;
            let report = inspect::Report::new(&scene);
            if json {
                println!("{}", serde_json::to_string_pretty(&report)?);
            } else {
                print!("{}", report.to_text());
            }
            Ok(())
        }
        Command::Render {
            shot,
            output,
            job,
            render: args,
        } => render_shot(&shot, &output, &job, &args),
        Command::Demo {
            output,
            render: args,
        } => demo(&output, &args),
    }
}

fn render_shot(shot_path: &Path, pattern: &str, job: &JobArgs, args: &RenderArgs) -> Result<()> {
    // Without --aov the shot's RenderVars, known once it is loaded, may ask for motion.
    let motion = args.aovs.is_empty() || args.aovs.iter().any(|a| a == Aov::Motion.name());
    let shot = shot::load_for_render(shot_path, job, motion)?;
    for w in &shot.scene.warnings {
        tracing::warn!("{}: {w}", shot_path.display());
    }
    let render_job = render::RenderJob::new(&shot.scene, args)?;
    let started = std::time::Instant::now();
    let files = render::render(shot, pattern, &render_job)?;
    eprintln!(
        "reel: rendered {} frame(s) at {}x{}, {} spp ({:?}) into {} in {:.1} s",
        files.len(),
        render_job.resolution[0],
        render_job.resolution[1],
        render_job.settings.spp,
        render_job.settings.integrator,
        render::pattern_dir(pattern).display(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

fn flatten(shot_path: &Path, output: &Path, job: &JobArgs) -> Result<()> {
    let scene = shot::load(shot_path, job, false)?;
    for w in &scene.warnings {
        tracing::warn!("{}: {w}", shot_path.display());
    }
    scene.save(output)?;
    let stats = scene.stats();
    eprintln!(
        "reel: wrote {} ({} frames, {} meshes, {} instances, {} bytes)",
        output.display(),
        scene.time.frames.len(),
        scene.meshes.len(),
        stats.instances,
        stats.bytes
    );
    Ok(())
}

fn demo(dir: &Path, args: &RenderArgs) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let usd = dir.join("shot.usda");
    std::fs::write(&usd, DEMO_SHOT).with_context(|| format!("writing {}", usd.display()))?;
    let reel = dir.join("shot.reel");
    flatten(&usd, &reel, &JobArgs::default())?;
    let scene = shot::load(&reel, &JobArgs::default(), false)?;
    print!("{}", inspect::Report::new(&scene).to_text());
    let pattern = dir.join("demo.####.exr");
    render_shot(&reel, &pattern.to_string_lossy(), &JobArgs::default(), args)
}
