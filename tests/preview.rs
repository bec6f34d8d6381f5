//! `cubefilter preview`: the fixed-up low levels show no step at the seams through a per-face
//! sampler (checked numerically on the rendered panels), the unfixed ones do, and the figure
//! is written as a PNG. `bake --png`: every level's preview enlarged and captioned.

mod common;

use cubefilter::geometry::sample::Sampler;
use cubefilter::job::{self, LoadOptions, OutputOptions};
use cubefilter::pictures::level::{caption_height, enlargement, MIN_PREVIEW_PX};
use cubefilter::pictures::preview::{self, PreviewOptions};
use cubefilter::pictures::tone;
use cubefilter::plan::Settings;
use cubefilter::reference::Reference;

use common::{artifacts_dir, default_input, load_cube, scratch};

/// One 8-bit sRGB step near mid grey is about 0.4 % in display value: "no visible step" is a
/// step across the seam no larger than the largest step between neighbours inside a face,
/// plus a tenth of that quantum.
const INVISIBLE: f32 = 0.1 / 255.0;

#[test]
fn fixed_up_levels_show_no_step_at_the_seams() {
    let (base, _) = load_cube(&default_input(), None);
    let options = PreviewOptions {
        panel_px: 160,
        ..PreviewOptions::default()
    };
    for settings in [Settings::cubemapgen(), Settings::cmft()] {
        let levels = preview::bake_levels(
            &Reference::default(),
            &base,
            &settings,
            &options.level_sizes,
        )
        .unwrap();
        let exposure = tone::auto_exposure(&base);
        for l in &levels {
            let steps = |level| {
                preview::seam_steps(&preview::render_panel(
                    level,
                    Sampler::PerFace,
                    exposure,
                    &options,
                ))
            };
            let (plain, fixed) = (steps(&l.filtered), steps(&l.fixed));
            let what = format!("{:?} {}²", settings.schedule, l.face_size);
            println!("{what}: without fixup {plain:?}, with fixup {fixed:?}");
            assert!(fixed.seam_pairs > 100, "{what}: the view must cross seams");
            assert!(
                fixed.excess <= INVISIBLE,
                "{what}: a step across a seam {} larger than beside it, after fixup",
                fixed.excess
            );
            // The check can see a seam: without fixup the steps stand out.
            assert!(plain.excess > 10.0 * INVISIBLE, "{what}: {plain:?}");
        }
    }
}

#[test]
fn preview_writes_a_png_of_the_figure() {
    let (base, _) = load_cube(&default_input(), Some(32));
    let options = PreviewOptions {
        panel_px: 48,
        ..PreviewOptions::default()
    };
    let (picture, levels) = preview::preview(
        &Reference::default(),
        &base,
        &Settings::cubemapgen(),
        &options,
    )
    .unwrap();
    assert_eq!(levels.len(), 2);
    let path = artifacts_dir().join("preview.png");
    picture.write_png(&path).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    // Width and height from the IHDR chunk.
    let be = |i: usize| u32::from_be_bytes(bytes[i..i + 4].try_into().unwrap());
    assert_eq!((be(16), be(20)), (picture.width, picture.height));
    // A size the chain does not have is a settings error naming the sizes it has.
    let bad = PreviewOptions {
        level_sizes: vec![3],
        ..options
    };
    let err =
        preview::preview(&Reference::default(), &base, &Settings::cubemapgen(), &bad).unwrap_err();
    assert!(err.to_string().contains("32, 16, 8, 4, 2, 1"), "{err}");
}

#[test]
fn png_previews_of_a_tiny_bake_are_enlarged_and_captioned() {
    let dir = scratch("png-previews");
    let out = dir.join("tiny.ktx2");
    let load = LoadOptions {
        face_size: Some(4),
        ..LoadOptions::default()
    };
    let outputs = OutputOptions {
        png: true,
        ..OutputOptions::default()
    };
    let settings = Settings::ggx();
    let outcome = job::bake_file(
        &Reference::default(),
        &default_input(),
        &out,
        &load,
        &settings,
        &outputs,
    )
    .unwrap();
    let plan = &outcome.report.plan;
    let captions = job::output::level_captions(plan);
    assert_eq!(captions.len(), 3);
    assert_eq!(
        captions[0],
        ["level 0 · 4×4", "the source, copied (roughness 0)"]
    );
    assert_eq!(captions[1][0], "level 1 · 2×2");
    assert!(
        captions[1][1].starts_with("roughness 0.5 · half-angle "),
        "{:?}",
        captions[1]
    );
    for (k, lp) in plan.levels.iter().enumerate() {
        let path = job::output::preview_path(&out, k);
        let png = image::open(&path).unwrap().to_rgba8();
        // A horizontal cross, 4N × 3N texels, each a square of s × s pixels.
        let (w, h) = (4 * lp.face_size, 3 * lp.face_size);
        let s = enlargement(w, h);
        assert!(
            w * s >= MIN_PREVIEW_PX && w * (s - 1) < MIN_PREVIEW_PX,
            "level {k}"
        );
        assert_eq!(png.width(), w * s, "level {k}");
        assert_eq!(png.height(), h * s + caption_height(2), "level {k}");
        // Texel (face +Z, 0, 0) sits in tile (1, 1): one colour over its whole square.
        let texel = png.get_pixel(lp.face_size * s, lp.face_size * s).0;
        for (dx, dy) in [(0, 0), (s - 1, 0), (0, s - 1), (s - 1, s - 1)] {
            let p = png
                .get_pixel(lp.face_size * s + dx, lp.face_size * s + dy)
                .0;
            assert_eq!(p, texel, "level {k}");
        }
        // The caption strip below the image: opaque, with light text on it.
        let strip: Vec<[u8; 4]> = (h * s..png.height())
            .flat_map(|y| (0..png.width()).map(move |x| (x, y)))
            .map(|(x, y)| png.get_pixel(x, y).0)
            .collect();
        assert!(strip.iter().all(|p| p[3] == 255), "level {k}");
        assert!(
            strip.iter().filter(|p| p[0] > 180).count() > 100,
            "level {k}"
        );
        // An unused tile of the cross stays transparent.
        assert_eq!(png.get_pixel(0, 0).0[3], 0, "level {k}");
    }
}
