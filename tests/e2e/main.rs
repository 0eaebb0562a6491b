//! End-to-end tests: the real `reel` command line on generated fixtures (written by usd-core,
//! with pxr's own answers beside them) and on the real third-party scenes in
//! `../shared/testdata/real`.

mod util;

mod bridge;
mod bridge_content;
mod bridge_materials;
mod bridge_ngons;
mod bridge_time;
mod cli;
mod daemon;
mod implicit;
mod multiframe;
mod pipeline_cli;
mod python_module;
mod real;
mod real_render;
mod real_shots;
mod render;
mod shots;
mod skel;
mod warnings;
