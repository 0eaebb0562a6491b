//! The data types of [`SceneDesc`].
//!
//! Geometry is split into what is stored once and what is placed: a [`MeshDesc`] holds topology
//! and (static or sampled) points in object space; an [`ObjectDesc`] places one mesh in the world;
//! an [`InstancerDesc`] places a set of prototypes many times (USD scene-graph instancing and
//! `PointInstancer` both land here), so a prototype's triangles exist once however many copies
//! the shot shows.

use std::collections::BTreeMap;

use glam::DAffine3;
use serde::{Deserialize, Serialize};

use super::animated::{Animated, TimeDesc};

/// Version of the scene format. Bumped on any change to these types; `.reel` files of another
/// version are refused with an error that says so.
pub const FORMAT_VERSION: u32 = 5;

/// Index into [`SceneDesc::meshes`].
pub type MeshId = u32;
/// Index into [`SceneDesc::materials`].
pub type MaterialId = u32;

/// A whole shot, flattened: the renderer's input.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SceneDesc {
    /// Where the shot came from (the USD file's path), for messages.
    pub source: String,
    /// The stage's authored up axis, before conversion to Reel's Y-up.
    pub up_axis: UpAxis,
    /// The stage's authored `metersPerUnit`; already applied to every length in this scene.
    pub meters_per_unit: f64,
    /// Frames to render and the sample times of every animated value.
    pub time: TimeDesc,
    /// Geometry, stored once each.
    pub meshes: Vec<MeshDesc>,
    /// Meshes placed once in the world.
    pub objects: Vec<ObjectDesc>,
    /// Prototypes placed many times.
    pub instancers: Vec<InstancerDesc>,
    /// Materials, referenced by index from objects, instancers and mesh subsets.
    pub materials: Vec<MaterialDesc>,
    /// UsdLux lights (emissive materials are lights too; the renderer finds those itself).
    pub lights: Vec<LightDesc>,
    /// The render camera, if the stage or the job named or had one.
    pub camera: Option<CameraDesc>,
    /// Resolution, products, AOVs and Reel's own settings.
    pub render: RenderSettingsDesc,
    /// Everything the bridge ignored or approximated, one line each.
    pub warnings: Vec<String>,
}

/// The authored up axis of a stage.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum UpAxis {
    Y,
    Z,
}

// ---------------------------------------------------------------------------------------------
// Geometry

/// A triangle mesh in object space. Topology is stored once; points once, or per sample when the
/// mesh deforms.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MeshDesc {
    /// The prim path the mesh came from (inside a prototype for instanced meshes).
    pub path: String,
    /// Triangles as indices into `points`, counter-clockwise seen from the front (right-handed;
    /// `orientation = leftHanded` has been flipped).
    pub triangles: Vec<[u32; 3]>,
    /// For each triangle, the authored face it was cut from (used by uniform primvars and
    /// GeomSubsets). Empty when every authored face was already a triangle in order.
    pub triangle_faces: Vec<u32>,
    /// Object-space positions.
    pub points: Animated<Vec<[f32; 3]>>,
    /// Authored normals, if any.
    pub normals: Option<Primvar<[f32; 3]>>,
    /// Texture coordinates (`primvars:st`), if any.
    pub st: Option<Primvar<[f32; 2]>>,
    /// `primvars:displayColor`, the colour used when no material is bound.
    pub display_color: Option<Primvar<[f32; 3]>>,
    /// Per-triangle material from GeomSubsets (`familyName = materialBind`): `None` where a triangle
    /// takes the material of its object or instance. Empty when the mesh has no such subsets.
    pub triangle_materials: Vec<Option<MaterialId>>,
    /// `doubleSided` as authored.
    pub double_sided: bool,
    /// Authored `subdivisionScheme` was not `none`: these triangles are the control cage.
    pub subdivided: bool,
}

impl MeshDesc {
    /// The material of triangle `t`: its own (a GeomSubset's), else `own`, the one bound to
    /// the mesh's object or instance.
    pub fn material_of(&self, t: usize, own: Option<MaterialId>) -> Option<MaterialId> {
        self.triangle_materials.get(t).copied().flatten().or(own)
    }

    /// Number of authored faces (the range of `triangle_faces`).
    pub fn face_count(&self) -> usize {
        if self.triangle_faces.is_empty() {
            self.triangles.len()
        } else {
            self.triangle_faces
                .iter()
                .max()
                .map_or(0, |&m| m as usize + 1)
        }
    }

