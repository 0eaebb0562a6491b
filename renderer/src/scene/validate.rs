//! Consistency checks run on every scene the bridge builds and every `.reel` file loaded.
//!
//! A scene that passes can be indexed without bounds checks failing: every id is in range, every
//! sampled value has one entry per sample time, every primvar matches its mesh, and no point or
//! transform holds NaN or infinity. Errors name the prim and the field.

use glam::DAffine3;

use super::animated::Animated;
use super::desc::*;
use super::error::SceneError;

impl SceneDesc {
    /// Checks the scene; the first problem found is returned.
    pub fn validate(&self) -> Result<(), SceneError> {
        let time = &self.time;
        let n = time.samples.len();
        if time.frames.is_empty() {
            return Err(SceneError::invalid(&self.source, "no frames to render"));
        }
        if time
            .samples
            .windows(2)
            .any(|w| w[0].partial_cmp(&w[1]) != Some(std::cmp::Ordering::Less))
        {
            return Err(SceneError::invalid(
                &self.source,
                "sample times are not strictly ascending",
            ));
        }
        if let Some(f) = time
            .frames
            .iter()
            .find(|&&f| time.sample_index(f).is_none())
        {
            return Err(SceneError::invalid(
                &self.source,
                format!("frame {f} is not a sample time"),
            ));
        }
        if !positive(time.time_codes_per_second) || !positive(self.meters_per_unit) {
            return Err(SceneError::invalid(
                &self.source,
                "timeCodesPerSecond and metersPerUnit must be positive",
            ));
        }
        let n_mat = self.materials.len();
        let n_mesh = self.meshes.len();

        for mesh in &self.meshes {
            validate_mesh(mesh, n, n_mat)?;
        }
        for obj in &self.objects {
            let p = obj.path.as_str();
            check_id(p, "mesh", obj.mesh as usize, n_mesh)?;
            check_material(p, obj.material, n_mat)?;
            check_transforms(p, "transform", &obj.transform, n)?;
            check_len(p, "visibility", &obj.visible, n)?;
        }
        for inst in &self.instancers {
            validate_instancer(inst, n, n_mesh, n_mat)?;
        }
        for light in &self.lights {
            let p = light.path.as_str();
            check_transforms(p, "transform", &light.transform, n)?;
            check_len(p, "emission", &light.emission, n)?;
            check_len(p, "visibility", &light.visible, n)?;
            for e in light.emission.values() {
                let vals = [e.intensity, e.exposure, e.color[0], e.color[1], e.color[2]];
                if vals.iter().any(|v| !v.is_finite()) {
                    return Err(SceneError::invalid(
                        p,
                        "intensity, exposure or color is not finite",
                    ));
                }
            }
        }
        if let Some(cam) = &self.camera {
            let p = cam.path.as_str();
            check_transforms(p, "transform", &cam.transform, n)?;
            check_len(p, "lens", &cam.lens, n)?;
            for lens in cam.lens.values() {
                if !positive(lens.focal_length_mm as f64)
                    || !positive(lens.horizontal_aperture_mm as f64)
                    || !positive(lens.vertical_aperture_mm as f64)
                {
                    return Err(SceneError::invalid(
                        p,
                        format!(
                            "focalLength and apertures must be positive (found {} mm, {} × {} mm)",
                            lens.focal_length_mm,
                            lens.horizontal_aperture_mm,
                            lens.vertical_aperture_mm
                        ),
                    ));
                }
                let [near, far] = lens.clipping_range_m;
                if !(near > 0.0 && far > near) {
                    return Err(SceneError::invalid(
                        p,
                        format!("clippingRange must satisfy 0 < near < far (found {near}, {far})"),
                    ));
                }
            }
        }
        let [w, h] = self.render.resolution;
        if w == 0 || h == 0 || w > 65536 || h > 65536 {
            return Err(SceneError::invalid(
                self.render.path.as_deref().unwrap_or(&self.source),
                format!("resolution {w}×{h} is outside 1..=65536"),
            ));
        }
        Ok(())
    }
}

fn validate_mesh(mesh: &MeshDesc, n: usize, n_mat: usize) -> Result<(), SceneError> {
    let p = mesh.path.as_str();
    check_len(p, "points", &mesh.points, n)?;
    let n_points = mesh.points.at(0).len();
    for pts in mesh.points.values() {
        if pts.len() != n_points {
            return Err(SceneError::invalid(p, "point count changes over time"));
        }
        if pts.iter().flatten().any(|v| !v.is_finite()) {
            return Err(SceneError::invalid(p, "points hold NaN or infinite values"));
        }
    }
    if let Some(t) = mesh
        .triangles
        .iter()
        .flatten()
        .find(|&&i| i as usize >= n_points)
    {
        return Err(SceneError::invalid(
            p,
            format!("index {t} out of range of {n_points} points"),
        ));
    }
    if !mesh.triangle_faces.is_empty() && mesh.triangle_faces.len() != mesh.triangles.len() {
        return Err(SceneError::invalid(
            p,
            "triangle_faces does not match the triangle count",
        ));
    }
    if !mesh.triangle_materials.is_empty() {
        if mesh.triangle_materials.len() != mesh.triangles.len() {
            return Err(SceneError::invalid(
                p,
                "subset materials do not match the triangle count",
            ));
        }
        for m in &mesh.triangle_materials {
            check_material(p, *m, n_mat)?;
        }
    }
    let faces = mesh.face_count();
    let tris = mesh.triangles.len();
    if let Some(pv) = &mesh.normals {
        check_primvar(p, "normals", pv, n, n_points, faces, tris)?;
    }
    if let Some(pv) = &mesh.st {
        check_primvar(p, "st", pv, n, n_points, faces, tris)?;
    }
    if let Some(pv) = &mesh.display_color {
        check_primvar(p, "displayColor", pv, n, n_points, faces, tris)?;
    }
    Ok(())
}

