//! The CPU path tracer: a line-by-line port of `shaders/pathtrace.wgsl` (same random
//! streams, same estimator, same BVH tree and triangle test) that runs on all cores with
//! rayon. It is both the independent implementation the GPU images are tested against
//! ([`render_reference`]) and a backend of its own ([`CpuRenderer`]): on a machine whose
//! only Vulkan device is a software rasteriser (lavapipe) it is several times faster than
//! the WGSL tracer running there.
//!
//! What keeps it fast: the environment and film are generic parameters (no virtual call
//! per ray), the hierarchy is four-wide ([`super::cpu_bvh`]), the film table is read in
//! f32 like the GPU reads its texture, per-slot shading data is precomputed once per
//! geometry, nothing is allocated per sample, and rayon works on whole image rows.
//!
//! One concept per file: [`env`] (light from the environment), [`film`] (the film's
//! R and T), [`bsdf`] (Lambert and GGX), [`scene`] (the BVH scene), [`integrator`] (the
//! estimator); the progressive driver is [`super::Progressive`].

mod bsdf;
mod env;
mod film;
mod integrator;
mod scene;
#[cfg(test)]
mod tests;

pub use env::{EnvLight, UniformEnv};
pub use film::{FilmColour, GreyFilm};
pub use integrator::render_reference;

use super::progressive::{Progressive, SampleBackend};
use super::{Backend, Camera, RenderSettings, SceneGeometry, TracerError};
use crate::bvh::SceneBvh;
use crate::env::Environment;
use crate::film::FilmLut;
use integrator::Ctx;
use scene::CpuScene;
use std::borrow::Cow;

/// The CPU tracer with the GPU [`super::Renderer`]'s interface: geometry that is rebuilt
/// or refitted, progressive accumulation keyed on camera and settings, a ray count per
/// call. The environment and film are owned and generic, so the hot loop calls them
/// directly.
pub type CpuRenderer<E = Environment, F = FilmLut> = Progressive<CpuSamples<E, F>>;

/// The CPU [`SampleBackend`]: scene, lights and film, and the per-pixel sums in memory.
pub struct CpuSamples<E = Environment, F = FilmLut> {
    env: E,
    film: F,
    scene: CpuScene,
    accum: Vec<[f32; 4]>,
    adapter: String,
}

impl<E: EnvLight, F: FilmColour> CpuSamples<E, F> {
    /// A backend with an empty scene, on rayon's current pool.
    pub fn new(env: E, film: F) -> Self {
        CpuSamples {
            env,
            film,
            scene: CpuScene::new(&SceneGeometry::default(), &[]).expect("the empty scene is valid"),
            accum: Vec::new(),
            adapter: format!("cpu (rayon, {} threads)", rayon::current_num_threads()),
        }
    }
}

impl<E: EnvLight, F: FilmColour> Progressive<CpuSamples<E, F>> {
    /// A renderer with an empty scene, on rayon's global pool.
    pub fn new(env: E, film: F) -> Self {
        Progressive::from_backend(CpuSamples::new(env, film))
    }
}

impl<E: EnvLight, F: FilmColour> SampleBackend for CpuSamples<E, F> {
    fn kind(&self) -> Backend {
        Backend::Cpu
    }

    /// "cpu (rayon, N threads)": what `--stats` reports as the adapter.
    fn adapter(&self) -> &str {
        &self.adapter
    }

    fn set_geometry(&mut self, scene: &SceneGeometry) -> Result<(), TracerError> {
        self.scene = CpuScene::new(scene, &self.film.film_iors())?;
        Ok(())
    }

    fn refit(&mut self, scene: &SceneGeometry) -> Result<(), TracerError> {
        self.scene.refit(scene, &self.film.film_iors())
    }

    fn clear_sums(&mut self, width: u32, height: u32) {
        self.accum.clear();
        self.accum
            .resize(width as usize * height as usize, [0.0; 4]);
    }

    fn add_samples(
        &mut self,
        camera: &Camera,
        settings: &RenderSettings,
        base: u32,
        count: u32,
    ) -> Result<u64, TracerError> {
        let ctx = Ctx {
            scene: &self.scene,
            env: &self.env,
            film: &self.film,
            s: *settings,
            frame: camera.frame(settings.width, settings.height)?,
        };
        Ok(ctx.accumulate(&mut self.accum, base, count))
    }

    fn read_sums(&self) -> Result<Cow<'_, [[f32; 4]]>, TracerError> {
        Ok(Cow::Borrowed(&self.accum))
    }

    fn bvh(&self) -> Option<&SceneBvh> {
        Some(&self.scene.bvh)
    }
}
