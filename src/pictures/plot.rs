//! The trade plot (`cubefilter tradeoff`): time per bake against relative L1 error, both on
//! log scales, one labelled point per setting. A setting with no error (the exact result, the
//! reference) has no place on a log scale: it is marked on the x axis at its time. The Pareto
//! front, the settings that no other beats in both time and error, is drawn as a line. plotters
//! draws the chart into a [`Picture`] ([`Canvas`]); the labels are placed here so that none
//! overlaps another label or a point.

use std::path::Path;

use plotters::prelude::*;

use super::backend::Canvas;
use super::font;
use super::picture::Picture;
use crate::{Error, Result};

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

/// A box in pixels, `[x0, x1) × [y0, y1)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PixelBox {
    /// Left edge (inclusive).
    pub x0: i32,
    /// Top edge (inclusive).
    pub y0: i32,
    /// Right edge (exclusive).
    pub x1: i32,
    /// Bottom edge (exclusive).
    pub y1: i32,
}

impl PixelBox {
    fn at(x: i32, y: i32, (w, h): (u32, u32)) -> PixelBox {
        PixelBox {
            x0: x,
            y0: y,
            x1: x + w as i32,
            y1: y + h as i32,
        }
    }

    /// Whether the two boxes share a pixel.
    pub fn overlaps(&self, o: &PixelBox) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }

    /// Whether this box lies inside `o`.
    pub fn within(&self, o: &PixelBox) -> bool {
        self.x0 >= o.x0 && self.x1 <= o.x1 && self.y0 >= o.y0 && self.y1 <= o.y1
    }

    /// Squared distance from (x, y) to the nearest pixel of the box.
    fn distance2(&self, (x, y): (i32, i32)) -> i64 {
        let dx = (x.clamp(self.x0, self.x1 - 1) - x) as i64;
        let dy = (y.clamp(self.y0, self.y1 - 1) - y) as i64;
        dx * dx + dy * dy
    }
}

/// Where the plot put its parts, in pixels (what the tests check).
#[derive(Clone, Debug)]
pub struct PlotLayout {
    /// The plotting area inside the axes.
    pub area: PixelBox,
    /// Each point's mark, in the order of the points.
    pub marks: Vec<(i32, i32)>,
    /// Each point's label box, in the order of the points.
    pub labels: Vec<PixelBox>,
    /// Indices of the points on the Pareto front, fastest first.
    pub front: Vec<usize>,
}

const WIDTH: u32 = 960;
const HEIGHT: u32 = 600;
const FONT: &str = "sans-serif";
const LABEL_PX: f32 = 13.0;
const FRONT_COLOR: RGBColor = RGBColor(31, 119, 180);
const OTHER_COLOR: RGBColor = RGBColor(150, 150, 150);
const GRID_COLOR: RGBColor = RGBColor(228, 228, 228);

/// Draws the plot of `points` and writes it to `path` as PNG.
pub fn plot(points: &[PlotPoint], path: &Path, title: &str) -> Result<PlotLayout> {
    let (picture, layout) = draw(points, title).map_err(|reason| Error::Output {
        path: path.to_owned(),
        reason: format!("drawing the plot: {reason}"),
    })?;
    picture.write_png(path)?;
    Ok(layout)
}

/// Indices of the points that no other point beats in both time and error (at least as good
/// in one, better in the other), fastest first.
pub fn pareto_front(points: &[PlotPoint]) -> Vec<usize> {
    let beats = |q: &PlotPoint, p: &PlotPoint| {
        q.milliseconds <= p.milliseconds
            && q.rel_l1 <= p.rel_l1
            && (q.milliseconds < p.milliseconds || q.rel_l1 < p.rel_l1)
    };
    let mut front: Vec<usize> = (0..points.len())
        .filter(|&i| !points.iter().any(|q| beats(q, &points[i])))
        .collect();
    front.sort_by(|&a, &b| points[a].milliseconds.total_cmp(&points[b].milliseconds));
    front
}

