//! Rendering of soap films: exact thin-film optics and colour on the CPU, environments,
//! BVH building, and the wgpu path tracer that runs the same optics in WGSL.

pub mod bvh;
pub mod colour;
pub mod env;
pub mod film;
pub mod gpu;
pub mod image_out;
pub mod preview;
pub mod sim_geometry;
pub mod tracer;

pub use bubble_sim;
