//! Device acquisition shared by the path tracer, the optics shader tests and the window.

mod context;
pub use context::{GpuContext, GpuError};
