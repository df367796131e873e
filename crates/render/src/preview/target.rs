//! Offscreen colour targets and their readback (screenshots, tests).

use super::PreviewError;
use crate::gpu::readback::{map_read, staging_buffer};

/// A preview target can be drawn into, shown by egui (sampled) and read back (copied).
pub const TARGET_USAGE: wgpu::TextureUsages = wgpu::TextureUsages::RENDER_ATTACHMENT
    .union(wgpu::TextureUsages::TEXTURE_BINDING)
    .union(wgpu::TextureUsages::COPY_SRC)
    .union(wgpu::TextureUsages::COPY_DST);

/// The texture may also be viewed as its non-sRGB twin ([`raw_view`]): a UI toolkit that
/// treats textures as already gamma-encoded (egui) then samples the stored bytes as they
/// are, which both shows the right colours and skips a per-texel sRGB decode that costs
/// a software rasteriser more than the whole preview.
pub fn create_target(
    device: &wgpu::Device,
    format: wgpu::TextureFormat,
    width: u32,
    height: u32,
) -> wgpu::Texture {
    let raw = [format.remove_srgb_suffix()];
    let view_formats: &[wgpu::TextureFormat] = if raw[0] != format { &raw } else { &[] };
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some("preview target"),
        size: wgpu::Extent3d {
            width: width.max(1),
            height: height.max(1),
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: TARGET_USAGE,
        view_formats,
    })
}

/// A view of a [`create_target`] texture that reads its stored (sRGB-encoded) bytes
/// without decoding them.
pub fn raw_view(texture: &wgpu::Texture) -> wgpu::TextureView {
    texture.create_view(&wgpu::TextureViewDescriptor {
        format: Some(texture.format().remove_srgb_suffix()),
        ..Default::default()
    })
}

/// Copies an 8-bit RGBA(-sRGB) or BGRA texture back as tightly packed RGBA rows (blocking).
/// The bytes are the texture's stored values: sRGB-encoded for an sRGB format.
pub fn read_rgba8(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &wgpu::Texture,
) -> Result<Vec<u8>, PreviewError> {
    use wgpu::TextureFormat as F;
    let format = texture.format();
    let bgra = match format {
        F::Rgba8Unorm | F::Rgba8UnormSrgb => false,
        F::Bgra8Unorm | F::Bgra8UnormSrgb => true,
        f => return Err(PreviewError::Format(f)),
    };
    let (w, h) = (texture.width(), texture.height());
    let row = w * 4;
    let padded =
        row.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    let staging = staging_buffer(device, "preview readback", padded as u64 * h as u64);
    let mut enc = device.create_command_encoder(&Default::default());
    enc.copy_texture_to_buffer(
        texture.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &staging,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded),
                rows_per_image: Some(h),
            },
        },
        texture.size(),
    );
    queue.submit([enc.finish()]);
    let mut out = map_read(device, &staging, |data| {
        let mut out = Vec::with_capacity((row * h) as usize);
        for y in 0..h as usize {
            let start = y * padded as usize;
            out.extend_from_slice(&data[start..start + row as usize]);
        }
        out
    })
    .map_err(|e| PreviewError::Readback(e.0))?;
    if bgra {
        for px in out.chunks_exact_mut(4) {
            px.swap(0, 2);
        }
    }
    Ok(out)
}
