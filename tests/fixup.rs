//! The edge seam fixup, the warp and stretch remappings, and the seam metric: the adjacency
//! derived from the face table, seams closed on both executors, GPU against the CPU reference,
//! invariants, and a real HDRI whose low levels lose their seams.

mod common;

use glam::DVec3;
use wgpu::util::DeviceExt;

use cubefilter::geometry::cube::{
    self, output_direction, remapped_coordinate, DIRECTION_STRETCH, DIRECTION_WARP, FACES,
};
use cubefilter::geometry::cubemap::average_faces;
use cubefilter::geometry::edges::{cube_corners, cube_edges, CubeEdge, FaceEdge, FaceSide};
use cubefilter::gpu::fixup::FixupPipelines;
use cubefilter::gpu::readback::read_level;
use cubefilter::gpu::{Gpu, GpuOptions};
use cubefilter::measure::seam;
use cubefilter::plan::{Fixup, FixupMode, Kernel, Plan, Schedule, Settings};
use cubefilter::reference::{self, fixup, Walk};
use cubefilter::{CubeLevel, Cubemap};

use common::*;

const SIZES: [u32; 6] = [1, 2, 3, 4, 8, 31];
const EDGE_MODES: [FixupMode; 4] = [
    FixupMode::PullLinear,
    FixupMode::PullHermite,
    FixupMode::AverageLinear,
    FixupMode::AverageHermite,
];
const WIDTHS: [u32; 4] = [1, 2, 3, 16];

/// The largest relative difference between texels that must be equal after a fixup: every
/// pair facing each other across an edge, every corner triple, and all six texels of a 1×1.
fn worst_seam(level: &CubeLevel) -> f64 {
    let n = level.face_size;
    let t = &level.texels;
    let rel = |a: usize, b: usize| {
        (0..4)
            .map(|c| {
                let (x, y) = (t[a][c] as f64, t[b][c] as f64);
                (x - y).abs() / x.abs().max(y.abs()).max(1e-30)
            })
            .fold(0.0, f64::max)
    };
    let mut worst = 0.0f64;
    for e in cube_edges() {
        for i in 0..n {
            let [a, b] = e.texel_pair(i, 0, n);
            worst = worst.max(rel(a, b));
        }
    }
    for c in cube_corners() {
        let [a, b, d] = c.map(|t| t.index(n));
        worst = worst.max(rel(a, b)).max(rel(a, d));
    }
    if n == 1 {
        for f in 1..FACES {
            worst = worst.max(rel(0, f));
        }
    }
    worst
}

fn is_border(n: u32, x: u32, y: u32) -> bool {
    x == 0 || y == 0 || x == n - 1 || y == n - 1
}

/// Runs the GPU fixup pass on `level` directly.
fn gpu_fixup(gpu: &Gpu, pipelines: &FixupPipelines, level: &CubeLevel, f: &Fixup) -> CubeLevel {
    let buffer = gpu
        .device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("test.fixup.level"),
            contents: bytemuck::cast_slice(&level.texels),
            usage: wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::COPY_SRC
                | wgpu::BufferUsages::COPY_DST,
        });
    pipelines
        .apply(
            &gpu.device,
            &gpu.queue,
            &buffer,
            &gpu.binding_limits().windows(level.face_size, 1),
            f,
        )
        .unwrap();
    read_level(&gpu.device, &gpu.queue, &buffer, level.face_size).unwrap()
}

