//! Ray tracing acceleration: a two-level BVH.
//!
//! - [`bvh`]: the binned-SAH binary BVH both levels are built as, in parallel.
//! - [`wide_bvh`]: that tree collapsed to eight children per node, and the traversal loop shared
//!   by both levels, the multi-frame structure's and closest-hit and any-hit queries: eight child
//!   boxes per SIMD test, nearest child first, any-hit stopping at the first hit.
//! - `avx2`: the wide box test in AVX2 behind run-time detection (the one module allowed
//!   `unsafe`).
//! - [`triangle`]: watertight ray/triangle intersection; [`triangle_packet`]: the same test on
//!   four triangles at once, bit for bit.
//! - [`blas`]: the bottom level, one per mesh or prototype mesh, in object space; static meshes are
//!   built once per shot, deforming ones per frame.
//! - [`tlas`]: the top level over instances with their transforms (and motion keys), and the
//!   world-space `intersect` / `occluded` queries.
//! - [`fan`]: shaft culling for a fan of segments from one point: one traversal finds the few
//!   triangles any of them can meet, against which each is then tested alone (the multi-frame
//!   pass's views of a first vertex from every camera).
//! - [`mfvds`]: multi-frame visibility: one query answers for every frame of a window of frames.

mod avx2;
pub mod blas;
pub mod bvh;
pub mod fan;
pub mod mfvds;
pub mod tlas;
pub mod triangle;
pub mod triangle_packet;
pub mod wide_bvh;

#[cfg(test)]
mod tests;

pub use crate::geometry::Motion;
pub use blas::Blas;
pub use fan::{Fan, Touched};
pub use tlas::{Accel, Hit, Instance};
