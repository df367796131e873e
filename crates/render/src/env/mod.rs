//! Environments: the light arriving from infinitely far away, for rays that leave the scene.
//!
//! Every source (equirect HDR file, six-face skybox, uniform colour, procedural sky) becomes
//! one equirect float image with an importance-sampling distribution, on the CPU
//! ([`Environment`]) and on the GPU ([`EnvironmentGpu`], `shaders/environment.wgsl`).
//! The direction ↔ image mapping is defined once, in [`coords`].

pub mod coords;
mod distribution;
mod environment;
mod error;
pub(crate) mod gpu;
mod load;
mod sky;
pub mod skybox;
mod spec;

pub use environment::{EnvSample, Environment};
pub use error::EnvError;
pub use gpu::{EnvironmentGpu, ENVIRONMENT_WGSL, ENV_BIND_GROUP};
pub use load::{load_rgb, srgb_to_linear, RgbImage};
pub use sky::SkyParams;
pub use spec::{EnvSource, EnvSpec};