#[test]
fn adjacency_is_derived_and_matches_direction_to_face() {
    let edges = cube_edges();
    assert_eq!(edges.len(), 12);
    // Every face side is on exactly one edge, and an edge joins two different faces.
    for face in 0..FACES {
        for side in FaceSide::ALL {
            let me = FaceEdge { face, side };
            let on = edges.iter().filter(|e| e.sides.contains(&me)).count();
            assert_eq!(on, 1, "{me:?} is on {on} edges");
        }
    }
    for e in &edges {
        assert_ne!(e.sides[0].face, e.sides[1].face, "{e:?}");
        assert_ne!(
            e.sides[0].face / 2,
            e.sides[1].face / 2,
            "{e:?} joins opposite faces"
        );
    }
    // The walking order, checked independently of how it was derived: a point just past a
    // border texel's outer boundary must fall, by direction_to_face, into its partner.
    for n in [1u32, 2, 3, 4, 5, 8, 31] {
        for e in &edges {
            for t in 0..n {
                let pair = e.texel_pair(t, 0, n);
                for (me, other) in [(0, 1), (1, 0)] {
                    let side = e.sides[me];
                    let (x, y) = side
                        .side
                        .texel(if me == 0 { t } else { pos(e, t, n) }, 0, n);
                    let (a, b) = (cube::texel_center(x, n), cube::texel_center(y, n));
                    let out = 1.0 + 1e-6;
                    let (a, b) = match side.side {
                        FaceSide::Top => (a, -out),
                        FaceSide::Bottom => (a, out),
                        FaceSide::Left => (-out, b),
                        FaceSide::Right => (out, b),
                    };
                    let (f2, a2, b2) = cube::direction_to_face(cube::face_point(side.face, a, b));
                    let texel = |c: f64| (((c + 1.0) * 0.5 * n as f64).floor() as u32).min(n - 1);
                    let landed =
                        (f2 * n as usize + texel(b2) as usize) * n as usize + texel(a2) as usize;
                    assert_eq!(
                        landed, pair[other],
                        "n={n} {e:?} t={t}: past side {me} lands on texel {landed}, partner {}",
                        pair[other]
                    );
                }
            }
        }
    }
    // Corners: 8 cube corners of three texels on three faces, covering the 24 face corners, the
    // three texel centres equally far from the corner.
    let corners = cube_corners();
    assert_eq!(corners.len(), 8);
    let mut seen = std::collections::HashSet::new();
    for c in &corners {
        let faces: std::collections::HashSet<_> = c.iter().map(|t| t.face).collect();
        assert_eq!(faces.len(), 3, "{c:?}");
        for n in [2u32, 5] {
            let dirs = c.map(|t| {
                let i = t.index(n);
                let n2 = (n * n) as usize;
                cube::texel_direction(i / n2, (i % n2) as u32 % n, (i % n2) as u32 / n, n)
            });
            let corner = cube::unit(dirs.iter().copied().sum::<DVec3>());
            let angles = dirs.map(|d| d.dot(corner));
            assert!(
                (angles[0] - angles[1]).abs() < 1e-12 && (angles[0] - angles[2]).abs() < 1e-12,
                "{c:?}: {angles:?}"
            );
        }
        for t in c {
            assert!(seen.insert(*t), "{t:?} in two corners");
        }
    }
    assert_eq!(seen.len(), 24);
}

/// Position on the second side of `e` facing position `t` of the first.
fn pos(e: &CubeEdge, t: u32, n: u32) -> u32 {
    if e.reversed {
        n - 1 - t
    } else {
        t
    }
}

#[test]
fn fixup_closes_every_seam_cpu() {
    for n in SIZES {
        let base = noise_cube(n, 3 + n as u64);
        for mode in EDGE_MODES {
            for width in WIDTHS {
                let mut level = base.clone();
                fixup::apply(
                    &mut level,
                    &Fixup {
                        mode,
                        width_texels: width,
                    },
                );
                // The CPU computes each group's mean once in f64: members are bit-identical.
                assert_eq!(worst_seam(&level), 0.0, "n={n} {mode:?} width {width}");
                assert_eq!(seam::seam_stats(&level).max_relative, 0.0);
                assert!(seam::seam_stats(&base).max_relative > 0.0);
            }
        }
    }
}

#[test]
fn fixup_of_a_1x1_level_is_the_mean_of_six() {
    let base = noise_cube(1, 9);
    let mut fixed = base.clone();
    fixup::apply(
        &mut fixed,
        &Fixup {
            mode: FixupMode::PullHermite,
            width_texels: 1,
        },
    );
    let mut averaged = base.clone();
    average_faces(&mut averaged);
    assert_eq!(fixed, averaged);
}

