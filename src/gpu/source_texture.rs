//! The gather's sources as textures: a weighted source level (and a moments level's moments)
//! copied into a 2D-array texture of six N×N layers, which the gather reads with
//! `textureLoad` as a read-only storage texture instead of indexing the storage buffer
//! (`TEXTURE_SOURCE` in gather.wgsl). The table passes read the same textures sampled.
//!
//! Why: lavapipe (llvmpipe) loads from a storage buffer lane by lane, in a loop with a bounds
//! check per lane, while a texel fetch is one vector gather; and a sampled texture's
//! `textureLoad` takes a mip level, which it resolves lane by lane in an outlined fetch, where a
//! storage texture binds one level. `examples/load_rate.rs` measures the three with the same
//! indices, 2.7e8 divergent vec4 loads each way in one process:
//!
//! | machine (Mesa 22.3.6, 2 cores) | storage buffer | texture | storage texture |
//! |---|---|---|---|
//! | the CI machine of the earlier sessions | 3.8–7.6e7 loads/s | 3.5–6.8e8 | – |
//! | an AVX-512 EPYC (2026-12-25, four runs) | 4.5–6.4e8 | 7.3–8.8e8 | 1.8–2.4e9 |
//!
//! A workgroup-uniform index did not help the buffer (7.3–7.7e7 on the first machine): llvmpipe
//! does not see it as uniform inside a loop. Read-only storage access to RGBA32F is in the
//! WebGPU core, so every adapter has it.
//!
//! The copy is made once per source buffer and bake ([`SourceTextures`]) by
//! `copy_buffer_to_texture`, which binds nothing, so a source larger than one storage binding
//! needs no windows. Where a source is larger than the adapter's textures, or
//! [`Gpu::read_sources_from_buffers`] asked for it, the gather reads the buffer as before.

use std::collections::HashMap;

use crate::geometry::cube::FACES;
use crate::Result;

use super::window::RowWindow;
use super::Gpu;

/// Bytes of one RGBA f32 texel.
const TEXEL_BYTES: u32 = 16;

/// Texels [`Gpu::texture_from_host`] makes at a time, at most (whole rows; 1 MiB).
const HOST_RUN_TEXELS: usize = 1 << 16;

/// Most bytes of rows [`Gpu::texture_from_host`] stages at once, in buffers one after another:
/// small enough that each stage's memory, freed once the queue has copied it, is taken again
/// by the next rather than faulted in afresh (the driver's `malloc`: glibc maps a block above
/// its threshold, which grows to at most 32 MiB, on its own, and unmaps it when it is freed).
/// The check's probe sources at 512² (the 24 MiB weighted base and the references' levels),
/// six bakes each: 30–35 ms in one 24 MiB stage, 19–25 ms in 4 MiB stages; at 1024² about
/// 100 ms either way.
const HOST_STAGING_BYTES: usize = 4 << 20;

/// Global rows `first..first + count` of a level of face size `side` made by `fill` (whole rows
/// of one face at a time, at most `run_rows`) and copied into `view`, which holds them from
/// its start.
fn stage_rows_into(
    mut view: wgpu::BufferViewMut,
    first: usize,
    count: usize,
    side: usize,
    run_rows: usize,
    fill: &(impl Fn(usize, &mut [[f32; 4]]) + Sync),
) {
    let row_bytes = side * TEXEL_BYTES as usize;
    let mut scratch = vec![[0.0f32; 4]; run_rows.min(count) * side];
    let mut row = first;
    while row < first + count {
        let face_end = (row / side + 1) * side;
        let rows = run_rows.min(face_end - row).min(first + count - row);
        let run = &mut scratch[..rows * side];
        fill(row * side, run);
        let at = (row - first) * row_bytes;
        view.slice(at..at + rows * row_bytes)
            .copy_from_slice(bytemuck::cast_slice(run));
        row += rows;
    }
}