    /// True when the mesh looks the same in every frame: its points and every primvar that
    /// shading reads (normals, st, displayColor) are stored once.
    pub fn is_static(&self) -> bool {
        self.points.is_static()
            && self.normals.as_ref().is_none_or(|p| p.values.is_static())
            && self.st.as_ref().is_none_or(|p| p.values.is_static())
            && self
                .display_color
                .as_ref()
                .is_none_or(|p| p.values.is_static())
    }

    /// The authored face of triangle `t`.
    pub fn face_of(&self, t: usize) -> usize {
        if self.triangle_faces.is_empty() {
            t
        } else {
            self.triangle_faces[t] as usize
        }
    }
}

/// How a primvar's values map onto a mesh (UsdGeom interpolation, already de-indexed).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Interpolation {
    /// One value for the whole mesh.
    Constant,
    /// One value per authored face (see [`MeshDesc::triangle_faces`]).
    Uniform,
    /// One value per point (`vertex` and `varying`).
    Vertex,
    /// One value per triangle corner: `values[3 * t + k]` is corner `k` of triangle `t`.
    FaceVarying,
}

/// A primvar: values with their interpolation. Indexed primvars are expanded by the bridge.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Primvar<T> {
    pub interpolation: Interpolation,
    pub values: Animated<Vec<T>>,
}

/// One mesh placed in the world.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObjectDesc {
    /// The prim path.
    pub path: String,
    pub mesh: MeshId,
    /// World from object (Reel world: Y-up, metres).
    pub transform: Animated<DAffine3>,
    /// Computed visibility (inherited `invisible` makes it false).
    pub visible: Animated<bool>,
    /// Bound material (`None`: displayColor or the default grey).
    pub material: Option<MaterialId>,
}

/// A set of prototypes placed many times: a `PointInstancer`, or all scene-graph instances of one
/// USD prototype.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InstancerDesc {
    /// The PointInstancer prim, or the USD prototype's path for scene-graph instancing.
    pub path: String,
    /// Prototypes: each is a set of meshes with transforms relative to the prototype.
    pub prototypes: Vec<PrototypeDesc>,
    /// Per instance: which prototype. Its length is the instance count.
    pub proto_indices: Vec<u32>,
    /// Per instance: world from prototype. Static, or one `Vec` (of instance-count entries) per
    /// sample.
    pub transforms: Animated<Vec<DAffine3>>,
    /// Per instance visibility (PointInstancer `invisibleIds`, instance prims' visibility).
    pub visible: Animated<Vec<bool>>,
    /// Scene-graph instances: the instance prims' paths (empty for a PointInstancer, whose
    /// instances are named `<path>[i]`).
    pub instance_paths: Vec<String>,
    /// Per instance: the material bound on the instance prim, for prototype parts that bind none
    /// themselves. Empty when no instance binds one.
    pub instance_materials: Vec<Option<MaterialId>>,
}

impl InstancerDesc {
    /// Number of instances.
    pub fn len(&self) -> usize {
        self.proto_indices.len()
    }

    /// True when the instancer places nothing.
    pub fn is_empty(&self) -> bool {
        self.proto_indices.is_empty()
    }
}

/// A prototype of an instancer: meshes placed relative to the prototype's root.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PrototypeDesc {
    /// The prototype's root prim path.
    pub path: String,
    pub parts: Vec<PrototypePart>,
}

/// One mesh of a prototype.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PrototypePart {
    pub mesh: MeshId,
    /// Prototype from mesh. Scaled in the prototype's authored units; the instance transforms
    /// carry the conversion to Reel's world.
    pub transform: Animated<DAffine3>,
    pub material: Option<MaterialId>,
    pub visible: Animated<bool>,
}

// ---------------------------------------------------------------------------------------------
// Camera

/// The render camera.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CameraDesc {
    /// The camera prim's path.
    pub path: String,
    /// World from camera: a rigid transform (the unit conversion is applied to its translation,
    /// so the camera space is metric). The camera looks down −Z with +Y up, as in USD.
    pub transform: Animated<DAffine3>,
    pub projection: Projection,
    /// Lens and film parameters, possibly time-sampled.
    pub lens: Animated<LensDesc>,
    /// Shutter interval relative to the frame, in frames (`shutter:open`, `shutter:close`).
    pub shutter: [f64; 2],
    /// The linear exposure scale of the image (pxr's `UsdGeomCamera::ComputeLinearExposureScale`:
    /// `2^exposure` times the `exposure:*` attributes' ISO · time / f-stop² · responsivity).
    pub exposure: Animated<f32>,
}

/// Perspective or orthographic projection.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Projection {
    Perspective,
    Orthographic,
}

