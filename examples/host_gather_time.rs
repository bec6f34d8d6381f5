//! Times the host's two gathers of every level of the cmft job from the pyramid, by box
//! averages and by moments: the f64 reference (`reference::filter_level_with`) against the f32
//! one that makes the host levels (`reference::lanes`), with their taps inside the cone (the
//! f32 inside test may decide a texel centre within its rounding of the rim otherwise) and how
//! far apart their texels are:
//!
//! ```text
//! cargo run --release --example host_gather_time -- MAP.exr FACE_SIZE
//! ```
use std::time::Instant;

use cubefilter::geometry::pyramid::HostPyramid;
use cubefilter::io::{read_latlong_cube, LatLongConvention};
use cubefilter::plan::{Plan, Settings, SourcePolicy};
use cubefilter::reference::{self, lanes, Walk};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [map, size] = &args[..] else {
        panic!("usage: host_gather_time MAP FACE_SIZE");
    };
    let size: u32 = size.parse().expect("a face size");
    let base = read_latlong_cube(
        map.as_ref(),
        size,
        &Default::default(),
        LatLongConvention::Gltf,
    )
    .unwrap_or_else(|e| panic!("{map}: {e}"))
    .cube;
    println!(
        "| by | level | size | source | taps inside (f64, f32 − f64) | f64 ms | f32 ms | \
         f64 ÷ f32 | largest relative difference |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    for moments in [false, true] {
        let mut settings = Settings::cmft();
        settings.source = Some(SourcePolicy::Pyramid);
        settings.pyramid_moments = moments;
        let plan = Plan::new(size, &settings).expect("a plan");
        let mut host = HostPyramid::default();
        for lp in plan.levels.iter().map(|lp| lp.gathered()) {
            let (src, table, m) = reference::host_source(&base, &mut host, &lp);
            let start = Instant::now();
            let (f64s, want) =
                reference::filter_level_with(src, table, m.as_deref(), &lp, Walk::Regions);
            let f64_ms = start.elapsed().as_secs_f64() * 1e3;
            let start = Instant::now();
            let (f32s, got) = lanes::filter_level(src, table, m.as_deref(), &lp);
            let f32_ms = start.elapsed().as_secs_f64() * 1e3;
            let worst = f64s
                .texels
                .iter()
                .zip(&f32s.texels)
                .flat_map(|(a, b)| (0..3).map(move |c| (a[c] - b[c]).abs() / a[c].abs().max(1e-3)))
                .fold(0.0f32, f32::max);
            let by = if moments { "moments" } else { "box" };
            println!(
                "| {by} | {} | {}² | {}² | {:.3e}, {} | {f64_ms:.2} | {f32_ms:.2} | {:.1} | \
                 {worst:.1e} |",
                lp.level,
                lp.face_size,
                src.face_size,
                want.inside as f64,
                got.inside as i64 - want.inside as i64,
                f64_ms / f32_ms
            );
        }
    }
}
