//! Plots as hand-written SVG (no plotting dependency): stacked line panels, x–y line plots with
//! markers, body-shape filmstrips and heat maps.
//!
//! The output is plain SVG 1.1 text starting with `<svg`, viewable in any browser. Every
//! function checks its input, renders to a string and writes the file atomically. A path ending in `.png` gets the same figure as a PNG image
//! instead, rasterised at twice the SVG's size by [`crate::svg_to_png`] (cargo feature `png`,
//! on by default; without it such a path is an [`IoError::InvalidPlot`]).
//!
//! Conventions shared by the plots:
//! - axis ranges come from the finite data; non-finite values are left out (in line plots they
//!   break the line, in heat maps the cell is drawn grey);
//! - tick values are "nice" (1, 2 or 5 times a power of ten) and labelled numerically;
//! - each contiguous run of at least two finite points of a line is one `<polyline>`; a lone
//!   finite point between gaps is drawn as a small `<circle>`. So a series without gaps is
//!   exactly one `<polyline>` element.

use std::fmt::Write as _;
use std::path::Path;

use crate::atomic::write_bytes_atomic;
use crate::IoError;

/// One line of a [`Panel`]: a label (shown in the legend) and one y value per x value.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Series {
    /// The legend label, e.g. `"simulated"`.
    pub label: String,
    /// The y values, as many as the plot's x values; non-finite values break the line.
    pub values: Vec<f64>,
}

impl Series {
    /// A series with the given label and values.
    #[must_use]
    pub fn new(label: impl Into<String>, values: Vec<f64>) -> Self {
        Self {
            label: label.into(),
            values,
        }
    }
}

/// One panel of [`plot_panels`]: a y axis label (with unit) and the series drawn against it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Panel {
    /// The y axis label, e.g. `"speed (m/s)"`.
    pub y_label: String,
    /// The lines drawn in this panel; a legend is shown when there are two or more.
    pub series: Vec<Series>,
}

impl Panel {
    /// A panel with the given y label and series.
    #[must_use]
    pub fn new(y_label: impl Into<String>, series: Vec<Series>) -> Self {
        Self {
            y_label: y_label.into(),
            series,
        }
    }
}

/// One frame of [`plot_snapshots`]: a caption and the body's midline as (x, y) points in metres,
/// head first.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Snapshot {
    /// The caption drawn under the frame, e.g. `"t = 0.25 T"`.
    pub caption: String,
    /// The midline points in metres, head first; non-finite points break the line.
    pub points: Vec<[f64; 2]>,
}

impl Snapshot {
    /// A snapshot with the given caption and points.
    #[must_use]
    pub fn new(caption: impl Into<String>, points: Vec<[f64; 2]>) -> Self {
        Self {
            caption: caption.into(),
            points,
        }
    }
}

/// Line colours (the Tableau 10 palette), used in order and then repeated.
pub(crate) const PALETTE: [&str; 10] = [
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
    "#bcbd22", "#17becf",
];

/// Viridis sampled at nine evenly spaced points; [`colormap`] interpolates linearly between them.
const VIRIDIS: [[u8; 3]; 9] = [
    [0x44, 0x01, 0x54],
    [0x47, 0x2d, 0x7b],
    [0x3b, 0x52, 0x8b],
    [0x2c, 0x72, 0x8e],
    [0x21, 0x91, 0x8c],
    [0x28, 0xae, 0x80],
    [0x5e, 0xc9, 0x62],
    [0xad, 0xdc, 0x30],
    [0xfd, 0xe7, 0x25],
];

/// Fill of heat-map cells whose value is not finite.
const MISSING_FILL: &str = "#d9d9d9";

const FONT: &str = "font-family=\"Helvetica, Arial, sans-serif\"";

// ---------------------------------------------------------------------------------------------
// Small helpers

/// Escapes text for use in SVG content and attribute values.
fn esc(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for ch in s.chars() {
        match ch {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            // Control characters other than tab/newline are not allowed in XML 1.0.
            c if (c as u32) < 0x20 && c != '\t' && c != '\n' => out.push(' '),
            c => out.push(c),
        }
    }
    out
}

/// The colour of `t` in [0, 1] on the viridis-like scale, as `#rrggbb`.
#[must_use]
pub fn colormap(t: f64) -> String {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let pos = t * (VIRIDIS.len() - 1) as f64;
    let i = (pos.floor() as usize).min(VIRIDIS.len() - 2);
    let f = pos - i as f64;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    let mix = |k: usize| {
        let v = f64::from(a[k]) + (f64::from(b[k]) - f64::from(a[k])) * f;
        v.round().clamp(0.0, 255.0) as u8
    };
    format!("#{:02x}{:02x}{:02x}", mix(0), mix(1), mix(2))
}

