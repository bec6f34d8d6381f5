//! The trade plot: time against error, one point per setting (`cubefilter tradeoff`).

use std::path::Path;

use super::picture::Picture;
use crate::Result;

/// One labelled point of the plot.
#[derive(Clone, Debug)]
pub struct PlotPoint {
    /// The setting's name, the point's label.
    pub name: String,
    /// Its bake time in milliseconds (the x axis).
    pub milliseconds: f64,
    /// Relative L1 error against the exact result (0 for the exact result itself).
    pub rel_l1: f64,
}

/// A log-log plot of time (x) against relative L1 error (y), one labelled point per setting
/// (the exact result, error 0, sits on the bottom edge).
pub fn plot(rows: &[PlotPoint], path: &Path, title: &str) -> Result<()> {
    let (w, h) = (900u32, 560u32);
    let (left, right, top, bottom) = (90u32, 30u32, 40u32, 60u32);
    // Dark like the preview figure (the built-in font draws light ink).
    let mut pic = Picture::new(w, h, [24, 24, 24]);
    let ink = [225, 225, 225];
    let (t0, t1) = rows.iter().fold((f64::MAX, f64::MIN), |(a, b), r| {
        (a.min(r.milliseconds), b.max(r.milliseconds))
    });
    let (x0, x1) = ((t0 * 0.7).log10().floor(), (t1 * 1.4).log10().ceil());
    let (y0, y1) = (-7.0f64, 0.0f64);
    let px = |t: f64| left as f64 + (t.log10() - x0) / (x1 - x0) * (w - left - right) as f64;
    let py = |e: f64| {
        top as f64
            + (y1 - e.max(1e-7).log10().clamp(y0, y1)) / (y1 - y0) * (h - top - bottom) as f64
    };
    // Axes and decade grid.
    for x in left..w - right {
        pic.put(x, h - bottom, ink);
    }
    for y in top..=h - bottom {
        pic.put(left, y, ink);
    }
    for d in (x0 as i32)..=(x1 as i32) {
        let x = px(10f64.powi(d)) as u32;
        for y in (top..h - bottom).step_by(4) {
            pic.put(x, y, [70, 70, 70]);
        }
        let label = if d >= 3 {
            format!("{}S", 10f64.powi(d - 3))
        } else {
            format!("{}MS", 10f64.powi(d))
        };
        pic.text(x.saturating_sub(12), h - bottom + 8, &label, 2);
    }
    for d in (y0 as i32)..=(y1 as i32) {
        let y = py(10f64.powi(d)) as u32;
        for x in (left..w - right).step_by(4) {
            pic.put(x, y, [70, 70, 70]);
        }
        pic.text(8, y.saturating_sub(7), &format!("1E{d}"), 2);
    }
    pic.text(left, 10, title, 2);
    pic.text(
        w / 2 - 120,
        h - 22,
        "TIME (LOG)  VS  REL. L1 ERROR (LOG)",
        2,
    );
    // Label boxes placed so far, to keep labels of nearby points from overlapping.
    let mut placed: Vec<(i64, i64, i64, i64)> = Vec::new();
    for (i, r) in rows.iter().enumerate() {
        let (x, y) = (px(r.milliseconds) as i64, py(r.rel_l1) as i64);
        let c = [
            [235, 90, 80],
            [90, 150, 245],
            [90, 210, 120],
            [240, 190, 60],
        ][i % 4];
        for dy in -4i64..=4 {
            for dx in -4i64..=4 {
                if dx * dx + dy * dy <= 16 {
                    pic.put((x + dx) as u32, (y + dy) as u32, c);
                }
            }
        }
        // The first of a few spots beside the point whose box (6 px a glyph, 7 high) is free.
        let width = 6 * r.name.chars().count() as i64;
        let spots = [
            (x + 8, y - 14),
            (x + 8, y + 7),
            (x - 8 - width, y - 14),
            (x - 8 - width, y + 7),
            (x + 8, y - 24),
            (x + 8, y + 17),
            (x - 8 - width, y - 24),
            (x - 8 - width, y + 17),
        ];
        let free = |&(lx, ly): &(i64, i64)| {
            placed
                .iter()
                .all(|&(ax, ay, bx, by)| lx + width < ax || lx > bx || ly + 7 < ay || ly > by)
        };
        let (lx, ly) = spots.iter().copied().find(free).unwrap_or(spots[i % 2]);
        placed.push((lx, ly, lx + width, ly + 7));
        pic.text(lx.max(0) as u32, ly.max(0) as u32, &r.name, 1);
    }
    pic.write_png(path)
}
