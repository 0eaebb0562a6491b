//! Stopping a render cleanly: SIGINT/SIGTERM, and the end of the process that started it.
//!
//! A frame is written through [`renderer::fs::write_atomic`], inside [`guard_write`]. On a
//! signal, [`exit_on_signal`]'s thread takes the same lock — waiting for a write in flight to be
//! renamed into place — and exits with 130 while holding it, so no later write starts: frames
//! finished before the signal are whole files, the frame in flight is dropped, and no temporary
//! file is left behind. The renderer has no way to stop a frame midway, so exiting is the
//! prompt way out; nothing else in the process needs tearing down (the `reel` binary's
//! interpreter, which would, is never started in a rendering process: shots are flattened in a
//! child `reel flatten`).
//!
//! [`exit_when_stdin_closes`] does the same when the parent process goes away. The daemon and
//! `reel render` give every child a pipe as its standard input and never write to it: when the
//! parent exits — even by SIGKILL — the kernel closes the pipe, the child reads end-of-file and
//! stops. A parent stops one child on purpose (`reel cancel`, a graceful shutdown) the same way,
//! by closing that pipe. No child outlives the daemon by more than the write it is finishing,
//! and no `unsafe` (`prctl(PR_SET_PDEATHSIG)`) is needed.

use std::sync::Mutex;

/// Held while a file is renamed into place, and by the exiting thread.
static WRITING: Mutex<()> = Mutex::new(());

/// The exit code of an interrupted job.
pub const INTERRUPTED: i32 = 130;

/// Runs `write` so that an interrupting exit waits for it and comes after it.
pub fn guard_write<R>(write: impl FnOnce() -> R) -> R {
    let _held = WRITING.lock().unwrap_or_else(|e| e.into_inner());
    write()
}

/// Exits with 130 once no write is in flight (blocks later writes forever).
fn exit_interrupted(why: &str) -> ! {
    let _held = WRITING.lock().unwrap_or_else(|e| e.into_inner());
    eprintln!("reel: {why}: stopping; finished frames are complete, nothing partial was written");
    std::process::exit(INTERRUPTED)
}

/// Exits with 130 on SIGINT or SIGTERM (see the module docs). Returns an error when the
/// handlers cannot be installed.
pub fn exit_on_signal() -> std::io::Result<()> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM])?;
    std::thread::Builder::new()
        .name("reel-signals".into())
        .spawn(move || {
            if let Some(sig) = signals.forever().next() {
                let name = if sig == SIGINT { "SIGINT" } else { "SIGTERM" };
                exit_interrupted(name);
            }
        })?;
    Ok(())
}

/// Exits with 130 when standard input reaches its end: the parent that holds the other end of
/// the pipe exited or closed it (see the module docs).
pub fn exit_when_stdin_closes() -> std::io::Result<()> {
    std::thread::Builder::new()
        .name("reel-parent-watch".into())
        .spawn(|| {
            let mut buf = [0u8; 256];
            let mut stdin = std::io::stdin().lock();
            loop {
                match std::io::Read::read(&mut stdin, &mut buf) {
                    Ok(0) => exit_interrupted("the process that started this render went away"),
                    Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                    Err(_) => exit_interrupted("standard input failed"),
                    Ok(_) => {}
                }
            }
        })?;
    Ok(())
}