/// Minimum and maximum of the finite values, if any.
fn finite_range(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// Widens an empty or degenerate range so that it can be mapped to pixels.
fn widen(range: Option<(f64, f64)>) -> (f64, f64) {
    match range {
        None => (0.0, 1.0),
        Some((lo, hi)) if hi > lo && (hi - lo).is_finite() => (lo, hi),
        Some((lo, _)) => {
            let d = if lo == 0.0 { 1.0 } else { lo.abs() * 0.1 };
            (lo - d, lo + d)
        }
    }
}

/// A "nice" step (1, 2 or 5 times a power of ten) giving about `target` intervals over `span`.
pub(crate) fn nice_step(span: f64, target: f64) -> f64 {
    let raw = span / target.max(1.0);
    if !(raw.is_finite() && raw > 0.0) {
        return 1.0;
    }
    let mag = 10f64.powf(raw.log10().floor());
    let norm = raw / mag;
    let m = if norm < 1.5 {
        1.0
    } else if norm < 3.0 {
        2.0
    } else if norm < 7.0 {
        5.0
    } else {
        10.0
    };
    m * mag
}

/// Nice tick values within `[lo, hi]` (about `target` intervals) and the step between them.
fn nice_ticks(lo: f64, hi: f64, target: f64) -> (Vec<f64>, f64) {
    let step = nice_step(hi - lo, target);
    let eps = step * 1e-9;
    let first = ((lo - eps) / step).ceil();
    let last = ((hi + eps) / step).floor();
    let mut ticks = Vec::new();
    if first.is_finite() && last.is_finite() && last >= first && last - first < 1000.0 {
        let mut k = first;
        while k <= last {
            let v = k * step;
            ticks.push(if v.abs() < eps { 0.0 } else { v });
            k += 1.0;
        }
    }
    (ticks, step)
}

/// `[lo, hi]` widened outwards to multiples of a nice step, for value axes.
fn nice_bounds(lo: f64, hi: f64, target: f64) -> (f64, f64) {
    let step = nice_step(hi - lo, target);
    let eps = step * 1e-9;
    let (a, b) = (
        ((lo + eps) / step).floor() * step,
        ((hi - eps) / step).ceil() * step,
    );
    if a.is_finite() && b.is_finite() && b > a {
        (a, b)
    } else {
        (lo, hi)
    }
}

/// A tick label for `v` on an axis whose ticks are `step` apart.
pub(crate) fn tick_label(v: f64, step: f64) -> String {
    if v == 0.0 {
        return "0".to_string();
    }
    let big = v.abs().max(step);
    if (1e-4..1e6).contains(&step) && big < 1e6 {
        let decimals = (-step.log10().floor()).clamp(0.0, 10.0) as usize;
        format!("{v:.decimals$}")
    } else {
        let decimals = (v.abs().log10().floor() - step.log10().floor()).clamp(0.0, 10.0) as usize;
        format!("{v:.decimals$e}")
    }
}

/// `v` with about four significant digits, for colour bar labels.
fn short_number(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let a = v.abs();
    if (1e-3..1e5).contains(&a) {
        let decimals = (3.0 - a.log10().floor()).clamp(0.0, 6.0) as usize;
        let s = format!("{v:.decimals$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        format!("{v:.3e}")
    }
}

/// Pixel coordinate formatting: two decimals are plenty.
fn px(v: f64) -> String {
    format!("{v:.2}")
}

/// A linear map from a data interval onto a pixel interval.
#[derive(Clone, Copy)]
struct Scale {
    d0: f64,
    d1: f64,
    p0: f64,
    p1: f64,
}

impl Scale {
    fn map(&self, v: f64) -> f64 {
        self.p0 + (v - self.d0) / (self.d1 - self.d0) * (self.p1 - self.p0)
    }
}

/// An SVG document under construction.
pub(crate) struct Svg {
    out: String,
}

impl Svg {
    pub(crate) fn new(width: f64, height: f64, title: &str) -> Self {
        let mut out = String::with_capacity(16 * 1024);
        let _ = writeln!(
            out,
            "<svg xmlns=\"http://www.w3.org/2000/svg\" version=\"1.1\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\" {FONT}>",
            w = px(width),
            h = px(height)
        );
        let _ = writeln!(out, "<title>{}</title>", esc(title));
        let _ = writeln!(
            out,
            "<rect x=\"0\" y=\"0\" width=\"{}\" height=\"{}\" fill=\"white\"/>",
            px(width),
            px(height)
        );
        Self { out }
    }

    fn raw(&mut self, s: &str) {
        self.out.push_str(s);
        self.out.push('\n');
    }

    /// Text at (x, y); `anchor` is `start`, `middle` or `end`; `extra` adds attributes.
    pub(crate) fn text(
        &mut self,
        x: f64,
        y: f64,
        anchor: &str,
        size: f64,
        content: &str,
        extra: &str,
    ) {
        let _ = writeln!(
            self.out,
            "<text x=\"{}\" y=\"{}\" text-anchor=\"{anchor}\" font-size=\"{}\"{}{extra}>{}</text>",
            px(x),
            px(y),
            size,
            if extra.is_empty() { "" } else { " " },
            esc(content)
        );
    }

    /// Text rotated by -90° about (x, y): a vertical axis label reading upwards.
    fn vtext(&mut self, x: f64, y: f64, size: f64, content: &str) {
        let extra = format!("transform=\"rotate(-90 {} {})\"", px(x), px(y));
        self.text(x, y, "middle", size, content, &extra);
    }

    pub(crate) fn line(&mut self, x1: f64, y1: f64, x2: f64, y2: f64, style: &str) {
        let _ = writeln!(
            self.out,
            "<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" {style}/>",
            px(x1),
            px(y1),
            px(x2),
            px(y2)
        );
    }

    pub(crate) fn rect(&mut self, x: f64, y: f64, w: f64, h: f64, style: &str) {
        let _ = writeln!(
            self.out,
            "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" {style}/>",
            px(x),
            px(y),
            px(w.max(0.0)),
            px(h.max(0.0))
        );
    }

    fn circle(&mut self, x: f64, y: f64, r: f64, style: &str) {
        let _ = writeln!(
            self.out,
            "<circle cx=\"{}\" cy=\"{}\" r=\"{}\" {style}/>",
            px(x),
            px(y),
            px(r)
        );
    }

    /// Draws a line through `points` (pixels), broken wherever a point is `None`: each run of
    /// two or more points becomes one `<polyline>`, a lone point a small circle.
    fn broken_line(
        &mut self,
        points: impl IntoIterator<Item = Option<(f64, f64)>>,
        stroke: &str,
        width: f64,
    ) {
        let mut run: Vec<(f64, f64)> = Vec::new();
        let flush = |run: &mut Vec<(f64, f64)>, svg: &mut Self| {
            match run.len() {
                0 => {}
                1 => svg.circle(
                    run[0].0,
                    run[0].1,
                    width.max(1.0),
                    &format!("fill=\"{stroke}\""),
                ),
                _ => {
                    let mut pts = String::with_capacity(run.len() * 16);
                    for (i, (x, y)) in run.iter().enumerate() {
                        if i > 0 {
                            pts.push(' ');
                        }
                        let _ = write!(pts, "{},{}", px(*x), px(*y));
                    }
                    let _ = writeln!(
                        svg.out,
                        "<polyline fill=\"none\" stroke=\"{stroke}\" stroke-width=\"{width}\" stroke-linejoin=\"round\" stroke-linecap=\"round\" points=\"{pts}\"/>"
                    );
                }
            }
            run.clear();
        };
        for p in points {
            match p {
                Some(xy) => run.push(xy),
                None => flush(&mut run, self),
            }
        }
        flush(&mut run, self);
    }

    pub(crate) fn finish(mut self) -> String {
        self.out.push_str("</svg>\n");
        self.out
    }
}

pub(crate) fn plot_err(path: &Path, reason: String) -> IoError {
    IoError::InvalidPlot {
        path: path.to_path_buf(),
        reason,
    }
}

/// Rough width in pixels of `text` at `size` (for placing legends).
fn text_width(text: &str, size: f64) -> f64 {
    text.chars().count() as f64 * size * 0.6
}

// ---------------------------------------------------------------------------------------------
// Stacked line panels

const PANEL_WIDTH: f64 = 900.0;
const PANEL_HEIGHT: f64 = 260.0;
const PANEL_LEFT: f64 = 90.0;
const PANEL_RIGHT: f64 = 20.0;
const PANEL_TOP: f64 = 50.0;
const PANEL_GAP: f64 = 30.0;
const PANEL_BOTTOM: f64 = 60.0;

/// Stacked panels sharing the x axis (e.g. speed over time above power over time). Axes with
/// "nice" tick values and numeric tick labels, axis labels, legend when a panel has >1 series,
/// title. Width ~900 px, each panel ~260 px high. Non-finite values break the polyline.
///
/// Every series must have `x.len()` values. The x range is that of the finite x values; each
/// panel's y range is that of its finite values, widened to nice tick values.
///
/// # Errors
/// [`IoError::InvalidPlot`] if a series' length differs from `x.len()`, [`IoError::Write`] if
/// the file cannot be written.
pub fn plot_panels(
    path: &Path,
    title: &str,
    x_label: &str,
    x: &[f64],
    panels: &[Panel],
) -> Result<(), IoError> {
    check_panels(path, x, panels)?;
    write_plot(path, &render_panels(title, x_label, x, panels))
}

/// The SVG text of [`plot_panels`], for embedding (e.g. in an HTML report).
///
/// # Errors
/// [`IoError::InvalidPlot`] (with an empty path) if a series' length differs from `x.len()`.
pub fn svg_panels(
    title: &str,
    x_label: &str,
    x: &[f64],
    panels: &[Panel],
) -> Result<String, IoError> {
    check_panels(Path::new(""), x, panels)?;
    Ok(render_panels(title, x_label, x, panels))
}

fn check_panels(path: &Path, x: &[f64], panels: &[Panel]) -> Result<(), IoError> {
    for (k, panel) in panels.iter().enumerate() {
        for s in &panel.series {
            if s.values.len() != x.len() {
                return Err(plot_err(
                    path,
                    format!(
                        "panel {} ({:?}), series {:?} has {} values but x has {}",
                        k + 1,
                        panel.y_label,
                        s.label,
                        s.values.len(),
                        x.len()
                    ),
                ));
            }
        }
    }
    Ok(())
}

fn render_panels(title: &str, x_label: &str, x: &[f64], panels: &[Panel]) -> String {
    let n = panels.len().max(1) as f64;
    let height = PANEL_TOP + n * PANEL_HEIGHT + PANEL_BOTTOM - PANEL_GAP;
    let mut svg = Svg::new(PANEL_WIDTH, height, title);
    svg.text(
        PANEL_WIDTH / 2.0,
        30.0,
        "middle",
        18.0,
        title,
        "font-weight=\"bold\"",
    );

    let (x0, x1) = widen(finite_range(x.iter().copied()));
    let xs = Scale {
        d0: x0,
        d1: x1,
        p0: PANEL_LEFT,
        p1: PANEL_WIDTH - PANEL_RIGHT,
    };
    let (xticks, xstep) = nice_ticks(x0, x1, 8.0);
    let grid = "stroke=\"#e5e5e5\" stroke-width=\"1\"";
    let axis = "stroke=\"black\" stroke-width=\"1\"";

    let mut bottom = PANEL_TOP + PANEL_HEIGHT - PANEL_GAP;
    for (k, panel) in panels.iter().enumerate() {
        let top = PANEL_TOP + k as f64 * PANEL_HEIGHT;
        bottom = top + PANEL_HEIGHT - PANEL_GAP;
        let yr = finite_range(panel.series.iter().flat_map(|s| {
            s.values
                .iter()
                .zip(x)
                .filter(|(_, xv)| xv.is_finite())
                .map(|(v, _)| *v)
        }));
        let (ylo, yhi) = widen(yr);
        let (y0, y1) = nice_bounds(ylo, yhi, 5.0);
        let ys = Scale {
            d0: y0,
            d1: y1,
            p0: bottom,
            p1: top,
        };

        // Grid and ticks.
        for &t in &xticks {
            let p = xs.map(t);
            svg.line(p, top, p, bottom, grid);
            svg.line(p, bottom, p, bottom + 5.0, axis);
        }
        let (yticks, ystep) = nice_ticks(y0, y1, 5.0);
        for &t in &yticks {
            let p = ys.map(t);
            svg.line(PANEL_LEFT, p, xs.p1, p, grid);
            svg.line(PANEL_LEFT - 5.0, p, PANEL_LEFT, p, axis);
            svg.text(
                PANEL_LEFT - 8.0,
                p + 4.0,
                "end",
                11.0,
                &tick_label(t, ystep),
                "",
            );
        }
        svg.rect(
            PANEL_LEFT,
            top,
            xs.p1 - PANEL_LEFT,
            bottom - top,
            "fill=\"none\" stroke=\"black\" stroke-width=\"1\"",
        );
        svg.vtext(22.0, (top + bottom) / 2.0, 13.0, &panel.y_label);

        // Lines.
        for (i, s) in panel.series.iter().enumerate() {
            let colour = PALETTE[i % PALETTE.len()];
            svg.raw(&format!(
                "<g class=\"series\" data-label=\"{}\">",
                esc(&s.label)
            ));
            svg.broken_line(
                x.iter().zip(&s.values).map(|(&xv, &yv)| {
                    (xv.is_finite() && yv.is_finite()).then(|| (xs.map(xv), ys.map(yv)))
                }),
                colour,
                1.5,
            );
            svg.raw("</g>");
        }

        // Legend.
        if panel.series.len() > 1 {
            let size = 11.0;
            let w = 42.0
                + panel
                    .series
                    .iter()
                    .map(|s| text_width(&s.label, size))
                    .fold(0.0, f64::max);
            let h = 8.0 + 16.0 * panel.series.len() as f64;
            // The corner whose box covers the fewest data points, top right on ties.
            let corners = [
                (xs.p1 - w - 8.0, top + 8.0),
                (PANEL_LEFT + 8.0, top + 8.0),
                (xs.p1 - w - 8.0, bottom - h - 8.0),
                (PANEL_LEFT + 8.0, bottom - h - 8.0),
            ];
            let covered = |&(cx, cy): &(f64, f64)| {
                panel
                    .series
                    .iter()
                    .flat_map(|s| x.iter().zip(&s.values))
                    .filter(|(xv, yv)| xv.is_finite() && yv.is_finite())
                    .filter(|(&xv, &yv)| {
                        let (p, q) = (xs.map(xv), ys.map(yv));
                        p >= cx && p <= cx + w && q >= cy && q <= cy + h
                    })
                    .count()
            };
            let (lx, ly) = corners
                .iter()
                .min_by_key(|c| covered(c))
                .copied()
                .unwrap_or(corners[0]);
            svg.rect(
                lx,
                ly,
                w,
                h,
                "fill=\"white\" fill-opacity=\"0.85\" stroke=\"#999999\" stroke-width=\"0.8\"",
            );
            for (i, s) in panel.series.iter().enumerate() {
                let colour = PALETTE[i % PALETTE.len()];
                let yy = ly + 12.0 + 16.0 * i as f64;
                svg.line(
                    lx + 8.0,
                    yy,
                    lx + 30.0,
                    yy,
                    &format!("stroke=\"{colour}\" stroke-width=\"2\""),
                );
                svg.text(lx + 36.0, yy + 4.0, "start", size, &s.label, "");
            }
        }
    }

    // Shared x axis: labels under the bottom panel.
    for &t in &xticks {
        svg.text(
            xs.map(t),
            bottom + 18.0,
            "middle",
            11.0,
            &tick_label(t, xstep),
            "",
        );
    }
    svg.text(
        (PANEL_LEFT + xs.p1) / 2.0,
        bottom + 42.0,
        "middle",
        13.0,
        x_label,
        "",
    );
    svg.finish()
}

// ---------------------------------------------------------------------------------------------
// Body-shape snapshots

const SNAP_TARGET_WIDTH: f64 = 900.0;
const SNAP_MARGIN: f64 = 20.0;
const SNAP_MIN_CELL: f64 = 110.0;
const SNAP_MAX_DRAW_HEIGHT: f64 = 220.0;
const SNAP_PAD: f64 = 12.0;
const SNAP_TOP: f64 = 50.0;

/// A strip of body-shape snapshots (like a filmstrip of a swimming fish seen from above): each frame is
/// a polyline of (x, y) points in metres (head first); frames are drawn left to right in equal cells
/// with one shared, equal-aspect scale, each with a caption (e.g. "t = 0.25 T"); the first point of
/// each frame is drawn as a filled circle (the head) of radius `head_radius_m`.
///
/// Each frame is centred horizontally in its cell; vertically all frames share one y range, so
/// lateral excursions compare across frames, and a dashed line marks y = 0 when it is in range.
/// A scale bar under the first cell gives the length scale. The head is drawn at least 1.5 px
/// in radius so that it stays visible. Non-finite points are skipped (breaking the line).
///
/// # Errors
/// [`IoError::InvalidPlot`] if `head_radius_m` is negative or not finite, [`IoError::Write`] if
/// the file cannot be written.
pub fn plot_snapshots(
    path: &Path,
    title: &str,
    frames: &[Snapshot],
    head_radius_m: f64,
) -> Result<(), IoError> {
    if !(head_radius_m.is_finite() && head_radius_m >= 0.0) {
        return Err(plot_err(
            path,
            format!("head radius must be finite and >= 0, got {head_radius_m}"),
        ));
    }
    let svg = render_snapshots(title, frames, head_radius_m);
    write_plot(path, &svg)
}

fn finite_point(p: &[f64; 2]) -> bool {
    p[0].is_finite() && p[1].is_finite()
}

fn render_snapshots(title: &str, frames: &[Snapshot], head_r: f64) -> String {
    // Per-frame x extents (including the head disc) and the shared y extent.
    let extent = |f: &Snapshot| -> Option<(f64, f64, f64, f64)> {
        let mut r: Option<(f64, f64, f64, f64)> = None;
        for (i, p) in f.points.iter().enumerate().filter(|(_, p)| finite_point(p)) {
            let pad = if i == 0 { head_r } else { 0.0 };
            let (a, b, c, d) = (p[0] - pad, p[0] + pad, p[1] - pad, p[1] + pad);
            r = Some(match r {
                None => (a, b, c, d),
                Some((x0, x1, y0, y1)) => (x0.min(a), x1.max(b), y0.min(c), y1.max(d)),
            });
        }
        r
    };
    let extents: Vec<_> = frames.iter().map(extent).collect();
    let mut span_x = extents
        .iter()
        .flatten()
        .map(|e| e.1 - e.0)
        .fold(0.0, f64::max);
    let (mut y_lo, mut y_hi) = extents
        .iter()
        .flatten()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), e| {
            (lo.min(e.2), hi.max(e.3))
        });
    if y_lo > y_hi {
        (y_lo, y_hi) = (-0.5, 0.5);
    }
    let mut span_y = y_hi - y_lo;
    if !(span_x > 0.0 && span_x.is_finite()) {
        span_x = if span_y > 0.0 && span_y.is_finite() {
            span_y
        } else {
            1.0
        };
    }
    if !(span_y > 0.0 && span_y.is_finite()) {
        // A straight body: give it a tenth of its length of room, centred on the line.
        span_y = span_x * 0.1;
        let mid = 0.5 * (y_lo + y_hi);
        (y_lo, y_hi) = (mid - span_y / 2.0, mid + span_y / 2.0);
    }

    let n = frames.len().max(1) as f64;
    let cell_w = ((SNAP_TARGET_WIDTH - 2.0 * SNAP_MARGIN) / n).max(SNAP_MIN_CELL);
    let width = 2.0 * SNAP_MARGIN + n * cell_w;
    let scale = ((cell_w - 2.0 * SNAP_PAD) / span_x).min(SNAP_MAX_DRAW_HEIGHT / span_y);
    let draw_h = span_y * scale;
    let cell_h = draw_h + 2.0 * SNAP_PAD;
    let height = SNAP_TOP + cell_h + 70.0;

    let mut svg = Svg::new(width, height, title);
    svg.text(
        width / 2.0,
        30.0,
        "middle",
        18.0,
        title,
        "font-weight=\"bold\"",
    );
    let colour = PALETTE[0];
    let head_px = (head_r * scale).max(1.5);
    let y_px = |y: f64| SNAP_TOP + SNAP_PAD + (y_hi - y) * scale;

    for (k, frame) in frames.iter().enumerate() {
        let left = SNAP_MARGIN + k as f64 * cell_w;
        svg.rect(
            left + 2.0,
            SNAP_TOP,
            cell_w - 4.0,
            cell_h,
            "fill=\"none\" stroke=\"#dddddd\" stroke-width=\"1\"",
        );
        if y_lo <= 0.0 && 0.0 <= y_hi {
            svg.line(
                left + 4.0,
                y_px(0.0),
                left + cell_w - 4.0,
                y_px(0.0),
                "stroke=\"#bbbbbb\" stroke-width=\"1\" stroke-dasharray=\"4 3\"",
            );
        }
        let centre = left + cell_w / 2.0;
        let mid_x = extents[k].map_or(0.0, |e| 0.5 * (e.0 + e.1));
        let x_px = |x: f64| centre + (x - mid_x) * scale;
        svg.raw(&format!(
            "<g class=\"frame\" data-caption=\"{}\">",
            esc(&frame.caption)
        ));
        svg.broken_line(
            frame
                .points
                .iter()
                .map(|p| finite_point(p).then(|| (x_px(p[0]), y_px(p[1])))),
            colour,
            2.0,
        );
        if let Some(head) = frame.points.first().filter(|p| finite_point(p)) {
            svg.circle(
                x_px(head[0]),
                y_px(head[1]),
                head_px,
                &format!("fill=\"{colour}\""),
            );
        }
        svg.raw("</g>");
        svg.text(
            centre,
            SNAP_TOP + cell_h + 18.0,
            "middle",
            12.0,
            &frame.caption,
            "",
        );
    }

    // Scale bar under the first cell.
    let bar_m = nice_step(span_x, 3.0);
    let bar_px = bar_m * scale;
    let bx = SNAP_MARGIN + 8.0;
    let by = SNAP_TOP + cell_h + 42.0;
    let bar = "stroke=\"black\" stroke-width=\"1.5\"";
    svg.line(bx, by, bx + bar_px, by, bar);
    svg.line(bx, by - 4.0, bx, by + 4.0, bar);
    svg.line(bx + bar_px, by - 4.0, bx + bar_px, by + 4.0, bar);
    svg.text(
        bx + bar_px + 6.0,
        by + 4.0,
        "start",
        11.0,
        &format!("{} m", tick_label(bar_m, bar_m)),
        "",
    );
    svg.finish()
}

