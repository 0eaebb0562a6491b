//! How a vertex on a moving object is carried into another frame of the window: by the change
//! of its object's transform where the object moves rigidly, or by its triangle and
//! barycentric coordinates on the mesh as the other frame poses it where the mesh deforms.

use glam::{Affine3A, Mat3, Vec3};

use super::ShiftTarget;
use crate::integrator::bdpt::Bdpt;
use crate::integrator::bdpt::vertex::Vertex;
use crate::world::{FrameScene, InstanceData};

/// How the vertices on one of the source frame's instances are carried into the other frames.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Carry {
    /// Not carried: the instance is stable (nothing to carry), or what chooses its BSDF's
    /// lobes (texture coordinates, display colour) animates, so a frame's own sample and a
    /// neighbour's shifted one could disagree on whether the path is shifted.
    No,
    /// Its mesh is the same in every frame: by the change of its transform.
    Rigid,
    /// Its points or normals animate: by triangle and barycentric coordinates.
    Surface,
}

impl Carry {
    /// How `instance`'s vertices are carried (`unique`: its prim path and mesh name it alone,
    /// so it can be found again in another frame).
    pub(super) fn of(frame: &FrameScene, instance: &InstanceData, unique: bool) -> Self {
        let mesh = &frame.scene.desc.meshes[instance.mesh as usize];
        let lobes_still = mesh.st.as_ref().is_none_or(|p| p.values.is_static())
            && mesh
                .display_color
                .as_ref()
                .is_none_or(|p| p.values.is_static());
        if instance.stable || !unique || !lobes_still {
            Carry::No
        } else if mesh.is_static() {
            Carry::Rigid
        } else {
            Carry::Surface
        }
    }
}

/// Where a carried object is in a target frame.
#[derive(Clone, Copy, Debug)]
pub(super) struct Placement {
    /// The object's instance there.
    instance: u32,
    /// The map of its rigid motion, where it moves rigidly (by rotation, translation and
    /// uniform scale); otherwise its vertices are carried by triangle and barycentric
    /// coordinates.
    rigid: Option<RigidMap>,
}

/// Where B lies on its triangle in the source frame: what the surface carries of one shifted
/// path into every frame of the window share (made once, when the first needs it).
pub(super) type SourceTriangle = std::cell::OnceCell<Option<OnTriangle>>;

#[derive(Clone, Copy, Debug)]
pub(super) struct OnTriangle {
    uv: [f32; 2],
    twice_area: f32,
}

/// The map M = W_h W_f⁻¹ of a rigid motion (kept beside the surface carry, which gives the
/// same answer, because it is cheaper: on the sliding-card shot the pass took 12–20 % longer
/// with every rigid vertex carried by its surface).
#[derive(Clone, Copy, Debug)]
struct RigidMap {
    m: Affine3A,
    linear: Mat3,
    /// `linear`'s inverse transpose (normals go by it).
    normals: Mat3,
    det: f32,
}