#[test]
fn fixup_gpu_matches_cpu_and_closes_every_seam() {
    let Some(gpu) = gpu() else { return };
    let pipelines = FixupPipelines::new(&gpu.device);
    for n in SIZES {
        let base = noise_cube(n, 17 + n as u64);
        for mode in EDGE_MODES {
            for width in WIDTHS {
                let f = Fixup {
                    mode,
                    width_texels: width,
                };
                let g = gpu_fixup(gpu, &pipelines, &base, &f);
                let mut c = base.clone();
                fixup::apply(&mut c, &f);
                let what = format!("n={n} {mode:?} width {width}");
                let seam = worst_seam(&g);
                assert!(seam <= 1e-6, "{what}: GPU seam left {seam:.2e}");
                let cmp = compare_level(&g, &c, 1e-6, 1e-6);
                assert_eq!(cmp.failures, 0, "{}", cmp.describe(&what));
            }
        }
    }
}

#[test]
fn gpu_bake_with_fixup_matches_cpu_reference() {
    // The pass inside the bake: every level fixed up before it becomes the next one's source.
    let Some(gpu) = gpu() else { return };
    for (mode, width) in [
        (FixupMode::PullLinear, 3),
        (FixupMode::AverageHermite, 4),
        (FixupMode::Warp, 1),
        (FixupMode::Stretch, 1),
    ] {
        for n in [31u32, 32] {
            let mut s = Settings::cubemapgen();
            s.kernel = Kernel::Cone;
            s.schedule = Schedule::CubeMapGen {
                base_angle_deg: 8.0,
                mip_angle_deg: 10.0,
                mip_scale: 2.0,
            };
            s.fixup = Fixup {
                mode,
                width_texels: width,
            };
            let base = smooth_cube_with_sun(n);
            let plan = Plan::new(n, &s).unwrap();
            let (g, gr) = gpu
                .bake(&base, &plan, &GpuOptions::default(), &mut |_| {})
                .unwrap();
            let (c, cr) = reference::bake(&base, &plan, Walk::Regions, &mut |_| {});
            assert_cubes_close(
                &format!("fixup-gpu-vs-cpu-{mode:?}-{n}"),
                &g,
                &c,
                1e-4,
                1e-4,
                0.0,
                2e-5,
            );
            for (a, b) in gr.iter().zip(&cr) {
                assert_eq!(a.seam_before.is_some(), mode.is_edge_pass());
                assert_eq!(b.seam_before.is_some(), mode.is_edge_pass());
                let (sa, sb) = (a.seam_after.unwrap(), b.seam_after.unwrap());
                if mode.is_edge_pass() {
                    assert!(sa.max_relative < 1e-5, "{mode:?} level {}: {sa:?}", a.level);
                    assert_eq!(sb.max_relative, 0.0);
                }
            }
        }
    }
}

