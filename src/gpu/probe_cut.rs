//! How a probe's work is cut for the device (`gpu::probe`): which walk its level takes, its
//! texels in tiles within the visit budget, each walk in chunks or runs of source rows within
//! lavapipe's loop limit, and the dispatches those make, with the sums the host adds up after.

use super::gather::{
    GatherParams, ProbeWalk, FLAG_FIRST_CHUNK, FLAG_LAST_CHUNK, KERNEL_POWER, KERNEL_POWER_10,
    KERNEL_POWER_4, KERNEL_POWER_6, PARAMS_STRIDE, PROBE_ENTRY_POINTS,
};
use super::gather_items::{packed_params, walk_chunks_in};
use super::schedule::{self, Schedule};
use super::series::shader_kernel;
use super::window::RowWindow;
use super::{Gpu, GpuOptions};
use crate::plan::LevelPlan;

/// The shader kernel a probe of `lp` runs: cosine power always by the full `power_log` (its
/// series below x = 1/4, the logarithm beyond; as accurate as the split variants everywhere),
/// so that one pipeline serves every level of a check.
fn probe_kernel(lp: &LevelPlan) -> u32 {
    match shader_kernel(lp) {
        KERNEL_POWER_4 | KERNEL_POWER_6 | KERNEL_POWER_10 => KERNEL_POWER,
        k => k,
    }
}

/// Every item's uniforms (PARAMS_STRIDE apart) and its dispatch, for `count` listed texels cut
/// as `cut`: tiles of `cut.per_tile` texels, each walking every run of `runs` (consecutive
/// source rows inside the window of the binding it names, from [`row_ranges`] with
/// `cut.rows_per_item`), each run's walk in `cut.chunks`; one dispatch takes up to `per_item`
/// runs of a window at once, one row of workgroups each (their sums kept apart, `probe_slot`
/// in gather.wgsl), `cut.group` texels per workgroup. A few texels of a wide cone walk long
/// runs: dispatched one run at a time, at 512² the check's three or four texels of levels 4–8
/// ran a few workgroups a dispatch, one dispatch after another.
fn probe_items(
    cut: &ProbeCut,
    count: u32,
    runs: &[(RowWindow, usize)],
    per_item: u32,
) -> (Vec<u8>, Vec<ProbeItem>) {
    let (level, per_tile, chunks) = (&cut.level, cut.per_tile, cut.chunks);
    // Consecutive runs of one window, at most `per_item` of them: (first run, runs).
    let mut batches: Vec<(usize, usize)> = Vec::new();
    for (k, run) in runs.iter().enumerate() {
        match batches.last_mut() {
            Some((first, n)) if runs[*first].1 == run.1 && *n < per_item.max(1) as usize => *n += 1,
            _ => batches.push((k, 1)),
        }
    }
    let (mut params, mut items) = (Vec::new(), Vec::new());
    for row_offset in (0..count).step_by(per_tile.max(1) as usize) {
        let row_count = per_tile.min(count - row_offset);
        for &(first, n) in &batches {
            let (window, binding) = (runs[first].0, runs[first].1);
            for c in 0..chunks {
                let mut flags = level.flags;
                if c == 0 {
                    flags |= FLAG_FIRST_CHUNK;
                }
                if c + 1 == chunks {
                    flags |= FLAG_LAST_CHUNK;
                }
                let p = GatherParams {
                    row_offset,
                    row_count,
                    col_offset: 0,
                    col_count: level.dst_size,
                    face_first: 0,
                    dst_base: 0,
                    src_base: window.base,
                    src_row_first: window.first_row,
                    src_row_end: runs[first + n - 1].0.end_row,
                    chunk_index: c,
                    flags,
                    probe_runs: runs.len() as u32,
                    probe_run_rows: cut.rows_per_item.unwrap_or(0),
                    probe_run_base: first as u32,
                    ..*level
                };
                items.push(ProbeItem {
                    offset: (params.len() as u64 * PARAMS_STRIDE) as u32,
                    groups: row_count.div_ceil(cut.group),
                    runs: n as u32,
                    window: binding,
                });
                params.push(p);
            }
        }
    }
    (packed_params(&params), items)
}

