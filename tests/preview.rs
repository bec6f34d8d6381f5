//! `cubefilter preview`: the fixed-up low levels show no step at the seams through a per-face
//! sampler (checked numerically on the rendered panels), the unfixed ones do, and the figure
//! is written as a PNG.

mod common;

use cubefilter::geometry::sample::Sampler;
use cubefilter::pictures::preview::{self, PreviewOptions};
use cubefilter::pictures::tone;
use cubefilter::plan::Settings;
use cubefilter::reference::Reference;

use common::{artifacts_dir, default_input, load_cube};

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
