//! The progressive driver, separated from what computes the samples as pbrt separates an
//! integrator's driver (`Render`) from `Li`: [`Progressive`] owns what invalidates the
//! accumulated samples (camera, settings other than `spp`, image size, geometry), the
//! sample count, the throughput stats and the mean-image read-back; a [`SampleBackend`]
//! (the WGSL tracer, [`super::GpuSamples`], or the CPU port, [`super::CpuSamples`]) only
//! holds geometry and adds samples into per-pixel sums.

use super::image::HdrImage;
use super::{Backend, Camera, FilmModel, RenderSettings, SceneGeometry, TracerError};
use crate::bvh::SceneBvh;
use crate::colour::spaces::{apply_f32, to_f32};
use crate::colour::{desaturate_to_gamut, AP1_LUMINANCE};
use glam::Vec3;
use std::borrow::Cow;
use std::time::{Duration, Instant};

/// What differs between the GPU and the CPU tracer: where the geometry and the per-pixel
/// sums (rgb sum, sample count) live, and how samples are added to them. Sample `i` of a
/// pixel must be the same whichever call adds it, so that accumulating in batches gives
/// the bytes of one call (`progressive_accumulation_draws_the_same_samples_and_counts_rays`).
pub trait SampleBackend {
    /// Which tracer this is ([`Backend::Gpu`] or [`Backend::Cpu`], never `Auto`).
    fn kind(&self) -> Backend;
    /// What `--stats` reports as the adapter.
    fn adapter(&self) -> &str;
    /// Full rebuild (new BVH); needed when meshes or triangles changed.
    fn set_geometry(&mut self, scene: &SceneGeometry) -> Result<(), TracerError>;
    /// Vertices moved, topology unchanged: refit the BVH in O(n).
    fn refit(&mut self, scene: &SceneGeometry) -> Result<(), TracerError>;
    /// Zeroes the sums of a `width × height` image.
    fn clear_sums(&mut self, width: u32, height: u32);
    /// Adds samples `base..base + count` of every pixel to the sums and returns the rays
    /// traced. `settings` are validated and `camera.frame` succeeds for them.
    fn add_samples(
        &mut self,
        camera: &Camera,
        settings: &RenderSettings,
        base: u32,
        count: u32,
    ) -> Result<u64, TracerError>;
    /// The sums of the image last cleared, row-major.
    fn read_sums(&self) -> Result<Cow<'_, [[f32; 4]]>, TracerError>;
    /// The current hierarchy (for CPU cross-checks), once geometry is set.
    fn bvh(&self) -> Option<&SceneBvh>;
}

impl<B: SampleBackend + ?Sized> SampleBackend for Box<B> {
    fn kind(&self) -> Backend {
        (**self).kind()
    }
    fn adapter(&self) -> &str {
        (**self).adapter()
    }
    fn set_geometry(&mut self, scene: &SceneGeometry) -> Result<(), TracerError> {
        (**self).set_geometry(scene)
    }
    fn refit(&mut self, scene: &SceneGeometry) -> Result<(), TracerError> {
        (**self).refit(scene)
    }
    fn clear_sums(&mut self, width: u32, height: u32) {
        (**self).clear_sums(width, height)
    }
    fn add_samples(
        &mut self,
        camera: &Camera,
        settings: &RenderSettings,
        base: u32,
        count: u32,
    ) -> Result<u64, TracerError> {
        (**self).add_samples(camera, settings, base, count)
    }
    fn read_sums(&self) -> Result<Cow<'_, [[f32; 4]]>, TracerError> {
        (**self).read_sums()
    }
    fn bvh(&self) -> Option<&SceneBvh> {
        (**self).bvh()
    }
}

/// Throughput of one `render`/`accumulate` call.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderStats {
    /// Rays traced (camera, bounce and shadow rays), counted by the tracer that ran.
    pub rays: u64,
    pub seconds: f64,
    pub mrays_per_s: f64,
    pub spp: u32,
    pub adapter: String,
}

/// Accumulated samples stay valid while these are unchanged.
type AccumKey = (Camera, RenderSettings);

/// Progressive accumulation over a [`SampleBackend`]: samples add up while camera,
/// settings (other than `spp`) and geometry stay the same, and restart when any changes.
pub struct Progressive<B: ?Sized> {
    spp_so_far: u32,
    last_key: Option<AccumKey>,
    /// Size of the image whose sums the backend holds (`None` before any samples).
    dims: Option<(u32, u32)>,
    backend: B,
}

impl<B: SampleBackend> Progressive<B> {
    pub fn from_backend(backend: B) -> Self {
        Progressive {
            spp_so_far: 0,
            last_key: None,
            dims: None,
            backend,
        }
    }
}

impl<B: SampleBackend + ?Sized> Progressive<B> {
    pub fn backend(&self) -> &B {
        &self.backend
    }