/// The plot as a picture, and where its parts went.
pub fn draw(
    points: &[PlotPoint],
    title: &str,
) -> std::result::Result<(Picture, PlotLayout), String> {
    let mut picture = Picture::new(WIDTH, HEIGHT, [255, 255, 255]);
    let (x_range, y_range) = ranges(points);
    let (x_ticks, y_ticks) = (ticks_125(&x_range), decades(&y_range));
    let y_axis = y_range.start;
    let front = pareto_front(points);
    let layout = {
        let root = Canvas(&mut picture).into_drawing_area();
        let mut chart = ChartBuilder::on(&root)
            .caption(title, (FONT, 19))
            .margin(16)
            .x_label_area_size(52)
            .y_label_area_size(78)
            .build_cartesian_2d(
                x_range.log_scale().with_key_points(x_ticks),
                y_range.log_scale().with_key_points(y_ticks),
            )
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc("time per bake (log scale)")
            .y_desc("relative L1 error against exact (log scale)")
            .x_label_formatter(&|t| time_label(*t))
            .y_label_formatter(&|e| power_of_ten_label(*e))
            .label_style((FONT, 14))
            .axis_desc_style((FONT, 15))
            .bold_line_style(GRID_COLOR)
            .draw()
            .map_err(|e| e.to_string())?;
        // On a log scale error 0 lies at minus infinity: such points sit on the x axis.
        let on_chart = |p: &PlotPoint| (p.milliseconds, p.rel_l1.max(y_axis));
        let front_line: Vec<(f64, f64)> = front.iter().map(|&i| on_chart(&points[i])).collect();
        chart
            .draw_series(std::iter::once(PathElement::new(
                front_line,
                FRONT_COLOR.stroke_width(2),
            )))
            .map_err(|e| e.to_string())?;
        for (i, p) in points.iter().enumerate() {
            let color = if front.contains(&i) {
                FRONT_COLOR
            } else {
                OTHER_COLOR
            };
            let at = on_chart(p);
            let result = if p.rel_l1 > 0.0 {
                chart.draw_series(std::iter::once(Circle::new(at, 4, color.filled())))
            } else {
                chart.draw_series(std::iter::once(TriangleMarker::new(at, 8, BLACK.filled())))
            };
            result.map_err(|e| e.to_string())?;
        }
        let marks: Vec<(i32, i32)> = points
            .iter()
            .map(|p| chart.backend_coord(&on_chart(p)))
            .collect();
        let (xs, ys) = chart.plotting_area().get_pixel_range();
        let area = PixelBox {
            x0: xs.start,
            y0: ys.start,
            x1: xs.end,
            y1: ys.end,
        };
        let labels =
            label_points(&root, points, &marks, &front, area).map_err(|e| e.to_string())?;
        PlotLayout {
            area,
            marks,
            labels,
            front,
        }
    };
    Ok((picture, layout))
}

/// Sets each point's label beside its mark ([`place_labels`]), clear of the other labels, the
/// marks, the front's line and the legend; returns the label boxes.
fn label_points<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    points: &[PlotPoint],
    marks: &[(i32, i32)],
    front: &[usize],
    area: PixelBox,
) -> std::result::Result<Vec<PixelBox>, DrawingAreaErrorKind<DB::ErrorType>> {
    let legend = legend(root, area)?;
    let texts: Vec<String> = points
        .iter()
        .map(|p| match p.rel_l1 > 0.0 {
            true => p.name.clone(),
            false => format!("{}: the reference, error 0", p.name),
        })
        .collect();
    let sizes: Vec<(u32, u32)> = texts.iter().map(|t| font::text_size(t, LABEL_PX)).collect();
    let front_px: Vec<(i32, i32)> = front.iter().map(|&i| marks[i]).collect();
    let mut obstacles = line_boxes(&front_px);
    obstacles.push(legend);
    let placed = place_labels(marks, &sizes, &obstacles, area);
    for ((text, &(label, leader)), &mark) in texts.iter().zip(&placed).zip(marks) {
        if leader {
            let end = (
                mark.0.clamp(label.x0, label.x1 - 1),
                mark.1.clamp(label.y0, label.y1 - 1),
            );
            root.draw(&PathElement::new(vec![mark, end], OTHER_COLOR))?;
        }
        let at = (label.x0, label.y0);
        root.draw(&Text::new(text.clone(), at, (FONT, LABEL_PX as f64)))?;
    }
    Ok(placed.into_iter().map(|(b, _)| b).collect())
}

