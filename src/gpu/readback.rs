//! The one place that maps buffers: copy to a staging buffer, map, wait, copy out.

use crate::geometry::cube::FACES;
use crate::geometry::cubemap::CubeLevel;
use crate::{Error, Result};

use super::device::wait;

/// Bytes one staging copy of [`read_into`] holds: large levels come back in pieces of this
/// size, so that the host holds one copy of them (and the device one staging buffer) rather
/// than a staging copy, a mapped copy and the result.
const STAGING_BYTES: u64 = 64 << 20;

/// Reads `size` bytes from the start of `buffer` (which needs COPY_SRC usage).
pub fn read_buffer(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    buffer: &wgpu::Buffer,
    size: u64,
) -> Result<Vec<u8>> {
    let mut out = vec![0u8; size as usize];
    read_into(device, queue, buffer, &mut out)?;
    Ok(out)
}

/// Fills `out` (a multiple of 4 bytes) from the start of `buffer` (COPY_SRC usage), through
/// one staging buffer of at most 64 MiB, piece by piece.
pub fn read_into(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    buffer: &wgpu::Buffer,
    out: &mut [u8],
) -> Result<()> {
    let total = out.len() as u64;
    if total == 0 {
        return Ok(());
    }
    let piece = STAGING_BYTES.min(total);
    let staging = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("cubefilter.readback"),
        size: piece,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    for (k, chunk) in out.chunks_mut(piece as usize).enumerate() {
        let len = chunk.len() as u64;
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("cubefilter.readback"),
        });
        encoder.copy_buffer_to_buffer(buffer, k as u64 * piece, &staging, 0, len);
        let index = queue.submit([encoder.finish()]);
        let (tx, rx) = std::sync::mpsc::channel();
        staging.map_async(wgpu::MapMode::Read, ..len, move |r| {
            let _ = tx.send(r);
        });
        wait(device, index)?;
        rx.recv()
            .map_err(|_| Error::Gpu("buffer map callback never ran".into()))?
            .map_err(|e| Error::Gpu(format!("mapping the readback buffer failed: {e}")))?;
        chunk.copy_from_slice(
            &staging
                .get_mapped_range(..len)
                .map_err(|e| Error::Gpu(format!("reading the mapped buffer failed: {e}")))?,
        );
        staging.unmap();
    }
    Ok(())
}

/// Reads the first `sizes[k]` bytes of each of `buffers` (COPY_SRC usage, sizes multiples of
/// 4) through one staging buffer and one wait.
pub fn read_buffers(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    buffers: &[&wgpu::Buffer],
    sizes: &[u64],
) -> Result<Vec<Vec<u8>>> {
    QueuedRead::new(device, queue, buffers, sizes).finish(device, super::device::WAIT_TIMEOUT)
}

/// The copies of [`read_buffers`] submitted into one staging buffer, mapped once the device
/// gets to them, and read back later ([`finish`](Self::finish)): the host goes on meanwhile,
/// and so does the device with whatever is submitted after (the wait is for this submission
/// alone).
pub struct QueuedRead {
    /// The staging buffer and the submission that fills it; `None` where there is nothing.
    staging: Option<(wgpu::Buffer, wgpu::SubmissionIndex)>,
    mapped: std::sync::mpsc::Receiver<std::result::Result<(), wgpu::BufferAsyncError>>,
    sizes: Vec<u64>,
}

impl QueuedRead {
    /// Submits the copies of the first `sizes[k]` bytes of each of `buffers` (COPY_SRC usage,
    /// sizes multiples of 4) into one staging buffer, and its mapping.
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        buffers: &[&wgpu::Buffer],
        sizes: &[u64],
    ) -> Self {
        let encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("cubefilter.readback"),
        });
        Self::behind(device, queue, encoder, buffers, sizes)
    }

    /// [`new`](Self::new), the copies recorded into `encoder` after what it holds, and
    /// submitted with it.
    pub fn behind(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        mut encoder: wgpu::CommandEncoder,
        buffers: &[&wgpu::Buffer],
        sizes: &[u64],
    ) -> Self {
        let (tx, mapped) = std::sync::mpsc::channel();
        let total: u64 = sizes.iter().sum();
        let sizes = sizes.to_vec();
        if total == 0 {
            queue.submit([encoder.finish()]);
            return QueuedRead {
                staging: None,
                mapped,
                sizes,
            };
        }
        let staging = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("cubefilter.readback"),
            size: total,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut at = 0;
        for (b, &size) in buffers.iter().zip(&sizes) {
            encoder.copy_buffer_to_buffer(b, 0, &staging, at, size);
            at += size;
        }
        let index = queue.submit([encoder.finish()]);
        staging.map_async(wgpu::MapMode::Read, .., move |r| {
            let _ = tx.send(r);
        });
        QueuedRead {
            staging: Some((staging, index)),
            mapped,
            sizes,
        }
    }

    /// Waits (at most `timeout`) for the copies and returns each buffer's bytes.
    pub fn finish(
        self,
        device: &wgpu::Device,
        timeout: std::time::Duration,
    ) -> Result<Vec<Vec<u8>>> {
        let Some((staging, index)) = self.staging else {
            return Ok(self.sizes.iter().map(|_| Vec::new()).collect());
        };
        super::device::wait_for(device, index, timeout)?;
        self.mapped
            .recv()
            .map_err(|_| Error::Gpu("buffer map callback never ran".into()))?
            .map_err(|e| Error::Gpu(format!("mapping the readback buffer failed: {e}")))?;
        let mut out = Vec::with_capacity(self.sizes.len());
        {
            let bytes = staging
                .get_mapped_range(..)
                .map_err(|e| Error::Gpu(format!("reading the mapped buffer failed: {e}")))?;
            let mut at = 0usize;
            for &size in &self.sizes {
                out.push(bytes[at..at + size as usize].to_vec());
                at += size as usize;
            }
        }
        staging.unmap();
        Ok(out)
    }
}

/// Reads a level buffer (6·N² RGBA f32 texels) back as a `CubeLevel`.
pub fn read_level(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    level: &wgpu::Buffer,
    face_size: u32,
) -> Result<CubeLevel> {
    let mut texels = vec![[0.0f32; 4]; FACES * (face_size as usize).pow(2)];
    read_into(device, queue, level, bytemuck::cast_slice_mut(&mut texels))?;
    Ok(CubeLevel { face_size, texels })
}
