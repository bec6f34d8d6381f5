//! The scenes the estimator examples share (`estimator_survey`, `estimator_replay`): the
//! twelve bundled maps and three of them with a sun composited on (a 1° disc of 3e4).

use std::path::PathBuf;

use cubefilter::job::{load_input, LoadOptions};
use cubefilter::measure::scenes::add_sun;
use cubefilter::plan::{Settings, SourcePolicy};
use cubefilter::CubeLevel;
use glam::DVec3;

/// The bundled maps, in `tests/data/hdri`.
pub const BUNDLED: [&str; 12] = [
    "apartment.exr",
    "bridge.exr",
    "city.exr",
    "dawn.exr",
    "forest.exr",
    "hall.exr",
    "lab.exr",
    "lobby.exr",
    "night.exr",
    "studio.exr",
    "venice.exr",
    "warehouse.exr",
];

/// Below this true error a level is counted apart: f32 noise and the exact bake's own rounding
/// are a few 1e-6 there, and the estimator is not held to a ratio.
pub const RATIO_FLOOR: f64 = 1e-4;

/// Named cubes.
pub type Named = Vec<(String, CubeLevel)>;

/// The bundled maps and the sun maps, as `size`² cubes.
pub fn scenes(size: u32) -> cubefilter::Result<(Named, Named)> {
    let hdri = |name: &str| {
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data/hdri")
            .join(name)
    };
    let sanitize = LoadOptions::default().sanitize;
    let load = |name: &str| load_input(&hdri(name), Some(size), &sanitize).map(|(c, _)| c);
    let suns = [
        ("city + sun", "city.exr", DVec3::new(0.3, 0.8, -0.5)),
        (
            "forest + low sun",
            "forest.exr",
            DVec3::new(-0.9, 0.15, 0.4),
        ),
        ("venice + sun", "venice.exr", DVec3::new(-0.4, 0.7, -0.6)),
    ];
    let mut bundled = Vec::new();
    for name in BUNDLED {
        bundled.push((name.to_string(), load(name)?));
    }
    let mut sun_maps = Vec::new();
    for (label, name, dir) in suns {
        let mut cube = load(name)?;
        add_sun(&mut cube, dir, 1.0, [3e4, 2.9e4, 2.6e4]);
        sun_maps.push((label.to_string(), cube));
    }
    Ok((bundled, sun_maps))
}

/// The survey's jobs, (scene, preset, cube, settings): every scene under cmft at
/// `--max-error 0.005`, and the sun maps and the first three bundled maps under GGX at 0.01;
/// with "pyramid", every scene as `bake` does by default (cmft from the pyramid, no target,
/// checked: the wide levels measured in two levels). `which` is "cmft", "ggx", "both" (the
/// two), "pyramid" or "all" (the three).
pub fn jobs<'a>(
    bundled: &'a Named,
    sun_maps: &'a Named,
    which: &str,
) -> Vec<(&'a str, &'static str, &'a CubeLevel, Settings)> {
    let mut cmft = Settings::cmft();
    cmft.max_error = Some(0.005);
    let mut ggx = Settings::ggx();
    ggx.max_error = Some(0.01);
    let mut out = Vec::new();
    if which == "cmft" || which == "both" || which == "all" {
        for (name, base) in bundled.iter().chain(sun_maps) {
            out.push((name.as_str(), "cmft", base, cmft.clone()));
        }
    }
    if which == "ggx" || which == "both" || which == "all" {
        for (name, base) in sun_maps.iter().chain(&bundled[..3]) {
            out.push((name.as_str(), "ggx", base, ggx.clone()));
        }
    }
    if which == "pyramid" || which == "all" {
        let mut pyramid = Settings::cmft();
        pyramid.source = Some(SourcePolicy::Pyramid);
        for (name, base) in bundled.iter().chain(sun_maps) {
            out.push((name.as_str(), "pyramid", base, pyramid.clone()));
        }
    }
    out
}
