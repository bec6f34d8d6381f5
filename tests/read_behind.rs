//! Levels read behind their gathers (`GpuOptions::read_behind`: each level's read recorded with
//! its gather's last dispatches, and the next level's gather handed to the device before the
//! host reads this one) against every level waited for and then read: the same texels, bit for
//! bit, and the same tap counts. The plans cover the passes that follow a gather: upsampled
//! levels and the face average by moments (cmft under `--max-error`), CubeMapGen's chain with
//! its edge fixup (each level gathered from the one before), and GGX's split levels (a tail
//! gathered after the core, one of them at half the level's size) beside a copied level 0.

mod common;

use cubefilter::gpu::memory::QUEUED_READ_BYTES;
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
    // Each plan with the passes after a gather that it is here for.
    let cases = [
        (
            "cmft --max-error 0.005",
            Plan::first_choice(256, &cmft).unwrap(),
            &[Pass::Upsample, Pass::AverageFaces][..],
        ),
        (
            "cubemapgen",
            Plan::new(64, &Settings::cubemapgen()).unwrap(),
            &[Pass::Fixup][..],
        ),
        (
            "ggx --max-error 0.01",
            Plan::first_choice(128, &ggx).unwrap(),
            &[Pass::Tail, Pass::Copy][..],
        ),
    ];
    for (what, plan, wanted) in &cases {
        let passes: Vec<Pass> = plan.levels.iter().flat_map(|l| l.passes()).collect();
        assert!(
            wanted.iter().all(|p| passes.contains(p)),
            "{what}: the plan lacks the passes it is here for"
        );
        // Every level is small enough to be read behind its gather where that is on.
        for lp in plan.levels.iter().filter(|l| !l.copy_source) {
            let bytes = 16 * 6 * (lp.gathered().face_size as u64).pow(2);
            assert!(bytes <= QUEUED_READ_BYTES, "{what} level {}", lp.level);
        }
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