/// Camera optics at one sample.
///
/// Lens and film quantities are in millimetres (USD authors them in tenths of a scene unit;
/// the bridge converts with `metersPerUnit`), distances in metres.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LensDesc {
    pub focal_length_mm: f32,
    pub horizontal_aperture_mm: f32,
    pub vertical_aperture_mm: f32,
    pub horizontal_aperture_offset_mm: f32,
    pub vertical_aperture_offset_mm: f32,
    /// Near and far clipping planes, metres.
    pub clipping_range_m: [f32; 2],
    /// `fStop`; 0 disables depth of field.
    pub f_stop: f32,
    /// Focus distance, metres.
    pub focus_distance_m: f32,
}

// ---------------------------------------------------------------------------------------------
// Lights

/// A UsdLux light. The emission is stored as authored so the renderer can apply the UsdLux formula:
/// `radiance = intensity · 2^exposure · color · blackbody(temperature)`, divided by the world-space
/// area when `normalize` is set.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LightDesc {
    pub path: String,
    pub shape: LightShape,
    /// World from light (Reel world; may carry the authored scale).
    pub transform: Animated<DAffine3>,
    pub emission: Animated<LightEmission>,
    pub normalize: bool,
    pub visible: Animated<bool>,
    /// The emission at every authored key over the stage's whole timeline, whatever frames a
    /// run holds (the bridge's; empty where it does not animate, or animates by a spline with
    /// no keys to list). `None`: the shot's samples stand for them (a shot built in Rust holds
    /// all of them). The multi-frame pass picks a light whose emission changes by its
    /// brightest key, and reuses the paths it ends only if it never goes dark on them: every
    /// chunk of a shot decides alike.
    pub emission_keys: Option<Vec<LightEmission>>,
}

/// Light geometry, in the light's local space and metres.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum LightShape {
    /// Emits along local −Z from a `width × height` rectangle in the XY plane.
    Rect {
        width: f32,
        height: f32,
        texture: Option<String>,
    },
    /// Emits along local −Z from a disk in the XY plane.
    Disk {
        radius: f32,
    },
    Sphere {
        radius: f32,
        treat_as_point: bool,
    },
    /// Along local −Z; `angle` is the angular diameter in degrees.
    Distant {
        angle: f32,
    },
    /// Environment; `texture` is a resolved path (textured domes come later; constant now).
    Dome {
        texture: Option<String>,
    },
    /// Along local X.
    Cylinder {
        length: f32,
        radius: f32,
        treat_as_line: bool,
    },
}

impl LightShape {
    /// The UsdLux type name.
    pub fn type_name(&self) -> &'static str {
        match self {
            LightShape::Rect { .. } => "RectLight",
            LightShape::Disk { .. } => "DiskLight",
            LightShape::Sphere { .. } => "SphereLight",
            LightShape::Distant { .. } => "DistantLight",
            LightShape::Dome { .. } => "DomeLight",
            LightShape::Cylinder { .. } => "CylinderLight",
        }
    }
}

/// A light's emission parameters at one sample.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LightEmission {
    pub intensity: f32,
    pub exposure: f32,
    pub color: [f32; 3],
    /// Kelvin when `enableColorTemperature` is on.
    pub color_temperature: Option<f32>,
    pub diffuse: f32,
    pub specular: f32,
}

// ---------------------------------------------------------------------------------------------
// Materials

/// A UsdPreviewSurface material.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MaterialDesc {
    pub path: String,
    pub diffuse_color: Input<[f32; 3]>,
    pub emissive_color: Input<[f32; 3]>,
    pub metallic: Input<f32>,
    pub roughness: Input<f32>,
    pub specular_color: Input<[f32; 3]>,
    pub use_specular_workflow: bool,
    pub ior: f32,
    pub clearcoat: Input<f32>,
    pub clearcoat_roughness: Input<f32>,
    pub opacity: Input<f32>,
    /// UsdPreviewSurface `opacityThreshold`: above zero, `opacity` is a cut-out mask (the
    /// surface is absent where opacity is below the threshold, fully opaque elsewhere).
    pub opacity_threshold: f32,
    /// Tangent-space normal map, if connected.
    pub normal: Option<TextureDesc>,
    /// The image bytes of this material's textures that only USD's asset resolver can read
    /// (inside a `.usdz` package, `char.usdz[0/albedo.jpg]`, or behind a custom resolver), keyed
    /// by the texture's [`TextureDesc::file`]. The bytes travel with the scene, so a flattened
    /// `.reel` renders where neither the package nor the resolver is; textures that are plain
    /// files are read from disk by path and have no entry.
    pub embedded_textures: BTreeMap<String, Vec<u8>>,
}

