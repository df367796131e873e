//! The tracer returns the image type that `image_out` writes.

pub use crate::image_out::HdrImage;
