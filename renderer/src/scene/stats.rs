//! Storage statistics: how much of a scene is stored once and how much per frame.

use serde::Serialize;

use super::desc::SceneDesc;

/// What `reel inspect` reports under `stats`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SceneStats {
    /// Triangles whose points are stored once (static meshes and prototypes).
    pub triangles_stored_once: u64,
    /// Triangles whose points are stored again for each sample (deforming meshes), per sample.
    pub triangles_per_frame: u64,
    /// Triangles the shot shows at its first frame, counting every instance.
    pub triangles_rendered: u64,
    /// Instances placed by instancers.
    pub instances: u64,
    /// Size of the flattened scene in `.reel` encoding.
    pub bytes: u64,
}

impl SceneDesc {
    /// Computes the statistics (encodes the scene once to measure it).
    pub fn stats(&self) -> SceneStats {
        let mut once = 0;
        let mut per_frame = 0;
        for m in &self.meshes {
            if m.points.is_static() {
                once += m.triangles.len() as u64;
            } else {
                per_frame += m.triangles.len() as u64;
            }
        }
        let mut rendered: u64 = self
            .objects
            .iter()
            .map(|o| self.meshes[o.mesh as usize].triangles.len() as u64)
            .sum();
        let mut instances = 0;
        for inst in &self.instancers {
            let proto_tris: Vec<u64> = inst
                .prototypes
                .iter()
                .map(|p| {
                    p.parts
                        .iter()
                        .map(|part| self.meshes[part.mesh as usize].triangles.len() as u64)
                        .sum()
                })
                .collect();
            rendered += inst
                .proto_indices
                .iter()
                .map(|&i| proto_tris[i as usize])
                .sum::<u64>();
            instances += inst.len() as u64;
        }
        SceneStats {
            triangles_stored_once: once,
            triangles_per_frame: per_frame,
            triangles_rendered: rendered,
            instances,
            bytes: self.to_bytes().len() as u64,
        }
    }
}
