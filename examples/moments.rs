//! Experiment (not shipped): a moment-preserving pyramid. Each pyramid texel keeps its energy
//! centroid and spread; the gather places its energy at the centroid with a kernel widened by
//! the spread, normalised by the kernel's integral.
use cubefilter::cube::{self, FACES};
use cubefilter::plan::{Plan, Settings, Source, SourcePolicy};
use cubefilter::reference::{self, Walk};
use cubefilter::tradeoff::level_metrics;
use cubefilter::CubeLevel;

struct Box_ {
    e: [f64; 3],
    omega: f64,
    c: [f64; 3],  // energy centroid (unit)
    v: f64,       // per-axis variance of energy about it
    cg: [f64; 3], // geometric centroid
    vg: f64,
}

fn boxes(base: &CubeLevel, p: u32) -> Vec<Box_> {
    let nb = base.face_size;
    let n = nb >> p;
    let s = 1u32 << p;
    let mut out = Vec::new();
    for face in 0..FACES {
        for y in 0..n {
            for x in 0..n {
                let (mut e, mut om, mut m, mut l, mut mg) =
                    ([0.0; 3], 0.0, [0.0; 3], 0.0, [0.0; 3]);
                for yy in 0..s {
                    for xx in 0..s {
                        let (bx, by) = (x * s + xx, y * s + yy);
                        let w = cube::texel_solid_angle(bx, by, nb);
                        let d = cube::texel_direction(face, bx, by, nb);
                        let v = base.get(face, bx, by);
                        let lum = (v[0] + v[1] + v[2]) as f64 / 3.0;
                        for c in 0..3 {
                            e[c] += w * v[c] as f64;
                            m[c] += w * lum * d[c];
                            mg[c] += w * d[c];
                        }
                        om += w;
                        l += w * lum;
                    }
                }
                let len = cube::dot(m, m).sqrt();
                let leng = cube::dot(mg, mg).sqrt();
                let (c, v) = if l > 0.0 && len > 0.0 {
                    (cube::normalize(m), (1.0 - len / l).max(0.0))
                } else {
                    (cube::normalize(mg), (1.0 - leng / om).max(0.0))
                };
                out.push(Box_ {
                    e,
                    omega: om,
                    c,
                    v,
                    cg: cube::normalize(mg),
                    vg: (1.0 - leng / om).max(0.0),
                });
            }
        }
    }
    out
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = &args[1];
    let size: u32 = args.get(2).map_or(128, |s| s.parse().unwrap());
    let k: f64 = args.get(3).map_or(0.7, |s| s.parse().unwrap());
    let (base, _) =
        cubefilter::bake::load_input(path.as_ref(), Some(size), &Default::default()).unwrap();
    let mut exact_s = Settings::cmft();
    exact_s.source = Some(SourcePolicy::Exact);
    let exact_plan = Plan::new(size, &exact_s).unwrap();
    let exact = reference::bake(&base, &exact_plan, Walk::Regions, &mut |_| {}).0;
    let mut ps = Settings::cmft();
    ps.source = Some(SourcePolicy::Pyramid);
    ps.min_kernel_texels = k;
    let pplan = Plan::new(size, &ps).unwrap();
    let pyr = reference::bake(&base, &pplan, Walk::Regions, &mut |_| {}).0;
    for (lp, xp) in pplan.levels.iter().zip(&exact_plan.levels) {
        let Source::Pyramid(p) = lp.source else {
            continue;
        };
        let bx = boxes(&base, p);
        let n = xp.cosine_power;
        let cos_max = xp.half_angle_rad.cos();
        let d_analytic = 2.0 * std::f64::consts::PI * (1.0 - cos_max.powf(n + 1.0)) / (n + 1.0);
        let out_n = lp.face_size;
        let threads = 2;
        let mut v1 = CubeLevel::from_fn(out_n, |_, _, _| [0.0; 4]);
        let mut v2 = v1.clone();
        let texels: Vec<(usize, u32, u32)> = (0..FACES)
            .flat_map(|f| (0..out_n).flat_map(move |y| (0..out_n).map(move |x| (f, x, y))))
            .collect();
        let results: Vec<Vec<([f32; 4], [f32; 4])>> = std::thread::scope(|sc| {
            let hs: Vec<_> = texels
                .chunks(texels.len().div_ceil(threads))
                .map(|chunk| {
                    let bx = &bx;
                    sc.spawn(move || {
                        chunk
                            .iter()
                            .map(|&(f, x, y)| {
                                let a = cube::texel_direction(f, x, y, out_n);
                                let (mut num, mut den_g) = ([0.0f64; 3], 0.0f64);
                                for b in bx {
                                    let ce = cube::dot(b.c, a);
                                    if ce >= cos_max - 0.05 {
                                        if ce >= cos_max {
                                            let nj = n / (1.0 + n * b.v);
                                            let w = nj / n * ce.powf(nj);
                                            for c in 0..3 {
                                                num[c] += w * b.e[c];
                                            }
                                        }
                                        let cg = cube::dot(b.cg, a);
                                        if cg >= cos_max {
                                            let ng = n / (1.0 + n * b.vg);
                                            den_g += b.omega * ng / n * cg.powf(ng);
                                        }
                                    }
                                }
                                let r1 = [
                                    (num[0] / d_analytic) as f32,
                                    (num[1] / d_analytic) as f32,
                                    (num[2] / d_analytic) as f32,
                                    1.0,
                                ];
                                let r2 = [
                                    (num[0] / den_g) as f32,
                                    (num[1] / den_g) as f32,
                                    (num[2] / den_g) as f32,
                                    1.0,
                                ];
                                (r1, r2)
                            })
                            .collect()
                    })
                })
                .collect();
            hs.into_iter().map(|h| h.join().unwrap()).collect()
        });
        for (&(f, x, y), (r1, r2)) in texels.iter().zip(results.into_iter().flatten()) {
            v1.set(f, x, y, r1);
            v2.set(f, x, y, r2);
        }
        let m = lp.level as usize;
        println!(
            "L{m} {}² from P{p} {}²: current {:.2e}  moments/analytic {:.2e}  moments/geometric {:.2e}",
            out_n, lp.source_size,
            level_metrics(&pyr.levels[m], &exact.levels[m]).rel_l1,
            level_metrics(&v1, &exact.levels[m]).rel_l1,
            level_metrics(&v2, &exact.levels[m]).rel_l1,
        );
    }
}
