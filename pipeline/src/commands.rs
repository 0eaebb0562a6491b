//! The subcommands: each turns its flags into a [`JobSpec`] (or daemon arguments) and calls
//! the runner the daemon and the Python module share.

use std::path::Path;

use crate::cli::{Cli, Command, JobArgs, ProgressArg, RenderArgs, RenderCli};
use crate::error::{Classify, ReelError};
use crate::job::JobSpec;
use crate::progress::{AlfLines, Bar, JsonLines, ProgressSink, Quiet};
use crate::render::{self, pattern_dir};
use crate::shot::{self, Flattener};
use crate::{daemon, inspect, interrupt};

/// The bundled demo shot, embedded so `reel demo` works from any folder.
pub const DEMO_SHOT: &str = include_str!("../demo/shot.usda");

/// Runs one command.
pub fn run(cli: Cli) -> Result<(), ReelError> {
    if cli.exit_with_stdin {
        interrupt::exit_when_stdin_closes().render_err("watching standard input")?;
    }
    match cli.command {
        Command::Flatten {
            shot,
            output,
            job,
            require_camera,
            next_time_codes,
            sample_handles,
        } => flatten(
            &job.to_spec(shot)?,
            &output,
            require_camera,
            next_time_codes,
            sample_handles,
            !cli.quiet,
        ),
        Command::Inspect { shot, json, job } => {
            let scene = shot::load(&job.to_spec(shot)?, false)?;
            let report = inspect::Report::new(&scene);
            if json {
                let text = serde_json::to_string_pretty(&report).render_err("writing JSON")?;
                println!("{text}");
            } else {
                print!("{}", report.to_text());
            }
            Ok(())
        }
        Command::Render(args) => render_command(&args),
        Command::Demo {
            output,
            render: args,
        } => demo(&output, &args),
        Command::Watch(args) => daemon::watch(&args),
        Command::Status { store, json } => daemon::status(&daemon::store_path(&store)?, json),
        Command::Retry { store, job } => daemon::retry(&daemon::store_path(&store)?, job),
        Command::Cancel { store, job } => daemon::cancel(&daemon::store_path(&store)?, job),
    }
}

fn render_command(args: &RenderCli) -> Result<(), ReelError> {
    // Nothing in this process starts Python (shots are flattened in a child), so these
    // handlers stay the process's own.
    interrupt::exit_on_signal().render_err("installing the signal handlers")?;
    let spec = args.to_spec()?;
    let flattener = Flattener::child_of_current_exe()?;
    if args.validate {
        let (plan, failure) = render::plan::plan(&spec, &flattener)?;
        print!("{}", plan.to_text());
        return failure.map_or(Ok(()), Err);
    }
    let sink: Box<dyn ProgressSink> = match args.progress {
        ProgressArg::Auto => Box::new(Bar::new()),
        ProgressArg::Alf => Box::new(AlfLines::new()),
        ProgressArg::Json => Box::new(JsonLines),
        ProgressArg::None => Box::new(Quiet),
    };
    run_and_report(&spec, &flattener, sink.as_ref())
}

fn run_and_report(
    spec: &JobSpec,
    flattener: &Flattener,
    sink: &dyn ProgressSink,
) -> Result<(), ReelError> {
    let outcome = render::run_job(spec, flattener, sink, None)?;
    let skipped = if outcome.skipped.is_empty() {
        String::new()
    } else {
        format!(" ({} existing, skipped)", outcome.skipped.len())
    };
    eprintln!(
        "reel: rendered {} frame(s){skipped} at {}x{}, {} spp ({}) into {} in {:.1} s",
        outcome.written.len(),
        outcome.resolution[0],
        outcome.resolution[1],
        outcome.samples,
        outcome.integrator,
        pattern_dir(&spec.output).display(),
        outcome.seconds
    );
    Ok(())
}

fn flatten(
    spec: &JobSpec,
    output: &Path,
    require_camera: bool,
    next_time_codes: bool,
    handles: u32,
    announce: bool,
) -> Result<(), ReelError> {
    let mut options = shot::flatten_options(spec, require_camera)?;
    options.next_time_codes = next_time_codes;
    options.handles = handles;
    if shot::is_reel_file(&spec.shot) {
        return Err(ReelError::usage(format!(
            "{}: already a flattened .reel file",
            spec.shot.display()
        )));
    }
    let scene = usd_bridge::flatten(&spec.shot, &options)?;
    for w in &scene.warnings {
        tracing::warn!("{}: {w}", spec.shot.display());
    }
    scene
        .save(output)
        .render_err(format!("writing {}", output.display()))?;
    let stats = scene.stats();
    if announce {
        eprintln!(
            "reel: wrote {} ({} frames, {} meshes, {} instances, {} bytes)",
            output.display(),
            scene.time.frames.len(),
            scene.meshes.len(),
            stats.instances,
            stats.bytes
        );
    }
    Ok(())
}

fn demo(dir: &Path, args: &RenderArgs) -> Result<(), ReelError> {
    std::fs::create_dir_all(dir).render_err(format!("creating {}", dir.display()))?;
    let usd = dir.join("shot.usda");
    std::fs::write(&usd, DEMO_SHOT).render_err(format!("writing {}", usd.display()))?;
    let reel = dir.join("shot.reel");
    flatten(
        &JobArgs::default().to_spec(usd)?,
        &reel,
        false,
        false,
        0,
        true,
    )?;
    let scene = shot::load(&JobArgs::default().to_spec(reel.clone())?, false)?;
    print!("{}", inspect::Report::new(&scene).to_text());
    // After the in-process flatten: these handlers chain to the interpreter's own.
    interrupt::exit_on_signal().render_err("installing the signal handlers")?;
    let mut spec = JobArgs::default().to_spec(reel)?;
    spec.output = dir.join("demo.####.exr").to_string_lossy().into_owned();
    args.apply(&mut spec)?;
    run_and_report(&spec, &Flattener::InProcess, &Bar::new())
}
