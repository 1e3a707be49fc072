//! Bar charts: panels side by side, one bar per category in each (e.g. the time and the energy
//! of each case of a modulation test, thesis Fig. 4.21).
//!
//! Each panel's value axis starts at 0 and ends at a nice tick value above the tallest bar,
//! with room for the bar's value printed above it. A non-finite value draws no bar (its
//! category is still labelled). Bars take the palette's colours by category, so a category has
//! the same colour in every panel.

use std::path::Path;

use crate::svg::{nice_step, plot_err, tick_label, write_plot, Svg, PALETTE};
use crate::IoError;

/// One category of a bar chart: its label under the bars and an optional second, grey line.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BarCategory {
    /// The label under the category's bars.
    pub label: String,
    /// A second, smaller grey line under the label (empty: none).
    pub sublabel: String,
}

impl BarCategory {
    /// A category labelled `label`, with a grey `sublabel` line (may be empty).
    pub fn new(label: impl Into<String>, sublabel: impl Into<String>) -> Self {
        Self {
            label: label.into(),
            sublabel: sublabel.into(),
        }
    }
}

/// One panel of a bar chart: its heading and one value per category.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BarPanel {
    /// The heading above the panel, with the unit (e.g. `"total time (s)"`).
    pub label: String,
    /// One value per category (non-finite: no bar).
    pub values: Vec<f64>,
}

impl BarPanel {
    /// A panel headed `label` with one value per category.
    pub fn new(label: impl Into<String>, values: Vec<f64>) -> Self {
        Self {
            label: label.into(),
            values,
        }
    }
}

const BAR_PANEL_WIDTH: f64 = 380.0;
const BAR_PANEL_HEIGHT: f64 = 420.0;
const BAR_LEFT: f64 = 70.0;
const BAR_RIGHT: f64 = 20.0;
const BAR_TOP: f64 = 70.0;
const BAR_BOTTOM: f64 = 60.0;

/// Writes a bar chart: `panels` side by side (each ~380 × 420 px), one bar per category, a
/// title above and `note` (may be empty) in grey below. SVG, or PNG for a `.png` path.
///
/// # Errors
/// [`IoError::InvalidPlot`] if a panel has not one value per category, [`IoError::Write`] if
/// the file cannot be written.
pub fn plot_bars(
    path: &Path,
    title: &str,
    categories: &[BarCategory],
    panels: &[BarPanel],
    note: &str,
) -> Result<(), IoError> {
    check_bars(path, categories, panels)?;
    write_plot(path, &render_bars(title, categories, panels, note))
}

/// The SVG text of [`plot_bars`], for embedding.
///
/// # Errors
/// [`IoError::InvalidPlot`] (with an empty path) if a panel has not one value per category.
pub fn svg_bars(
    title: &str,
    categories: &[BarCategory],
    panels: &[BarPanel],
    note: &str,
) -> Result<String, IoError> {
    check_bars(Path::new(""), categories, panels)?;
    Ok(render_bars(title, categories, panels, note))
}

fn check_bars(path: &Path, categories: &[BarCategory], panels: &[BarPanel]) -> Result<(), IoError> {
    if let Some(p) = panels.iter().find(|p| p.values.len() != categories.len()) {
        return Err(plot_err(
            path,
            format!(
                "panel {:?} has {} values for {} categories",
                p.label,
                p.values.len(),
                categories.len()
            ),
        ));
    }
    Ok(())
}

