//! GGX levels split into a core and a tail (`plan::split_tail`) against the cut cones they
//! replace: per split level of the ggx preset's first choice under `--max-error 0.01`, the
//! solid-angle-weighted relative L1 against the exact bake of the level as cut (one gather by
//! moments over a cone cut short of the schedule's), as split (both baked on the device), and
//! split with the ramp at other places (in f64 on the host, over a sample of the level's
//! texels: where the weight passes from the core to the tail, in the tail source's texels).
//! Each level is also baked alone, cut and split, three times each in turn, and timed (its
//! pipelines built first). A measurement, not a test.
//!
//! `cargo run --release --example split_tail -- [INPUT] [SIZE] [sun]` (defaults: the bundled
//! city.exr, 256; `sun` composites a 1° disc of 3e4 at 0.3, 0.8, −0.5 onto it).

use cubefilter::exec::Executor;
use cubefilter::geometry::cube;
use cubefilter::geometry::pyramid::{moments_final, HostPyramid};
use cubefilter::measure::metrics::level_metrics;
use cubefilter::plan::{
    ggx_k, truncated_cone, truncation_share, LevelPlan, Plan, Ramp, Settings, Source,
};
use cubefilter::CubeLevel;
use glam::DVec3;

/// A pyramid texel as a moments gather reads it.
struct Tap {
    centre: DVec3,
    at: DVec3,
    widen: f64,
    value: [f64; 3],
}

fn taps(host: &mut HostPyramid, base: &CubeLevel, k: u32, lp: &LevelPlan) -> Vec<Tap> {
    let (level, moments) = host.level_and_moments(base, k);
    let table = cube::texel_table(level.face_size);
    let widening = 4.0 * ggx_k(lp.cosine_power);
    table
        .iter()
        .zip(&level.texels)
        .zip(moments)
        .map(|((t, v), m)| {
            let [x, y, z, spread] = moments_final(*m);
            Tap {
                centre: t.direction,
                at: DVec3::new(x, y, z),
                widen: widening * spread,
                value: [0, 1, 2].map(|c| v[c] as f64 * t.solid_angle),
            }
        })
        .collect()
}

/// Σ value·w·share over the taps whose centre is inside the cone of `half_angle` round `axis`
/// (GGX widened as gather.wgsl's `kernel_weight`), over the lobe's integral.
fn gather(taps: &[Tap], axis: DVec3, lp: &LevelPlan, half_angle: f64, ramp: Ramp) -> [f64; 3] {
    let cos_max = half_angle.cos();
    let k = ggx_k(lp.cosine_power);
    let mut s = [0.0; 3];
    for t in taps.iter().filter(|t| t.centre.dot(axis) >= cos_max) {
        let c2 = (t.at - axis).length_squared();
        let q = 1.0 + c2 * k;
        let r = 1.0 / (q * q);
        let w = (1.0 - 0.5 * c2).max(0.0) * r * (1.0 + t.widen * (2.0 * c2 * k - 1.0) * r).max(0.0);
        let w = w * ramp.factor(c2);
        for (s, v) in s.iter_mut().zip(t.value) {
            *s += w * v;
        }
    }
    s.map(|v| v / lp.lobe_integral)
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
            "level {m} ({}², {:?}): cut at {:.1}°: {:.3e}, {:.0} taps a texel; split (tail \
             levels: {}, band from {:.1}° to {:.1}°): {:.3e}, {:.0} taps",
            lp.face_size,
            lp.source,
            cut.half_angle_rad.to_degrees(),
            level_metrics(&as_cut.levels[0], exact).rel_l1,
            cut.expected_taps,
            split.tail_levels,
            split.from_rad.to_degrees(),
            split.to_rad.to_degrees(),
            level_metrics(&as_split.levels[0], exact).rel_l1,
            lp.expected_taps,
        );
        let Source::Pyramid(p) = lp.source else {
            continue;
        };
        let fine = taps(&mut host, &base, p, lp);
        // The host's alternatives: one tail level, its band elsewhere.
        let coarse = taps(&mut host, &base, p + 1, lp);
        let table = cube::texel_table(lp.face_size);
        let stride = (table.len() / 6000).max(1);
        let texel = 2.0 / (size >> (p + 1)) as f64;
        for (from, to) in [(1.0, 2.0), (2.0, 3.0), (3.0, 4.5), (4.0, 6.0)] {
            let (from_rad, to_rad) = (from * texel, to * texel);
            let core = Ramp {
                rise: None,
                fall: Some([from_rad, to_rad]),
            };
            let tail = Ramp {
                rise: Some([from_rad, to_rad]),
                fall: None,
            };
            let (mut num, mut den) = (0.0, 0.0);
            for (i, t) in table.iter().enumerate().step_by(stride) {
                let a = gather(&fine, t.direction, lp, to_rad, core);
                let b = gather(&coarse, t.direction, lp, lp.half_angle_rad, tail);
                for c in 0..3 {
                    let e = exact.texels[i][c] as f64;
                    num += t.solid_angle * (a[c] + b[c] - e).abs();
                    den += t.solid_angle * e.abs();
                }
            }
            println!(
                "  one tail level, ramp from {from} to {to} of its texels ({:.1}° to {:.1}°): {:.3e} \
                 (every {stride}th texel)",
                from_rad.to_degrees(),
                to_rad.to_degrees(),
                num / den
            );
        }
    }
    Ok(())
}
