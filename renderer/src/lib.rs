//! Reel's renderer library.
//!
//! - [`scene`]: the animated scene format, the plain description of a shot the USD bridge
//!   produces (no Python here: `cargo test -p renderer` runs without it).
//! - [`world`]: a [`world::Scene`] built once from a [`SceneDesc`] (materials, textures, static
//!   geometry) and the [`world::FrameScene`] built from it for one frame (instances, lights, camera).
//! - [`accel`]: the two-level BVH; [`geometry`]: rays, boxes, frames.
//! - [`camera`], [`sampling`], [`material`], [`light`]: what a path is made of.
//! - [`integrator`]: the bidirectional path tracer, the reference path tracer and the frame driver.
//! - [`film`]: per-pixel accumulation and light-tracing splats.
//! - [`fs`]: atomic file writes (unique temporary name, fsync, rename), used by every writer.
//!
//! Coordinate conventions used everywhere in this crate:
//! - Reel's world is **Y-up, right-handed, in metres**. The bridge converts Z-up stages and applies
//!   `metersPerUnit` once, when it flattens.
//! - Transforms are [`glam::DAffine3`] in column-vector convention (`p_world = m * p_local`) in
//!   the scene format, and `f32` [`glam::Affine3A`] once built for rendering.
//!   [`scene::usd_matrix`] turns one into USD's row-major, row-vector `GfMatrix4d` layout.

// `!(x > 0.0)` is how this crate rejects NaN along with non-positive values, on purpose.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod accel;
pub mod aov;
pub mod camera;
pub mod film;
pub mod fs;
pub mod geometry;
pub mod integrator;
pub mod light;
pub mod material;
pub mod output;
pub mod sampling;
pub mod scene;
pub mod scenes;
pub mod temporal;
pub mod world;

pub use scene::{FrameSpec, SceneDesc, SceneError};
