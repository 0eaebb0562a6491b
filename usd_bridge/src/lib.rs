//! The bridge from USD to Reel: flattens a composed, time-sampled stage into a
//! [`renderer::SceneDesc`].
//!
//! usd-core (`pxr`) does the composition (sublayers, references, payloads, variants, inherits),
//! UsdSkel skinning and PointInstancer maths; it is driven through an embedded CPython via pyo3.
//! Python stays inside this crate: callers see only [`flatten`], [`FlattenOptions`] and
//! [`BridgeError`].
//!
//! Flow: [`python`] finds usd-core and loads `python/reel_flatten.py`, which walks the stage and
//! returns plain data with every large array as little-endian bytes (bulk copies out of `Vt`, no
//! per-element Python loops); [`convert`] turns that into a `SceneDesc`, applying Reel's Y-up,
//! metre world once, and the scene is validated before it is returned. Beside it,
//! `python/reel_skel.py` poses skinned meshes with pxr's UsdSkelBakeSkinning at every sample
//! time, and `python/reel_tessellate.py` tessellates implicit gprims.

mod convert;
mod error;
mod python;

pub use error::BridgeError;
pub use python::{exit_process, venv_path};

use pyo3::prelude::*;
use pyo3::types::PyDict;
use renderer::{FrameSpec, SceneDesc};

/// What the job asks of the flattening.
#[derive(Clone, Debug, Default)]
pub struct FlattenOptions {
    /// Frames to flatten; `None`: the stage's start to end time code.
    pub frames: Option<FrameSpec>,
    /// The render camera's prim path; `None`: the render settings' camera, else the only (or
    /// first) camera in the stage.
    pub camera: Option<String>,
    /// Fail when the stage has no camera (renders need one; inspection does not).
    pub require_camera: bool,
    /// Purposes to render besides `default`; `None`: the render settings' `includedPurposes`,
    /// else `render`.
    pub purposes: Option<Vec<String>>,
    /// Also sample each frame's next time code (not as a frame): what motion vectors of a
    /// closed shutter are taken from.
    pub next_time_codes: bool,
    /// The UsdRender.Settings prim to render with; `None`: the stage's
    /// `renderSettingsPrimPath`, else its first RenderSettings prim.
    pub render_settings: Option<String>,
    /// Also sample `handles` frames each side of the range (not as frames; see
    /// `renderer::scene::handle_times`): what the multi-frame pass feeds its reuse with.
    pub handles: u32,
}

/// Opens `path` with usd-core and flattens it.
pub fn flatten(path: &std::path::Path, options: &FlattenOptions) -> Result<SceneDesc, BridgeError> {
    let path_str = path.to_string_lossy().into_owned();
    python::with_flatten_module(|py, module| {
        let internal = |e: PyErr| BridgeError::Internal(python::format_err(py, &e));
        let opts = PyDict::new(py);
        opts.set_item(
            "frames",
            options.frames.as_ref().map(|f| f.frames().to_vec()),
        )
        .map_err(internal)?;
        opts.set_item("camera", options.camera.as_deref())
            .map_err(internal)?;
        opts.set_item("require_camera", options.require_camera)
            .map_err(internal)?;
        opts.set_item("next_time_codes", options.next_time_codes)
            .map_err(internal)?;
        opts.set_item("handles", options.handles)
            .map_err(internal)?;
        opts.set_item("render_settings", options.render_settings.as_deref())
            .map_err(internal)?;
        opts.set_item("purposes", options.purposes.clone())
            .map_err(internal)?;
        let result = module
            .getattr("flatten")
            .and_then(|f| f.call1((&path_str, opts)));
        let data = match result {
            Ok(d) => d,
            Err(e) => {
                let user_error = module
                    .getattr("FlattenError")
                    .map(|cls| e.is_instance(py, &cls))
                    .unwrap_or(false);
                return Err(if user_error {
                    BridgeError::Input(e.value(py).to_string())
                } else {
                    internal(e)
                });
            }
        };
        let scene = convert::scene_from_py(&data).map_err(internal)?;
        scene.validate()?;
        Ok(scene)
    })
}
