//! Stand-in for `image_out::HdrImage` until that module lands (same fields).

/// Linear HDR image, RGBA, row-major from the top-left; alpha is 1.
#[derive(Clone, Debug, PartialEq)]
pub struct HdrImage {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<[f32; 4]>,
}
