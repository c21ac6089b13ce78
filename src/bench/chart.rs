//! The benchmark as a grouped bar chart (Mrays/s per traversal, one group per
//! model and resolution), the graphical companion of Table 5.1 (thesis 5.3).

use super::Record;
use crate::render::chart::{register_font, ChartError};
use crate::render::output::write_rgb_image;
use std::path::Path;

const BAR_COLORS: [(u8, u8, u8); 6] =
    [(31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189), (140, 86, 75)];

/// Draws the records' Mrays/s as a bar chart into the PNG `path`.
pub fn draw(path: &Path, records: &[Record]) -> Result<(), ChartError> {
    let (threads, cpu) = records.first().map_or((0, String::new()), |r| (r.threads, r.cpu.clone()));
    use plotters::prelude::*;
    use plotters::style::text_anchor::{HPos, Pos, VPos};

    register_font()?;

    let mut groups: Vec<(String, u32, u32)> = Vec::new();
    let mut algos: Vec<&str> = Vec::new();
    for r in records {
        if !groups.iter().any(|g| (&g.0, g.1, g.2) == (&r.model, r.width, r.height)) {
            groups.push((r.model.clone(), r.width, r.height));
        }
        if !algos.contains(&r.algo) {
            algos.push(r.algo);
        }
    }
    let ymax = records.iter().map(|r| r.mrays_per_s).fold(0.0f64, f64::max).max(1e-3) * 1.2;
    let (w, h) = (1200u32, 700u32);
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let e = ChartError::draw;
        root.fill(&WHITE).map_err(e)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(format!("svocast traversals: Mrays/s ({threads} threads, {cpu})"), ("sans-serif", 22))
            .margin(20)
            .x_label_area_size(50)
            .y_label_area_size(70)
            .build_cartesian_2d(0f64..groups.len() as f64, 0f64..ymax)
            .map_err(e)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(groups.len().max(1))
            .x_label_formatter(&|_| String::new())
            .y_desc("Mrays/s")
            .label_style(("sans-serif", 15))
            .draw()
            .map_err(e)?;
        let bw = 0.8 / algos.len().max(1) as f64;
        for (ai, algo) in algos.iter().enumerate() {
            let (r, g, b) = BAR_COLORS[ai % BAR_COLORS.len()];
            let color = RGBColor(r, g, b);
            // Each of this traversal's records, placed in its (model, resolution) group.
            let placed: Vec<(f64, f64)> = records
                .iter()
                .filter(|rec| rec.algo == *algo)
                .filter_map(|rec| {
                    let gi = groups
                        .iter()
                        .position(|g| (&g.0, g.1, g.2) == (&rec.model, rec.width, rec.height))?;
                    Some((gi as f64 + 0.1 + ai as f64 * bw, rec.mrays_per_s))
                })
                .collect();
            let bars = placed
                .iter()
                .map(|&(x0, v)| Rectangle::new([(x0, 0.0), (x0 + bw * 0.95, v)], color.filled()));
            chart
                .draw_series(bars)
                .map_err(e)?
                .label(*algo)
                .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 14, y + 6)], color.filled()));
            let values = placed.iter().map(|&(x0, v)| {
                let style =
                    ("sans-serif", 13).into_text_style(&root).pos(Pos::new(HPos::Center, VPos::Bottom));
                Text::new(format!("{v:.1}"), (x0 + 0.5 * bw, v), style)
            });
            chart.draw_series(values).map_err(e)?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .label_font(("sans-serif", 16))
            .draw()
            .map_err(e)?;
        for (gi, (model, gw, gh)) in groups.iter().enumerate() {
            let (px, py) = chart.backend_coord(&(gi as f64 + 0.5, 0.0));
            let style = ("sans-serif", 16).into_text_style(&root).pos(Pos::new(HPos::Center, VPos::Top));
            root.draw(&Text::new(format!("{model}, {gw}x{gh}"), (px, py + 8), style)).map_err(e)?;
        }
        root.present().map_err(e)?;
    }
    write_rgb_image(path, w, h, buf)?;
    Ok(())
}
