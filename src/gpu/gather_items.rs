//! How a gather is cut into items (shaders/gather.wgsl reads one item's uniforms through a
//! dynamic offset): walks into chunks inside the adapter's loop budget, output rows into tiles
//! inside a submission's visit budget and one output window, the source into windows
//! (src/gpu/window.rs).

use crate::geometry::cube::{FACES, FACE_BASIS};
use crate::plan::{LevelPlan, Tiles};

use super::gather::{
    entry_point, GatherParams, FLAG_FIRST_CHUNK, FLAG_LAST_CHUNK, FLAG_MIRROR, FLAG_MIRROR_ONLY,
    FLAG_MIRROR_Y, FLAG_WINDOWED, PARAMS_STRIDE,
};
use super::schedule::{self, Schedule};
use super::window::{BindingLimits, RowWindow};
use super::{Gpu, GpuOptions};

/// Taps per chunk of a walk of `lp` under `schedule`, and the chunks of its longest walk: each
/// chunk stays inside the adapter's loop budget, counting one iteration per tap, per row (even
/// a skipped one) and a few for the faces.
pub(super) fn walk_chunks(
    gpu: &Gpu,
    lp: &LevelPlan,
    all_texels: bool,
    schedule: Schedule,
) -> (u32, u32) {
    let strided = matches!(schedule, Schedule::Wide | Schedule::WideQuad);
    walk_chunks_in(
        gpu,
        lp,
        all_texels,
        schedule,
        schedule::invocations(schedule),
        strided,
    )
}

/// [`walk_chunks`] for walks of `schedule`'s bounds in workgroups of `invocations`, each lane
/// taking every WIDE_LANES-th tap of a row where `strided`, every tap otherwise.
pub(super) fn walk_chunks_in(
    gpu: &Gpu,
    lp: &LevelPlan,
    all_texels: bool,
    schedule: Schedule,
    invocations: u32,
    strided: bool,
) -> (u32, u32) {
    let (max_taps, max_rows) = schedule::walk_bounds(lp, all_texels, schedule);
    // `loop_budget` is per invocation of a 64-invocation workgroup; smaller workgroups
    // share gallivm's limit among fewer invocations.
    let budget = gpu.loop_budget * 64 / invocations;
    let chunk_taps = if strided {
        // Each lane runs one iteration per WIDE_LANES taps of a row, and up to two per row.
        budget
            .saturating_sub(2 * max_rows + 64)
            .max(64)
            .saturating_mul(schedule::WIDE_LANES)
    } else {
        budget.saturating_sub(max_rows + 64).max(64)
    };
    let chunks = max_taps.div_ceil(chunk_taps as u64).max(1) as u32;
    (chunk_taps, chunks)
}

/// One tile of a gather's output: `row_count` rows (or listed texels) from `row_offset` and
/// `col_count` columns from `col_offset` (whole rows but where a patched level gathers some
/// tiles), of faces `face_first` on (all six where `faces` is 6, one where the level is
/// windowed or patched), inside output window `window`.
#[derive(Clone, Copy, Debug)]
pub(super) struct Tile {
    pub row_offset: u32,
    pub row_count: u32,
    pub col_offset: u32,
    pub col_count: u32,
    pub face_first: u32,
    pub faces: u32,
    pub window: usize,
    /// `flags` bits of this tile's items besides the level's: [`FLAG_MIRROR`] and
    /// [`FLAG_MIRROR_Y`] where its walks also gather their blocks' mirror images, with
    /// [`FLAG_MIRROR_ONLY`] where they write only one image (a patch's piece in another quarter
    /// of a face than the top left, gathered from its image there).
    pub flags: u32,
}

impl Tile {
    /// Output texels walked in this tile of a level of face size `n`: all, but where the walks
    /// write their images too, only those of the left half (x mirror) and of the top half
    /// (y mirror) walk.
    fn walked_texels(&self, n: u32) -> u64 {
        let all_images = self.flags & FLAG_MIRROR_ONLY == 0;
        // The span [first, first + count) cut at the middle where that axis is mirrored.
        let walked = |first: u32, count: u32, mirror: u32| {
            if all_images && self.flags & mirror != 0 {
                first.max(n / 2).min(first + count) - first
            } else {
                count
            }
        };
        let cols = walked(self.col_offset, self.col_count, FLAG_MIRROR);
        let rows = walked(self.row_offset, self.row_count, FLAG_MIRROR_Y);
        rows as u64 * cols as u64 * self.faces as u64
    }
}