impl Bdpt<'_> {
    /// Where `b`'s object is in `target` at `b`'s time; `None` where it is not there. A rigid
    /// object's map is kept where it is a similarity with a positive determinant: under any
    /// other linear map a normal-mapped shading normal would not follow the surface as the
    /// target frame's own hit makes it, so the vertex is carried by its surface.
    pub(super) fn placement(&self, target: &ShiftTarget, b: &Vertex) -> Option<Placement> {
        let instance = (*target.instances.get(b.instance as usize)?)?;
        let carry = self.shift?.carry.get(b.instance as usize).copied()?;
        if carry != Carry::Rigid {
            return (carry == Carry::Surface).then_some(Placement {
                instance,
                rigid: None,
            });
        }
        let from = self.frame.instances[b.instance as usize].motion.at(b.time);
        let to = target.frame.instances[instance as usize].motion.at(b.time);
        let m: Affine3A = to * from.inverse();
        let linear = Mat3::from(m.matrix3);
        let det = linear.determinant();
        let gram = linear.transpose() * linear;
        let scale = gram.x_axis.x;
        let similar = [gram.x_axis, gram.y_axis, gram.z_axis]
            .iter()
            .enumerate()
            .all(|(c, col)| {
                (0..3).all(|r| {
                    let want = if r == c { scale } else { 0.0 };
                    (col[r] - want).abs() <= 1e-4 * scale
                })
            });
        Some(Placement {
            instance,
            rigid: (det > 0.0 && similar).then(|| RigidMap {
                m,
                linear,
                normals: linear.inverse().transpose(),
                det,
            }),
        })
    }

    /// `b` carried into `target` by `placement`, facing `prev` of where it lands (its
    /// neighbour on its own subpath, which does not move, or for a first vertex the target's
    /// lens point seen from there: `wo` points to it, and the BSDF takes its side as the
    /// walk's hit would; `None`: that frame cannot see it), and the area Jacobian dA_h / dA_f of the carry at `b`; `None`
    /// where the triangle vanishes in either frame. `source` holds where `b` lies on its
    /// triangle, shared by the carries of one path into every frame.
    pub(super) fn carried(
        &self,
        target: &ShiftTarget,
        b: &Vertex,
        (placement, source): (Placement, &SourceTriangle),
        prev: impl Fn(Vec3) -> Option<Vec3>,
    ) -> Option<(Vertex, f32)> {
        let mut bh = b.clone();
        if let Some(RigidMap {
            m,
            linear,
            normals,
            det,
        }) = placement.rigid
        {
            let bsdf = b.bsdf?.moved(linear, normals);
            let p = m.transform_point3(b.p);
            let wo = (prev(p)? - p).normalize_or_zero();
            // Where the move turns the surface's other side to `prev`, the target's own hit
            // takes that side: carried by its surface then.
            if bsdf.ng.dot(wo) >= 0.0 {
                bh.p = p;
                bh.ng = (normals * b.ng).normalize_or_zero();
                bh.ns = bsdf.frame.n;
                bh.bsdf = Some(bsdf);
                bh.wo = wo;
                return Some((bh, det * (normals * b.ng.normalize_or_zero()).length()));
            }
        }
        let instance = placement.instance;
        let OnTriangle {
            uv,
            twice_area: area_f,
        } = (*source.get_or_init(|| self.on_triangle(b)))?;
        let to = target.frame.triangle_at(instance, b.prim, b.time)?;
        let area_h = twice_area(to);
        if !(area_h > 0.0) {
            return None;
        }
        let p = to[0] * (1.0 - uv[0] - uv[1]) + to[1] * uv[0] + to[2] * uv[1];
        let wo = (prev(p)? - p).normalize_or_zero();
        let hit = target.frame.surface_at(instance, b.prim, uv, b.time, wo);
        let bsdf = hit.bsdf(wo);
        bh.p = hit.p;
        bh.ng = hit.ng;
        bh.st = hit.st;
        bh.ns = bsdf.frame.n;
        bh.bsdf = Some(bsdf);
        bh.wo = wo;
        Some((bh, area_h / area_f))
    }

    /// `b`, the light end of a path on a light that moves ([`moving_light`]), carried onto
    /// the same light in `target` by its place on the light's shape (its coordinates along a
    /// rectangle's or disk's axes, its direction from a sphere's centre, a point light's
    /// position), facing `prev`, with the carry's area Jacobian (1: the light keeps its area);
    /// `None` where the light is not there, or not the same light but for its place.
    pub(super) fn carried_light(
        &self,
        target: &ShiftTarget,
        b: &Vertex,
        prev: Vec3,
    ) -> Option<(Vertex, f32)> {
        use crate::light::LightShapeKind as K;
        let l = moving_light(self.frame, b)? as usize;
        let from = &self.frame.lights[l];
        // The same light but for its place: the tolerance of `light_only_moves`, symmetric
        // (so f's record and h's agree on whether each can carry into the other).
        let close = |a: f32, b: f32| (a - b).abs() <= 1e-4 * a.abs().max(b.abs());
        let to = target.frame.lights.get(l).filter(|to| {
            to.path == from.path && (0..3).all(|c| close(to.radiance[c], from.radiance[c]))
        })?;
        let (p, n, jacobian) = match (&from.shape, &to.shape) {
            (
                K::Quad {
                    corner: c0,
                    ex: x0,
                    ey: y0,
                    area: a0,
                    ..
                },
                K::Quad {
                    corner: c1,
                    ex: x1,
                    ey: y1,
                    normal: n1,
                    area: a1,
                },
            )
            | (
                K::Disk {
                    center: c0,
                    ex: x0,
                    ey: y0,
                    area: a0,
                    ..
                },
                K::Disk {
                    center: c1,
                    ex: x1,
                    ey: y1,
                    normal: n1,
                    area: a1,
                },
            ) => {
                let [u, v] = barycentrics([*c0, *c0 + *x0, *c0 + *y0], b.p)?;
                (*c1 + *x1 * u + *y1 * v, *n1, a1 / a0)
            }
            (
                K::Sphere {
                    center: c0,
                    radius: r0,
                },
                K::Sphere {
                    center: c1,
                    radius: r1,
                },
            ) => {
                let d = ((b.p - *c0) / *r0).normalize_or_zero();
                (*c1 + d * *r1, d, (r1 / r0).powi(2))
            }
            (K::Point { .. }, K::Point { position }) => (*position, Vec3::ZERO, 1.0),
            _ => return None,
        };
        // The weights read the light's densities per area from the source frame's light: the
        // same light only where it keeps its area.
        if !close(jacobian, 1.0) {
            return None;
        }
        let mut bh = b.clone();
        bh.p = p;
        bh.ng = n;
        bh.ns = n;
        bh.wo = (prev - p).normalize_or_zero();
        Some((bh, jacobian))
    }

    /// Where `b` lies on its triangle in the source frame; `None` where the triangle has no
    /// area or is a sliver too thin to tell.
    fn on_triangle(&self, b: &Vertex) -> Option<OnTriangle> {
        let from = self.frame.triangle_at(b.instance, b.prim, b.time)?;
        let twice_area = twice_area(from);
        if !(twice_area > 0.0) {
            return None;
        }
        Some(OnTriangle {
            uv: barycentrics(from, b.p)?,
            twice_area,
        })
    }
}