/// The source rows a probe's walks are split into: each window's rows in runs of at most
/// `rows` (all of them where `rows` is `None`), with the index of the window whose binding
/// they are read through. A run's walk visits only its own rows: unlike chunks of a walk's
/// taps, which each count the taps of every row before their own (the rows' spans computed
/// again and again: at 4096², 180 chunks of a hemisphere's walk over its 12 000 rows), a
/// run costs its taps and the region set-up of its faces.
fn row_ranges(src_windows: &[RowWindow], rows: Option<u32>) -> Vec<(RowWindow, usize)> {
    src_windows
        .iter()
        .enumerate()
        .flat_map(|(k, w)| {
            let step = rows.unwrap_or(w.end_row - w.first_row).max(1);
            (w.first_row..w.end_row)
                .step_by(step as usize)
                .map(move |first| {
                    let end_row = (first + step).min(w.end_row);
                    (
                        RowWindow {
                            first_row: first,
                            end_row,
                            ..*w
                        },
                        k,
                    )
                })
        })
        .collect()
}

/// One dispatch of a probe: its uniforms' offset, workgroups per run and runs (a row of
/// workgroups each), and source window.
#[derive(Clone, Copy, Debug)]
pub(super) struct ProbeItem {
    pub(super) offset: u32,
    pub(super) groups: u32,
    pub(super) runs: u32,
    pub(super) window: usize,
}

/// The pipeline a probe of `lp` runs: its shader kernel ([`probe_kernel`]) and how its
/// texels' walks are spread over a workgroup's lanes. (A lockstep walk, four listed texels per
/// invocation sharing each load of the whole source, measured 3–4× slower than the wide walk
/// on lavapipe at 256² and 1024², and was taken out.)
pub(super) fn variant(lp: &LevelPlan) -> (u32, ProbeWalk) {
    let walk = if lp.box_radius_texels >= WIDE_RADIUS_TEXELS || lp.half_angle_rad >= WIDE_HALF_ANGLE
    {
        ProbeWalk::Wide
    } else {
        ProbeWalk::Texel
    };
    (probe_kernel(lp), walk)
}

/// Half-angle from which a probe's lanes share each texel's walk whatever the source's size:
/// a cone of 60° holds a quarter of the sphere.
const WIDE_HALF_ANGLE: f64 = std::f64::consts::FRAC_PI_3;

/// Cone radius, in source texels at a face centre, from which a probe's lanes share each
/// texel's walk (`gather_probe`) rather than each walking its own (`gather_probe_texel`).
/// Listed texels lie far apart, so lanes walking their own cones load from far apart and
/// diverge: at 256² the check's levels 0–2 (radii 14–33 texels) ran at 0.6–0.9e8 exact
/// visits/s so, against 2.2–4.4e8 for the wide levels; walked wide, a batch of the twelve
/// bundled maps spent 1.18–1.20 s checking against 1.28–1.32 s (two alternating batches), and
/// 1024² was unchanged (1.96–2.07 s against 1.95–2.09 s).
const WIDE_RADIUS_TEXELS: f64 = 8.0;

/// Most workgroups one dispatch may have along x, or y (WebGPU's limit).
const MAX_GROUPS: u32 = 65535;

/// Each listed texel's runs of `lanes` slots (`sums`, texel after texel) added up into one
/// run's: in f32, first run first, as the walk's chunks add into one slot on the device.
pub(super) fn add_runs(sums: &[[f32; 4]], runs: usize, lanes: usize) -> Vec<[f32; 4]> {
    if runs <= 1 {
        return sums.to_vec();
    }
    sums.chunks_exact(runs * lanes)
        .flat_map(|texel| {
            let (first, rest) = texel.split_at(lanes);
            let mut lane_sums = first.to_vec();
            for run in rest.chunks_exact(lanes) {
                for (s, v) in lane_sums.iter_mut().zip(run) {
                    *s = [0, 1, 2, 3].map(|c| v[c] + s[c]);
                }
            }
            lane_sums
        })
        .collect()
}

