//! Levels larger than one binding (issue 14): a second device that binds at most 16 KiB at
//! once reaches 32² and 16² levels only through windows (src/gpu/window.rs), as an adapter
//! with a 128 MiB binding reaches a 4096² one. Every pass must give what the whole-level
//! bindings of the shared device give: elementwise passes bit for bit, sums within f32
//! rounding of the different order in which windows add them up.

mod common;

use std::sync::OnceLock;

use common::{compare_level, gpu, noise_cube, probes_of, smooth_cube_with_sun, EVERY_SCHEDULE};
use cubefilter::exec::Probe;
use cubefilter::gpu::fixup::FixupPipelines;
use cubefilter::gpu::readback::read_level;
use cubefilter::gpu::{Gpu, GpuOptions, Schedule};
use cubefilter::plan::{Fixup, FixupMode, Kernel, Plan, Settings, Source, SourcePolicy};
use cubefilter::{CubeLevel, Cubemap};
use wgpu::util::DeviceExt;

/// Bytes the windowed device binds at once: 16 KiB, 1/6 of a 32² level.
const WINDOW_BYTES: u64 = 16 << 10;

/// A device of its own (the shared one binds whole levels), limited to [`WINDOW_BYTES`], whose
/// gathers read their sources from the storage buffers through windows, as on an adapter
/// whose textures are too small for the source: so the comparisons with the shared device,
/// which reads texture copies (src/gpu/source_texture.rs), check both paths against each other.
fn windowed() -> Option<&'static Gpu> {
    gpu()?;
    static GPU: OnceLock<Gpu> = OnceLock::new();
    Some(GPU.get_or_init(|| limited_device(true)))
}

/// A device of its own whose bindings hold at most [`WINDOW_BYTES`], reading the passes'
/// sources from storage buffers where `buffers` (else from textures, where they fit).
fn limited_device(buffers: bool) -> Gpu {
    let g = Gpu::new().expect("another device on the adapter");
    g.limit_bindings(WINDOW_BYTES);
    g.read_sources_from_buffers(buffers);
    // The bakes' reduce, moments and weight passes through windows too (a CPU adapter makes
    // those sources on the host by default).
    g.make_sources_on_host(false);
    g
}

fn bake(g: &Gpu, base: &CubeLevel, settings: &Settings, options: &GpuOptions) -> Cubemap {
    let plan = Plan::new(base.face_size, settings).unwrap();
    g.bake(base, &plan, options, &mut |_| {}).unwrap().0
}

fn assert_same(what: &str, windowed: &Cubemap, whole: &Cubemap, rel: f64) {
    assert_eq!(windowed.levels.len(), whole.levels.len());
    for (k, (a, b)) in windowed.levels.iter().zip(&whole.levels).enumerate() {
        let cmp = compare_level(a, b, rel, rel);
        assert_eq!(
            cmp.failures,
            0,
            "{}",
            cmp.describe(&format!("{what} level {k}"))
        );
    }
}

#[test]
fn the_shared_device_reads_textures_and_the_windowed_one_buffers() {
    let (Some(shared), Some(w)) = (gpu(), windowed()) else {
        return;
    };
    assert!(shared.texture_source_fits(32) && shared.texture_source_fits(1023));
    assert!(!w.texture_source_fits(32));
}

#[test]
fn the_limit_really_cuts_levels_into_windows() {
    let Some(w) = windowed() else { return };
    let limits = w.binding_limits();
    assert_eq!(limits.max_bytes, WINDOW_BYTES);
    assert!(!limits.fits_whole(32) && !limits.fits_whole(16) && limits.fits_whole(8));
    let windows = limits.windows(32, 1);
    assert!(windows.len() >= 6, "{windows:?}");
    // Windows tile the level's rows in order, each inside the limit and aligned.
    let mut row = 0;
    for win in &windows {
        assert_eq!(win.first_row, row);
        let (first, end) = win.texels();
        assert!(win.base <= first);
        assert!((end - win.base) as u64 * 16 <= WINDOW_BYTES, "{win:?}");
        assert_eq!(win.base as u64 * 8 % limits.offset_alignment, 0, "{win:?}");
        row = win.end_row;
    }
    assert_eq!(row, 6 * 32);
}

