//! Blocking copies from GPU memory to the CPU: copy into a `MAP_READ` staging buffer, map
//! it, wait on the device. The tracer's sums, the preview's pixels and the optics shader
//! tests all read back this way.

use thiserror::Error;

/// Why a read-back failed: the device poll, the map callback, or the mapped range.
#[derive(Debug, Error)]
#[error("{0}")]
pub struct ReadbackError(pub String);

/// A `MAP_READ | COPY_DST` buffer of `size` bytes to copy into and map.
pub fn staging_buffer(device: &wgpu::Device, label: &str, size: u64) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// Maps `staging` (after the copies into it were submitted), waits for the device, and
/// hands its bytes to `read`; the buffer is unmapped again afterwards.
pub fn map_read<T>(
    device: &wgpu::Device,
    staging: &wgpu::Buffer,
    read: impl FnOnce(&[u8]) -> T,
) -> Result<T, ReadbackError> {
    let fail = |e: &dyn std::fmt::Display| ReadbackError(e.to_string());
    let (tx, rx) = std::sync::mpsc::channel();
    staging.map_async(wgpu::MapMode::Read, .., move |r| {
        let _ = tx.send(r);
    });
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| fail(&e))?;
    rx.recv().map_err(|e| fail(&e))?.map_err(|e| fail(&e))?;
    let out = {
        let data = staging.get_mapped_range(..).map_err(|e| fail(&e))?;
        read(&data)
    };
    staging.unmap();
    Ok(out)
}

/// The first `size` bytes of `src` (which needs `COPY_SRC`), blocking.
pub fn read_buffer(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    src: &wgpu::Buffer,
    size: u64,
) -> Result<Vec<u8>, ReadbackError> {
    let staging = staging_buffer(device, "readback", size);
    let mut enc = device.create_command_encoder(&Default::default());
    enc.copy_buffer_to_buffer(src, 0, &staging, 0, size);
    queue.submit([enc.finish()]);
    map_read(device, &staging, <[u8]>::to_vec)
}