/// How a probe of `count` texels is cut up ([`Gpu::probe_cut`]).
pub(super) struct ProbeCut {
    pub(super) kernel: u32,
    pub(super) walk: ProbeWalk,
    /// The level's uniforms, chunk size set.
    pub(super) level: GatherParams,
    pub(super) chunks: u32,
    /// Source rows per item, where a walk is split by rows (see [`row_ranges`]) rather than
    /// into chunks of its taps.
    pub(super) rows_per_item: Option<u32>,
    /// Estimated visits of one texel's item.
    pub(super) per_texel: f64,
    /// Listed texels per workgroup.
    pub(super) group: u32,
    /// Listed texels per tile (per item).
    pub(super) per_tile: u32,
}

impl Gpu {
    /// [`probe_items`] for `count` texels cut as `cut`, over the source `windows` cut into runs
    /// ([`row_ranges`]): as many runs a dispatch as the visit budget allows. Also the runs of
    /// every texel's walk, one slot of sums each.
    pub(super) fn cut_items(
        &self,
        cut: &ProbeCut,
        count: u32,
        windows: &[RowWindow],
        options: &GpuOptions,
    ) -> (Vec<u8>, Vec<ProbeItem>, u32) {
        let runs = row_ranges(windows, cut.rows_per_item);
        let run_visits = cut.per_texel * cut.per_tile as f64;
        let per_item = (self.visit_budget(options) / run_visits.max(1.0)).floor() as u32;
        let (bytes, items) = probe_items(cut, count, &runs, per_item.clamp(1, MAX_GROUPS));
        (bytes, items, runs.len() as u32)
    }