// ---------------------------------------------------------------------------------------------
// Heat map

const HEAT_WIDTH: f64 = 900.0;
const HEAT_LEFT: f64 = 90.0;
const HEAT_RIGHT: f64 = 150.0;
const HEAT_TOP: f64 = 50.0;
const HEAT_PLOT_HEIGHT: f64 = 460.0;
const HEAT_BOTTOM: f64 = 60.0;

/// Checks that `v` is finite and strictly monotonic (either direction).
fn check_axis(path: &Path, name: &str, v: &[f64]) -> Result<(), IoError> {
    if v.is_empty() {
        return Err(plot_err(path, format!("{name} is empty")));
    }
    if let Some(i) = v.iter().position(|a| !a.is_finite()) {
        return Err(plot_err(
            path,
            format!("{name}[{i}] = {} is not finite", v[i]),
        ));
    }
    let up = v.windows(2).all(|w| w[1] > w[0]);
    let down = v.windows(2).all(|w| w[1] < w[0]);
    if !(up || down) {
        return Err(plot_err(
            path,
            format!("{name} must be strictly monotonic (increasing or decreasing)"),
        ));
    }
    Ok(())
}

/// Cell edges around the centres `v`: midpoints between neighbours, the outer edges half a
/// spacing beyond the ends (±0.5 around a single value).
fn cell_edges(v: &[f64]) -> Vec<f64> {
    if v.len() == 1 {
        return vec![v[0] - 0.5, v[0] + 0.5];
    }
    let n = v.len();
    let mut e = Vec::with_capacity(n + 1);
    e.push(v[0] - 0.5 * (v[1] - v[0]));
    e.extend(v.windows(2).map(|w| 0.5 * (w[0] + w[1])));
    e.push(v[n - 1] + 0.5 * (v[n - 1] - v[n - 2]));
    e
}

