//! Windows into level buffers: how every pass reaches a level larger than one binding.
//!
//! A level of face size N is one buffer of 6·N² texels (up to the adapter's buffer limit), but
//! an adapter may bind only part of it at once (`max_storage_buffer_binding_size`: 128 MiB on
//! lavapipe and by WebGPU's default, a 2896² level). Every pass therefore sees a level through
//! [`RowWindow`]s: runs of the level's 6·N *global rows* (row g is row g mod N of face g / N),
//! contiguous in memory, each bound at an offset the adapter accepts. A level that fits one
//! binding has one window, the whole level, and the passes run as they always did.
//!
//! A shader indexes a window by the level's own texel index minus the window's `base`, so its
//! index arithmetic stays that of the whole level.

use crate::geometry::cube::FACES;

/// Global rows [`first_row`, `end_row`) of a level, bound from texel `base` (at or before
/// the first row's first texel, where the adapter's offset alignment allows a binding to
/// start) to the end row's last texel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RowWindow {
    /// First global row (face · N + row).
    pub first_row: u32,
    /// One past the last global row.
    pub end_row: u32,
    /// The level's texel index at the binding's start.
    pub base: u32,
    /// Face size N of the level.
    pub face_size: u32,
}

impl RowWindow {
    /// The whole level as one window.
    pub fn whole(face_size: u32) -> RowWindow {
        RowWindow {
            first_row: 0,
            end_row: FACES as u32 * face_size,
            base: 0,
            face_size,
        }
    }

    /// Level texels [first, end) the window holds: its rows.
    pub fn texels(&self) -> (u32, u32) {
        (
            self.first_row * self.face_size,
            self.end_row * self.face_size,
        )
    }

    /// Rows of the window.
    pub fn rows(&self) -> u32 {
        self.end_row - self.first_row
    }

    /// The window bound in `buffer`, whose texels are `texel_bytes` long.
    pub fn binding<'a>(
        &self,
        buffer: &'a wgpu::Buffer,
        texel_bytes: u64,
    ) -> wgpu::BindingResource<'a> {
        let (_, end) = self.texels();
        let offset = self.base as u64 * texel_bytes;
        wgpu::BindingResource::Buffer(wgpu::BufferBinding {
            buffer,
            offset,
            size: wgpu::BufferSize::new((end as u64 - self.base as u64) * texel_bytes),
        })
    }
}

/// What bindings may hold on an adapter: the most bytes, and the alignment of their offsets.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BindingLimits {
    /// `max_storage_buffer_binding_size`, or less where a caller asked for smaller windows.
    pub max_bytes: u64,
    /// `min_storage_buffer_offset_alignment`.
    pub offset_alignment: u64,
}

/// Bytes of an RGBA f32 texel, the widest a window holds.
const TEXEL_BYTES: u64 = 16;
/// Bytes of the narrowest texel a window is bound over (the solid-angle table's f32).
const NARROWEST_TEXEL: u64 = 4;

impl BindingLimits {
    /// The limits of `device`.
    pub fn of(device: &wgpu::Device) -> BindingLimits {
        let l = device.limits();
        BindingLimits {
            max_bytes: l.max_storage_buffer_binding_size,
            offset_alignment: l.min_storage_buffer_offset_alignment as u64,
        }
    }

    /// Texels a window's `base` is a multiple of: its offset is then aligned for texels of 4,
    /// 8 and 16 bytes alike.
    fn base_step(&self) -> u64 {
        (self.offset_alignment / NARROWEST_TEXEL).max(1)
    }

    /// Whether a level of face size `n` fits one binding.
    pub fn fits_whole(&self, n: u32) -> bool {
        TEXEL_BYTES * FACES as u64 * (n as u64).pow(2) <= self.max_bytes
    }

    /// The most rows of a level of face size `n` one window may hold, a multiple of `step`
    /// (at least `step`): the rows and the slack before them that alignment may add.
    pub fn rows_per_window(&self, n: u32, step: u32) -> u32 {
        let texels = (self.max_bytes / TEXEL_BYTES).saturating_sub(self.base_step());
        let rows = (texels / n as u64).min(FACES as u64 * n as u64) as u32;
        (rows - rows % step).max(step)
    }

    /// The window over global rows [first, end) of a level of face size `n`.
    pub fn window(&self, n: u32, first: u32, end: u32) -> RowWindow {
        let whole = RowWindow::whole(n);
        if self.fits_whole(n) {
            return RowWindow {
                first_row: first,
                end_row: end,
                ..whole
            };
        }
        let step = self.base_step();
        let start = first as u64 * n as u64;
        RowWindow {
            first_row: first,
            end_row: end,
            base: (start - start % step) as u32,
            face_size: n,
        }
    }

    /// A level of face size `n` cut into windows of at most `rows_per_window(n, step)` rows,
    /// each starting on a multiple of `step` rows (one window where the level fits).
    pub fn windows(&self, n: u32, step: u32) -> Vec<RowWindow> {
        if self.fits_whole(n) {
            return vec![RowWindow::whole(n)];
        }
        let total = FACES as u32 * n;
        let per = self.rows_per_window(n, step);
        (0..total.div_ceil(per))
            .map(|k| self.window(n, k * per, ((k + 1) * per).min(total)))
            .collect()
    }

    /// Windows of one face's rows, none spanning two faces, each starting on a multiple of
    /// `step` rows of the face: for passes that work face by face.
    pub fn face_windows(&self, n: u32, face: u32, step: u32) -> Vec<RowWindow> {
        let per = self.rows_per_window(n, step).min(n);
        (0..n.div_ceil(per))
            .map(|k| {
                let first = face * n + k * per;
                self.window(n, first, face * n + ((k + 1) * per).min(n))
            })
            .collect()
    }
}
