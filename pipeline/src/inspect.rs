//! The `reel inspect` report.
//!
//! JSON keys (stable; pipeline tools parse them):
//! - `frames`, `fps` (timeCodesPerSecond), `samples` (all sample times);
//! - `camera`: `path`, `world_from_camera` (one 4×4 per frame, USD's row-major, row-vector
//!   convention, in Reel's Y-up metre world);
//! - `meshes`: per mesh prim path: `triangles`, `static`, `instances`, `world_bounds` (per frame
//!   `[xmin, ymin, zmin, xmax, ymax, zmax]`, the aligned box of the object-space bounds under each
//!   placement, as `UsdGeomBBoxCache` computes it; `null` when not visible at that frame);
//! - `lights`, `materials`, `stats`, `warnings`, and `up_axis` / `meters_per_unit` as authored.

use std::collections::BTreeMap;
use std::fmt::Write;

use glam::{DAffine3, DVec3};
use renderer::scene::stats::SceneStats;
use renderer::scene::{SceneDesc, usd_matrix};
use serde::Serialize;

#[derive(Debug, Serialize)]
pub struct Report {
    pub source: String,
    pub frames: Vec<f64>,
    pub fps: f64,
    pub samples: Vec<f64>,
    pub up_axis: String,
    pub meters_per_unit: f64,
    pub resolution: [u32; 2],
    pub camera: Option<CameraReport>,
    pub meshes: BTreeMap<String, MeshReport>,
    pub lights: Vec<LightReport>,
    pub materials: Vec<MaterialReport>,
    pub settings: serde_json::Value,
    pub stats: SceneStats,
    pub warnings: Vec<String>,
}

#[derive(Debug, Serialize)]
pub struct CameraReport {
    pub path: String,
    pub world_from_camera: Vec<[[f64; 4]; 4]>,
    pub focal_length_mm: Vec<f32>,
}

#[derive(Debug, Serialize)]
pub struct MeshReport {
    pub triangles: usize,
    #[serde(rename = "static")]
    pub is_static: bool,
    pub instances: usize,
    pub subdivided: bool,
    pub world_bounds: Vec<Bounds>,
}

#[derive(Debug, Serialize)]
pub struct LightReport {
    pub path: String,
    #[serde(rename = "type")]
    pub kind: String,
}

#[derive(Debug, Serialize)]
pub struct MaterialReport {
    pub path: String,
    pub emissive: bool,
}

/// An axis-aligned box; serialized as `[xmin, ymin, zmin, xmax, ymax, zmax]`, or `null` when empty.
#[derive(Clone, Copy, Debug)]
pub struct Bounds {
    min: DVec3,
    max: DVec3,
}

impl Bounds {
    const EMPTY: Bounds = Bounds {
        min: DVec3::splat(f64::INFINITY),
        max: DVec3::splat(f64::NEG_INFINITY),
    };

    fn of_points(points: &[[f32; 3]]) -> Bounds {
        let mut b = Bounds::EMPTY;
        for p in points {
            let p = DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64);
            b.min = b.min.min(p);
            b.max = b.max.max(p);
        }
        b
    }

    fn is_empty(&self) -> bool {
        self.min.x > self.max.x
    }

    /// Grows by this box's eight corners under `m` (the aligned range of a transformed box).
    fn add_transformed(&mut self, local: &Bounds, m: &DAffine3) {
        if local.is_empty() {
            return;
        }
        // Arvo's method: per axis, the extreme of each matrix term.
        let mut min = m.translation;
        let mut max = m.translation;
        for col in 0..3 {
            let axis = m.matrix3.col(col);
            let a = axis * local.min[col];
            let b = axis * local.max[col];
            min += a.min(b);
            max += a.max(b);
        }
        self.min = self.min.min(min);
        self.max = self.max.max(max);
    }
}