/// A heat map (for later sweeps): `z[i][j]` at `(x[j], y[i])`, a perceptual colour scale (viridis-like
/// interpolation of a few control colours), colour bar with min/max labels, axis labels.
///
/// `x` and `y` are cell centres, finite and strictly monotonic (increasing or decreasing, not
/// necessarily evenly spaced); cells extend half-way to their neighbours. The colour scale spans
/// the finite z values; non-finite cells are drawn light grey.
///
/// # Errors
/// [`IoError::InvalidPlot`] if `x` or `y` is empty, not finite or not monotonic, or `z` is not a
/// `y.len()` × `x.len()` grid; [`IoError::Write`] if the file cannot be written.
#[allow(clippy::too_many_arguments)]
pub fn plot_heatmap(
    path: &Path,
    title: &str,
    x_label: &str,
    x: &[f64],
    y_label: &str,
    y: &[f64],
    z: &[Vec<f64>],
    z_label: &str,
) -> Result<(), IoError> {
    check_axis(path, "x", x)?;
    check_axis(path, "y", y)?;
    if z.len() != y.len() {
        return Err(plot_err(
            path,
            format!("z has {} rows but y has {} values", z.len(), y.len()),
        ));
    }
    if let Some((i, row)) = z.iter().enumerate().find(|(_, r)| r.len() != x.len()) {
        return Err(plot_err(
            path,
            format!("z[{i}] has {} values but x has {}", row.len(), x.len()),
        ));
    }
    let svg = render_heatmap(title, x_label, x, y_label, y, z, z_label);
    write_plot(path, &svg)
}