/// The legend in the plotting area's top right corner; returns its box.
fn legend<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    area: PixelBox,
) -> std::result::Result<PixelBox, DrawingAreaErrorKind<DB::ErrorType>> {
    let text = "Pareto front: no other setting is both faster and more accurate";
    let (w, h) = font::text_size(text, LABEL_PX);
    let (x, y) = (area.x1 - w as i32 - 40, area.y0 + 8);
    let mid = y + h as i32 / 2;
    root.draw(&PathElement::new(
        vec![(x, mid), (x + 26, mid)],
        FRONT_COLOR.stroke_width(2),
    ))?;
    root.draw(&Text::new(text, (x + 32, y), (FONT, LABEL_PX as f64)))?;
    Ok(PixelBox {
        x0: x - 4,
        y0: y - 4,
        x1: area.x1,
        y1: y + h as i32 + 4,
    })
}

/// Small boxes along the polyline through `points`, so that no label is set across the line.
fn line_boxes(points: &[(i32, i32)]) -> Vec<PixelBox> {
    let mut out = Vec::new();
    for pair in points.windows(2) {
        let ((ax, ay), (bx, by)) = (pair[0], pair[1]);
        let steps = ((bx - ax).abs().max((by - ay).abs()) / 3).max(1);
        for k in 0..=steps {
            let x = ax + (bx - ax) * k / steps;
            let y = ay + (by - ay) * k / steps;
            out.push(PixelBox {
                x0: x - 2,
                y0: y - 2,
                x1: x + 3,
                y1: y + 3,
            });
        }
    }
    out
}

/// The axes' ranges: time with room either side; whole decades of error around the points.
fn ranges(points: &[PlotPoint]) -> (std::ops::Range<f64>, std::ops::Range<f64>) {
    let finite = |v: f64| v.is_finite() && v > 0.0;
    let (t_lo, t_hi) = min_max(points.iter().map(|p| p.milliseconds).filter(|&t| finite(t)))
        .unwrap_or((1.0, 10.0));
    let (e_lo, e_hi) =
        min_max(points.iter().map(|p| p.rel_l1).filter(|&e| finite(e))).unwrap_or((1e-3, 1e-1));
    // The lowest decade below the smallest error by at least a factor 2, so that no point sits
    // on the axis where the zero-error marks are.
    let y0 = 10f64.powf((e_lo / 2.0).log10().floor());
    let y1 = 10f64.powf(e_hi.log10().ceil()).max(10.0 * y0);
    ((t_lo / 1.5)..(t_hi * 1.5), y0..y1)
}

fn min_max(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values.fold(None, |acc, v| match acc {
        None => Some((v, v)),
        Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
    })
}

/// The 1–2–5 values of each decade inside `range`.
fn ticks_125(range: &std::ops::Range<f64>) -> Vec<f64> {
    let first = range.start.log10().floor() as i32;
    let last = range.end.log10().ceil() as i32;
    (first..=last)
        .flat_map(|d| [1.0, 2.0, 5.0].map(|m| m * 10f64.powi(d)))
        .filter(|v| range.contains(v))
        .collect()
}

/// The powers of ten inside `range`, its ends included.
fn decades(range: &std::ops::Range<f64>) -> Vec<f64> {
    let first = range.start.log10().round() as i32;
    let last = range.end.log10().round() as i32;
    (first..=last).map(|d| 10f64.powi(d)).collect()
}

