//! Reel's renderer library.
//!
//! Today it holds the animated scene format ([`scene`]): the plain, serializable description of a
//! shot that the USD bridge produces and that everything downstream (acceleration structures, the
//! multi-frame pass, the framebuffer) is built from. It has no Python dependency; `cargo test -p
//! renderer` runs on a machine without Python.
//!
//! Coordinate conventions used everywhere in this crate:
//! - Reel's world is **Y-up, right-handed, in metres**. The bridge converts Z-up stages and applies
//!   `metersPerUnit` once, when it flattens.
//! - Transforms are [`glam::DAffine3`] in column-vector convention (`p_world = m * p_local`).
//!   [`scene::usd_matrix`] turns one into USD's row-major, row-vector `GfMatrix4d` layout.

pub mod scene;

pub use scene::{FrameSpec, SceneDesc, SceneError};
