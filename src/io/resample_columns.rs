//! The side faces' tap columns summed for four faces at once, each source row interpolated at
//! the columns' longitudes once and kept for the next texel rows where they read it again
//! (`integrate_side_rows` in src/io/resample.rs).

use super::super::latlong_source::{RowPair, TapSource};

/// Adds to `values` (one per side face) one tap column's taps `column` (rows and weights, each
/// pair taken through `rows`) at the four faces' longitudes `us`, each source row interpolated
/// at them once: `cache` holds them for tap column `i` (see [`ColumnRows`]). Per face the taps
/// are summed in their order, in f32, then added to the face's f64 sum.
#[inline(always)]
pub(super) fn add_columns(
    source: &TapSource,
    column: &[(RowPair, f32)],
    us: [f64; 4],
    (i, cache): (usize, &mut ColumnRows),
    rows: impl Fn(RowPair) -> RowPair,
    values: &mut [[f64; 4]],
) {
    let mut sums = [[0.0f32; 4]; 4];
    let interpolated = |k: u32| us.map(|u| source.row_at(k, u));
    let i = cache.column(i);
    for &(pair, w) in column {
        let pair = rows(pair);
        let top = cache.get(i, pair.top, || interpolated(pair.top));
        let v = if pair.bottom == pair.top {
            top
        } else {
            let bottom = cache.get(i, pair.bottom, || interpolated(pair.bottom));
            std::array::from_fn(|f| pair.blend(top[f], bottom[f]))
        };
        for (sum, v) in sums.iter_mut().zip(&v) {
            for c in 0..4 {
                sum[c] += w * v[c];
            }
        }
    }
    for (value, sum) in values.iter_mut().zip(&sums) {
        for c in 0..4 {
            value[c] += sum[c] as f64;
        }
    }
}

/// Per tap column of the side faces, the last two source rows interpolated at the column's
/// four longitudes (one per side face), by row index. Down a tap column the rows only move
/// on, so each is interpolated once for the column; and the next texel rows' taps of the
/// same column read the same rows where the map's pixels are taller than the cube's texels
/// (a 512×256 map to 256² and larger), so a worker that makes consecutive rows
/// ([`RESAMPLE_BAND`]) interpolates them once for all of those.
pub(super) struct ColumnRows {
    slots: Vec<[(u32, [[f32; 4]; 4]); 2]>,
    /// The slot used last per column (the other is replaced on a miss).
    last: Vec<u8>,
}

impl ColumnRows {
    /// For `columns` tap columns over `n` texels: kept per column where they are at most
    /// [`SHARED_TAPS`] a texel and [`MAX_KEPT_COLUMNS`] in all, else for the column at hand
    /// alone (with more taps the texel rows share no source rows; with more columns, faces
    /// past 4096², the slots would take megabytes a worker).
    pub(super) fn new(n: usize, columns: usize) -> Self {
        let shared = columns <= SHARED_TAPS * n && columns <= MAX_KEPT_COLUMNS;
        let kept = if shared { columns } else { 1 };
        Self {
            slots: vec![[(u32::MAX, [[0.0; 4]; 4]); 2]; kept],
            last: vec![0; kept],
        }
    }

    /// Where tap column `i` keeps its rows: its own slots, or (kept for one column) the one
    /// pair, cleared for it.
    #[inline]
    fn column(&mut self, i: usize) -> usize {
        if self.slots.len() > 1 {
            return i;
        }
        self.slots[0] = [(u32::MAX, [[0.0; 4]; 4]); 2];
        0
    }

    #[inline]
    fn get(&mut self, i: usize, k: u32, value: impl FnOnce() -> [[f32; 4]; 4]) -> [[f32; 4]; 4] {
        let slots = &mut self.slots[i];
        if let Some(slot) = slots.iter().position(|s| s.0 == k) {
            self.last[i] = slot as u8;
            return slots[slot].1;
        }
        let slot = 1 - self.last[i] as usize;
        self.last[i] = slot as u8;
        slots[slot] = (k, value());
        slots[slot].1
    }
}

/// Most tap columns per texel for which [`ColumnRows`] keeps every column's rows: the cube's
/// texels then span at most about one map pixel (the taps fall 4.5 to a pixel).
const SHARED_TAPS: usize = 4;

/// Most tap columns whose rows [`ColumnRows`] keeps: 136 bytes each, so 2.2 MB a worker for
/// the rows and their mirrors.
const MAX_KEPT_COLUMNS: usize = 1 << 14;

/// Consecutive items of the resampling's work a worker takes at once, so that it makes
/// neighbouring texel rows (see [`ColumnRows`]).
pub(super) const RESAMPLE_BAND: usize = 8;
