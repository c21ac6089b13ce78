//! `svocast accuracy --chart`: error against time, a Pareto plot (feature
//! `chart`). Each setting is a point at its frame time and its error, one
//! series per leaf shape, labelled by levels (and stop depth where it is not
//! the leaves); each series' Pareto front (no other point of the series is both
//! faster and more accurate) is joined by a line, the choices worth making.
//! Two panels: the median depth error, and the silhouette mismatch.

use crate::render::chart::{register_font, ChartError};
use crate::render::output::write_rgb_image;
use std::path::Path;

/// One measured setting, as the chart needs it.
#[derive(Clone, Debug)]
pub struct Point {
    /// The series: the leaf shape.
    pub series: String,
    /// The method, drawn as the marker: circles for the first method named,
    /// triangles for the others.
    pub method: String,
    /// The text beside the point (levels, and stop depth).
    pub label: String,
    /// Milliseconds per frame.
    pub ms: f64,
    /// Median depth error, in the chart's unit.
    pub median_error: f64,
    /// Extra plus missed pixels, as a share of the mesh's hit pixels.
    pub mismatch: f64,
}

const COLORS: [(u8, u8, u8); 6] =
    [(31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189), (140, 86, 75)];

/// The points of `points` on the Pareto front of (ms, `value`): none other is
/// at least as fast and as accurate and better in one, ordered by time.
pub fn pareto_front(points: &[&Point], value: impl Fn(&Point) -> f64) -> Vec<(f64, f64)> {
    let mut v: Vec<(f64, f64)> = points.iter().map(|p| (p.ms, value(p))).collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let mut front: Vec<(f64, f64)> = Vec::new();
    for p in v {
        if front.last().is_none_or(|l| p.1 < l.1) {
            front.push(p);
        }
    }
    front
}