/// Global rows `first_row..first_row + rows` of a level of face size `side`, made by `fill`
/// (`fill(first, run)` writes texels `first..first + run.len()`, face by face, row-major, in
/// runs of whole rows of one face), written into `buffer`, mapped at its creation and holding
/// them from its start. Where they are more than a run's worth, the cores share them, each
/// part made and copied (its fresh pages faulted in) by its own thread, through a view of its
/// own bytes.
pub(super) fn fill_mapped(
    buffer: &wgpu::Buffer,
    first_row: usize,
    rows: usize,
    side: usize,
    fill: &(impl Fn(usize, &mut [[f32; 4]]) + Sync),
) {
    let row_bytes = side * TEXEL_BYTES as usize;
    let run_rows = (HOST_RUN_TEXELS / side).clamp(1, side);
    let threads = std::thread::available_parallelism().map_or(1, |t| t.get());
    let parts = threads.min(rows * side / HOST_RUN_TEXELS).max(1);
    let per = rows.div_ceil(parts);
    let view_of = |part: usize| {
        let end = (part + per).min(rows);
        buffer
            .slice((part * row_bytes) as u64..(end * row_bytes) as u64)
            .get_mapped_range_mut()
            .expect("a buffer mapped at creation maps whole")
    };
    if parts == 1 {
        return stage_rows_into(view_of(0), first_row, rows, side, run_rows, fill);
    }
    std::thread::scope(|s| {
        for part in (0..rows).step_by(per) {
            let view = view_of(part);
            let (first, count) = (first_row + part, per.min(rows - part));
            s.spawn(move || stage_rows_into(view, first, count, side, run_rows, fill));
        }
    });
}

/// Copies global rows `first_row..first_row + rows` of a level of face size `n` (row g is row
/// g mod n of face g / n) from `buffer`, which holds them from its start, into `texture`, face
/// f in layer f: a copy per face's stretch of rows, or per row where a row's bytes are not a
/// multiple of 256 (N not a multiple of 16), which needs no row pitch.
fn copy_rows(
    encoder: &mut wgpu::CommandEncoder,
    buffer: &wgpu::Buffer,
    texture: &wgpu::Texture,
    n: u32,
    first_row: u32,
    rows: u32,
) {
    let row_bytes = n * TEXEL_BYTES;
    let aligned = row_bytes.is_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
    let mut row = first_row;
    while row < first_row + rows {
        let face_end = (row / n + 1) * n;
        let count = if aligned {
            face_end.min(first_row + rows) - row
        } else {
            1
        };
        encoder.copy_buffer_to_texture(
            wgpu::TexelCopyBufferInfo {
                buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: (row - first_row) as u64 * row_bytes as u64,
                    bytes_per_row: (count > 1).then_some(row_bytes),
                    rows_per_image: None,
                },
            },
            wgpu::TexelCopyTextureInfo {
                texture,
                mip_level: 0,
                origin: wgpu::Origin3d {
                    x: 0,
                    y: row % n,
                    z: row / n,
                },
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::Extent3d {
                width: n,
                height: count,
                depth_or_array_layers: 1,
            },
        );
        row += count;
    }
}

/// What a gather reads its source through: the texture views where the source is copied into
/// textures, or nothing (the storage buffers).
#[derive(Clone, Copy)]
pub(super) struct SourceViews<'a> {
    pub src: Option<&'a wgpu::TextureView>,
    pub moments: Option<&'a wgpu::TextureView>,
}

impl SourceViews<'_> {
    /// Reading the storage buffers.
    pub const BUFFERS: SourceViews<'static> = SourceViews {
        src: None,
        moments: None,
    };

    /// Whether the gather reads textures.
    pub fn textured(&self) -> bool {
        self.src.is_some()
    }
}

/// Texture copies of the source buffers a bake's gathers read, made on first use and kept
/// while the buffers are (the walk keeps its weighted sources and moments for the bake).
#[derive(Default)]
pub(super) struct SourceTextures {
    views: HashMap<wgpu::Buffer, wgpu::TextureView>,
}

impl SourceTextures {
    /// Keeps `view` as the texture of `stands_for`, a buffer that holds nothing and stands for
    /// a source made on the host straight into a texture.
    pub fn insert(&mut self, stands_for: wgpu::Buffer, view: wgpu::TextureView) {
        self.views.insert(stands_for, view);
    }

    /// The texture copy of `buffer`, a level of face size `n`, or `None` where the gather is
    /// to read the buffer itself.
    pub fn view(&mut self, gpu: &Gpu, buffer: &wgpu::Buffer, n: u32) -> Option<wgpu::TextureView> {
        if !gpu.texture_source_fits(n) {
            return None;
        }
        let view = self
            .views
            .entry(buffer.clone())
            .or_insert_with(|| gpu.source_texture(buffer, n));
        Some(view.clone())
    }
}

impl Gpu {
    /// Whether a gather over a source of face size `n` reads it as a texture: on, unless
    /// [`read_sources_from_buffers`](Self::read_sources_from_buffers) turned it off, wherever
    /// the adapter's 2D-array textures hold N×N×6.
    pub fn texture_source_fits(&self, n: u32) -> bool {
        let limits = self.device.limits();
        !self
            .buffer_sources
            .load(std::sync::atomic::Ordering::Relaxed)
            && n <= limits.max_texture_dimension_2d
            && FACES as u32 <= limits.max_texture_array_layers
    }

