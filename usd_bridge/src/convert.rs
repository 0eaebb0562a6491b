//! Python data from `reel_flatten.py` to [`SceneDesc`], with Reel's world conversion.
//!
//! The Python side returns the stage as authored: its up axis, its units, USD's row-major
//! matrices. Here, once, every world-space transform gets `C = metersPerUnit · R_up`, where
//! `R_up` turns a Z-up stage into Reel's Y-up ((x, y, z) ↦ (x, z, −y)):
//! - geometry (objects, instancers): `world = C · M`; points stay in authored object units;
//! - camera and lights: `world = C · M · S⁻¹` with `S = metersPerUnit`, so their local frames keep
//!   USD's axes (camera looks down −Z, lights emit along −Z) in metres, and their sizes, clipping
//!   and focus distances are converted to metres;
//! - prototype parts are relative to their prototype and stay as authored.

use glam::{DAffine3, DMat3, DVec3};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use renderer::scene::*;

type Py<'py> = Bound<'py, PyAny>;

fn get<'py>(d: &Py<'py>, key: &str) -> PyResult<Py<'py>> {
    d.get_item(key)
}

fn opt<'py>(d: &Py<'py>, key: &str) -> PyResult<Option<Py<'py>>> {
    let v = d.get_item(key)?;
    Ok(if v.is_none() { None } else { Some(v) })
}

fn bytes<'a>(obj: &'a Py<'_>) -> PyResult<&'a [u8]> {
    Ok(obj.cast::<PyBytes>()?.as_bytes())
}

fn pod<T: bytemuck::Pod>(obj: &Py<'_>) -> PyResult<Vec<T>> {
    let b = bytes(obj)?;
    if b.len() % std::mem::size_of::<T>() != 0 {
        return Err(PyValueError::new_err(
            "array byte length is not a multiple of its element",
        ));
    }
    Ok(bytemuck::pod_collect_to_vec(b))
}

fn matrices(obj: &Py<'_>) -> PyResult<Vec<DAffine3>> {
    let raw: Vec<f64> = pod(obj)?;
    Ok(raw
        .chunks_exact(16)
        .map(|c| from_usd_matrix(c.try_into().unwrap_or(&[0.0; 16])))
        .collect())
}

fn matrix(obj: &Py<'_>) -> PyResult<DAffine3> {
    matrices(obj)?
        .pop()
        .ok_or_else(|| PyValueError::new_err("empty matrix"))
}

fn animated<'py, T>(
    obj: &Py<'py>,
    mut f: impl FnMut(&Py<'py>) -> PyResult<T>,
) -> PyResult<Animated<T>> {
    let d = obj.cast::<PyDict>()?;
    if let Some(v) = d.get_item("static")? {
        return Ok(Animated::Static(f(&v)?));
    }
    let list = get(obj, "sampled")?;
    let values = list
        .try_iter()?
        .map(|v| f(&v?))
        .collect::<PyResult<Vec<T>>>()?;
    Ok(Animated::Sampled(values))
}

/// Reel's world from the stage's world.
pub fn world_conversion(up: UpAxis, meters_per_unit: f64) -> DAffine3 {
    let rot = match up {
        UpAxis::Y => DMat3::IDENTITY,
        UpAxis::Z => DMat3::from_cols(DVec3::X, DVec3::NEG_Z, DVec3::Y),
    };
    DAffine3::from_mat3(rot * meters_per_unit)
}

struct Units {
    /// World conversion `C`.
    c: DAffine3,
    /// `S⁻¹`, the inverse unit scale for metric local frames.
    s_inv: DAffine3,
    mpu: f64,
}

impl Units {
    fn geometry(&self, m: &DAffine3) -> DAffine3 {
        self.c * *m
    }
    fn framed(&self, m: &DAffine3) -> DAffine3 {
        self.c * *m * self.s_inv
    }
    fn len(&self, v: f64) -> f32 {
        (v * self.mpu) as f32
    }
}

