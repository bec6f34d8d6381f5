//! `cubefilter preview`: pictures of low mip levels as two kinds of sampler see them, looking
//! across a cube corner: the paper's figure (Isidoro & Mitchell 2005, fig. 3).
//!
//! Columns: no angular filtering (per-face box mips, what a 2D mip generator makes), angular
//! extent filtering without fixup, and with the edge fixup. Rows, per level: a sampler without
//! cross-face filtering (each face its own clamp-to-edge bilinear 2D texture, as on DX9-era
//! and GLES2 hardware) and a seamless cube sampler (bilinear across faces; at a cube corner
//! the missing tap is the mean of the three corner texels, as ARB_seamless_cube_map says).
//! All rendering is plain CPU code; the bakes go through the normal executors.

use super::picture::{text_width, Picture};
use super::tone::{auto_exposure, srgb8, tone_map};
use glam::DVec3;

use crate::exec::Executor;
use crate::geometry::cube;
use crate::geometry::cubemap::CubeLevel;
use crate::geometry::sample::{sample, Sampler};
use crate::measure::seam::{self, SeamStats};
use crate::plan::{FixupMode, Plan, Settings};
use crate::{Error, Result};

/// What to draw.
#[derive(Clone, Debug)]
pub struct PreviewOptions {
    /// Face sizes of the levels to show, one block of panels each (the paper's: 4 and 2).
    pub level_sizes: Vec<u32>,
    /// Width and height of one panel in pixels.
    pub panel_px: u32,
    /// Where the camera looks; the default (1, 1, 1) is the corner of +X, +Y and +Z.
    pub look: [f64; 3],
    /// Horizontal and vertical field of view, degrees.
    pub fov_deg: f64,
    /// Exposure in stops on top of the automatic one (log-average luminance of the input to
    /// middle grey, Reinhard's key 0.18).
    pub exposure_ev: f64,
}

impl Default for PreviewOptions {
    fn default() -> Self {
        PreviewOptions {
            level_sizes: vec![4, 2],
            panel_px: 256,
            look: [1.0, 1.0, 1.0],
            fov_deg: 90.0,
            exposure_ev: 0.0,
        }
    }
}

/// The three versions of one level that the figure compares.
#[derive(Clone, Debug)]
pub struct PreviewLevel {
    /// The mip level shown.
    pub level: u32,
    /// Its face size.
    pub face_size: u32,
    /// Per-face box mips of the input: no angular filtering.
    pub unfiltered: CubeLevel,
    /// The bake without fixup.
    pub filtered: CubeLevel,
    /// The bake with fixup.
    pub fixed: CubeLevel,
}

impl PreviewLevel {
    /// The figure's three columns, left to right: unfiltered, filtered, filtered + fixup.
    pub fn columns(&self) -> [&CubeLevel; 3] {
        [&self.unfiltered, &self.filtered, &self.fixed]
    }
}

/// One rendered view: display values in [0, 1] (tone-mapped, before sRGB quantisation) and
/// the face each pixel's direction falls on.
#[derive(Clone, Debug)]
pub struct Panel {
    /// Width and height in pixels.
    pub size: u32,
    /// `size²` display values, row by row from the top.
    pub rgb: Vec<[f32; 3]>,
    /// Per pixel, the cube face (0..6) its direction falls on: where the seams are drawn.
    pub face: Vec<u8>,
}

/// The settings of the two bakes: `settings` without fixup, and with its edge fixup (or, when
/// `settings` asks for none, CubeMapGen's pull-hermite at the asked width).
pub fn fixup_pair(settings: &Settings) -> (Settings, Settings) {
    let mut plain = settings.clone();
    plain.fixup.mode = FixupMode::None;
    let mut fixed = settings.clone();
    if fixed.fixup.mode == FixupMode::None {
        fixed.fixup.mode = FixupMode::PullHermite;
    }
    (plain, fixed)
}