fn render_heatmap(
    title: &str,
    x_label: &str,
    x: &[f64],
    y_label: &str,
    y: &[f64],
    z: &[Vec<f64>],
    z_label: &str,
) -> String {
    let height = HEAT_TOP + HEAT_PLOT_HEIGHT + HEAT_BOTTOM;
    let mut svg = Svg::new(HEAT_WIDTH, height, title);
    svg.text(
        HEAT_WIDTH / 2.0,
        30.0,
        "middle",
        18.0,
        title,
        "font-weight=\"bold\"",
    );

    let (left, right) = (HEAT_LEFT, HEAT_WIDTH - HEAT_RIGHT);
    let (top, bottom) = (HEAT_TOP, HEAT_TOP + HEAT_PLOT_HEIGHT);
    let xe = cell_edges(x);
    let ye = cell_edges(y);
    let (xe0, xe1) = widen(finite_range(xe.iter().copied()));
    let (ye0, ye1) = widen(finite_range(ye.iter().copied()));
    let xs = Scale {
        d0: xe0,
        d1: xe1,
        p0: left,
        p1: right,
    };
    let ys = Scale {
        d0: ye0,
        d1: ye1,
        p0: bottom,
        p1: top,
    };
    let zr = finite_range(z.iter().flatten().copied());

    svg.raw("<g class=\"cells\" shape-rendering=\"crispEdges\">");
    for (i, row) in z.iter().enumerate() {
        let (ya, yb) = (ys.map(ye[i]), ys.map(ye[i + 1]));
        for (j, &v) in row.iter().enumerate() {
            let (xa, xb) = (xs.map(xe[j]), xs.map(xe[j + 1]));
            let fill = match zr {
                Some((lo, hi)) if v.is_finite() => {
                    let t = if hi > lo { (v - lo) / (hi - lo) } else { 0.5 };
                    colormap(t)
                }
                _ => MISSING_FILL.to_string(),
            };
            // A quarter-pixel overlap hides hairline seams between neighbouring cells.
            svg.rect(
                xa.min(xb),
                ya.min(yb),
                (xb - xa).abs() + 0.25,
                (yb - ya).abs() + 0.25,
                &format!("fill=\"{fill}\""),
            );
        }
    }
    svg.raw("</g>");

    // Axes.
    let axis = "stroke=\"black\" stroke-width=\"1\"";
    svg.rect(
        left,
        top,
        right - left,
        bottom - top,
        "fill=\"none\" stroke=\"black\" stroke-width=\"1\"",
    );
    let (xticks, xstep) = nice_ticks(xe0, xe1, 8.0);
    for &t in &xticks {
        let p = xs.map(t);
        svg.line(p, bottom, p, bottom + 5.0, axis);
        svg.text(p, bottom + 18.0, "middle", 11.0, &tick_label(t, xstep), "");
    }
    let (yticks, ystep) = nice_ticks(ye0, ye1, 6.0);
    for &t in &yticks {
        let p = ys.map(t);
        svg.line(left - 5.0, p, left, p, axis);
        svg.text(left - 8.0, p + 4.0, "end", 11.0, &tick_label(t, ystep), "");
    }
    svg.text(
        (left + right) / 2.0,
        bottom + 42.0,
        "middle",
        13.0,
        x_label,
        "",
    );
    svg.vtext(22.0, (top + bottom) / 2.0, 13.0, y_label);

    // Colour bar.
    let bx = right + 30.0;
    let bw = 18.0;
    let mut defs =
        String::from("<defs><linearGradient id=\"colourbar\" x1=\"0\" y1=\"1\" x2=\"0\" y2=\"0\">");
    for k in 0..VIRIDIS.len() {
        let t = k as f64 / (VIRIDIS.len() - 1) as f64;
        let _ = write!(
            defs,
            "<stop offset=\"{}\" stop-color=\"{}\"/>",
            px(t),
            colormap(t)
        );
    }
    defs.push_str("</linearGradient></defs>");
    svg.raw(&defs);
    svg.rect(
        bx,
        top,
        bw,
        bottom - top,
        "fill=\"url(#colourbar)\" stroke=\"black\" stroke-width=\"0.8\"",
    );
    let (zmin, zmax) = match zr {
        Some((lo, hi)) => (short_number(lo), short_number(hi)),
        None => ("none".to_string(), "none".to_string()),
    };
    svg.text(
        bx + bw + 6.0,
        top + 10.0,
        "start",
        11.0,
        &zmax,
        "class=\"zmax\"",
    );
    svg.text(
        bx + bw + 6.0,
        bottom,
        "start",
        11.0,
        &zmin,
        "class=\"zmin\"",
    );
    svg.vtext(bx + bw + 60.0, (top + bottom) / 2.0, 13.0, z_label);
    svg.finish()
}