pub fn scene_from_py(d: &Py<'_>) -> PyResult<SceneDesc> {
    let up = match get(d, "up_axis")?.extract::<String>()?.as_str() {
        "Z" => UpAxis::Z,
        _ => UpAxis::Y,
    };
    let mpu: f64 = get(d, "meters_per_unit")?.extract()?;
    let units = Units {
        c: world_conversion(up, mpu),
        s_inv: DAffine3::from_scale(DVec3::splat(1.0 / mpu)),
        mpu,
    };
    let t = get(d, "time")?;
    let time = TimeDesc {
        frames: get(&t, "frames")?.extract()?,
        samples: get(&t, "samples")?.extract()?,
        time_codes_per_second: get(&t, "tcps")?.extract()?,
        frames_per_second: get(&t, "fps")?.extract()?,
    };
    let meshes = list(d, "meshes", mesh)?;
    let materials = list(d, "materials", material)?;
    let objects = list(d, "objects", |o| {
        Ok(ObjectDesc {
            path: get(o, "path")?.extract()?,
            mesh: get(o, "mesh")?.extract()?,
            transform: animated(&get(o, "transform")?, |m| Ok(units.geometry(&matrix(m)?)))?,
            visible: animated(&get(o, "visible")?, |v| v.extract())?,
            material: get(o, "material")?.extract()?,
        })
    })?;
    let instancers = list(d, "instancers", |i| instancer(i, &units))?;
    let lights = list(d, "lights", |l| light(l, &units))?;
    let camera = opt(d, "camera")?.map(|c| camera(&c, &units)).transpose()?;
    let render = render_settings(&get(d, "render")?)?;
    Ok(SceneDesc {
        source: get(d, "source")?.extract()?,
        up_axis: up,
        meters_per_unit: mpu,
        time,
        meshes,
        objects,
        instancers,
        materials,
        lights,
        camera,
        render,
        warnings: get(d, "warnings")?.extract()?,
    })
}

fn list<'py, T>(
    d: &Py<'py>,
    key: &str,
    mut f: impl FnMut(&Py<'py>) -> PyResult<T>,
) -> PyResult<Vec<T>> {
    get(d, key)?.try_iter()?.map(|v| f(&v?)).collect()
}

fn interpolation(s: &str) -> Interpolation {
    match s {
        "constant" => Interpolation::Constant,
        "uniform" => Interpolation::Uniform,
        "faceVarying" => Interpolation::FaceVarying,
        _ => Interpolation::Vertex,
    }
}

fn primvar<T: bytemuck::Pod>(obj: Option<Py<'_>>) -> PyResult<Option<Primvar<T>>> {
    obj.map(|p| {
        Ok(Primvar {
            interpolation: interpolation(&get(&p, "interpolation")?.extract::<String>()?),
            values: animated(&get(&p, "values")?, pod)?,
        })
    })
    .transpose()
}

fn mesh(m: &Py<'_>) -> PyResult<MeshDesc> {
    let tri_mats: Vec<i32> = pod(&get(m, "triangle_materials")?)?;
    Ok(MeshDesc {
        path: get(m, "path")?.extract()?,
        triangles: pod(&get(m, "triangles")?)?,
        triangle_faces: pod(&get(m, "triangle_faces")?)?,
        points: animated(&get(m, "points")?, pod)?,
        normals: primvar(opt(m, "normals")?)?,
        st: primvar(opt(m, "st")?)?,
        display_color: primvar(opt(m, "display_color")?)?,
        triangle_materials: tri_mats.iter().map(|&i| u32::try_from(i).ok()).collect(),
        double_sided: get(m, "double_sided")?.extract()?,
        subdivided: get(m, "subdivided")?.extract()?,
    })
}

fn instancer(i: &Py<'_>, units: &Units) -> PyResult<InstancerDesc> {
    let prototypes = list(i, "prototypes", |p| {
        Ok(PrototypeDesc {
            path: get(p, "path")?.extract()?,
            parts: list(p, "parts", |part| {
                Ok(PrototypePart {
                    mesh: get(part, "mesh")?.extract()?,
                    transform: animated(&get(part, "transform")?, matrix)?,
                    material: get(part, "material")?.extract()?,
                    visible: animated(&get(part, "visible")?, |v| v.extract())?,
                })
            })?,
        })
    })?;
    let inst_mats: Vec<i32> = pod(&get(i, "instance_materials")?)?;
    Ok(InstancerDesc {
        path: get(i, "path")?.extract()?,
        prototypes,
        proto_indices: pod(&get(i, "proto_indices")?)?,
        transforms: animated(&get(i, "transforms")?, |m| {
            Ok(matrices(m)?.iter().map(|x| units.geometry(x)).collect())
        })?,
        visible: animated(&get(i, "visible")?, |v| {
            Ok(bytes(v)?.iter().map(|&b| b != 0).collect())
        })?,
        instance_paths: get(i, "instance_paths")?.extract()?,
        instance_materials: inst_mats.iter().map(|&m| u32::try_from(m).ok()).collect(),
    })
}

