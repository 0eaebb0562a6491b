//! Physics tests of the renderer: known answers, sampling checks, and agreement between the
//! bidirectional and the reference path tracer. They run in plain `cargo test`, no Python.

mod accel;
mod aov_values;
mod aovs;
mod bsdf;
mod camera;
mod convergence;
mod cutouts;
mod determinism;
mod emission;
mod features;
mod furnace;
mod lights;
mod record;
mod robustness;
mod temporal;
mod textures;
mod transport;
mod util;