/// Bakes `base` with and without fixup on `executor` and collects the levels of the asked
/// face sizes (each must be in the chain).
pub fn bake_levels(
    executor: &dyn Executor,
    base: &CubeLevel,
    settings: &Settings,
    level_sizes: &[u32],
) -> Result<Vec<PreviewLevel>> {
    let (plain, fixed) = fixup_pair(settings);
    let plan_plain = Plan::new(base.face_size, &plain)?;
    let plan_fixed = Plan::new(base.face_size, &fixed)?;
    // Check the asked sizes before spending time on the bakes.
    let indices = level_sizes
        .iter()
        .map(|&size| {
            plan_plain
                .levels
                .iter()
                .position(|l| l.face_size == size)
                .ok_or_else(|| {
                    Error::Settings(format!(
                        "no {size}² level in the chain of a {}² input with {} levels: pick sizes from [{}]",
                        base.face_size,
                        plan_plain.levels.len(),
                        plan_plain
                            .levels
                            .iter()
                            .map(|l| l.face_size.to_string())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ))
                })
        })
        .collect::<Result<Vec<usize>>>()?;
    let (a, _) = executor.bake(base, &plan_plain, &mut |_| {})?;
    let (b, _) = executor.bake(base, &plan_fixed, &mut |_| {})?;
    indices
        .into_iter()
        .map(|k| {
            let size = plan_plain.levels[k].face_size;
            Ok(PreviewLevel {
                level: k as u32,
                face_size: size,
                unfiltered: box_downsample(base, size)?,
                filtered: a.levels[k].clone(),
                fixed: b.levels[k].clone(),
            })
        })
        .collect()
}

/// Per-face box mip of `base` at `face_size` (which must divide the base size): what a 2D
/// mip generator makes, with no look across face edges.
pub fn box_downsample(base: &CubeLevel, face_size: u32) -> Result<CubeLevel> {
    let n = base.face_size;
    if face_size == 0 || !n.is_multiple_of(face_size) {
        return Err(Error::Settings(format!(
            "a {face_size}² box mip of a {n}² cube needs a size that divides {n}"
        )));
    }
    let r = n / face_size;
    let inv = 1.0 / (r * r) as f64;
    Ok(CubeLevel::from_fn(face_size, |f, x, y| {
        let mut sum = [0.0f64; 4];
        for j in 0..r {
            for i in 0..r {
                let t = base.get(f, x * r + i, y * r + j);
                for c in 0..4 {
                    sum[c] += t[c] as f64;
                }
            }
        }
        sum.map(|v| (v * inv) as f32)
    }))
}

/// Renders `level` through `sampler` with a pinhole camera looking at `options.look`.
pub fn render_panel(
    level: &CubeLevel,
    sampler: Sampler,
    exposure: f64,
    options: &PreviewOptions,
) -> Panel {
    let size = options.panel_px;
    let forward = cube::unit(options.look);
    let up_hint = if forward.y.abs() > 0.99 {
        DVec3::Z
    } else {
        DVec3::Y
    };
    let right = cube::unit(forward.cross(up_hint));
    let up = right.cross(forward);
    let half = (0.5 * options.fov_deg).to_radians().tan();
    let mut rgb = Vec::with_capacity((size * size) as usize);
    let mut face = Vec::with_capacity((size * size) as usize);
    for py in 0..size {
        for px in 0..size {
            let sx = (2.0 * (px as f64 + 0.5) / size as f64 - 1.0) * half;
            let sy = (1.0 - 2.0 * (py as f64 + 0.5) / size as f64) * half;
            let d = forward + sx * right + sy * up;
            rgb.push(tone_map(sample(level, d, sampler), exposure));
            face.push(cube::direction_to_face(d).0 as u8);
        }
    }
    Panel { size, rgb, face }
}

/// Display-value steps at the face seams of a panel. A picture without a seam changes across
/// a seam about as it does next to it, so each step across a seam (two neighbouring pixels on
/// different faces) is compared with the steps just before and after it along the same row
/// or column, inside each face: where the picture is continuous the middle step of three is
/// no larger than the two others together (a kink, such as a clamped sampler's, included);
/// a seam's jump adds to it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SeamSteps {
    /// Largest step across a seam (largest channel difference of the two pixels).
    pub across_seams: f32,
    /// Largest excess of a step across a seam over the sum of its two inside neighbours:
    /// at most 0 where the picture is continuous, about the seam's jump where it is not.
    pub excess: f32,
    /// Largest step between neighbouring pixels of one face, anywhere.
    pub within_faces: f32,
    /// Neighbouring pixel pairs that straddle a seam.
    pub seam_pairs: u32,
}