    /// The walk, chunks and tiles of a probe of `count` texels of `lp`.
    pub(super) fn probe_cut(&self, lp: &LevelPlan, count: u32, options: &GpuOptions) -> ProbeCut {
        // Narrow cones walk short rows: one invocation per texel; wide ones share a texel's
        // long rows among a workgroup's lanes.
        let (kernel, walk) = variant(lp);
        let schedule = match walk {
            ProbeWalk::Wide => Schedule::Wide,
            ProbeWalk::Texel => Schedule::PerTexel,
        };
        let invocations = PROBE_ENTRY_POINTS[walk as usize].1[0];
        let visits = schedule::estimated_visits(lp, false, schedule);
        let n = lp.source_size;
        let budget = self.loop_budget * 64 / invocations;
        let (chunk_taps, chunks, rows_per_item, per_texel) = match walk {
            ProbeWalk::Wide => {
                // Each lane walks every WIDE_LANES-th row whole (gather.wgsl's `gather_probe`):
                // at most ⌈rows / WIDE_LANES⌉ rows of the walk's widest (a cone spans as many
                // columns of a face as rows), an iteration each and one more; the face loop and
                // set-up take the rest of a 64-iteration margin. Where the whole walk does not
                // fit, it is split into runs of source rows (see [`row_ranges`]).
                let (_, max_rows) = schedule::walk_bounds(lp, false, schedule);
                let widest = (max_rows / 6).clamp(1, n);
                let lanes = schedule::WIDE_LANES;
                let rows = lanes * (budget.saturating_sub(64) / (widest + 1)).max(1);
                if max_rows <= rows {
                    (u32::MAX, 1, None, visits)
                } else {
                    let run_visits = (rows as f64 * widest as f64).min(visits);
                    (u32::MAX, 1, Some(rows), run_visits)
                }
            }
            ProbeWalk::Texel => {
                let (chunk_taps, chunks) =
                    walk_chunks_in(self, lp, false, schedule, invocations, false);
                // A walk longer than one chunk is split into runs of source rows instead, as
                // many as the loop budget allows: per row, one iteration per tap and one more.
                let rows = (budget.saturating_sub(64) / (n + 1)).max(1);
                if chunks > 1 && rows < 6 * n {
                    let run_visits = (rows as f64 * n as f64).min(visits);
                    (u32::MAX, 1, Some(rows), run_visits)
                } else {
                    (chunk_taps, chunks, None, visits / chunks as f64)
                }
            }
        };
        // Listed texels per workgroup: one for the wide walk, one per invocation otherwise.
        let group = match walk {
            ProbeWalk::Wide => 1,
            ProbeWalk::Texel => invocations,
        };
        let per_tile = ((self.visit_budget(options) / per_texel.max(1.0)).floor() as u32)
            .clamp(1, count.min(MAX_GROUPS * group));
        let level = GatherParams {
            chunk_taps,
            ..GatherParams::for_level(lp, false)
        };
        ProbeCut {
            kernel,
            walk,
            level,
            chunks,
            rows_per_item,
            per_texel,
            group,
            per_tile,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two source windows of a 16² source: rows 0–40 at texel 0, rows 40–96 at texel 512.
    fn two_windows() -> [RowWindow; 2] {
        let window = |first_row, end_row, base| RowWindow {
            first_row,
            end_row,
            base,
            face_size: 16,
        };
        [window(0, 40, 0), window(40, 96, 512)]
    }

    /// A probe's runs go to dispatches by window, at most `per_item` each, in order: each
    /// dispatch's uniforms name its first run among all the texel's runs, its rows, and the
    /// run length its workgroup rows step by; and the host adds a texel's runs lane by lane in
    /// f32, first run first, as the device added them into one slot before.
    #[test]
    fn runs_share_dispatches_by_window_and_add_in_order() {
        let windows = two_windows();
        let runs = row_ranges(&windows, Some(16));
        let cut = ProbeCut {
            kernel: KERNEL_POWER,
            walk: ProbeWalk::Wide,
            level: GatherParams {
                dst_size: 8,
                ..Default::default()
            },
            chunks: 1,
            rows_per_item: Some(16),
            per_texel: 1.0,
            group: 1,
            per_tile: 5,
        };
        let (bytes, items) = probe_items(&cut, 7, &runs, 2);
        let params: Vec<GatherParams> = bytes
            .chunks_exact(PARAMS_STRIDE as usize)
            .map(|b| bytemuck::pod_read_unaligned(&b[..std::mem::size_of::<GatherParams>()]))
            .collect();
        let seen: Vec<_> = items
            .iter()
            .zip(&params)
            .map(|(i, p)| {
                assert_eq!(p.probe_runs, 7);
                assert_eq!(p.probe_run_rows, 16);
                assert_ne!(p.flags & FLAG_FIRST_CHUNK, 0);
                (
                    p.row_offset,
                    i.groups,
                    p.probe_run_base,
                    i.runs,
                    p.src_row_first,
                    p.src_row_end,
                    i.window,
                )
            })
            .collect();
        // Tiles of 5 and 2 texels; window 0's three runs in two dispatches, window 1's four
        // in two.
        let per_tile = |t: u32, g: u32| {
            vec![
                (t, g, 0, 2, 0, 32, 0),
                (t, g, 2, 1, 32, 40, 0),
                (t, g, 3, 2, 40, 72, 1),
                (t, g, 5, 2, 72, 96, 1),
            ]
        };
        assert_eq!(seen, [per_tile(0, 5), per_tile(5, 2)].concat());
        let sums: Vec<[f32; 4]> = (0..2 * 3 * 2)
            .map(|k| [1e8, 1.0, 0.1 * k as f32, k as f32].map(|v| v / (k + 1) as f32))
            .collect();
        let added = add_runs(&sums, 3, 2);
        assert_eq!(added.len(), 2 * 2);
        for texel in 0..2 {
            for lane in 0..2 {
                let mut slot = sums[texel * 6 + lane];
                for run in 1..3 {
                    let v = sums[texel * 6 + run * 2 + lane];
                    slot = [0, 1, 2, 3].map(|c| v[c] + slot[c]);
                }
                assert_eq!(added[texel * 2 + lane], slot);
            }
        }
        assert_eq!(add_runs(&sums, 1, 2), sums);
    }

    /// Runs of rows cover each window's rows exactly once, in order, each naming its window's
    /// binding; without a run length, one run per window.
    #[test]
    fn row_ranges_cover_every_window_once() {
        let windows = two_windows();
        assert_eq!(
            row_ranges(&windows, None),
            vec![(windows[0], 0), (windows[1], 1)]
        );
        let runs = row_ranges(&windows, Some(16));
        let rows: Vec<(u32, u32, u32, usize)> = runs
            .iter()
            .map(|(w, k)| (w.first_row, w.end_row, w.base, *k))
            .collect();
        assert_eq!(
            rows,
            vec![
                (0, 16, 0, 0),
                (16, 32, 0, 0),
                (32, 40, 0, 0),
                (40, 56, 512, 1),
                (56, 72, 512, 1),
                (72, 88, 512, 1),
                (88, 96, 512, 1),
            ]
        );
    }
}