fn camera(c: &Py<'_>, units: &Units) -> PyResult<CameraDesc> {
    let mm = |v: f64| (v * units.mpu * 100.0) as f32; // tenths of a scene unit -> mm
    let lens = animated(&get(c, "lens")?, |l| {
        let (f, ha, va, ho, vo, near, far, fstop, focus): (
            f64,
            f64,
            f64,
            f64,
            f64,
            f64,
            f64,
            f64,
            f64,
        ) = l.extract()?;
        Ok(LensDesc {
            focal_length_mm: mm(f),
            horizontal_aperture_mm: mm(ha),
            vertical_aperture_mm: mm(va),
            horizontal_aperture_offset_mm: mm(ho),
            vertical_aperture_offset_mm: mm(vo),
            clipping_range_m: [units.len(near), units.len(far)],
            f_stop: fstop as f32,
            focus_distance_m: units.len(focus),
        })
    })?;
    Ok(CameraDesc {
        path: get(c, "path")?.extract()?,
        transform: animated(&get(c, "transform")?, |m| Ok(units.framed(&matrix(m)?)))?,
        projection: if get(c, "projection")?.extract::<String>()? == "orthographic" {
            Projection::Orthographic
        } else {
            Projection::Perspective
        },
        lens,
        shutter: get(c, "shutter")?.extract()?,
        exposure: animated(&get(c, "exposure")?, |e| e.extract())?,
    })
}

fn light(l: &Py<'_>, units: &Units) -> PyResult<LightDesc> {
    let s = get(l, "shape")?;
    let f = |k: &str| -> PyResult<f64> { get(&s, k)?.extract() };
    let shape = match get(&s, "type")?.extract::<String>()?.as_str() {
        "RectLight" => LightShape::Rect {
            width: units.len(f("width")?),
            height: units.len(f("height")?),
            texture: get(&s, "texture")?.extract()?,
        },
        "DiskLight" => LightShape::Disk {
            radius: units.len(f("radius")?),
        },
        "SphereLight" => LightShape::Sphere {
            radius: units.len(f("radius")?),
            treat_as_point: get(&s, "treat_as_point")?.extract()?,
        },
        "DistantLight" => LightShape::Distant {
            angle: f("angle")? as f32,
        },
        "DomeLight" => LightShape::Dome {
            texture: get(&s, "texture")?.extract()?,
        },
        "CylinderLight" => LightShape::Cylinder {
            length: units.len(f("length")?),
            radius: units.len(f("radius")?),
            treat_as_line: get(&s, "treat_as_line")?.extract()?,
        },
        other => return Err(PyValueError::new_err(format!("unknown light type {other}"))),
    };
    Ok(LightDesc {
        path: get(l, "path")?.extract()?,
        shape,
        transform: animated(&get(l, "transform")?, |m| Ok(units.framed(&matrix(m)?)))?,
        emission: animated(&get(l, "emission")?, emission)?,
        normalize: get(l, "normalize")?.extract()?,
        visible: animated(&get(l, "visible")?, |v| v.extract())?,
        emission_keys: Some(
            get(l, "emission_keys")?
                .try_iter()?
                .map(|e| emission(&e?))
                .collect::<PyResult<_>>()?,
        ),
    })
}

/// A UsdLux emission as the bridge writes it: (intensity, exposure, colour, temperature or
/// None, diffuse, specular).
fn emission(e: &Bound<'_, PyAny>) -> PyResult<LightEmission> {
    let (intensity, exposure, color, temp, diffuse, specular): (
        f32,
        f32,
        [f32; 3],
        Option<f32>,
        f32,
        f32,
    ) = e.extract()?;
    Ok(LightEmission {
        intensity,
        exposure,
        color,
        color_temperature: temp,
        diffuse,
        specular,
    })
}

fn wrap(s: &str) -> Wrap {
    match s {
        "clamp" => Wrap::Clamp,
        "repeat" => Wrap::Repeat,
        "mirror" => Wrap::Mirror,
        // `black`, and `useMetadata` with no metadata to use (the UsdPreviewSurface spec).
        _ => Wrap::Black,
    }
}