/// Every item's uniforms, PARAMS_STRIDE apart, item (tile t, source window w, chunk c) at
/// (t·W + w)·chunks + c: `level` with the tile's rows and dst window base, the source window's
/// rows and base, chunk c of `chunks`, and the walk's first/last-chunk flags (the first chunk
/// of the first window starts the sums, the last of the last writes the texel). Also each
/// item's uniforms, for the caller's dispatches.
pub(super) fn item_params(
    level: &GatherParams,
    tiles: &[Tile],
    dst_windows: &[RowWindow],
    src_windows: &[RowWindow],
    chunks: u32,
) -> (Vec<u8>, Vec<GatherParams>) {
    let count = tiles.len() * src_windows.len() * chunks as usize;
    let mut items = Vec::with_capacity(count);
    let windowed = src_windows.len() > 1;
    for tile in tiles {
        for (w, src) in src_windows.iter().enumerate() {
            for c in 0..chunks {
                let mut flags = level.flags | tile.flags;
                if c == 0 && w == 0 {
                    flags |= FLAG_FIRST_CHUNK;
                }
                if c + 1 == chunks && w + 1 == src_windows.len() {
                    flags |= FLAG_LAST_CHUNK;
                }
                if windowed {
                    flags |= FLAG_WINDOWED;
                }
                let p = GatherParams {
                    row_offset: tile.row_offset,
                    row_count: tile.row_count,
                    col_offset: tile.col_offset,
                    col_count: tile.col_count,
                    face_first: tile.face_first,
                    dst_base: dst_windows.get(tile.window).map_or(0, |d| d.base),
                    src_base: src.base,
                    src_row_first: src.first_row,
                    src_row_end: src.end_row,
                    chunk_index: c,
                    flags,
                    ..*level
                };
                items.push(p);
            }
        }
    }
    (packed_params(&items), items)
}

/// `params` as the uniforms buffer binds them, item k at k·PARAMS_STRIDE (dynamic offsets).
pub(super) fn packed_params(params: &[GatherParams]) -> Vec<u8> {
    let mut bytes = vec![0u8; params.len() * PARAMS_STRIDE as usize];
    for (at, p) in bytes.chunks_exact_mut(PARAMS_STRIDE as usize).zip(params) {
        at[..std::mem::size_of::<GatherParams>()].copy_from_slice(bytemuck::bytes_of(p));
    }
    bytes
}

/// The pieces of a patched level's listed tiles (`LevelPlan::tiles`) in the whole level's
/// `tiles`: each listed tile cut by the tiles' rows, faces and output windows, so that it keeps
/// their submission budget and bindings. Pieces start where their tiles do, on even rows and
/// columns wherever the tile side is even (on every power-of-two face), so their 2×2 blocks
/// are the whole level's, walked the same.
///
/// Where the whole level walks mirrored (its tiles carry [`FLAG_MIRROR`] and [`FLAG_MIRROR_Y`]),
/// a piece is cut at the face's middle column and row: its top-left part is walked as itself
/// (the whole level's top-left quarter is, bit for bit), each other part is gathered as the
/// image of its image in the top-left quarter ([`FLAG_MIRROR_ONLY`]), so that it too is made as
/// the whole level makes it.
fn patch_pieces(patch: &Tiles, n: u32, tiles: &[Tile]) -> Vec<Tile> {
    let mut pieces = Vec::new();
    for &index in &patch.list {
        let r = patch.rect(n, index);
        for t in tiles {
            let on_face = (t.face_first..t.face_first + t.faces).contains(&r.face);
            let first = r.y.max(t.row_offset);
            let end = (r.y + r.height).min(t.row_offset + t.row_count);
            if !on_face || first >= end {
                continue;
            }
            let piece = Tile {
                row_offset: first,
                row_count: end - first,
                col_offset: r.x,
                col_count: r.width,
                face_first: r.face,
                faces: 1,
                window: t.window,
                flags: 0,
            };
            if t.flags & (FLAG_MIRROR | FLAG_MIRROR_Y) == 0 {
                pieces.push(piece);
                continue;
            }
            pieces.extend(mirrored_quarters(piece, n, t.flags));
        }
    }
    pieces
}

