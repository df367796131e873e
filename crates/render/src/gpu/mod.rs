//! Device acquisition shared by the path tracer, the optics shader tests and the window,
//! and the wgpu boilerplate they share: buffer creation ([`buffers`]), bind groups
//! ([`bind`]) and blocking read-back ([`readback`]).

pub mod bind;
pub mod buffers;
mod context;
#[cfg(test)]
mod layout_tests;
pub mod readback;
pub use context::{GpuContext, GpuError};
pub use readback::{read_buffer, ReadbackError};
