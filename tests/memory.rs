//! Device memory is planned before anything is allocated, and a bake that cannot fit fails
//! with a message a user can act on. No GPU needed.

use cubefilter::gpu::MemoryPlan;
use cubefilter::plan::{Plan, Settings, SourcePolicy};

#[test]
fn a_4096_chain_is_planned_and_refused_where_it_cannot_fit() {
    let plan = Plan::new(4096, &Settings::cmft()).unwrap();
    let memory = MemoryPlan::new(&plan);
    let level0 = 16 * 6 * 4096u64 * 4096;
    assert_eq!(
        memory.largest_buffer_bytes, level0,
        "a 4096² RGBA32F level is 1.5 GiB"
    );
    // Base, its weighted copy and that copy's texture, its table, and the level-0 output,
    // partial sums, readback and tap counts.
    assert!(
        memory.peak_bytes >= 7 * level0 && memory.peak_bytes < 9 * level0,
        "{memory:?}"
    );
    // WebGPU's default 256 MiB per buffer: refused, naming sizes and the largest power-of-two
    // --size that fits (1672² would, but sizes are powers of two everywhere else).
    let err = memory
        .check(256 << 20, "test adapter")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("1536 MiB") && err.contains("256 MiB") && err.contains("--size 1024 or less"),
        "{err}"
    );
    assert!(
        MemoryPlan::new(&Plan::new(1024, &Settings::cmft()).unwrap())
            .check(256 << 20, "test")
            .is_ok()
    );
}

#[test]
fn pyramid_and_chain_memory_is_counted() {
    let level = |n: u64| 16 * 6 * n * n;
    // cmft exact at 64: base, weighted base + its texture copy + solid-angle table (an f32 per
    // texel, a quarter of a level), 4 × the 64² output (output, partial sums, readback copy,
    // and the per-texel tap counts with their readback copy), and the next level's gather in
    // flight while one is read, with its read queued behind it (at most 3 × the 64² output).
    let exact = MemoryPlan::new(&Plan::new(64, &Settings::cmft()).unwrap());
    assert_eq!(
        exact.peak_bytes,
        level(64) + 2 * level(64) + level(64) / 4 + 4 * level(64) + 3 * level(64)
    );
    // The same with a pyramid: its reduced levels and their weighted copies and tables come in.
    let mut s = Settings::cmft();
    s.source = Some(SourcePolicy::Pyramid);
    let plan = Plan::new(64, &s).unwrap();
    let pyramid = MemoryPlan::new(&plan);
    assert!(
        pyramid.peak_bytes > level(64) + 3 * level(64),
        "{pyramid:?}: {}",
        plan.table()
    );
    // The CubeMapGen chain keeps every level but the last for the next one.
    let chain = MemoryPlan::new(&Plan::new(64, &Settings::cubemapgen()).unwrap());
    let kept: u64 = (0..6).map(|k| level(64 >> k)).sum();
    assert!(chain.peak_bytes >= kept + 3 * level(64), "{chain:?}");
}

#[test]
fn copied_levels_weight_nothing_and_the_check_is_counted_after_the_bake() {
    let level = |n: u64| 16 * 6 * n * n;
    // GGX from the base: level 0 is a copy of it (upload and readback at most), so the
    // weighted sources are the base's alone, for levels 1…; the largest gathered output is
    // level 1's.
    let exact = MemoryPlan::new(&Plan::new(64, &Settings::ggx()).unwrap());
    assert_eq!(
        exact.peak_bytes,
        level(64)
            + 2 * level(64)
            + level(64) / 4
            + (4 * level(32)).max(2 * level(64))
            + 3 * level(32)
    );
    // The same measured against exact (pyramid sources): the check then holds the base, its
    // weighted copy and that copy's texture, and the base's table, after the bake is done.
    let mut s = Settings::ggx();
    s.source = Some(SourcePolicy::Pyramid);
    let plan = Plan::new(64, &s).unwrap();
    let pyramid = MemoryPlan::new(&plan);
    assert!(plan.settings.check_accuracy);
    assert!(
        pyramid.peak_bytes >= 3 * level(64) + level(64) / 4,
        "{pyramid:?}: {}",
        plan.table()
    );
    // Without the check the bake alone counts; with it, never less.
    let mut unchecked = s.clone();
    unchecked.check_accuracy = false;
    let without = MemoryPlan::new(&Plan::new(64, &unchecked).unwrap());
    assert!(
        without.peak_bytes <= pyramid.peak_bytes,
        "{without:?} {pyramid:?}"
    );
}