    /// Makes every gather read its source from the storage buffers (through windows where a
    /// source is larger than a binding), as on an adapter whose textures are too small: for
    /// tests, which compare both paths.
    pub fn read_sources_from_buffers(&self, on: bool) {
        self.buffer_sources
            .store(on, std::sync::atomic::Ordering::Relaxed);
    }

    /// Whether a bake makes the sources its gathers read from the base, its pyramid and their
    /// moments on the host ([`Passes::sources_on_host`](crate::exec::walk::Passes::sources_on_host)),
    /// not by the reduce, moments and weight passes: on a CPU adapter, unless
    /// [`make_sources_on_host`](Self::make_sources_on_host) chose. There the device is the
    /// host's own cores, and the passes cost more than the host's f64 pyramid and weighing:
    /// the base is written into a texture for the pyramid's first reduction and the moments,
    /// and each weighted source written by one pass and copied into a texture by another.
    pub fn sources_on_host(&self) -> bool {
        match self.host_sources.load(std::sync::atomic::Ordering::Relaxed) {
            0 => self.adapter_info.device_type == wgpu::DeviceType::Cpu,
            choice => choice == 1,
        }
    }

    /// Makes bakes make their sources on the host (`true`) or by the device's passes, whatever
    /// the adapter: for tests, which hold either to the other.
    pub fn make_sources_on_host(&self, host: bool) {
        let choice = if host { 1 } else { 2 };
        self.host_sources
            .store(choice, std::sync::atomic::Ordering::Relaxed);
    }

    /// The windows a gather over a source of face size `n` binds it in: one, the whole level,
    /// where it reads a texture; else as many as the storage binding limit needs.
    pub(super) fn source_windows(&self, n: u32) -> Vec<RowWindow> {
        if self.texture_source_fits(n) {
            vec![RowWindow::whole(n)]
        } else {
            self.binding_limits().windows(n, 1)
        }
    }

    /// A texture holding `buffer`'s level of face size `n`, face f in layer f, copied on the
    /// queue (before any later submission reads it).
    pub(super) fn source_texture(&self, buffer: &wgpu::Buffer, n: u32) -> wgpu::TextureView {
        let texture = rgba32f_array(
            &self.device,
            &format!("cubefilter.source_texture.{n}"),
            n,
            FACES as u32,
            wgpu::TextureUsages::COPY_DST,
        );
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("cubefilter.source_texture.copy"),
            });
        copy_rows(&mut encoder, buffer, &texture, n, 0, FACES as u32 * n);
        self.queue.submit([encoder.finish()]);
        self.note_device_memory();
        texture.create_view(&wgpu::TextureViewDescriptor {
            label: Some("cubefilter.source_texture.view"),
            dimension: Some(wgpu::TextureViewDimension::D2Array),
            ..Default::default()
        })
    }

    /// A texture of a level of face size `n` made on the host, face f in layer f: `fill(first,
    /// run)` writes its texels `first..first + run.len()` (face by face, row-major) in runs of
    /// whole rows of one face, each copied into a staging buffer mapped at its creation (up to
    /// [`HOST_STAGING_BYTES`] of rows), which the queue then copies into the texture. No
    /// storage buffer lies between, as none is read where a gather reads textures: what the
    /// accuracy check's probes read their host-made sources through (src/gpu/probe.rs).
    /// Written a run at a time through `Queue::write_texture` instead, each run took staging
    /// memory of its own: the 512² base's 25 MB spent 35 ms of a core in copies and faults.
    pub(super) fn texture_from_host(
        &self,
        label: &str,
        n: u32,
        fill: impl Fn(usize, &mut [[f32; 4]]) + Sync,
    ) -> Result<wgpu::TextureView> {
        let texture = rgba32f_array(
            &self.device,
            label,
            n,
            FACES as u32,
            wgpu::TextureUsages::COPY_DST,
        );
        let side = n as usize;
        let row_bytes = side * TEXEL_BYTES as usize;
        let all_rows = FACES * side;
        let stage_rows = (HOST_STAGING_BYTES / row_bytes).clamp(1, all_rows);
        for first_row in (0..all_rows).step_by(stage_rows) {
            let rows = stage_rows.min(all_rows - first_row);
            let staging = self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("cubefilter.source_texture.staging"),
                size: (rows * row_bytes) as u64,
                usage: wgpu::BufferUsages::MAP_WRITE | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: true,
            });
            fill_mapped(&staging, first_row, rows, side, &fill);
            staging.unmap();
            let mut encoder = self
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("cubefilter.source_texture.upload"),
                });
            copy_rows(
                &mut encoder,
                &staging,
                &texture,
                n,
                first_row as u32,
                rows as u32,
            );
            let index = self.queue.submit([encoder.finish()]);
            // One staging buffer alive at a time.
            if first_row + rows < all_rows {
                super::device::wait(&self.device, index)?;
            }
        }
        self.note_device_memory();
        Ok(array_view(&texture))
    }

    /// A texture holding `texels`, a level of face size `n` (face by face, row-major), written
    /// from the host as [`texture_from_host`](Self::texture_from_host) writes one.
    pub(super) fn texture_of_texels(
        &self,
        label: &str,
        n: u32,
        texels: &[[f32; 4]],
    ) -> Result<wgpu::TextureView> {
        self.texture_from_host(label, n, |first, run| {
            run.copy_from_slice(&texels[first..first + run.len()])
        })
    }

    /// A 1×1 texture bound where a pipeline reads no texture source, and a 16-byte buffer bound
    /// where one reads nothing but textures.
    pub(super) fn stand_ins(&self) -> &(wgpu::TextureView, wgpu::Buffer) {
        self.stand_ins.get_or_init(|| {
            let texture = rgba32f_array(
                &self.device,
                "cubefilter.source_texture.stand_in",
                1,
                1,
                wgpu::TextureUsages::empty(),
            );
            let view = array_view(&texture);
            let buffer = self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("cubefilter.source_buffer.stand_in"),
                size: TEXEL_BYTES as u64,
                usage: wgpu::BufferUsages::STORAGE,
                mapped_at_creation: false,
            });
            (view, buffer)
        })
    }
}