// ---------------------------------------------------------------------------------------------
// Scatter/line plot with its own x values per series

/// One series of [`plot_xy`]: a legend label and (x, y) points, drawn in the given order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct XySeries {
    /// The legend label, e.g. `"phase lag 30°"`.
    pub label: String,
    /// The x values of the points.
    pub x: Vec<f64>,
    /// The y values of the points, as many as `x`.
    pub y: Vec<f64>,
}

impl XySeries {
    /// A series with the given label and points.
    #[must_use]
    pub fn new(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Self {
            label: label.into(),
            x,
            y,
        }
    }
}

const XY_WIDTH: f64 = 900.0;
const XY_HEIGHT: f64 = 560.0;
const XY_LEFT: f64 = 90.0;
const XY_RIGHT: f64 = 20.0;
const XY_TOP: f64 = 50.0;
const XY_BOTTOM: f64 = 60.0;

/// Radius in pixels of the point markers of [`plot_xy`].
const MARKER_RADIUS: f64 = 3.5;

/// Series with more points than this are drawn as lines only (a time series), since markers
/// would merge into a band.
const MARKER_MAX_POINTS: usize = 120;

/// A line plot of y against x where each series has its own (possibly non-uniform) x values,
/// e.g. a metric against a swept parameter, one line per value of another parameter. Each
/// finite point is marked with a circle (`class="marker"`; not on series of more than 120
/// points, such as time series) and consecutive finite points are
/// joined (a non-finite point breaks the line); a legend is shown when there are two or more
/// series. Both axes span the finite points, the y axis widened to nice tick values.
///
/// # Errors
/// [`IoError::InvalidPlot`] if a series' `x` and `y` differ in length, [`IoError::Write`] if
/// the file cannot be written.
pub fn plot_xy(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[XySeries],
) -> Result<(), IoError> {
    check_xy(path, series)?;
    write_plot(path, &render_xy(title, x_label, y_label, series))
}

