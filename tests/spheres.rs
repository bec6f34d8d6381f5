//! The selective-blur demo: roughness picks the level, and rougher spheres are smoother.

use cubefilter::pictures::spheres;
use cubefilter::plan::{Plan, Settings};
use cubefilter::reference::{self, Walk};

mod common;

#[test]
fn roughness_level_inverts_the_ggx_schedule() {
    let plan = Plan::new(64, &Settings::ggx()).unwrap();
    for lp in &plan.levels {
        let r = lp.roughness.expect("ggx levels carry their roughness");
        let level = spheres::roughness_level(&plan, r);
        assert!(
            (level - lp.level as f64).abs() < 1e-9,
            "r={r}: level {level}, want {}",
            lp.level
        );
    }
    // Between two levels the lookup blends them.
    let mid = 0.5 * (plan.levels[2].roughness.unwrap() + plan.levels[3].roughness.unwrap());
    let level = spheres::roughness_level(&plan, mid);
    assert!(level > 2.0 && level < 3.0, "{level}");
}

#[test]
fn rougher_spheres_are_smoother() {
    let (base, _) = common::load_cube(&common::hdri("bridge.exr"), Some(32));
    let plan = Plan::new(32, &Settings::ggx()).unwrap();
    let (cube, _) = reference::bake(&base, &plan, Walk::Regions, &mut |_| {});
    let count = 5;
    let size = 64;
    let exposure = cubefilter::pictures::tone::auto_exposure(&cube.levels[0]);
    let picture = spheres::render(&cube, &plan, count, size, exposure).unwrap();
    assert_eq!((picture.width, picture.height), (count * size, size));
    // Detail over each sphere's inner disc (away from the label and the rim): the mean step
    // between horizontally neighbouring pixels. Low-frequency light (sky above, ground below)
    // stays on a rough sphere; detail must not.
    let luminance = |x: u32, y: u32| {
        let i = 3 * (y * picture.width + x) as usize;
        let p = &picture.rgb[i..i + 3];
        0.2126 * p[0] as f64 + 0.7152 * p[1] as f64 + 0.0722 * p[2] as f64
    };
    let spread: Vec<f64> = (0..count)
        .map(|k| {
            let (mut sum, mut n) = (0.0, 0usize);
            for y in 0..size {
                for x in 0..size - 1 {
                    let (sx, sy) = (
                        (x as f64 + 1.0) / size as f64 * 2.0 - 1.0,
                        (y as f64 + 0.5) / size as f64 * 2.0 - 1.0,
                    );
                    if sx * sx + sy * sy < 0.5 {
                        sum += (luminance(k * size + x + 1, y) - luminance(k * size + x, y)).abs();
                        n += 1;
                    }
                }
            }
            sum / n as f64
        })
        .collect();
    println!("detail per sphere, mirror to rough: {spread:?}");
    assert!(
        spread[0] > 4.0 * spread[count as usize - 1],
        "mirror {:.2} vs rough {:.2}: {spread:?}",
        spread[0],
        spread[count as usize - 1]
    );
    for w in spread.windows(2) {
        assert!(
            w[1] <= w[0] * 1.05,
            "spread should fall with roughness: {spread:?}"
        );
    }
}
