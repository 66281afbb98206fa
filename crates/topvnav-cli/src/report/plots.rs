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

/// Horizontal bars, one a label, the labels on the left in rows of their own (long names,
/// such as failure causes, never run into each other), the first at the top.
pub fn hbar_chart(title: &str, labels: &[String], values: &[f64], colour: RGBColor) -> Result<String> {
    let n = labels.len().max(1);
    let longest = labels.iter().map(|l| l.chars().count()).max().unwrap_or(0) as u32;
    let mut svg = String::new();
    {
        let height = 70 + 30 * n as u32;
        let root = SVGBackend::with_string(&mut svg, (560, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow::anyhow!("{e}"))?;
        let x_max = values.iter().copied().fold(1.0, f64::max) * 1.1;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size((7 * longest + 16).clamp(60, 300))
            .build_cartesian_2d(0.0..x_max, 0.0..n as f64)
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        let labels_owned = labels.to_vec();
        chart
            .configure_mesh()
            .disable_y_mesh()
            .y_labels(4 * n + 1)
            .y_label_formatter(&|y| {
                // Each bar's label once, at its centre; the first bar at the top.
                let k = (y - 0.5).round();
                if (y - 0.5 - k).abs() < 1e-6 && k >= 0.0 && (k as usize) < n {
                    labels_owned.get(n - 1 - k as usize).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .draw()
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        chart
            .draw_series(values.iter().enumerate().map(|(i, v)| {
                let y0 = (n - 1 - i) as f64 + 0.15;
                Rectangle::new([(0.0, y0), (*v, y0 + 0.7)], colour.filled())
            }))
            .map_err(|e| anyhow::anyhow!("{e}"))?;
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The `(x, y)` and text of every `<text>` element of an SVG.
    fn texts(svg: &str) -> Vec<(f64, f64, String)> {
        svg.split("<text")
            .skip(1)
            .filter_map(|t| {
                let num = |k: &str| t.split(&format!("{k}=\"")).nth(1)?.split('"').next()?.parse::<f64>().ok();
                let body = t.split('>').nth(1)?.split('<').next()?.trim().to_string();
                Some((num("x")?, num("y")?, body))
            })
            .collect()
    }

    #[test]
    fn failure_cause_labels_each_have_a_row_of_their_own() {
        let causes: Vec<String> =
            ["stopped_at_false_detection", "stopped_short", "never_saw_goal", "saw_goal_never_reached", "step_limit"]
                .map(String::from)
                .to_vec();
        let svg = hbar_chart("Failure causes", &causes, &[3.0, 10.0, 7.0, 1.0, 0.0], RGBColor(200, 80, 60)).unwrap();
        let t = texts(&svg);
        let mut rows: Vec<(f64, &str)> =
            t.iter().filter(|(_, _, s)| causes.contains(s)).map(|(_, y, s)| (*y, s.as_str())).collect();
        assert_eq!(rows.len(), causes.len(), "every cause is labelled once: {t:?}");
        rows.sort_by(|a, b| a.0.total_cmp(&b.0));
        // Top to bottom in the given order, at least a 12 px line apart.
        assert_eq!(rows.iter().map(|r| r.1).collect::<Vec<_>>(), causes.iter().map(String::as_str).collect::<Vec<_>>());
        for pair in rows.windows(2) {
            assert!(pair[1].0 - pair[0].0 >= 12.0, "{pair:?}");
        }
        // The labels stay inside the picture, on its left.
        assert!(t.iter().filter(|(_, _, s)| causes.contains(s)).all(|(x, _, _)| *x >= 0.0 && *x < 320.0), "{t:?}");
    }
}