/// A piece of a level whose walks gather the images of `mirrors` ([`FLAG_MIRROR`],
/// [`FLAG_MIRROR_Y`]), cut at the face's middle column (x mirror) and row (y mirror): the part
/// the walks make as itself, and each other part as the image of its image there.
fn mirrored_quarters(piece: Tile, n: u32, mirrors: u32) -> Vec<Tile> {
    let half = n / 2;
    // The spans [first, end) of an axis on either side of the middle, and whether each is the
    // far side: columns or rows [max(a, N/2), b) are the images of [N − b, N − max(a, N/2)).
    let sides = |first: u32, count: u32, mirrored: bool| {
        let end = first + count;
        if !mirrored {
            return vec![(first, count, false)];
        }
        let mut v = Vec::new();
        if first < half {
            v.push((first, end.min(half) - first, false));
        }
        if end > half {
            let from = first.max(half);
            v.push((n - end, end - from, true));
        }
        v
    };
    let mut parts = Vec::new();
    for (col_offset, col_count, far_x) in sides(
        piece.col_offset,
        piece.col_count,
        mirrors & FLAG_MIRROR != 0,
    ) {
        for (row_offset, row_count, far_y) in sides(
            piece.row_offset,
            piece.row_count,
            mirrors & FLAG_MIRROR_Y != 0,
        ) {
            let mut face = piece.face_first;
            let mut flags = 0;
            if far_x {
                face = mirror_face(face, 0);
                flags |= FLAG_MIRROR;
            }
            if far_y {
                face = mirror_face(face, 1);
                flags |= FLAG_MIRROR_Y;
            }
            if flags != 0 {
                flags |= FLAG_MIRROR_ONLY;
            }
            parts.push(Tile {
                row_offset,
                row_count,
                col_offset,
                col_count,
                face_first: face,
                flags,
                ..piece
            });
        }
    }
    parts
}

/// The face holding the mirror images of `face`'s texels under the reflection of world axis
/// `axis` (0 x, 1 y): the face whose normal is the reflected normal. Its columns (x) or rows (y)
/// run reversed, as `mirror_x_face` and `mirror_y_face` in gather.wgsl take them (the test
/// below checks both against [`FACE_BASIS`]).
fn mirror_face(face: u32, axis: usize) -> u32 {
    let mut forward = FACE_BASIS[face as usize].forward;
    forward[axis] = -forward[axis];
    FACE_BASIS
        .iter()
        .position(|b| b.forward == forward)
        .expect("the cube is symmetric under its axes' reflections") as u32
}

/// How one level's gather is cut up: walks into chunks (each inside the adapter's loop
/// budget), output rows into tiles (each inside the submission's visit budget and one output
/// window), the source into windows (src/gpu/window.rs).
pub(super) struct GatherWork {
    pub schedule: Schedule,
    /// The level's uniforms with `chunk_taps` set; per-item fields are filled per item.
    pub level_params: GatherParams,
    pub chunks: u32,
    pub tiles: Vec<Tile>,
    /// Windows of the output level (one, the whole level, where it fits a binding).
    pub dst_windows: Vec<RowWindow>,
    /// Windows of the source.
    pub src_windows: Vec<RowWindow>,
    /// Estimated visits of one output texel's walk in one item (one chunk in one source window).
    pub texel_visits: f64,
}

impl GatherWork {
    pub fn new(gpu: &Gpu, lp: &LevelPlan, options: &GpuOptions) -> Self {
        let n = lp.face_size;
        let level_params = GatherParams::for_level(lp, options.all_texels);
        let schedule = schedule::schedule(
            lp,
            options.all_texels,
            options.min_quad_efficiency,
            options.schedule,
        );
        let (chunk_taps, chunks) = walk_chunks(gpu, lp, options.all_texels, schedule);
        let limits = gpu.binding_limits();
        let src_windows = gpu.source_windows(lp.source_size);
        // Visits of one output row of one face, one chunk, one source window (an upper bound:
        // a window holds only part of each walk).
        let per_texel = schedule::estimated_visits(lp, options.all_texels, schedule);
        let faces = if limits.fits_whole(n) {
            FACES as u32
        } else {
            1
        };
        // Mirror walks (FLAG_MIRROR) where the tiles are whole rows of all six faces, the source
        // one binding, the lobe the same for a texel and its image (no moments: the energy
        // centroids are the scene's, not symmetric; no seam remapping), and the left halves whole
        // blocks (a patch's pieces too: an even tile side). A quarter of the invocations then
        // walk (the faces' top-left quarters), each for four times the texels.
        let mirror = options.mirror
            && matches!(schedule, Schedule::Quad | Schedule::WideQuad)
            && faces == FACES as u32
            && lp.tiles.as_ref().is_none_or(|t| t.size.is_multiple_of(2))
            && src_windows.len() == 1
            && !lp.moments
            && level_params.direction_mode == 0
            && n.is_multiple_of(4);
        let texel_visits = (per_texel / chunks as f64).max(1.0);
        // A top-half row's walks, the dearest: half its texels' where they walk mirrored.
        let row_visits = texel_visits * n as f64 / if mirror { 2.0 } else { 1.0 };
        // Tiles of whole output rows that fit one submission's budget; they start on block rows.
        let rows_per_tile =
            ((gpu.visit_budget(options) / (row_visits * faces as f64)).floor() as u32).clamp(1, n);
        let rows_per_tile = if rows_per_tile < n {
            (rows_per_tile - rows_per_tile % 16).max(16).min(n)
        } else {
            n
        };
        let (dst_windows, tiles) = if faces == FACES as u32 {
            let tiles = (0..n.div_ceil(rows_per_tile))
                .map(|t| Tile {
                    row_offset: t * rows_per_tile,
                    row_count: rows_per_tile.min(n - t * rows_per_tile),
                    col_offset: 0,
                    col_count: n,
                    face_first: 0,
                    faces,
                    window: 0,
                    flags: if mirror {
                        FLAG_MIRROR | FLAG_MIRROR_Y
                    } else {
                        0
                    },
                })
                .collect();
            (vec![RowWindow::whole(n)], tiles)
        } else {
            Self::face_tiles(&limits, n, rows_per_tile)
        };
        let tiles = match &lp.tiles {
            Some(patch) => patch_pieces(patch, n, &tiles),
            None => tiles,
        };
        GatherWork {
            schedule,
            level_params: GatherParams {
                chunk_taps,
                ..level_params
            },
            chunks,
            tiles,
            dst_windows,
            src_windows,
            texel_visits,
        }
    }