fn render_bars(title: &str, categories: &[BarCategory], panels: &[BarPanel], note: &str) -> String {
    let (pw, ph) = (BAR_PANEL_WIDTH, BAR_PANEL_HEIGHT);
    let width = panels.len().max(1) as f64 * pw;
    let mut svg = Svg::new(width, ph, title);
    svg.text(
        width / 2.0,
        26.0,
        "middle",
        16.0,
        title,
        "font-weight=\"bold\"",
    );
    let n = categories.len().max(1);
    for (pi, panel) in panels.iter().enumerate() {
        let x0 = pi as f64 * pw + BAR_LEFT;
        let x1 = (pi + 1) as f64 * pw - BAR_RIGHT;
        let (y0, y1) = (ph - BAR_BOTTOM, BAR_TOP);
        let vmax = panel
            .values
            .iter()
            .copied()
            .filter(|v| v.is_finite())
            .fold(0.0, f64::max);
        let step = nice_step(if vmax > 0.0 { vmax } else { 1.0 }, 5.0);
        // Room above the tallest bar for its label.
        let mut top_v = (vmax / step).ceil().max(1.0) * step;
        if vmax >= 0.95 * top_v {
            top_v += step;
        }
        let ymap = |v: f64| y0 - v / top_v * (y0 - y1);
        svg.text(
            (x0 + x1) / 2.0,
            BAR_TOP - 14.0,
            "middle",
            13.0,
            &panel.label,
            "",
        );
        let ticks = (top_v / step).round() as usize;
        for k in 0..=ticks {
            let v = k as f64 * step;
            let y = ymap(v);
            svg.line(x0, y, x1, y, "stroke=\"#e5e5e5\" stroke-width=\"1\"");
            svg.text(x0 - 6.0, y + 4.0, "end", 11.0, &tick_label(v, step), "");
        }
        let slot = (x1 - x0) / n as f64;
        for (i, (c, v)) in categories.iter().zip(&panel.values).enumerate() {
            let bx = x0 + slot * (i as f64 + 0.15);
            let bw = slot * 0.7;
            let cx = bx + bw / 2.0;
            if v.is_finite() {
                let yt = ymap(v.max(0.0));
                svg.rect(
                    bx,
                    yt,
                    bw,
                    y0 - yt,
                    &format!("fill=\"{}\"", PALETTE[i % PALETTE.len()]),
                );
                svg.text(cx, yt - 5.0, "middle", 11.0, &format!("{v:.1}"), "");
            }
            // Labels shrink to fit their slot, within readable sizes.
            let fit = |s: &str, lo: f64, hi: f64| {
                (slot * 0.85 / (0.6 * s.chars().count().max(1) as f64)).clamp(lo, hi)
            };
            svg.text(
                cx,
                y0 + 16.0,
                "middle",
                fit(&c.label, 6.0, 11.0),
                &c.label,
                "",
            );
            if !c.sublabel.is_empty() {
                svg.text(
                    cx,
                    y0 + 30.0,
                    "middle",
                    fit(&c.sublabel, 5.0, 9.0),
                    &c.sublabel,
                    "fill=\"#555555\"",
                );
            }
        }
        svg.line(x0, y0, x1, y0, "stroke=\"black\" stroke-width=\"1\"");
        svg.line(x0, y0, x0, y1, "stroke=\"black\" stroke-width=\"1\"");
    }
    if !note.is_empty() {
        svg.text(
            width / 2.0,
            ph - 8.0,
            "middle",
            11.0,
            note,
            "fill=\"#555555\"",
        );
    }
    svg.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_bar_per_finite_value() {
        let cats = [BarCategory::new("a", "1/2"), BarCategory::new("b & c", "")];
        let panels = [
            BarPanel::new("t (s)", vec![3.0, f64::NAN]),
            BarPanel::new("E (J)", vec![0.5, 2.0]),
        ];
        let svg = svg_bars("bars", &cats, &panels, "note").expect("svg");
        // Background plus three bars.
        assert_eq!(svg.matches("<rect ").count(), 4);
        assert!(svg.contains(">b &amp; c</text>") && svg.contains(">note</text>"));
        let bad = [BarPanel::new("x", vec![1.0])];
        assert!(matches!(
            svg_bars("bars", &cats, &bad, ""),
            Err(IoError::InvalidPlot { .. })
        ));
    }
}