/// The light `v` lies on, where it is one the shift carries: a UsdLux light with a place
/// (rectangle, disk, sphere or point: not one at infinity, nor an emissive triangle) that is
/// not the same in every frame. `v` is a light subpath's origin, a light point sampled for a
/// connection, or a camera subpath's hit on the light's shape.
pub(super) fn moving_light(frame: &FrameScene, v: &Vertex) -> Option<u32> {
    use crate::integrator::bdpt::vertex::VertexKind;
    use crate::light::LightShapeKind as K;
    let l = match v.kind {
        VertexKind::Light { light: Some(l) } => l,
        VertexKind::Surface if v.instance == u32::MAX && v.bsdf.is_none() => v.light?,
        _ => return None,
    };
    let light = frame.lights.get(l as usize)?;
    let placed = matches!(
        light.shape,
        K::Quad { .. } | K::Disk { .. } | K::Sphere { .. } | K::Point { .. }
    );
    // (A light whose emission alone changes is not carried: its paths are reused scaled.)
    (placed && !frame.light_is_stable(l) && !frame.light_is_scaled(l)).then_some(l)
}

/// Twice the area of a triangle.
fn twice_area(p: [Vec3; 3]) -> f32 {
    (p[1] - p[0]).cross(p[2] - p[0]).length()
}

/// The barycentric coordinates (of the second and third corner) of the point of triangle `p`
/// nearest `x`; `None` for a sliver too thin to tell.
fn barycentrics(p: [Vec3; 3], x: Vec3) -> Option<[f32; 2]> {
    let (e1, e2, d) = (p[1] - p[0], p[2] - p[0], x - p[0]);
    let (d11, d12, d22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
    let (d1, d2) = (d.dot(e1), d.dot(e2));
    let det = d11 * d22 - d12 * d12;
    let uv = [(d22 * d1 - d12 * d2) / det, (d11 * d2 - d12 * d1) / det];
    (det > 0.0 && uv.iter().all(|c| c.is_finite())).then_some(uv)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn barycentrics_give_back_the_point() {
        let p = [
            Vec3::new(0.3, -1.0, 2.0),
            Vec3::new(1.7, 0.2, 2.5),
            Vec3::new(-0.4, 0.9, 1.1),
        ];
        for [u, v] in [
            [0.2f32, 0.3],
            [0.0, 0.0],
            [1.0, 0.0],
            [0.0, 1.0],
            [0.45, 0.55],
        ] {
            let x = p[0] * (1.0 - u - v) + p[1] * u + p[2] * v;
            let [bu, bv] = barycentrics(p, x).expect("a triangle");
            assert!(
                (bu - u).abs() < 1e-5 && (bv - v).abs() < 1e-5,
                "{u} {v}: {bu} {bv}"
            );
        }
    }
}