impl MaterialDesc {
    /// UsdPreviewSurface's defaults.
    pub fn preview_surface_default(path: impl Into<String>) -> Self {
        Self {
            path: path.into(),
            diffuse_color: Input::Constant([0.18; 3]),
            emissive_color: Input::Constant([0.0; 3]),
            metallic: Input::Constant(0.0),
            roughness: Input::Constant(0.5),
            specular_color: Input::Constant([0.0; 3]),
            use_specular_workflow: false,
            ior: 1.5,
            clearcoat: Input::Constant(0.0),
            clearcoat_roughness: Input::Constant(0.01),
            opacity: Input::Constant(1.0),
            opacity_threshold: 0.0,
            normal: None,
            embedded_textures: BTreeMap::new(),
        }
    }

    /// True when the material may emit light: a non-black constant, or an emissive colour read
    /// from a texture or a primvar (whose values decide per surface).
    pub fn is_emissive(&self) -> bool {
        match &self.emissive_color {
            Input::Constant(c) => c.iter().any(|&v| v > 0.0),
            Input::Texture(_) | Input::Primvar { .. } => true,
        }
    }
}

/// A material input: a constant, a UsdUVTexture read, or a primvar read (UsdPrimvarReader).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Input<T> {
    Constant(T),
    Texture(TextureDesc),
    /// The mesh's primvar `name` (only `displayColor` is carried today); `fallback` elsewhere.
    Primvar {
        name: String,
        fallback: T,
    },
}

/// A UsdUVTexture as read by one input.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TextureDesc {
    /// Resolved path of the image (for a packaged image, Ar's package-relative path, whose
    /// bytes are in [`MaterialDesc::embedded_textures`]).
    pub file: String,
    /// Which output of the texture the input reads: `rgb`, `r`, `g`, `b` or `a`.
    pub channel: String,
    pub wrap_s: Wrap,
    pub wrap_t: Wrap,
    pub scale: [f32; 4],
    pub bias: [f32; 4],
    pub fallback: [f32; 4],
    /// `sRGB`, `raw` or `auto`.
    pub source_color_space: String,
    /// The primvar the st reader reads (usually `st`).
    pub st_primvar: String,
}

/// UsdUVTexture wrap modes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Wrap {
    Black,
    Clamp,
    Repeat,
    Mirror,
}

// ---------------------------------------------------------------------------------------------
// Render settings

/// UsdRender settings, and Reel's own `reel:*` attributes on the settings prim.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RenderSettingsDesc {
    /// The `UsdRenderSettings` prim, if the stage has one.
    pub path: Option<String>,
    pub resolution: [u32; 2],
    pub pixel_aspect_ratio: f32,
    /// The camera the settings name.
    pub camera: Option<String>,
    pub products: Vec<RenderProductDesc>,
    /// Purposes rendered besides `default` (usually `["render"]`).
    pub included_purposes: Vec<String>,
    pub reel: ReelSettings,
}

impl Default for RenderSettingsDesc {
    fn default() -> Self {
        Self {
            path: None,
            resolution: [640, 480],
            pixel_aspect_ratio: 1.0,
            camera: None,
            products: Vec::new(),
            included_purposes: vec!["default".into(), "render".into()],
            reel: ReelSettings::default(),
        }
    }
}

/// A `UsdRenderProduct` with its ordered RenderVars.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RenderProductDesc {
    pub path: String,
    /// `productName` (the output path pattern), if authored.
    pub name: Option<String>,
    pub vars: Vec<RenderVarDesc>,
}

/// A `UsdRenderVar`: an AOV.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RenderVarDesc {
    pub path: String,
    /// The AOV name (the prim's name, as compositors will see it).
    pub name: String,
    pub source_name: String,
    /// `sourceType`: `raw`, `primvar`, `lpe` or `intrinsic`.
    pub source_type: String,
    /// `dataType`, e.g. `color3f`, `float`, `normal3f`.
    pub data_type: String,
}

/// Reel's settings, authored as `reel:*` attributes on the settings prim. `None` means "not
/// authored": the job's defaults apply, and command-line flags override either.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ReelSettings {
    /// `reel:samples` (int): samples per pixel.
    pub samples: Option<u32>,
    /// `reel:integrator` (token): `bdpt` or `pt`.
    pub integrator: Option<String>,
    /// `reel:reuse` (bool): reuse path estimates across frames.
    pub reuse: Option<bool>,
    /// `reel:window` (int): frames in one multi-frame window.
    pub window: Option<u32>,
    /// `reel:motionSamples` (int): transform samples inside an open shutter.
    pub motion_samples: Option<u32>,
    /// `reel:seed` (int): sampler seed.
    pub seed: Option<u32>,
}