/// A device limited to [`WINDOW_BYTES`] per binding that still reads its table passes' sources
/// from textures: the passes' outputs are windowed while their inputs are whole.
fn windowed_textured() -> Option<&'static Gpu> {
    gpu()?;
    static GPU: OnceLock<Gpu> = OnceLock::new();
    Some(GPU.get_or_init(|| limited_device(false)))
}

#[test]
fn elementwise_passes_are_bit_identical_through_windows() {
    let (Some(whole), Some(w), Some(wt)) = (gpu(), windowed(), windowed_textured()) else {
        return;
    };
    assert!(wt.texture_source_fits(32) && !w.texture_source_fits(32));
    let level = noise_cube(32, 3);
    for (what, g) in [("buffers", w), ("textures", wt)] {
        for solid_angle in [true, false] {
            assert_eq!(
                g.weight_level(&level, solid_angle).unwrap().texels,
                whole.weight_level(&level, solid_angle).unwrap().texels,
                "weight (solid angle {solid_angle}), windows reading {what}"
            );
        }
        let a = g.reduce_passes(&level).unwrap();
        let b = whole.reduce_passes(&level).unwrap();
        assert_eq!(a.parent.texels, b.parent.texels, "reduce, {what}");
        assert_eq!(a.moments.texels, b.moments.texels, "moments_base, {what}");
        assert_eq!(
            a.parent_moments.texels, b.parent_moments.texels,
            "moments_reduce, {what}"
        );
        assert_eq!(
            a.halved_moments.texels, b.halved_moments.texels,
            "moments_base_halved, {what}"
        );
        assert_eq!(a.taps.texels, b.taps.texels, "moments_final, {what}");
    }
}

#[test]
fn fixup_is_bit_identical_through_windows() {
    let (Some(whole), Some(w)) = (gpu(), windowed()) else {
        return;
    };
    // The fixup adds its groups' members in the same order whatever the windows.
    let level = noise_cube(32, 5);
    for mode in [
        FixupMode::PullHermite,
        FixupMode::AverageLinear,
        FixupMode::PullLinear,
    ] {
        let fixup = Fixup {
            mode,
            width_texels: 4,
        };
        let run = |g: &Gpu| {
            let buffer = g
                .device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("test.level"),
                    contents: bytemuck::cast_slice(&level.texels),
                    usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
                });
            let windows = g.binding_limits().windows(32, 1);
            FixupPipelines::new(&g.device)
                .apply(&g.device, &g.queue, &buffer, &windows, &fixup)
                .unwrap();
            (
                windows.len(),
                read_level(&g.device, &g.queue, &buffer, 32).unwrap(),
            )
        };
        let (windows, a) = run(w);
        let (one, b) = run(whole);
        assert!(windows > 1 && one == 1);
        assert_eq!(a.texels, b.texels, "{mode:?}");
    }
}

#[test]
fn gathers_through_windows_match_whole_bindings() {
    let (Some(whole), Some(w)) = (gpu(), windowed()) else {
        return;
    };
    let base = smooth_cube_with_sun(32);
    let mut pyramid = Settings::cmft();
    pyramid.source = Some(SourcePolicy::Pyramid);
    let mut moments = pyramid.clone();
    moments.pyramid_moments = true;
    let mut disc = Settings::cubemapgen();
    disc.kernel = Kernel::Disc;
    let cases = [
        ("cmft exact", Settings::cmft()),
        ("cmft pyramid", pyramid),
        ("cmft pyramid moments", moments),
        ("ggx", Settings::ggx()),
        ("cubemapgen chain", Settings::cubemapgen()),
        ("cubemapgen disc", disc),
    ];
    for (what, s) in &cases {
        for schedule in EVERY_SCHEDULE {
            let options = GpuOptions {
                schedule,
                ..Default::default()
            };
            let a = bake(w, &base, s, &options);
            let b = bake(whole, &base, s, &options);
            assert_same(&format!("{what} {schedule:?}"), &a, &b, 2e-6);
        }
    }
}