fn validate_instancer(
    inst: &InstancerDesc,
    n: usize,
    n_mesh: usize,
    n_mat: usize,
) -> Result<(), SceneError> {
    let p = inst.path.as_str();
    let count = inst.len();
    for proto in &inst.prototypes {
        for part in &proto.parts {
            check_id(&proto.path, "mesh", part.mesh as usize, n_mesh)?;
            check_material(&proto.path, part.material, n_mat)?;
            check_transforms(&proto.path, "transform", &part.transform, n)?;
            check_len(&proto.path, "visibility", &part.visible, n)?;
        }
    }
    if let Some(&i) = inst
        .proto_indices
        .iter()
        .find(|&&i| i as usize >= inst.prototypes.len())
    {
        return Err(SceneError::invalid(
            p,
            format!(
                "protoIndices holds {i}, but there are {} prototypes",
                inst.prototypes.len()
            ),
        ));
    }
    check_len(p, "transforms", &inst.transforms, n)?;
    check_len(p, "visibility", &inst.visible, n)?;
    for xs in inst.transforms.values() {
        if xs.len() != count {
            return Err(SceneError::invalid(
                p,
                "transform count differs from the instance count",
            ));
        }
        if xs.iter().any(|x| !is_finite(x)) {
            return Err(SceneError::invalid(
                p,
                "instance transforms hold NaN or infinite values",
            ));
        }
    }
    if inst.visible.values().any(|v| v.len() != count) {
        return Err(SceneError::invalid(
            p,
            "visibility count differs from the instance count",
        ));
    }
    if !inst.instance_paths.is_empty() && inst.instance_paths.len() != count {
        return Err(SceneError::invalid(
            p,
            "instance path count differs from the instance count",
        ));
    }
    if !inst.instance_materials.is_empty() {
        if inst.instance_materials.len() != count {
            return Err(SceneError::invalid(
                p,
                "instance materials differ from the instance count",
            ));
        }
        for m in &inst.instance_materials {
            check_material(p, *m, n_mat)?;
        }
    }
    Ok(())
}

/// `v > 0`, false for NaN.
fn positive(v: f64) -> bool {
    v > 0.0
}

fn check_id(prim: &str, what: &str, id: usize, len: usize) -> Result<(), SceneError> {
    if id < len {
        Ok(())
    } else {
        Err(SceneError::invalid(
            prim,
            format!("{what} id {id} out of range (have {len})"),
        ))
    }
}

fn check_material(prim: &str, id: Option<MaterialId>, len: usize) -> Result<(), SceneError> {
    id.map_or(Ok(()), |m| check_id(prim, "material", m as usize, len))
}

fn check_len<T>(prim: &str, what: &str, a: &Animated<T>, n: usize) -> Result<(), SceneError> {
    match a {
        Animated::Sampled(v) if v.len() != n => Err(SceneError::invalid(
            prim,
            format!(
                "{what} has {} samples, the scene has {n} sample times",
                v.len()
            ),
        )),
        _ => Ok(()),
    }
}

fn is_finite(m: &DAffine3) -> bool {
    m.to_cols_array().iter().all(|v| v.is_finite())
}

fn check_transforms(
    prim: &str,
    what: &str,
    a: &Animated<DAffine3>,
    n: usize,
) -> Result<(), SceneError> {
    check_len(prim, what, a, n)?;
    if a.values().all(is_finite) {
        Ok(())
    } else {
        Err(SceneError::invalid(
            prim,
            format!("{what} holds NaN or infinite values"),
        ))
    }
}

fn check_primvar<T>(
    prim: &str,
    name: &str,
    pv: &Primvar<T>,
    n: usize,
    points: usize,
    faces: usize,
    triangles: usize,
) -> Result<(), SceneError> {
    check_len(prim, name, &pv.values, n)?;
    let expected = match pv.interpolation {
        Interpolation::Constant => 1,
        Interpolation::Uniform => faces,
        Interpolation::Vertex => points,
        Interpolation::FaceVarying => 3 * triangles,
    };
    match pv.values.values().find(|v| v.len() != expected) {
        Some(v) => Err(SceneError::invalid(
            prim,
            format!(
                "{name} has {} values, {:?} interpolation needs {expected}",
                v.len(),
                pv.interpolation
            ),
        )),
        None => Ok(()),
    }
}
