//! The report's SVG plots (plotters' SVG backend): grouped bars and histograms.

use anyhow::Result;
use plotters::prelude::*;

/// Grouped vertical bars: one group per label, one bar per series, on 0 … `y_max`.
pub fn bar_chart(title: &str, labels: &[String], series: &[(&str, Vec<f64>, RGBColor)], y_max: f64) -> Result<String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (560, 320)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow::anyhow!("{e}"))?;
        let n = labels.len().max(1);
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(60)
            .y_label_area_size(40)
            .build_cartesian_2d(0.0..n as f64, 0.0..y_max)
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        let labels_owned = labels.to_vec();
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(4 * n + 1)
            .x_label_formatter(&|x| {
                // Label each bar group once, at its centre.
                let k = (x - 0.5).round();
                if (x - 0.5 - k).abs() < 1e-6 && k >= 0.0 {
                    labels_owned.get(k as usize).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .draw()
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        let k = series.len().max(1) as f64;
        for (si, (name, values, colour)) in series.iter().enumerate() {
            let c = *colour;
            chart
                .draw_series(values.iter().enumerate().map(|(i, v)| {
                    let x0 = i as f64 + 0.1 + 0.8 * si as f64 / k;
                    Rectangle::new([(x0, 0.0), (x0 + 0.8 / k, *v)], c.filled())
                }))
                .map_err(|e| anyhow::anyhow!("{e}"))?
                .label(*name)
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 10, y + 5)], c.filled()));
        }
        if series.len() > 1 {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()
                .map_err(|e| anyhow::anyhow!("{e}"))?;
        }
        root.present().map_err(|e| anyhow::anyhow!("{e}"))?;
    }
    Ok(svg)
}

/// A histogram of `values` in `bins` bins over `lo` … `hi`.
pub fn histogram(title: &str, values: &[f64], lo: f64, hi: f64, bins: usize) -> Result<String> {
    let mut counts = vec![0f64; bins];
    for v in values {
        let k = (((v - lo) / (hi - lo)) * bins as f64).floor().clamp(0.0, bins as f64 - 1.0) as usize;
        counts[k] += 1.0;
    }
    let labels: Vec<String> = (0..bins).map(|k| format!("{:.2}", lo + (hi - lo) * k as f64 / bins as f64)).collect();
    let max = counts.iter().copied().fold(1.0, f64::max);
    bar_chart(title, &labels, &[("episodes", counts, RGBColor(70, 110, 200))], max * 1.1)
}
