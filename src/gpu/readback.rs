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
    let mut all = read_buffers(device, queue, &[buffer], &[size])?;
    Ok(all.pop().unwrap_or_default())
}

/// Reads the first `sizes[k]` bytes of each of `buffers` (COPY_SRC usage, sizes multiples of
/// 4) through one staging buffer and one wait.
pub fn read_buffers(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    buffers: &[&wgpu::Buffer],
    sizes: &[u64],
) -> Result<Vec<Vec<u8>>> {
    let total: u64 = sizes.iter().sum();
    if total == 0 {
        return Ok(sizes.iter().map(|_| Vec::new()).collect());
    }
    let staging = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("cubefilter.readback"),
        size: total,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("cubefilter.readback"),
    });
    let mut at = 0;
    for (b, &size) in buffers.iter().zip(sizes) {
        encoder.copy_buffer_to_buffer(b, 0, &staging, at, size);
        at += size;
    }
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
    let mut out = Vec::with_capacity(sizes.len());
    let mut at = 0usize;
    for &size in sizes {
        out.push(bytes[at..at + size as usize].to_vec());
        at += size as usize;
    }
    Ok(out)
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
