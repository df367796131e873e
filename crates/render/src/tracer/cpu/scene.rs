//! One topology's scene in the form the CPU tracer reads: the GPU's BVH (kept for
//! refitting), its four-wide form, and per-slot shading data derived once per geometry.

use super::super::cpu_bvh::CpuBvh;
use super::super::scene::FlatScene;
use super::super::{SceneGeometry, TracerError};
use super::bsdf::Mat;
use crate::bvh::SceneBvh;
use glam::{Vec3, Vec4};

/// the normalised geometric normal, which the GPU recomputes at every hit).
#[derive(Clone, Copy)]
pub(super) struct SlotShading {
    /// Per corner: shading normal (xyz) and film thickness (w).
    pub(super) corners: [Vec4; 3],
    pub(super) ng: Vec3,
    pub(super) meta: u32,
}

/// One topology's scene in the form the CPU tracer reads.
pub(super) struct CpuScene {
    /// The GPU's hierarchy: kept for refitting and as the source of `accel`.
    pub(super) bvh: SceneBvh,
    pub(super) accel: CpuBvh,
    pub(super) shading: Vec<SlotShading>,
    pub(super) materials: Vec<Mat>,
    /// (height, material index)
    pub(super) ground: Option<(f32, u32)>,
}

impl CpuScene {
    /// `film_iors`: the film refractive index of each film the tracer holds.
    pub(super) fn new(scene: &SceneGeometry, film_iors: &[f32]) -> Result<Self, TracerError> {
        let flat = FlatScene::new(scene, film_iors)?;
        let bvh = SceneBvh::build(&flat.tris)?;
        let mut s = CpuScene {
            accel: CpuBvh::default(),
            bvh,
            shading: Vec::new(),
            materials: flat.materials.iter().map(Mat::from).collect(),
            ground: flat.ground,
        };
        s.derive(&flat);
        Ok(s)
    }

    /// Refits the hierarchy to moved vertices (same meshes and triangle lists).
    pub(super) fn refit(
        &mut self,
        scene: &SceneGeometry,
        film_iors: &[f32],
    ) -> Result<(), TracerError> {
        let flat = FlatScene::new(scene, film_iors)?;
        if flat.tris.len() != self.bvh.triangle_count() {
            return Err(TracerError::TopologyChanged(format!(
                "{} triangles, expected {}",
                flat.tris.len(),
                self.bvh.triangle_count()
            )));
        }
        self.bvh.refit(&flat.tris)?;
        self.materials = flat.materials.iter().map(Mat::from).collect();
        self.ground = flat.ground;
        self.derive(&flat);
        Ok(())
    }

    /// Everything that follows from the hierarchy and the flat scene.
    fn derive(&mut self, flat: &FlatScene) {
        self.accel = CpuBvh::from_scene_bvh(&self.bvh);
        self.shading = self
            .bvh
            .order
            .iter()
            .zip(&self.bvh.triangles)
            .map(|(&o, t)| SlotShading {
                corners: flat.shading[o as usize].map(Vec4::from),
                // as the GPU computes it: normalize(cross(e1, e2))
                ng: Vec3::from(t.e1).cross(Vec3::from(t.e2)).normalize(),
                meta: flat.meta[o as usize],
            })
            .collect();
    }
}
