//! Levels read behind their gathers (`GpuOptions::read_behind`: each level's read recorded with
//! its gather's last dispatches, and the next level's gather handed to the device before the
//! host reads this one) against every level waited for and then read: the same texels, bit for
//! bit, and the same tap counts. The plans cover the passes that follow a gather: upsampled
//! levels and the face average by moments (cmft under `--max-error`), CubeMapGen's chain with
//! its edge fixup (each level gathered from the one before), and GGX's split levels (a tail
//! gathered after the core, one of them at half the level's size) beside a copied level 0.

mod common;

use cubefilter::gpu::GpuOptions;
use cubefilter::plan::{Pass, Plan, Settings};

use common::*;

#[test]
fn levels_read_behind_their_gathers_are_the_levels_waited_for() {
    let Some(gpu) = gpu() else { return };
    let mut cmft = Settings::cmft();
    cmft.max_error = Some(0.005);
    let mut ggx = Settings::ggx();
    ggx.max_error = Some(0.01);
    let cases = [
        (
            "cmft --max-error 0.005",
            Plan::first_choice(256, &cmft).unwrap(),
        ),
        (
            "cubemapgen",
            Plan::new(64, &Settings::cubemapgen()).unwrap(),
        ),
        (
            "ggx --max-error 0.01",
            Plan::first_choice(128, &ggx).unwrap(),
        ),
    ];
    for (what, plan) in &cases {
        let passes: Vec<_> = plan.levels.iter().flat_map(|l| l.passes()).collect();
        let has = |p: Pass| passes.contains(&p);
        let shown = match *what {
            "cubemapgen" => has(Pass::Fixup),
            "cmft --max-error 0.005" => has(Pass::Upsample) && has(Pass::AverageFaces),
            _ => has(Pass::Tail) && has(Pass::Copy),
        };
        assert!(shown, "{what}: the plan lacks the passes it is here for");
        let base = smooth_cube_with_sun(plan.base_size);
        let bake = |read_behind: bool| {
            let options = GpuOptions {
                read_behind,
                ..GpuOptions::default()
            };
            gpu.bake(&base, plan, &options, &mut |_| {}).unwrap()
        };
        let ((behind, behind_reports), (waited, waited_reports)) = (bake(true), bake(false));
        for (m, (a, b)) in behind.levels.iter().zip(&waited.levels).enumerate() {
            assert!(a.texels == b.texels, "{what}: level {m}'s texels differ");
        }
        for (a, b) in behind_reports.iter().zip(&waited_reports) {
            assert_eq!(
                a.texels_visited, b.texels_visited,
                "{what} level {}",
                a.level
            );
            assert_eq!(a.texels_inside, b.texels_inside, "{what} level {}", a.level);
        }
    }
}