    /// Which tracer runs ([`Backend::Gpu`] or [`Backend::Cpu`]).
    pub fn kind(&self) -> Backend {
        self.backend.kind()
    }

    pub fn adapter(&self) -> &str {
        self.backend.adapter()
    }

    /// The current hierarchy (the same tree on either backend).
    pub fn bvh(&self) -> Option<&SceneBvh> {
        self.backend.bvh()
    }

    /// Full rebuild: new BVH. Needed when meshes or triangles changed.
    pub fn set_geometry(&mut self, scene: &SceneGeometry) -> Result<(), TracerError> {
        self.backend.set_geometry(scene)?;
        self.reset();
        Ok(())
    }

    /// Vertices moved, topology unchanged: refits the BVH (O(n), no rebuild). Returns the
    /// CPU time spent.
    pub fn update_positions(&mut self, scene: &SceneGeometry) -> Result<Duration, TracerError> {
        let start = Instant::now();
        self.backend.refit(scene)?;
        self.reset();
        Ok(start.elapsed())
    }

    /// Forgets the accumulated samples.
    pub fn reset(&mut self) {
        self.spp_so_far = 0;
        self.last_key = None;
    }

    /// Samples accumulated since the last reset.
    pub fn spp_so_far(&self) -> u32 {
        self.spp_so_far
    }

    /// Adds `samples` samples per pixel to the running image and returns the total so far.
    /// A different camera or settings (other than `spp`) than the previous call restarts
    /// the accumulation.
    pub fn accumulate(
        &mut self,
        camera: &Camera,
        settings: &RenderSettings,
        samples: u32,
    ) -> Result<u32, TracerError> {
        Ok(self.accumulate_stats(camera, settings, samples)?.spp)
    }

    pub fn accumulate_stats(
        &mut self,
        camera: &Camera,
        settings: &RenderSettings,
        samples: u32,
    ) -> Result<RenderStats, TracerError> {
        settings.validate()?;
        camera.frame(settings.width, settings.height)?;
        let key = (
            *camera,
            RenderSettings {
                spp: 0,
                ..*settings
            },
        );
        let dims = (settings.width, settings.height);
        if self.last_key.as_ref() != Some(&key) || self.dims != Some(dims) {
            self.spp_so_far = 0;
            self.last_key = Some(key);
        }
        let start = Instant::now();
        if self.spp_so_far == 0 {
            self.dims = Some(dims);
            self.backend.clear_sums(dims.0, dims.1);
        }
        let rays = self
            .backend
            .add_samples(camera, settings, self.spp_so_far, samples)?;
        self.spp_so_far += samples;
        let seconds = start.elapsed().as_secs_f64();
        Ok(RenderStats {
            rays,
            seconds,
            mrays_per_s: rays as f64 / seconds.max(1e-9) / 1e6,
            spp: self.spp_so_far,
            adapter: self.backend.adapter().to_string(),
        })
    }

    /// The mean of the samples accumulated so far (black before any).
    pub fn read_image(&self) -> Result<HdrImage, TracerError> {
        let Some((w, h)) = self.dims else {
            return Ok(HdrImage {
                width: 0,
                height: 0,
                pixels: Vec::new(),
            });
        };
        let model = self
            .last_key
            .as_ref()
            .map_or(FilmModel::default(), |k| k.1.film_model);
        Ok(mean_image(w, h, &self.backend.read_sums()?, model))
    }

    /// A complete frame of `settings.spp` samples, from scratch.
    pub fn render(
        &mut self,
        camera: &Camera,
        settings: &RenderSettings,
    ) -> Result<(HdrImage, RenderStats), TracerError> {
        self.reset();
        let stats = self.accumulate_stats(camera, settings, settings.spp)?;
        Ok((self.read_image()?, stats))
    }
}

/// Per-pixel sums (colour, count) to the mean image in the working space (AP1). The RGB
/// models sum AP1 already; the spectral model sums CIE XYZ, converted here once per pixel
/// by `Observer::xyz_to_working` and desaturated into AP1 where a mean colour lies
/// outside it (`crate::colour::desaturate_to_gamut`), so no pixel is negative.
pub(crate) fn mean_image(
    width: u32,
    height: u32,
    accum: &[[f32; 4]],
    model: FilmModel,
) -> HdrImage {
    let to_working = (model == FilmModel::Spectral)
        .then(|| to_f32(&crate::film::cie::observer().xyz_to_working));
    let luma = AP1_LUMINANCE.map(|v| v as f32);
    HdrImage {
        width: width as usize,
        height: height as usize,
        pixels: accum
            .iter()
            .map(|s| {
                let n = s[3].max(1.0);
                let c = Vec3::new(s[0], s[1], s[2]) / n;
                let c = match &to_working {
                    Some(m) => Vec3::from(desaturate_to_gamut(apply_f32(m, c).into(), luma)),
                    None => c,
                };
                [c.x, c.y, c.z, 1.0]
            })
            .collect(),
    }
}
