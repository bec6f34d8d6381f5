//! GGX levels split into a core and a tail (`plan::split_tail`) against the cut cones they
//! replace: per split level of the ggx preset's first choice under `--max-error 0.01`, the
//! solid-angle-weighted relative L1 against the exact bake of the level as cut (one gather by
//! moments over a cone cut short of the schedule's), as split (both baked on the device), and
//! split with the tail at the level's size and the ramp at other places (the f64 reference's
//! gathers on the host, over a sample of the level's texels: where the weight passes from the
//! core to the tail, in the tail source's texels).
//! Each level is also baked alone, cut and split, three times each in turn, and timed (its
//! pipelines built first). A measurement, not a test.
//!
//! `cargo run --release --example split_tail -- [INPUT] [SIZE] [sun]` (defaults: the bundled
//! city.exr, 256; `sun` composites a 1° disc of 3e4 at 0.3, 0.8, −0.5 onto it).

use cubefilter::exec::Executor;
use cubefilter::geometry::cube;
use cubefilter::geometry::pyramid::HostPyramid;
use cubefilter::geometry::region::region_cone;
use cubefilter::measure::metrics::level_metrics;
use cubefilter::plan::{
    truncated_cone, truncation_share, LevelPlan, Plan, Settings, Source, Split,
};
use cubefilter::reference::gather::gather;
use cubefilter::reference::{Falloff, Moments, Walk};
use cubefilter::CubeLevel;

/// The f64 reference's gather `g` (by moments from a pyramid level of `base`) at every
/// `stride`-th texel of its level: the split's sums, each divided by the whole lobe's integral.
fn sampled(
    host: &mut HostPyramid,
    base: &CubeLevel,
    g: &LevelPlan,
    stride: usize,
) -> Vec<[f64; 4]> {
    let Source::Pyramid(k) = g.source else {
        panic!("a split's gathers read the pyramid")
    };
    let (src, moments) = host.level_and_moments(base, k);
    let table = cube::texel_table(g.source_size);
    let (falloff, cone) = (
        Falloff::new(g),
        region_cone(g.half_angle_rad, g.source_size),
    );
    let moments = Moments {
        texels: moments,
        lobe_integral: g.lobe_integral,
    };
    cube::texel_table(g.face_size)
        .iter()
        .step_by(stride)
        .map(|t| {
            let axis = t.direction;
            let sa = g.solid_angle_weighting;
            gather(
                src,
                &table,
                &falloff,
                &cone,
                sa,
                Some(moments),
                axis,
                Walk::Regions,
            )
            .0
        })
        .collect()
}

#[path = "shared/scene_args.rs"]
mod scene_args;
use scene_args::scene_from_args;

fn main() -> cubefilter::Result<()> {
    let (input, size, base, gpu) = scene_from_args()?;
    let mut settings = Settings::ggx();
    let exact_plan = Plan::new(size, &settings.exact())?;
    settings.max_error = Some(0.01);
    let plan = Plan::first_choice(size, &settings)?;
    let share = truncation_share(plan.settings.kernel) * 0.01;
    let (exact, _) = gpu.bake(&base, &exact_plan, &mut |_| {})?;
    let mut host = HostPyramid::default();
    println!("{input} at {size}², ggx --max-error 0.01 on {}", gpu.name());
    for lp in plan.levels.iter().filter(|l| l.split.is_some()) {
        let m = lp.level as usize;
        let split = lp.split.expect("filtered");
        let cut = truncated_cone(plan.level_with_moments(lp.level, lp.source, true), share);
        let alone = |l: &LevelPlan| Plan {
            levels: vec![l.clone()],
            ..plan.clone()
        };
        let (as_cut, _) = gpu.bake(&base, &alone(&cut), &mut |_| {})?;
        let (as_split, _) = gpu.bake(&base, &alone(lp), &mut |_| {})?;
        for _ in 0..3 {
            let t = std::time::Instant::now();
            gpu.bake(&base, &alone(&cut), &mut |_| {})?;
            let c = t.elapsed().as_secs_f64() * 1e3;
            let t = std::time::Instant::now();
            gpu.bake(&base, &alone(lp), &mut |_| {})?;
            println!(
                "  timed: cut {c:.1} ms, split {:.1} ms",
                t.elapsed().as_secs_f64() * 1e3
            );
        }
        let exact = &exact.levels[m];
        println!(
            "level {m} ({}², {:?}): cut at {:.1}°: {:.3e}, {:.0} taps a texel; split (band from \
             {:.1}° to {:.1}°, tail halved: {}): {:.3e}, {:.0} taps",
            lp.face_size,
            lp.source,
            cut.half_angle_rad.to_degrees(),
            level_metrics(&as_cut.levels[0], exact).rel_l1,
            cut.expected_taps,
            split.from_rad.to_degrees(),
            split.to_rad.to_degrees(),
            split.tail_halved,
            level_metrics(&as_split.levels[0], exact).rel_l1,
            lp.expected_taps,
        );
        // The host's alternatives: the tail at the level's size, its band elsewhere.
        let Source::Pyramid(p) = lp.source else {
            continue;
        };
        let table = cube::texel_table(lp.face_size);
        let stride = (table.len() / 6000).max(1);
        let texel = 2.0 / (size >> (p + 1)) as f64;
        for (from, to) in [(1.0, 2.0), (2.0, 3.0), (3.0, 4.5), (4.0, 6.0)] {
            let (from_rad, to_rad) = (from * texel, to * texel);
            let alternative = LevelPlan {
                split: Some(Split {
                    from_rad,
                    to_rad,
                    tail_halved: false,
                }),
                ..lp.clone()
            };
            let tail = alternative.tail_gathered().expect("split");
            let core = sampled(&mut host, &base, &alternative.gathered(), stride);
            let tail = sampled(&mut host, &base, &tail, stride);
            let (mut num, mut den) = (0.0, 0.0);
            let texels = table.iter().enumerate().step_by(stride);
            for (((i, t), a), b) in texels.zip(&core).zip(&tail) {
                for c in 0..3 {
                    let e = exact.texels[i][c] as f64;
                    num += t.solid_angle * (a[c] + b[c] - e).abs();
                    den += t.solid_angle * e.abs();
                }
            }
            println!(
                "  the tail at the level's size, ramp from {from} to {to} of its texels ({:.1}° to \
                 {:.1}°): {:.3e} (every {stride}th texel)",
                from_rad.to_degrees(),
                to_rad.to_degrees(),
                num / den
            );
        }
    }
    Ok(())
}
