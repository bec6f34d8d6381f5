//! Patches: a level that misses `--max-error` baked again from the finer source only in the
//! tiles where its check found the error, the rest kept (`job::accuracy`). The error of a
//! pyramid level gathers around its bright, small lights: at 256², half of level 0's error
//! (from P2 moments) lay in 0.3–5.5 % of its 32² tiles on warehouse, lobby, bridge and two sun
//! maps, so a patch costs a share of the whole level's refinement.

use std::collections::{BTreeSet, HashMap};

use crate::geometry::cubemap::CubeLevel;
use crate::plan::{LevelPlan, Source, Tiles};

use super::accuracy::{Probed, LEVEL_GAIN, MOMENTS_GAIN};

/// Texels a side of a patch's tiles on faces of `n`: an eighth of the face, 8 to 32.
pub fn patch_tile_size(n: u32) -> u32 {
    (n / 8).clamp(8, 32)
}

/// A patch baked again at most this share of a level's texels; a level whose error is spread
/// wider is baked again whole.
pub const PATCH_MAX_SHARE: f64 = 0.4;
/// A patch aims its level's expected error at this share of the target, leaving the fresh
/// sample's bound room to hold.
pub const PATCH_AIM: f64 = 0.5;
/// A patch is made only where its tiles need to hold at most this share of the level's
/// measured error; where they must hold nearly all of it the whole level is baked again.
pub const PATCH_MAX_ERROR_SHARE: f64 = 0.95;
/// A patch needs a fresh sample (the first chose its tiles, and measuring the patched level
/// on it would favour them): only where that sample costs at most this share of baking the
/// level whole from the finer source (the narrow levels, whose exact texels are cheap).
pub const PATCH_MAX_PROBE_SHARE: f64 = 0.25;

/// The tiles of level `from` (baked as `level`, failing `target` with `bound`) to bake again
/// from `finer` (its whole refinement): the fewest holding enough of the error the sample
/// found that the patched level's expected error falls to [`PATCH_AIM`] of the target, given
/// the fall `finer`'s source promises. (Adding the tiles beside them as well, 17 % of
/// warehouse.exr's level 0 at 256² instead of 5 %, took its bound to 1.4e-3 instead of
/// 2.2e-3, against E = 0.005, for twice the time.) `None` where a patch cannot pay or cannot
/// be measured: the whole level is baked again.
pub fn patch_tiles(
    from: &LevelPlan,
    finer: &LevelPlan,
    probed: &Probed,
    level: &CubeLevel,
    bound: f64,
    target: f64,
) -> Option<Tiles> {
    let n = from.face_size;
    // `finer` is gathered in tiles, so it must be its gather alone; `from` too, since its
    // passes after the gather would have to be redone over the patched level, but for an
    // upsampling, which the patch's own-size tiles replace.
    let patchable = from.tiles.is_none()
        && from.gathered().is_gather_alone()
        && finer.is_gather_alone()
        && !probed.sample.is_all()
        && n >= 32
        && probed.sample.taps <= PATCH_MAX_PROBE_SHARE * finer.level_taps();
    if !patchable {
        return None;
    }
    let fall = expected_fall(from, finer);
    // The error share the tiles must hold: bound·(1 − φ) + bound·φ/fall = PATCH_AIM·target.
    let share = (1.0 - PATCH_AIM * target / bound) / (1.0 - 1.0 / fall);
    if !(0.0..=PATCH_MAX_ERROR_SHARE).contains(&share) {
        return None;
    }
    let size = patch_tile_size(n);
    let mut tiles = Tiles {
        size,
        list: Vec::new(),
    };
    let mut scores: HashMap<u32, f64> = HashMap::new();
    for (t, e) in probed.sample.texel_errors(level, &probed.exact) {
        let (face, rem) = (t / (n * n), t % (n * n));
        *scores
            .entry(tiles.index_of(n, face, rem % n, rem / n))
            .or_default() += e;
    }
    let total: f64 = scores.values().sum();
    if total <= 0.0 {
        return None;
    }
    let mut ranked: Vec<(u32, f64)> = scores.into_iter().collect();
    ranked.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    let mut chosen = BTreeSet::new();
    let mut held = 0.0;
    for (index, score) in ranked {
        if held >= share * total {
            break;
        }
        held += score;
        chosen.insert(index);
    }
    tiles.list = chosen.into_iter().collect();
    (tiles.share(n) <= PATCH_MAX_SHARE).then_some(tiles)
}

/// The expected fall of a level's error from `from`'s source to `to`'s, as [`finer_source`](super::accuracy::finer_source)
/// expects it ([`MOMENTS_GAIN`], [`LEVEL_GAIN`] a pyramid level; the base is exact).
fn expected_fall(from: &LevelPlan, to: &LevelPlan) -> f64 {
    let (Source::Pyramid(p), Source::Pyramid(q)) = (from.source, to.source) else {
        return f64::INFINITY;
    };
    let moments = if to.moments && !from.moments {
        MOMENTS_GAIN
    } else {
        1.0
    };
    moments * LEVEL_GAIN.powi(p as i32 - q as i32)
}

/// Copies the texels of `tiles` from `patch` (a level gathered in those tiles) into `level`.
pub fn apply_patch(level: &mut CubeLevel, patch: &CubeLevel, tiles: &Tiles) {
    let n = level.face_size;
    for &index in &tiles.list {
        let r = tiles.rect(n, index);
        for y in r.y..r.y + r.height {
            let start = ((r.face * n + y) * n + r.x) as usize;
            let row = start..start + r.width as usize;
            level.texels[row.clone()].copy_from_slice(&patch.texels[row]);
        }
    }
}