impl Report {
    pub fn new(scene: &SceneDesc) -> Report {
        let time = &scene.time;
        let frame_samples: Vec<usize> = (0..time.frames.len())
            .map(|i| time.frame_sample_index(i).unwrap_or(0))
            .collect();
        let local: Vec<Vec<Bounds>> = scene
            .meshes
            .iter()
            .map(|m| m.points.values().map(|p| Bounds::of_points(p)).collect())
            .collect();
        let local_at = |mesh: usize, s: usize| local[mesh][s.min(local[mesh].len() - 1)];

        let mut meshes: BTreeMap<String, MeshReport> = BTreeMap::new();
        let frames = frame_samples.len();
        // Objects: one placement each.
        for obj in &scene.objects {
            let m = obj.mesh as usize;
            let report = mesh_entry(&mut meshes, scene, &obj.path, m, frames);
            report.instances += 1;
            for (f, &s) in frame_samples.iter().enumerate() {
                if *obj.visible.at(s) {
                    report.world_bounds[f].add_transformed(&local_at(m, s), obj.transform.at(s));
                }
            }
        }
        // Instancers: every visible instance of every part, under the prototype mesh's path.
        for inst in &scene.instancers {
            for (i, &p) in inst.proto_indices.iter().enumerate() {
                for part in &inst.prototypes[p as usize].parts {
                    let m = part.mesh as usize;
                    let report = mesh_entry(&mut meshes, scene, &scene.meshes[m].path, m, frames);
                    report.instances += 1;
                    for (f, &s) in frame_samples.iter().enumerate() {
                        if inst.visible.at(s)[i] && *part.visible.at(s) {
                            let world = inst.transforms.at(s)[i] * *part.transform.at(s);
                            report.world_bounds[f].add_transformed(&local_at(m, s), &world);
                        }
                    }
                }
            }
        }
        let camera = scene.camera.as_ref().map(|c| CameraReport {
            path: c.path.clone(),
            world_from_camera: frame_samples
                .iter()
                .map(|&s| usd_matrix(c.transform.at(s)))
                .collect(),
            focal_length_mm: frame_samples
                .iter()
                .map(|&s| c.lens.at(s).focal_length_mm)
                .collect(),
        });
        Report {
            source: scene.source.clone(),
            frames: time.frames.clone(),
            fps: time.time_codes_per_second,
            samples: time.samples.clone(),
            up_axis: format!("{:?}", scene.up_axis),
            meters_per_unit: scene.meters_per_unit,
            resolution: scene.render.resolution,
            camera,
            meshes,
            lights: scene
                .lights
                .iter()
                .map(|l| LightReport {
                    path: l.path.clone(),
                    kind: l.shape.type_name().into(),
                })
                .collect(),
            materials: scene
                .materials
                .iter()
                .map(|m| MaterialReport {
                    path: m.path.clone(),
                    emissive: m.is_emissive(),
                })
                .collect(),
            settings: serde_json::to_value(&scene.render).unwrap_or_default(),
            stats: scene.stats(),
            warnings: scene.warnings.clone(),
        }
    }

    /// The human-readable summary.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        let first = self.frames.first().copied().unwrap_or(0.0);
        let last = self.frames.last().copied().unwrap_or(0.0);
        let _ = writeln!(s, "shot        {}", self.source);
        let _ = writeln!(
            s,
            "frames      {} ({first} .. {last}) at {} fps, {} sample times",
            self.frames.len(),
            self.fps,
            self.samples.len()
        );
        let _ = writeln!(
            s,
            "stage       upAxis {}, metersPerUnit {}",
            self.up_axis, self.meters_per_unit
        );
        let _ = writeln!(
            s,
            "resolution  {} x {}",
            self.resolution[0], self.resolution[1]
        );
        match &self.camera {
            Some(c) => {
                let _ = writeln!(
                    s,
                    "camera      {} (focal length {} mm at the first frame)",
                    c.path, c.focal_length_mm[0]
                );
            }
            None => {
                let _ = writeln!(s, "camera      none (pass --camera PATH to render)");
            }
        }
        let _ = writeln!(s, "meshes      {}", self.meshes.len());
        for (path, m) in self.meshes.iter().take(20) {
            let _ = writeln!(
                s,
                "  {path}: {} triangles, {}, {} placement(s){}",
                m.triangles,
                if m.is_static { "static" } else { "deforming" },
                m.instances,
                if m.subdivided {
                    ", subdivision cage"
                } else {
                    ""
                }
            );
        }
        if self.meshes.len() > 20 {
            let _ = writeln!(s, "  ... and {} more", self.meshes.len() - 20);
        }
        let _ = writeln!(s, "lights      {}", self.lights.len());
        for l in &self.lights {
            let _ = writeln!(s, "  {}: {}", l.path, l.kind);
        }
        let _ = writeln!(s, "materials   {}", self.materials.len());
        let st = &self.stats;
        let _ = writeln!(
            s,
            "storage     {} triangles stored once, {} per frame sample, {} rendered, {} instances, {} bytes",
            st.triangles_stored_once,
            st.triangles_per_frame,
            st.triangles_rendered,
            st.instances,
            st.bytes
        );
        if !self.warnings.is_empty() {
            let _ = writeln!(s, "warnings    {}", self.warnings.len());
            for w in &self.warnings {
                let _ = writeln!(s, "  {w}");
            }
        }
        s
    }
}

fn mesh_entry<'a>(
    meshes: &'a mut BTreeMap<String, MeshReport>,
    scene: &SceneDesc,
    path: &str,
    mesh: usize,
    frames: usize,
) -> &'a mut MeshReport {
    let m = &scene.meshes[mesh];
    meshes
        .entry(path.to_string())
        .or_insert_with(|| MeshReport {
            triangles: m.triangles.len(),
            is_static: m.points.is_static(),
            instances: 0,
            subdivided: m.subdivided,
            world_bounds: vec![Bounds::EMPTY; frames],
        })
}

impl Serialize for Bounds {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let (min, max) = (self.min, self.max);
        (!self.is_empty())
            .then_some([min.x, min.y, min.z, max.x, max.y, max.z])
            .serialize(serializer)
    }
}
