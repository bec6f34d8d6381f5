//! The one place that maps buffers: copy to a staging buffer, map, wait, copy out.

use crate::geometry::cube::FACES;
use crate::geometry::cubemap::CubeLevel;
use crate::{Error, Result};

use super::device::wait;

/// Reads `size` bytes from the start of `buffer` (which needs COPY_SRC usage).
pub fn read_buffer(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    buffer: &wgpu::Buffer,
    size: u64,
) -> Result<Vec<u8>> {
    let staging = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("cubefilter.readback"),
        size,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("cubefilter.readback"),
    });
    encoder.copy_buffer_to_buffer(buffer, 0, &staging, 0, size);
    let index = queue.submit([encoder.finish()]);
    let (tx, rx) = std::sync::mpsc::channel();
    staging.map_async(wgpu::MapMode::Read, .., move |r| {
        let _ = tx.send(r);
    });
    wait(device, index)?;
    rx.recv()
        .map_err(|_| Error::Gpu("buffer map callback never ran".into()))?
        .map_err(|e| Error::Gpu(format!("mapping the readback buffer failed: {e}")))?;
    let bytes = staging
        .get_mapped_range(..)
        .map_err(|e| Error::Gpu(format!("reading the mapped buffer failed: {e}")))?
        .to_vec();
    staging.unmap();
    Ok(bytes)
}

/// Reads a level buffer (6·N² RGBA f32 texels) back as a `CubeLevel`.
pub fn read_level(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    level: &wgpu::Buffer,
    face_size: u32,
) -> Result<CubeLevel> {
    let bytes = read_buffer(
        device,
        queue,
        level,
        16 * FACES as u64 * (face_size as u64).pow(2),
    )?;
    Ok(CubeLevel {
        face_size,
        texels: bytemuck::pod_collect_to_vec(&bytes),
    })
}
