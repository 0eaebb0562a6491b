//! Ray tracing acceleration: a two-level BVH.
//!
//! - [`bvh`]: the binned-SAH binary BVH both levels use, built in parallel.
//! - [`triangle`]: watertight ray/triangle intersection.
//! - [`blas`]: the bottom level, one per mesh or prototype mesh, in object space; static meshes are
//!   built once per shot, deforming ones per frame.
//! - [`tlas`]: the top level over instances with their transforms (and motion keys), and the
//!   world-space `intersect` / `occluded` queries.
//! - [`mfvds`]: multi-frame visibility: one query answers for every frame of a window of frames.

pub mod blas;
pub mod bvh;
pub mod mfvds;
pub mod tlas;
mod traverse;
pub mod triangle;

pub use crate::geometry::Motion;
pub use blas::Blas;
pub use tlas::{Accel, Hit, Instance};