/// The SVG text of [`plot_xy`], for embedding (e.g. in an HTML report).
///
/// # Errors
/// [`IoError::InvalidPlot`] (with an empty path) if a series' `x` and `y` differ in length.
pub fn svg_xy(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[XySeries],
) -> Result<String, IoError> {
    check_xy(Path::new(""), series)?;
    Ok(render_xy(title, x_label, y_label, series))
}

fn check_xy(path: &Path, series: &[XySeries]) -> Result<(), IoError> {
    match series.iter().find(|s| s.x.len() != s.y.len()) {
        Some(s) => Err(plot_err(
            path,
            format!(
                "series {:?} has {} x values but {} y values",
                s.label,
                s.x.len(),
                s.y.len()
            ),
        )),
        None => Ok(()),
    }
}

fn render_xy(title: &str, x_label: &str, y_label: &str, series: &[XySeries]) -> String {
    let mut svg = Svg::new(XY_WIDTH, XY_HEIGHT, title);
    svg.text(
        XY_WIDTH / 2.0,
        30.0,
        "middle",
        18.0,
        title,
        "font-weight=\"bold\"",
    );
    let finite = |s: &XySeries| {
        s.x.iter()
            .zip(&s.y)
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .map(|(x, y)| (*x, *y))
            .collect::<Vec<_>>()
    };
    let points: Vec<(f64, f64)> = series.iter().flat_map(finite).collect();
    let (xlo, xhi) = widen(finite_range(points.iter().map(|p| p.0)));
    // A little room so that the end markers are not cut by the frame.
    let xpad = 0.03 * (xhi - xlo);
    let (x0, x1) = (xlo - xpad, xhi + xpad);
    let (ylo, yhi) = widen(finite_range(points.iter().map(|p| p.1)));
    let ypad = 0.03 * (yhi - ylo);
    let (y0, y1) = nice_bounds(ylo - ypad, yhi + ypad, 6.0);
    let (left, right) = (XY_LEFT, XY_WIDTH - XY_RIGHT);
    let (top, bottom) = (XY_TOP, XY_HEIGHT - XY_BOTTOM);
    let xs = Scale {
        d0: x0,
        d1: x1,
        p0: left,
        p1: right,
    };
    let ys = Scale {
        d0: y0,
        d1: y1,
        p0: bottom,
        p1: top,
    };
    let grid = "stroke=\"#e5e5e5\" stroke-width=\"1\"";
    let axis = "stroke=\"black\" stroke-width=\"1\"";
    let (xticks, xstep) = nice_ticks(x0, x1, 8.0);
    for &t in &xticks {
        let p = xs.map(t);
        svg.line(p, top, p, bottom, grid);
        svg.line(p, bottom, p, bottom + 5.0, axis);
        svg.text(p, bottom + 18.0, "middle", 11.0, &tick_label(t, xstep), "");
    }
    let (yticks, ystep) = nice_ticks(y0, y1, 6.0);
    for &t in &yticks {
        let p = ys.map(t);
        svg.line(left, p, right, p, grid);
        svg.line(left - 5.0, p, left, p, axis);
        svg.text(left - 8.0, p + 4.0, "end", 11.0, &tick_label(t, ystep), "");
    }
    svg.rect(
        left,
        top,
        right - left,
        bottom - top,
        "fill=\"none\" stroke=\"black\" stroke-width=\"1\"",
    );
    svg.text(
        (left + right) / 2.0,
        bottom + 42.0,
        "middle",
        13.0,
        x_label,
        "",
    );
    svg.vtext(22.0, (top + bottom) / 2.0, 13.0, y_label);

    for (i, s) in series.iter().enumerate() {
        let colour = PALETTE[i % PALETTE.len()];
        svg.raw(&format!(
            "<g class=\"series\" data-label=\"{}\">",
            esc(&s.label)
        ));
        let px_points: Vec<Option<(f64, f64)>> =
            s.x.iter()
                .zip(&s.y)
                .map(|(&x, &y)| (x.is_finite() && y.is_finite()).then(|| (xs.map(x), ys.map(y))))
                .collect();
        svg.broken_line(px_points.iter().copied(), colour, 1.5);
        let marked = px_points.len() <= MARKER_MAX_POINTS;
        for (x, y) in px_points.iter().flatten().filter(|_| marked) {
            svg.circle(
                *x,
                *y,
                MARKER_RADIUS,
                &format!(
                    "class=\"marker\" fill=\"{colour}\" stroke=\"white\" stroke-width=\"0.8\""
                ),
            );
        }
        svg.raw("</g>");
    }

    if series.len() > 1 {
        let size = 11.0;
        let w = 42.0
            + series
                .iter()
                .map(|s| text_width(&s.label, size))
                .fold(0.0, f64::max);
        let h = 8.0 + 16.0 * series.len() as f64;
        let corners = [
            (right - w - 8.0, top + 8.0),
            (left + 8.0, top + 8.0),
            (right - w - 8.0, bottom - h - 8.0),
            (left + 8.0, bottom - h - 8.0),
        ];
        // Points and samples along the lines, so that the legend avoids both.
        let samples: Vec<(f64, f64)> = series
            .iter()
            .flat_map(|s| {
                let f = finite(s);
                let joins: Vec<(f64, f64)> = f
                    .windows(2)
                    .flat_map(|w| {
                        (0..20).map(move |k| {
                            let t = f64::from(k) / 20.0;
                            (
                                w[0].0 + (w[1].0 - w[0].0) * t,
                                w[0].1 + (w[1].1 - w[0].1) * t,
                            )
                        })
                    })
                    .collect();
                f.into_iter().chain(joins)
            })
            .collect();
        let covered = |&(cx, cy): &(f64, f64)| {
            samples
                .iter()
                .filter(|(x, y)| {
                    let (px, py) = (xs.map(*x), ys.map(*y));
                    px >= cx - 4.0 && px <= cx + w + 4.0 && py >= cy - 4.0 && py <= cy + h + 4.0
                })
                .count()
        };
        let (lx, ly) = corners
            .iter()
            .copied()
            .min_by_key(|c| covered(c))
            .unwrap_or(corners[0]);
        svg.rect(
            lx,
            ly,
            w,
            h,
            "fill=\"white\" fill-opacity=\"0.9\" stroke=\"#999999\" stroke-width=\"0.8\"",
        );
        for (i, s) in series.iter().enumerate() {
            let colour = PALETTE[i % PALETTE.len()];
            let y = ly + 14.0 + 16.0 * i as f64;
            svg.line(
                lx + 6.0,
                y - 4.0,
                lx + 30.0,
                y - 4.0,
                &format!("stroke=\"{colour}\" stroke-width=\"2\""),
            );
            svg.circle(
                lx + 18.0,
                y - 4.0,
                MARKER_RADIUS,
                &format!("fill=\"{colour}\""),
            );
            svg.text(lx + 36.0, y, "start", size, &s.label, "");
        }
    }
    svg.finish()
}

