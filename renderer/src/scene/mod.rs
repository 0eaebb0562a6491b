//! The animated scene format: what a shot is, as plain data.
//!
//! [`SceneDesc`] is everything the renderer needs to know about a shot over a frame range, and
//! nothing more. Its guiding rule: **what does not change is stored once, only what varies is
//! sampled**. Each time-varying value is an [`Animated`]: either one `Static` value or one value
//! per entry of [`TimeDesc::samples`] (the frames, plus shutter sub-samples when motion blur is on).
//!
//! - [`desc`]: the data types (meshes, instancers, camera, lights, materials, render settings).
//! - [`animated`]: [`Animated`] and [`TimeDesc`], the time axis every sampled value shares.
//! - [`frames`]: USD's FrameSpec grammar (`101:148`, `101:148x2`, `1,5,9`).
//! - [`validate`]: the checks run on every scene built or loaded, with errors naming the prim.
//! - [`file`]: the compact on-disk form (`.reel`): a small header and a checksummed binary body.
//! - [`stats`]: storage statistics (triangles stored once vs per frame, bytes).

pub mod animated;
pub mod desc;
pub mod error;
pub mod file;
pub mod frames;
pub mod stats;
pub mod validate;

pub use animated::{Animated, TimeDesc};
pub use desc::*;
pub use error::SceneError;
pub use frames::{FrameSpec, handle_times};

use glam::{DAffine3, DMat4};

/// A transform as USD writes it: a row-major 4×4 `GfMatrix4d` for row vectors (translation in the
/// last row). Equal to the column-major array of the column-vector matrix.
pub fn usd_matrix(m: &DAffine3) -> [[f64; 4]; 4] {
    let a = DMat4::from(*m).to_cols_array_2d();
    [a[0], a[1], a[2], a[3]]
}

/// The inverse of [`usd_matrix`]: a `GfMatrix4d` (row-major, row vectors) as an affine transform.
/// The projective column of the USD matrix is ignored (USD transforms are affine in practice).
pub fn from_usd_matrix(rows: &[f64; 16]) -> DAffine3 {
    DAffine3::from_mat4(DMat4::from_cols_array(rows))
}