#[test]
fn sub_texel_cones_fall_back_to_their_nearest_texel_in_any_window() {
    let (Some(whole), Some(w)) = (gpu(), windowed()) else {
        return;
    };
    // A 16² level gathered from the 32² base with a cone far below a texel: its texel
    // centres lie between the source's, so no centre is inside the cones, and the nearest
    // texel each falls back to may lie in any of the source's windows.
    let base = noise_cube(32, 11);
    let plan = Plan::new(32, &Settings::cmft()).unwrap();
    let mut lp = plan.exact_level(1);
    assert_eq!(lp.face_size, 16);
    lp.half_angle_rad = 1e-4;
    let texels: Vec<u32> = (0..6 * 16 * 16).collect();
    let probe = [Probe {
        level: &lp,
        texels: &texels,
    }];
    let options = GpuOptions::default();
    let a = w.probe(&base, &probe, &options).unwrap();
    let b = whole.probe(&base, &probe, &options).unwrap();
    assert_eq!(a, b);
    // And each is a texel of the base, unfiltered (to the rounding of rgb·Ω / Ω).
    let close =
        |v: &[f32; 3], t: &[f32; 4]| (0..3).all(|c| (v[c] - t[c]).abs() <= 1e-6 * t[c].abs());
    for (k, v) in a[0].iter().enumerate() {
        assert!(
            base.texels.iter().any(|t| close(v, t)),
            "texel {k}: {v:?} is not a base texel"
        );
    }
}

#[test]
fn probes_and_sh_through_windows_match_whole_bindings() {
    let (Some(whole), Some(w)) = (gpu(), windowed()) else {
        return;
    };
    let base = smooth_cube_with_sun(32);
    let plan = Plan::new(32, &Settings::cmft()).unwrap();
    let levels: Vec<_> = (1..plan.levels.len() as u32)
        .map(|m| plan.level_from(m, Source::Base))
        .collect();
    let lists: Vec<Vec<u32>> = levels
        .iter()
        .map(|lp| (0..6 * lp.face_size * lp.face_size).step_by(7).collect())
        .collect();
    let probes = probes_of(&levels, &lists);
    let options = GpuOptions::default();
    let a = w.probe(&base, &probes, &options).unwrap();
    let b = whole.probe(&base, &probes, &options).unwrap();
    for (k, (pa, pb)) in a.iter().zip(&b).enumerate() {
        for (va, vb) in pa.iter().zip(pb) {
            for c in 0..3 {
                let tol = 2e-6 * vb[c].abs().max(1e-3);
                assert!((va[c] - vb[c]).abs() <= tol, "probe {k}: {va:?} vs {vb:?}");
            }
        }
    }
    let sa = w.project_sh(&base, 2).unwrap();
    let sb = whole.project_sh(&base, 2).unwrap();
    let scale = sb.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    for (ca, cb) in sa.iter().zip(&sb) {
        for c in 0..3 {
            assert!((ca[c] - cb[c]).abs() <= 1e-6 * scale, "{sa:?} vs {sb:?}");
        }
    }
}

/// Reading the source from a texture copy (the shared device) and from the storage buffer (a
/// device told to, with whole bindings) are the same loads of the same f32s, summed in the same
/// order: the bakes agree bit for bit, on every schedule and with moments.
#[test]
fn texture_and_buffer_sources_give_the_same_bits() {
    let Some(textured) = gpu() else {
        return;
    };
    static BUFFERS: OnceLock<Gpu> = OnceLock::new();
    let buffers = BUFFERS.get_or_init(|| {
        let g = Gpu::new().expect("a second device on the adapter");
        g.read_sources_from_buffers(true);
        g
    });
    assert!(textured.texture_source_fits(32) && !buffers.texture_source_fits(32));
    let base = smooth_cube_with_sun(32);
    let mut moments = Settings::cmft();
    moments.source = Some(SourcePolicy::Pyramid);
    moments.pyramid_moments = true;
    let mut ggx_moments = Settings::ggx();
    ggx_moments.source = Some(SourcePolicy::Pyramid);
    ggx_moments.pyramid_moments = true;
    for (what, s) in [
        ("cmft exact", Settings::cmft()),
        ("cmft pyramid moments", moments),
        ("ggx pyramid moments", ggx_moments),
        ("cubemapgen chain", Settings::cubemapgen()),
    ] {
        for schedule in [
            None,
            Some(Schedule::PerTexel),
            Some(Schedule::Wide),
            Some(Schedule::WideQuad),
        ] {
            let options = GpuOptions {
                schedule,
                ..Default::default()
            };
            let a = bake(textured, &base, &s, &options);
            let b = bake(buffers, &base, &s, &options);
            assert!(
                a == b,
                "{what} {schedule:?}: texture and buffer sources differ"
            );
        }
    }
}