    /// Output windows of a level too large for one binding, each inside one face and starting
    /// on a block row, and tiles of at most `rows_per_tile` rows inside them.
    fn face_tiles(
        limits: &BindingLimits,
        n: u32,
        rows_per_tile: u32,
    ) -> (Vec<RowWindow>, Vec<Tile>) {
        let mut windows = Vec::new();
        let mut tiles = Vec::new();
        for face in 0..FACES as u32 {
            for w in limits.face_windows(n, face, 2) {
                let first = w.first_row - face * n;
                let end = w.end_row - face * n;
                let mut row = first;
                while row < end {
                    let count = rows_per_tile.min(end - row);
                    tiles.push(Tile {
                        row_offset: row,
                        row_count: count,
                        col_offset: 0,
                        col_count: n,
                        face_first: face,
                        faces: 1,
                        window: windows.len(),
                        flags: 0,
                    });
                    row += count;
                }
                windows.push(w);
            }
        }
        (windows, tiles)
    }

    pub fn items(&self) -> u32 {
        (self.tiles.len() * self.src_windows.len()) as u32 * self.chunks
    }

    /// Every item's uniforms, PARAMS_STRIDE apart (read through a dynamic offset).
    pub fn params_bytes(&self) -> Vec<u8> {
        item_params(
            &self.level_params,
            &self.tiles,
            &self.dst_windows,
            &self.src_windows,
            self.chunks,
        )
        .0
    }

    /// The tile and source window of item `k`.
    pub fn item(&self, k: u32) -> (&Tile, usize) {
        let per_tile = self.src_windows.len() as u32 * self.chunks;
        (
            &self.tiles[(k / per_tile) as usize],
            ((k % per_tile) / self.chunks) as usize,
        )
    }

    /// Estimated visits of item `k`: its tile's walks, one chunk in one source window.
    pub fn item_visits(&self, k: u32) -> f64 {
        let tile = self.item(k).0;
        self.texel_visits * tile.walked_texels(self.level_params.dst_size) as f64
    }

    /// Output texels per workgroup along x and y.
    pub fn group(&self) -> u32 {
        entry_point(self.schedule).1
    }
}

#[cfg(test)]
mod tests {
    use super::mirror_face;
    use crate::geometry::cube::{texel_direction, FACES};
    use glam::DVec3;

    /// A texel's image under x → −x is column N − 1 − x of `mirror_face(f, 0)`, under y → −y row
    /// N − 1 − y of `mirror_face(f, 1)`: the reflected direction, as the mirror walks read and
    /// write them. The faces are those gather.wgsl's `mirror_x_face` and `mirror_y_face` give.
    #[test]
    fn mirror_faces_hold_the_reflected_texels() {
        let n = 8;
        for face in 0..FACES as u32 {
            for y in 0..n {
                for x in 0..n {
                    let d = texel_direction(face as usize, x, y, n);
                    let ix = texel_direction(mirror_face(face, 0) as usize, n - 1 - x, y, n);
                    let iy = texel_direction(mirror_face(face, 1) as usize, x, n - 1 - y, n);
                    assert!(
                        (ix - DVec3::new(-d.x, d.y, d.z)).length() < 1e-12,
                        "{face} {x} {y}"
                    );
                    assert!(
                        (iy - DVec3::new(d.x, -d.y, d.z)).length() < 1e-12,
                        "{face} {x} {y}"
                    );
                }
            }
        }
        let faces = |axis| {
            (0..FACES as u32)
                .map(|f| mirror_face(f, axis))
                .collect::<Vec<_>>()
        };
        assert_eq!(faces(0), [1, 0, 2, 3, 4, 5]);
        assert_eq!(faces(1), [0, 1, 3, 2, 4, 5]);
    }
}
