//! The trade plot: the exact result marked on the x axis (not on a made-up error floor), the
//! Pareto front found and drawn, and no label over another label or a point, on the README's
//! 256² run (written to target/test-artifacts/tradeoff.png to look at).

mod common;

use cubefilter::pictures::plot::{self, pareto_front, PlotPoint};

use common::artifacts_dir;

/// The plotted rows of the README's 256² table (the "pyramid K=0.7 as …" rows are not drawn).
fn readme_points() -> Vec<PlotPoint> {
    [
        ("exact", 2223.0, 0.0),
        ("exact as rgba16f", 2242.0, 1.60e-4),
        ("exact as rgb9e5", 2239.0, 7.40e-4),
        ("exact as rg11b10f", 2237.0, 3.72e-3),
        ("chain", 1783.0, 1.38e-1),
        ("pyramid K=0.5", 138.0, 8.07e-3),
        ("pyramid K=0.7", 165.0, 3.85e-3),
        ("pyramid K=1", 247.0, 2.13e-3),
        ("pyramid K=1.5", 833.0, 1.00e-3),
        ("pyramid K=2", 1341.0, 6.75e-4),
        ("pyramid K=3", 2166.0, 3.81e-4),
        ("pyramid K=4", 1750.0, 1.73e-4),
        ("pyramid K=0.7 moments", 308.0, 1.68e-3),
        ("pyramid K=1 moments", 434.0, 8.26e-4),
        ("max-error 0.005 moments", 1114.0, 3.23e-4),
        ("max-error 0.01", 1270.0, 4.62e-4),
        ("max-error 0.005", 1796.0, 2.11e-4),
        ("max-error 0.002", 1862.0, 9.40e-5),
    ]
    .into_iter()
    .map(|(name, milliseconds, rel_l1)| PlotPoint {
        name: name.to_string(),
        milliseconds,
        rel_l1,
    })
    .collect()
}

#[test]
fn the_front_holds_exactly_the_settings_nothing_beats() {
    let points = readme_points();
    let names: Vec<&str> = pareto_front(&points)
        .into_iter()
        .map(|i| points[i].name.as_str())
        .collect();
    assert_eq!(
        names,
        [
            "pyramid K=0.5",
            "pyramid K=0.7",
            "pyramid K=1",
            "pyramid K=0.7 moments",
            "pyramid K=1 moments",
            "max-error 0.005 moments",
            "pyramid K=4",
            "max-error 0.002",
            "exact",
        ]
    );
}

#[test]
fn the_plot_marks_exact_on_the_axis_and_keeps_labels_apart() {
    let points = readme_points();
    let path = artifacts_dir().join("tradeoff.png");
    let layout = plot::plot(
        &points,
        &path,
        "default.exr, 256² cube, on llvmpipe (LLVM 15.0.6, 256 bits) (Vulkan, Cpu)",
    )
    .unwrap();
    let png = image::open(&path).unwrap().to_rgb8();
    assert_eq!(png.dimensions(), (960, 600));
    let area = layout.area;
    // Error 0 has no place on a log scale: the exact result sits on the x axis, every point
    // with an error above it.
    let exact = layout.marks[0];
    assert!(
        (exact.1 - (area.y1 - 1)).abs() <= 1,
        "{exact:?} vs {area:?}"
    );
    for (p, m) in points.iter().zip(&layout.marks).skip(1) {
        assert!(m.1 < area.y1 - 8, "{} sits on the axis", p.name);
    }
    // The mark is drawn: dark pixels at the exact result's place on the axis.
    assert!(png.get_pixel(exact.0 as u32, exact.1 as u32 - 3).0[0] < 80);
    for (i, a) in layout.labels.iter().enumerate() {
        assert!(a.within(&area), "{}: {a:?} leaves {area:?}", points[i].name);
        for (j, b) in layout.labels.iter().enumerate().skip(i + 1) {
            assert!(
                !a.overlaps(b),
                "{} and {} overlap",
                points[i].name,
                points[j].name
            );
        }
        for (j, &(x, y)) in layout.marks.iter().enumerate() {
            let mark = plot::PixelBox {
                x0: x - 4,
                y0: y - 4,
                x1: x + 5,
                y1: y + 5,
            };
            assert!(
                !a.overlaps(&mark),
                "{} covers {}",
                points[i].name,
                points[j].name
            );
        }
    }
    assert_eq!(layout.front.len(), 9);
}