/// Writes a rendered plot: PNG when `path` ends in `.png` (any case), SVG otherwise.
pub(crate) fn write_plot(path: &Path, svg: &str) -> Result<(), IoError> {
    let png = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("png"));
    if png {
        let bytes =
            crate::raster::svg_to_png(svg, PNG_SCALE).map_err(|e| plot_err(path, e.to_string()))?;
        write_bytes_atomic(path, &bytes)
    } else {
        write_bytes_atomic(path, svg.as_bytes())
    }
}

/// Pixels per SVG unit of PNG output: 2, for sharp text on high-density screens and in print.
const PNG_SCALE: f64 = 2.0;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_steps() {
        assert_eq!(nice_step(10.0, 5.0), 2.0);
        assert_eq!(nice_step(1.0, 10.0), 0.1);
        assert_eq!(nice_step(7.0, 1.0), 10.0);
        let (t, s) = nice_ticks(0.0, 1.0, 5.0);
        assert_eq!(s, 0.2);
        assert_eq!(t.len(), 6);
        assert_eq!(tick_label(t[1], s), "0.2");
        assert_eq!(tick_label(t[5], s), "1.0");
        assert_eq!(tick_label(3e-7, 1e-7), "3e-7");
        assert_eq!(tick_label(2.5e7, 5e6), "2.5e7");
        let (a, b) = nice_bounds(0.13, 0.87, 5.0);
        assert!(
            (a - 0.1).abs() < 1e-12 && (b - 0.9).abs() < 1e-12,
            "{a} {b}"
        );
        let (a, b) = nice_bounds(0.3, 9.2, 5.0);
        assert!(a == 0.0 && b == 10.0, "{a} {b}");
    }

    #[test]
    fn colours() {
        assert_eq!(colormap(0.0), "#440154");
        assert_eq!(colormap(1.0), "#fde725");
        assert_eq!(colormap(0.5), "#21918c");
        assert_eq!(colormap(f64::NAN), "#440154");
    }

    #[test]
    fn escapes() {
        assert_eq!(esc("a<b & \"c\""), "a&lt;b &amp; &quot;c&quot;");
    }

    #[test]
    fn numbers() {
        assert_eq!(short_number(0.123456), "0.1235");
        assert_eq!(short_number(12.0), "12");
        assert_eq!(short_number(1.5e-6), "1.500e-6");
    }

    #[test]
    fn edges() {
        assert_eq!(cell_edges(&[0.0, 1.0, 3.0]), vec![-0.5, 0.5, 2.0, 4.0]);
        assert_eq!(cell_edges(&[2.0]), vec![1.5, 2.5]);
    }
}