/// The seam steps of a panel, over every horizontally or vertically adjacent pair of pixels.
pub fn seam_steps(panel: &Panel) -> SeamSteps {
    let s = panel.size as usize;
    let step = |i: usize, j: usize| {
        (0..3)
            .map(|c| (panel.rgb[i][c] - panel.rgb[j][c]).abs())
            .fold(0.0f32, f32::max)
    };
    let mut out = SeamSteps::default();
    // (pixel index, stride, pixels left after it along the line) in both directions.
    for y in 0..s {
        for x in 0..s {
            let i = y * s + x;
            for (stride, pos) in [(1usize, x), (s, y)] {
                if pos + 1 >= s {
                    continue;
                }
                let j = i + stride;
                let d = step(i, j);
                if panel.face[i] == panel.face[j] {
                    out.within_faces = out.within_faces.max(d);
                    continue;
                }
                out.across_seams = out.across_seams.max(d);
                out.seam_pairs += 1;
                // Only where both neighbours lie inside their own faces (not at a corner).
                if pos >= 1
                    && pos + 2 < s
                    && panel.face[i - stride] == panel.face[i]
                    && panel.face[j + stride] == panel.face[j]
                {
                    let local = step(i - stride, i) + step(j, j + stride);
                    out.excess = out.excess.max(d - local);
                }
            }
        }
    }
    out
}

/// Seam metric of each shown column, per level: what the picture shows, in numbers.
pub fn seam_table(levels: &[PreviewLevel]) -> Vec<(u32, [SeamStats; 3])> {
    levels
        .iter()
        .map(|l| (l.face_size, l.columns().map(seam::seam_stats)))
        .collect()
}

const MARGIN: u32 = 8;
const GAP: u32 = 4;
const LABEL_W: u32 = 112;
const TITLE_H: u32 = 26;
const BACKGROUND: [u8; 3] = [24, 24, 24];

/// The whole figure: a title row naming the columns, then per level a header and two rows of
/// panels (per-face sampler, seamless sampler), each row no filtering / filtered / fixed up
/// (with `fixup`).
pub fn compose(
    levels: &[PreviewLevel],
    exposure: f64,
    fixup: FixupMode,
    options: &PreviewOptions,
) -> Picture {
    let p = options.panel_px;
    // Larger labels where the panels leave room.
    let text_px = if p >= 220 { 20.0 } else { 13.0 };
    let width = 2 * MARGIN + LABEL_W + 3 * p + 2 * GAP;
    let block_h = TITLE_H + 2 * p + GAP;
    let height = 2 * MARGIN + TITLE_H + levels.len() as u32 * (block_h + GAP);
    let mut pic = Picture {
        width,
        height,
        rgb: BACKGROUND
            .iter()
            .copied()
            .cycle()
            .take((3 * width * height) as usize)
            .collect(),
    };
    let col_x = |c: u32| MARGIN + LABEL_W + c * (p + GAP);
    let fixed_title = format!("+ {}", fixup.name());
    for (c, title) in ["no filtering", "filtered", fixed_title.as_str()]
        .iter()
        .enumerate()
    {
        let w = text_width(title, text_px);
        pic.text(
            col_x(c as u32) + p.saturating_sub(w) / 2,
            MARGIN + 2,
            title,
            text_px,
        );
    }
    let mut y = MARGIN + TITLE_H;
    for l in levels {
        pic.text(
            MARGIN,
            y + 3,
            &format!("level {}: {}×{}", l.level, l.face_size, l.face_size),
            text_px,
        );
        y += TITLE_H;
        for (r, (sampler, name)) in [
            (Sampler::PerFace, "per-face"),
            (Sampler::Seamless, "seamless"),
        ]
        .into_iter()
        .enumerate()
        {
            let row_y = y + r as u32 * (p + GAP);
            pic.text(
                MARGIN,
                row_y + p.saturating_sub(text_px as u32) / 2,
                name,
                text_px,
            );
            for (c, level) in l.columns().into_iter().enumerate() {
                let panel = render_panel(level, sampler, exposure, options);
                blit(&mut pic, col_x(c as u32), row_y, &panel);
            }
        }
        y += 2 * p + GAP + GAP;
    }
    pic
}

/// Renders the figure for `base` baked with `settings` (with and without fixup) on `executor`.
pub fn preview(
    executor: &dyn Executor,
    base: &CubeLevel,
    settings: &Settings,
    options: &PreviewOptions,
) -> Result<(Picture, Vec<PreviewLevel>)> {
    let levels = bake_levels(executor, base, settings, &options.level_sizes)?;
    let exposure = auto_exposure(base) * 2f64.powf(options.exposure_ev);
    let fixup = fixup_pair(settings).1.fixup.mode;
    Ok((compose(&levels, exposure, fixup, options), levels))
}

/// Draws `panel` into `pic` with its top left at (x0, y0).
fn blit(pic: &mut Picture, x0: u32, y0: u32, panel: &Panel) {
    for y in 0..panel.size {
        for x in 0..panel.size {
            let v = panel.rgb[(y * panel.size + x) as usize];
            pic.put(x0 + x, y0 + y, v.map(|c| srgb8(c as f64)));
        }
    }
}