/// "50 ms", "200 ms", "1 s", "2.5 s".
fn time_label(ms: f64) -> String {
    let trim = |v: f64| {
        let s = format!("{v:.2}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    };
    if ms >= 1000.0 {
        format!("{} s", trim(ms / 1000.0))
    } else {
        format!("{} ms", trim(ms))
    }
}

/// 10⁻³ for 0.001.
fn power_of_ten_label(v: f64) -> String {
    let exponent = v.log10().round() as i32;
    let superscript: String = exponent
        .to_string()
        .chars()
        .map(|c| match c {
            '-' => '⁻',
            d => ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'][d as usize - '0' as usize],
        })
        .collect();
    format!("10{superscript}")
}

/// One label of `sizes[i]` beside each of `marks`, greedily, the most crowded marks first:
/// each takes the first spot around its mark, nearest first, whose box stays inside `bounds`
/// and meets no label placed before, no mark and no obstacle. Returns each box and whether it
/// lies far enough from its mark to need a leader line.
pub fn place_labels(
    marks: &[(i32, i32)],
    sizes: &[(u32, u32)],
    obstacles: &[PixelBox],
    bounds: PixelBox,
) -> Vec<(PixelBox, bool)> {
    let mark_box = |&(x, y): &(i32, i32)| PixelBox {
        x0: x - 5,
        y0: y - 5,
        x1: x + 6,
        y1: y + 6,
    };
    let mut taken: Vec<PixelBox> = obstacles
        .iter()
        .copied()
        .chain(marks.iter().map(mark_box))
        .collect();
    let crowd = |&(x, y): &(i32, i32)| {
        marks
            .iter()
            .filter(|&&(u, v)| (u - x).abs() < 120 && (v - y).abs() < 60)
            .count()
    };
    let mut order: Vec<usize> = (0..marks.len()).collect();
    order.sort_by_key(|&i| std::cmp::Reverse(crowd(&marks[i])));
    let mut placed = vec![(PixelBox::at(0, 0, (0, 0)), false); marks.len()];
    for i in order {
        let candidates = candidates(marks[i], sizes[i]);
        let free =
            |(b, _): &(PixelBox, bool)| b.within(&bounds) && taken.iter().all(|t| !b.overlaps(t));
        // Without a leader line, a label not clearly nearer its own mark than any other would
        // be read as another's: every other mark must be at least twice as far.
        let own = |&(b, leader): &(PixelBox, bool)| {
            let d = b.distance2(marks[i]);
            leader || (marks.iter().enumerate()).all(|(j, &m)| j == i || b.distance2(m) > 4 * d)
        };
        let choice = (candidates.iter().copied())
            .find(|c| free(c) && own(c))
            .or_else(|| candidates.iter().copied().find(free))
            .unwrap_or(candidates[0]);
        taken.push(choice.0);
        placed[i] = choice;
    }
    placed
}

/// Spots for a `size` label around `mark`, nearest first: right, left, above, below and the
/// four diagonals, at growing distances (the farther ones need a leader line).
fn candidates((x, y): (i32, i32), size: (u32, u32)) -> Vec<(PixelBox, bool)> {
    let (w, h) = (size.0 as i32, size.1 as i32);
    let mut out = Vec::new();
    for r in [7, 14, 24, 36, 52, 72, 96, 124, 156, 192] {
        let d = r * 7 / 10;
        for (lx, ly) in [
            (x + r, y - h / 2),
            (x - r - w, y - h / 2),
            (x + d, y - d - h),
            (x + d, y + d),
            (x - d - w, y - d - h),
            (x - d - w, y + d),
            (x - w / 2, y - r - h),
            (x - w / 2, y + r),
        ] {
            out.push((PixelBox::at(lx, ly, size), r > 14));
        }
    }
    out
}
