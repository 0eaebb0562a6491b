//! The subcommands, as functions the CLI (and later the daemon) call.

use std::path::Path;

use anyhow::{Context, Result};

use crate::cli::{Command, JobArgs};
use crate::{inspect, shot};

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
        Command::Demo { output } => demo(&output),
    }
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

fn demo(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let usd = dir.join("shot.usda");
    std::fs::write(&usd, DEMO_SHOT).with_context(|| format!("writing {}", usd.display()))?;
    let reel = dir.join("shot.reel");
    flatten(&usd, &reel, &JobArgs::default())?;
    let scene = shot::load(&reel, &JobArgs::default(), false)?;
    print!("{}", inspect::Report::new(&scene).to_text());
    eprintln!(
        "reel: demo shot flattened to {} (rendering lands with the renderer)",
        reel.display()
    );
    Ok(())
}