impl Gpu {
    /// One face of the solid-angle table of face size `n` (the same on every face) as an
    /// R32F 2D-array texture of one layer, made on first use and kept: what the table passes
    /// read where they read textures (src/gpu/table_pass.rs).
    pub(super) fn table_texture(&self, n: u32) -> std::sync::Arc<wgpu::TextureView> {
        let mut textures = self.table_textures.lock().expect("table textures poisoned");
        textures
            .entry(n)
            .or_insert_with(|| {
                let texture = array_texture(
                    &self.device,
                    &format!("cubefilter.table_texture.{n}"),
                    (n, 1, wgpu::TextureFormat::R32Float),
                    wgpu::TextureUsages::COPY_DST,
                );
                let omega = super::weight::face_omega(n);
                self.queue.write_texture(
                    texture.as_image_copy(),
                    bytemuck::cast_slice(&omega),
                    wgpu::TexelCopyBufferLayout {
                        offset: 0,
                        bytes_per_row: Some(4 * n),
                        rows_per_image: Some(n),
                    },
                    texture.size(),
                );
                std::sync::Arc::new(array_view(&texture))
            })
            .clone()
    }
}

/// A view of all of `texture`'s layers as a 2D array, as the passes bind it.
fn array_view(texture: &wgpu::Texture) -> wgpu::TextureView {
    texture.create_view(&wgpu::TextureViewDescriptor {
        dimension: Some(wgpu::TextureViewDimension::D2Array),
        ..Default::default()
    })
}

/// An RGBA32F 2D-array texture of `layers` n×n layers that shaders read (`TEXTURE_BINDING`),
/// with `usage` besides.
fn rgba32f_array(
    device: &wgpu::Device,
    label: &str,
    n: u32,
    layers: u32,
    usage: wgpu::TextureUsages,
) -> wgpu::Texture {
    array_texture(
        device,
        label,
        (n, layers, wgpu::TextureFormat::Rgba32Float),
        usage,
    )
}

/// A 1×1 2D-array texture of `layers` layers in `format`, viewed whole: what a pipeline's
/// warming dispatch binds in place of a real source or table of that kind (`gpu::prepare`).
pub(super) fn warm_texture(
    device: &wgpu::Device,
    format: wgpu::TextureFormat,
    layers: u32,
) -> wgpu::TextureView {
    let texture = array_texture(
        device,
        "cubefilter.warm",
        (1, layers, format),
        wgpu::TextureUsages::empty(),
    );
    array_view(&texture)
}

/// A 2D-array texture of (n, layers, format): `layers` n×n layers, that shaders read
/// (`TEXTURE_BINDING`), with `usage` besides.
fn array_texture(
    device: &wgpu::Device,
    label: &str,
    (n, layers, format): (u32, u32, wgpu::TextureFormat),
    usage: wgpu::TextureUsages,
) -> wgpu::Texture {
    // RGBA32F sources are read as read-only storage textures by the gathers
    // (`device::storage_texture_entry`), and sampled by the table passes.
    let storage = match format {
        wgpu::TextureFormat::Rgba32Float => wgpu::TextureUsages::STORAGE_BINDING,
        _ => wgpu::TextureUsages::empty(),
    };
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width: n,
            height: n,
            depth_or_array_layers: layers,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | storage | usage,
        view_formats: &[],
    })
}