#[test]
fn constant_environment_is_unchanged_by_every_mode() {
    let value = [0.25f32, 3.0, 1234.5, 1.0];
    let gpu = gpu();
    let pipelines = gpu.map(|g| FixupPipelines::new(&g.device));
    for n in SIZES {
        let base = CubeLevel::filled(n, value);
        for mode in EDGE_MODES {
            for width in WIDTHS {
                let f = Fixup {
                    mode,
                    width_texels: width,
                };
                let mut c = base.clone();
                fixup::apply(&mut c, &f);
                assert_eq!(c, base, "cpu n={n} {mode:?} width {width}");
                if let (Some(g), Some(p)) = (gpu, &pipelines) {
                    let out = gpu_fixup(g, p, &base, &f);
                    let cmp = compare_level(&out, &base, 1e-6, 0.0);
                    assert_eq!(
                        cmp.failures,
                        0,
                        "{}",
                        cmp.describe(&format!("gpu n={n} {mode:?}"))
                    );
                }
            }
        }
    }
    // Through whole bakes, the direction remappings included.
    for mode in [
        FixupMode::Warp,
        FixupMode::Stretch,
        FixupMode::PullHermite,
        FixupMode::AverageLinear,
    ] {
        for n in [1u32, 3, 8] {
            let mut s = Settings::cubemapgen();
            s.fixup = Fixup {
                mode,
                width_texels: 2,
            };
            let plan = Plan::new(n, &s).unwrap();
            let base = CubeLevel::filled(n, value);
            let mut bakes: Vec<(&str, Cubemap)> = vec![(
                "cpu",
                reference::bake(&base, &plan, Walk::Regions, &mut |_| {}).0,
            )];
            if let Some(g) = gpu {
                bakes.push((
                    "gpu",
                    g.bake(&base, &plan, &GpuOptions::default(), &mut |_| {})
                        .unwrap()
                        .0,
                ));
            }
            for (who, cube) in bakes {
                for (k, level) in cube.levels.iter().enumerate() {
                    for t in &level.texels {
                        for ch in 0..3 {
                            let err = (t[ch] - value[ch]).abs() / value[ch];
                            assert!(err < 2e-5, "{who} {mode:?} n={n} level {k}: {t:?}");
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn width_one_changes_only_border_texels() {
    let gpu = gpu();
    let pipelines = gpu.map(|g| FixupPipelines::new(&g.device));
    for n in [3u32, 4, 8, 31] {
        let base = noise_cube(n, 40 + n as u64);
        for mode in EDGE_MODES {
            let f = Fixup {
                mode,
                width_texels: 1,
            };
            let mut outs = vec![("cpu", {
                let mut c = base.clone();
                fixup::apply(&mut c, &f);
                c
            })];
            if let (Some(g), Some(p)) = (gpu, &pipelines) {
                outs.push(("gpu", gpu_fixup(g, p, &base, &f)));
            }
            for (who, out) in &outs {
                let mut border_changed = 0;
                for face in 0..FACES {
                    for y in 0..n {
                        for x in 0..n {
                            let (a, b) = (out.get(face, x, y), base.get(face, x, y));
                            if is_border(n, x, y) {
                                border_changed += (a != b) as u32;
                            } else {
                                assert_eq!(
                                    a, b,
                                    "{who} n={n} {mode:?}: inner texel {face} {x} {y} changed"
                                );
                            }
                        }
                    }
                }
                assert!(border_changed > 0, "{who} n={n} {mode:?}: nothing changed");
            }
            // And a wider band does reach inside (N ≥ 4, so that d = min(2, N/2) = 2).
            if n >= 4 {
                let mut c = base.clone();
                fixup::apply(
                    &mut c,
                    &Fixup {
                        mode,
                        width_texels: 2,
                    },
                );
                assert_ne!(c.get(0, n / 2, 1), base.get(0, n / 2, 1), "n={n} {mode:?}");
                if n >= 6 {
                    assert_eq!(c.get(0, n / 2, 2), base.get(0, n / 2, 2), "n={n} {mode:?}");
                }
            }
        }
    }
}

#[test]
fn pull_shifts_the_band_by_the_edge_change_and_average_blends_toward_it() {
    // Hand-computed on one texel: width 3 gives d = 3, so the texel one in gets f = 2/3.
    let n = 8;
    let base = noise_cube(n, 77);
    let e = cube_edges()[0];
    let t = 3;
    let [i0, i1] = e.texel_pair(t, 0, n);
    let [j0, _] = e.texel_pair(t, 1, n);
    let mean = |c: usize| (base.texels[i0][c] as f64 + base.texels[i1][c] as f64) / 2.0;
    for (mode, w) in [
        (FixupMode::PullLinear, 2.0 / 3.0),
        (FixupMode::PullHermite, 20.0 / 27.0),
        (FixupMode::AverageLinear, 2.0 / 3.0),
        (FixupMode::AverageHermite, 20.0 / 27.0),
    ] {
        let mut c = base.clone();
        fixup::apply(
            &mut c,
            &Fixup {
                mode,
                width_texels: 3,
            },
        );
        for ch in 0..3 {
            let inner = base.texels[j0][ch] as f64;
            let want = if matches!(mode, FixupMode::PullLinear | FixupMode::PullHermite) {
                // A pull that would undershoot zero is clamped there (HDR: no negative radiance).
                (inner + w * (mean(ch) - base.texels[i0][ch] as f64)).max(0.0)
            } else {
                inner + w * (mean(ch) - inner)
            };
            let got = c.texels[j0][ch] as f64;
            assert!(
                (got - want).abs() <= 1e-6 * want.abs() + 1e-30,
                "{mode:?}: {got} vs {want}"
            );
        }
    }
}

#[test]
fn stretch_gives_the_texels_across_an_edge_the_same_direction() {
    for n in [2u32, 3, 4, 8, 31] {
        for e in cube_edges() {
            for t in 0..n {
                let [a, b] = e.texel_pair(t, 0, n);
                let da = direction_of(a, n, DIRECTION_STRETCH);
                let db = direction_of(b, n, DIRECTION_STRETCH);
                assert!(
                    cube::chord2(da, db) < 1e-28,
                    "n={n} {e:?} t={t}: {da:?} vs {db:?}"
                );
            }
        }
        for c in cube_corners() {
            let d = c.map(|t| direction_of(t.index(n), n, DIRECTION_STRETCH));
            assert!(cube::chord2(d[0], d[1]) < 1e-28 && cube::chord2(d[0], d[2]) < 1e-28);
        }
        assert_eq!(remapped_coordinate(0, n, DIRECTION_STRETCH), -1.0);
        assert_eq!(remapped_coordinate(n - 1, n, DIRECTION_STRETCH), 1.0);
    }
    // A 1×1 face keeps its centre under both remappings.
    for mode in [DIRECTION_STRETCH, DIRECTION_WARP] {
        for face in 0..FACES {
            assert_eq!(
                output_direction(face, 0, 0, 1, mode),
                cube::texel_direction(face, 0, 0, 1)
            );
        }
    }
    // Mode 0 is exactly the texel centre.
    for face in 0..FACES {
        assert_eq!(
            output_direction(face, 2, 5, 7, 0),
            cube::texel_direction(face, 2, 5, 7)
        );
    }
}

#[test]
fn warp_lands_edge_texels_on_the_face_boundary() {
    for n in [2u32, 3, 4, 8, 31, 256] {
        let s = |i| remapped_coordinate(i, n, DIRECTION_WARP);
        assert!((s(0) + 1.0).abs() < 1e-12, "n={n}: {}", s(0));
        assert!((s(n - 1) - 1.0).abs() < 1e-12, "n={n}: {}", s(n - 1));
        // Monotonic, odd, and close to the standard centre in the middle of the face.
        for i in 0..n {
            let c = cube::texel_center(i, n);
            assert!((s(i) + s(n - 1 - i)).abs() < 1e-12);
            if i + 1 < n {
                assert!(s(i + 1) > s(i));
            }
            let a = (n * n) as f64 / ((n - 1) as f64).powi(3);
            assert!((s(i) - c - a * c * c * c).abs() < 1e-12);
        }
        // So the texels across an edge are filtered for (nearly) one direction.
        for e in cube_edges() {
            for t in 0..n {
                let [a, b] = e.texel_pair(t, 0, n);
                let c2 = cube::chord2(
                    direction_of(a, n, DIRECTION_WARP),
                    direction_of(b, n, DIRECTION_WARP),
                );
                assert!(c2 < 1e-24, "n={n} {e:?} t={t}: chord² {c2:e}");
            }
        }
    }
}

#[test]
fn run_time_lookups_fetch_the_texel_filtered_for_the_direction() {
    // A shader's lookup direction, remapped as README says, must reach a texel that was
    // filtered for that direction (at every texel's own direction, borders included).
    for (mode, lookup) in [
        (
            DIRECTION_STRETCH,
            seam::stretch_lookup as fn(DVec3, u32) -> DVec3,
        ),
        (DIRECTION_WARP, seam::warp_lookup),
    ] {
        for n in [1u32, 2, 3, 4, 8, 64, 1024] {
            for face in 0..FACES {
                for (x, y) in [
                    (0, 0),
                    (n - 1, 0),
                    (n / 2, n / 3),
                    (n - 1, n - 1),
                    (0, n / 2),
                ] {
                    let d = output_direction(face, x, y, n, mode);
                    let (f2, a, b) = cube::direction_to_face(lookup(d, n));
                    // The sampler reads the texel whose centre it hits.
                    let i = ((a + 1.0) * 0.5 * n as f64 - 0.5).round() as u32;
                    let j = ((b + 1.0) * 0.5 * n as f64 - 0.5).round() as u32;
                    assert!(
                        (a - cube::texel_center(i, n)).abs() < 1e-9,
                        "mode {mode} n={n}: a {a}"
                    );
                    assert!(
                        (b - cube::texel_center(j, n)).abs() < 1e-9,
                        "mode {mode} n={n}: b {b}"
                    );
                    let hit = output_direction(f2, i, j, n, mode);
                    assert!(
                        cube::chord2(hit, d) < 1e-20,
                        "mode {mode} n={n} face {face} ({x}, {y}): lookup reads a texel filtered for {hit:?}, not {d:?}"
                    );
                }
            }
        }
    }
    assert_eq!(seam::stretch_scale(128 >> 5), 1.0 - 32.0 / 128.0);
}

fn direction_of(index: usize, n: u32, mode: u32) -> DVec3 {
    let n2 = (n * n) as usize;
    let (face, rem) = (index / n2, (index % n2) as u32);
    output_direction(face, rem % n, rem / n, n, mode)
}

/// The bundled HDRI at its own 128², baked with CubeMapGen's chain and its default fixup
/// (pull-hermite, width 1). (At 64² the chain's 2×2 cones are so narrow that each 2×2 texel
/// copies a corner texel of the fixed-up 4×4 level: that level has no seam before its fixup.)
fn real_hdri_plan() -> (CubeLevel, Plan) {
    let (base, _) = load_cube(&default_input(), None);
    let plan = Plan::new(base.face_size, &Settings::cubemapgen()).unwrap();
    (base, plan)
}

fn check_seams_fall_to_zero(
    who: &str,
    reports: &[cubefilter::report::LevelReport],
    tolerance: f64,
) {
    for r in reports.iter().filter(|r| r.face_size <= 4) {
        let (before, after) = (r.seam_before.unwrap(), r.seam_after.unwrap());
        println!(
            "{who} level {} ({}²): seam max {:.4} mean {:.4} → max {:.2e} mean {:.2e}",
            r.level,
            r.face_size,
            before.max_relative,
            before.mean_relative,
            after.max_relative,
            after.mean_relative
        );
        assert!(
            before.max_relative > 0.01,
            "{who} level {}: {before:?}",
            r.level
        );
        assert!(
            after.max_relative <= tolerance,
            "{who} level {}: {after:?}",
            r.level
        );
    }
    let json = serde_json::to_value(&reports[reports.len() - 2]).unwrap();
    assert!(json["seam_before"]["max_relative"].is_number(), "{json}");
    assert!(json["seam_after"]["mean_relative"].is_number(), "{json}");
}

#[test]
fn seam_metric_falls_to_zero_with_fixup_on_a_real_hdri_cpu() {
    let (base, plan) = real_hdri_plan();
    let (_, reports) = reference::bake(&base, &plan, Walk::Regions, &mut |_| {});
    check_seams_fall_to_zero("cpu", &reports, 0.0);
}

#[test]
fn seam_metric_falls_to_zero_with_fixup_on_a_real_hdri_gpu() {
    let Some(gpu) = gpu() else { return };
    let (base, plan) = real_hdri_plan();
    let (_, reports) = gpu
        .bake(&base, &plan, &GpuOptions::default(), &mut |_| {})
        .unwrap();
    check_seams_fall_to_zero("gpu", &reports, 1e-6);
}

#[test]
fn pull_never_makes_radiance_negative() {
    // Noise over six decades: pulls next to bright edge texels undershoot without the clamp.
    let n = 16;
    let base = noise_cube(n, 9);
    for mode in [FixupMode::PullLinear, FixupMode::PullHermite] {
        let mut c = base.clone();
        fixup::apply(
            &mut c,
            &Fixup {
                mode,
                width_texels: 8,
            },
        );
        assert!(
            c.texels
                .iter()
                .all(|t| t[0] >= 0.0 && t[1] >= 0.0 && t[2] >= 0.0),
            "{mode:?} on the CPU"
        );
        if let Some(gpu) = gpu() {
            let buffer = gpu
                .device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("test.level"),
                    contents: bytemuck::cast_slice(&base.texels),
                    usage: wgpu::BufferUsages::STORAGE
                        | wgpu::BufferUsages::COPY_SRC
                        | wgpu::BufferUsages::COPY_DST,
                });
            let fixups = FixupPipelines::new(&gpu.device);
            fixups
                .apply(
                    &gpu.device,
                    &gpu.queue,
                    &buffer,
                    &gpu.binding_limits().windows(n, 1),
                    &Fixup {
                        mode,
                        width_texels: 8,
                    },
                )
                .unwrap();
            let g = read_level(&gpu.device, &gpu.queue, &buffer, n).unwrap();
            assert!(
                g.texels
                    .iter()
                    .all(|t| t[0] >= 0.0 && t[1] >= 0.0 && t[2] >= 0.0),
                "{mode:?} on the GPU"
            );
        }
    }
}