/// Draws `points` into the PNG `path`; `title` heads it, `unit` names the
/// depth error's unit.
pub fn draw(path: &Path, title: &str, unit: &str, points: &[Point]) -> Result<(), ChartError> {
    use plotters::prelude::*;
    use plotters::style::text_anchor::{HPos, Pos, VPos};
    register_font()?;
    let mut series: Vec<&str> = Vec::new();
    let mut methods: Vec<&str> = Vec::new();
    for p in points {
        if !series.contains(&p.series.as_str()) {
            series.push(&p.series);
        }
        if !methods.contains(&p.method.as_str()) {
            methods.push(&p.method);
        }
    }
    // Log axes: settings span decades of time and of error. Values at or below
    // zero (an exact picture) are drawn at the axis's floor.
    let range = |vals: Vec<f64>| {
        let pos: Vec<f64> = vals.into_iter().filter(|v| *v > 0.0 && v.is_finite()).collect();
        let lo = pos.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = pos.iter().copied().fold(0.0, f64::max);
        if pos.is_empty() {
            (1e-3, 1.0)
        } else {
            (lo / 1.6, hi * 1.6)
        }
    };
    let xr = range(points.iter().map(|p| p.ms).collect());
    let (w, h) = (1400u32, 640u32);
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let e = ChartError::draw;
        root.fill(&WHITE).map_err(e)?;
        let root = root.titled(title, ("sans-serif", 22)).map_err(e)?;
        let panels = root.split_evenly((1, 2));
        type Metric = fn(&Point) -> f64;
        let metrics: [(&str, Metric); 2] = [
            ("median depth error", |p: &Point| p.median_error),
            ("silhouette mismatch, % of hit pixels", |p: &Point| 100.0 * p.mismatch),
        ];
        for (panel, (name, metric)) in panels.iter().zip(metrics) {
            let yr = range(points.iter().map(metric).collect());
            let floor = yr.0;
            let y_of = |p: &Point| metric(p).max(floor);
            let y_desc =
                if name.starts_with("median") { format!("{name} ({unit})") } else { name.to_string() };
            let mut chart = ChartBuilder::on(panel)
                .margin(18)
                .x_label_area_size(45)
                .y_label_area_size(70)
                .build_cartesian_2d((xr.0..xr.1).log_scale(), (yr.0..yr.1).log_scale())
                .map_err(e)?;
            chart
                .configure_mesh()
                .x_desc("ms per frame")
                .y_desc(y_desc)
                .label_style(("sans-serif", 14))
                .draw()
                .map_err(e)?;
            for (si, s) in series.iter().enumerate() {
                let (r, g, b) = COLORS[si % COLORS.len()];
                let color = RGBColor(r, g, b);
                let mine: Vec<&Point> = points.iter().filter(|p| p.series == *s).collect();
                let front: Vec<(f64, f64)> =
                    pareto_front(&mine, metric).into_iter().map(|(x, y)| (x, y.max(floor))).collect();
                chart
                    .draw_series(std::iter::once(PathElement::new(front, color.stroke_width(2))))
                    .map_err(e)?
                    .label(*s)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2)));
                for p in &mine {
                    let at = (p.ms, y_of(p));
                    if methods.first() == Some(&p.method.as_str()) {
                        chart.draw_series(std::iter::once(Circle::new(at, 5, color.filled()))).map_err(e)?;
                    } else {
                        chart
                            .draw_series(std::iter::once(TriangleMarker::new(at, 6, color.filled())))
                            .map_err(e)?;
                    }
                    let style =
                        ("sans-serif", 12).into_text_style(panel).pos(Pos::new(HPos::Left, VPos::Bottom));
                    chart
                        .draw_series(std::iter::once(Text::new(format!(" {}", p.label), at, style)))
                        .map_err(e)?;
                }
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.9))
                .border_style(BLACK)
                .label_font(("sans-serif", 14))
                .draw()
                .map_err(e)?;
        }
        let note = match methods.as_slice() {
            [] => String::new(),
            [only] => format!("method {only}"),
            [first, rest @ ..] => format!("circles: {first}; triangles: {}", rest.join(", ")),
        };
        let style = ("sans-serif", 14).into_text_style(&root).pos(Pos::new(HPos::Left, VPos::Bottom));
        root.draw(&Text::new(note, (20, h as i32 - 40), style)).map_err(e)?;
        root.present().map_err(e)?;
    }
    write_rgb_image(path, w, h, buf)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(ms: f64, err: f64) -> Point {
        Point {
            series: "cube".into(),
            method: "m".into(),
            label: String::new(),
            ms,
            median_error: err,
            mismatch: 0.0,
        }
    }

    #[test]
    fn the_front_keeps_only_settings_nothing_beats() {
        let pts = [point(3.0, 1.0), point(1.0, 4.0), point(2.0, 5.0), point(4.0, 1.0), point(5.0, 0.5)];
        let refs: Vec<&Point> = pts.iter().collect();
        // (2, 5) is slower and worse than (1, 4); (4, 1) slower than (3, 1) and no better.
        assert_eq!(pareto_front(&refs, |p| p.median_error), vec![(1.0, 4.0), (3.0, 1.0), (5.0, 0.5)]);
    }

    #[test]
    fn a_chart_is_drawn_to_a_png() {
        if register_font().is_err() {
            // The chart needs a TrueType font; the bench chart's test says where
            // CI installs one. Without it drawing must fail with NoFont, not panic.
            let dir = tempfile::tempdir().unwrap();
            let e = draw(&dir.path().join("c.png"), "t", "vox", &[point(1.0, 1.0)]).unwrap_err();
            assert!(matches!(e, ChartError::NoFont | ChartError::BadFont), "{e}");
            return;
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("chart.png");
        let mut pts = vec![point(2.0, 1.0), point(8.0, 0.5), point(4.0, 0.0)];
        pts[2].series = "plane".into();
        pts[2].method = "other".into();
        draw(&path, "accuracy", "voxels", &pts).unwrap();
        let img = image::open(&path).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (1400, 640));
        // Both series' colours are on the picture.
        for (r, g, b) in &COLORS[..2] {
            assert!(img.pixels().any(|p| p.0 == [*r, *g, *b]), "colour {r},{g},{b} drawn");
        }
    }
}