fn texture(t: &Py<'_>) -> PyResult<TextureDesc> {
    Ok(TextureDesc {
        file: get(t, "file")?.extract()?,
        channel: get(t, "channel")?.extract()?,
        wrap_s: wrap(&get(t, "wrap_s")?.extract::<String>()?),
        wrap_t: wrap(&get(t, "wrap_t")?.extract::<String>()?),
        scale: get(t, "scale")?.extract()?,
        bias: get(t, "bias")?.extract()?,
        fallback: get(t, "fallback")?.extract()?,
        source_color_space: get(t, "source_color_space")?.extract()?,
        st_primvar: get(t, "st_primvar")?.extract()?,
    })
}

fn input<T>(
    inputs: &Py<'_>,
    name: &str,
    default: Input<T>,
    from: impl Fn(Vec<f32>) -> T,
) -> PyResult<Input<T>> {
    let Some(v) = inputs.cast::<PyDict>()?.get_item(name)? else {
        return Ok(default);
    };
    let kind: String = v.get_item(0)?.extract()?;
    Ok(match kind.as_str() {
        "const" => Input::Constant(from(v.get_item(1)?.extract()?)),
        "tex" => Input::Texture(texture(&v.get_item(1)?)?),
        _ => Input::Primvar {
            name: v.get_item(1)?.extract()?,
            fallback: from(v.get_item(2)?.extract()?),
        },
    })
}

fn material(m: &Py<'_>) -> PyResult<MaterialDesc> {
    let path: String = get(m, "path")?.extract()?;
    let d = MaterialDesc::preview_surface_default(path);
    let inputs = get(m, "inputs")?;
    let rgb = |v: Vec<f32>| [v[0], v[1], v[2]];
    let scalar = |v: Vec<f32>| v[0];
    Ok(MaterialDesc {
        diffuse_color: input(&inputs, "diffuseColor", d.diffuse_color, rgb)?,
        emissive_color: input(&inputs, "emissiveColor", d.emissive_color, rgb)?,
        metallic: input(&inputs, "metallic", d.metallic, scalar)?,
        roughness: input(&inputs, "roughness", d.roughness, scalar)?,
        specular_color: input(&inputs, "specularColor", d.specular_color, rgb)?,
        use_specular_workflow: get(m, "use_specular_workflow")?.extract()?,
        ior: get(m, "ior")?.extract()?,
        clearcoat: input(&inputs, "clearcoat", d.clearcoat, scalar)?,
        clearcoat_roughness: input(&inputs, "clearcoatRoughness", d.clearcoat_roughness, scalar)?,
        opacity: input(&inputs, "opacity", d.opacity, scalar)?,
        opacity_threshold: get(m, "opacity_threshold")?.extract()?,
        normal: opt(m, "normal")?.map(|t| texture(&t)).transpose()?,
        embedded_textures: get(m, "embedded_textures")?
            .cast::<PyDict>()?
            .iter()
            .map(|(k, v)| Ok((k.extract()?, bytes(&v)?.to_vec())))
            .collect::<PyResult<_>>()?,
        path: d.path,
    })
}

fn render_settings(r: &Py<'_>) -> PyResult<RenderSettingsDesc> {
    let reel = get(r, "reel")?;
    let reel_get = |k: &str| -> PyResult<Option<Py<'_>>> { reel.cast::<PyDict>()?.get_item(k) };
    let u = |k: &str| -> PyResult<Option<u32>> { reel_get(k)?.map(|v| v.extract()).transpose() };
    Ok(RenderSettingsDesc {
        path: get(r, "path")?.extract()?,
        resolution: get(r, "resolution")?.extract()?,
        pixel_aspect_ratio: get(r, "pixel_aspect")?.extract()?,
        camera: get(r, "camera")?.extract()?,
        products: list(r, "products", |p| {
            Ok(RenderProductDesc {
                path: get(p, "path")?.extract()?,
                name: get(p, "name")?.extract()?,
                vars: list(p, "vars", |v| {
                    Ok(RenderVarDesc {
                        path: get(v, "path")?.extract()?,
                        name: get(v, "name")?.extract()?,
                        source_name: get(v, "source_name")?.extract()?,
                        source_type: get(v, "source_type")?.extract()?,
                        data_type: get(v, "data_type")?.extract()?,
                    })
                })?,
            })
        })?,
        included_purposes: get(r, "purposes")?.extract()?,
        reel: ReelSettings {
            samples: u("samples")?,
            integrator: reel_get("integrator")?.map(|v| v.extract()).transpose()?,
            reuse: reel_get("reuse")?.map(|v| v.extract()).transpose()?,
            window: u("window")?,
            motion_samples: u("motion_samples")?,
            seed: u("seed")?,
        },
    })
}
