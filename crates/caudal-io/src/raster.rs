//! PNG output of the plots: a small rasteriser for exactly the SVG subset that [`crate::svg`]
//! writes, with anti-aliasing, and a PNG encoder.
//!
//! Elements drawn: `rect` (solid or `url(#id)` linear-gradient fill, optional stroke), `line`
//! (with `stroke-dasharray`), `polyline`, `circle`, and `text` (`text-anchor`, `font-size`,
//! `font-weight="bold"`, `transform="rotate(±90 x y)"`). `svg`, `g`, `defs`, `linearGradient`
//! and `stop` are understood, `title` is skipped, anything else is ignored. Colours are `#rgb`,
//! `#rrggbb`, `white`, `black` or `none`.
//!
//! Text uses the pre-rasterised Noto Sans Mono glyphs of the `noto-sans-mono-bitmap` crate
//! (SIL Open Font License; Basic Latin, Latin-1 Supplement and a few specials, so `°`, `²`, `·`
//! and `µ` are there), scaled to the font size, so no system font is needed and the output is
//! the same on every machine. Characters outside those ranges are drawn as `?`.
//!
//! The PNG is 8-bit RGB, compressed with `miniz_oxide` (zlib).

#[cfg(feature = "png")]
mod imp {
    use std::collections::HashMap;

    use noto_sans_mono_bitmap::{get_raster, FontWeight, RasterHeight, RasterizedChar};

    /// An RGB colour with components in [0, 1].
    type Rgb = [f32; 3];

    /// A linear gradient: direction in bounding-box units and colour stops.
    #[derive(Clone, Default)]
    struct Gradient {
        x1: f64,
        y1: f64,
        x2: f64,
        y2: f64,
        stops: Vec<(f64, Rgb)>,
    }

    impl Gradient {
        fn at(&self, t: f64) -> Rgb {
            let t = t.clamp(0.0, 1.0);
            let Some(first) = self.stops.first() else {
                return [0.0; 3];
            };
            if t <= first.0 {
                return first.1;
            }
            for w in self.stops.windows(2) {
                let ((a, ca), (b, cb)) = (w[0], w[1]);
                if t <= b {
                    let f = if b > a {
                        ((t - a) / (b - a)) as f32
                    } else {
                        1.0
                    };
                    return [0, 1, 2].map(|k| ca[k] + (cb[k] - ca[k]) * f);
                }
            }
            self.stops.last().map_or([0.0; 3], |s| s.1)
        }
    }

    /// What a fill is painted with.
    enum Paint<'a> {
        Solid(Rgb),
        /// A gradient over the bounding box (x0, y0, x1, y1) in pixels.
        Gradient(&'a Gradient, [f64; 4]),
    }

    /// The image being drawn: RGB, row-major.
    struct Canvas {
        w: usize,
        h: usize,
        px: Vec<Rgb>,
    }

    impl Canvas {
        fn new(w: usize, h: usize) -> Self {
            Self {
                w,
                h,
                px: vec![[1.0; 3]; w * h],
            }
        }

        fn blend(&mut self, x: usize, y: usize, c: Rgb, a: f32) {
            if a <= 0.0 || x >= self.w || y >= self.h {
                return;
            }
            let a = a.min(1.0);
            let p = &mut self.px[y * self.w + x];
            for k in 0..3 {
                p[k] += (c[k] - p[k]) * a;
            }
        }

        /// Clamped integer pixel range covering [a, b).
        fn span(a: f64, b: f64, n: usize) -> (usize, usize) {
            let lo = a.floor().max(0.0);
            let hi = b.ceil().min(n as f64);
            if hi <= lo {
                (0, 0)
            } else {
                (lo as usize, hi as usize)
            }
        }

        /// Fills the axis-aligned rectangle [x0, x1] × [y0, y1] with exact area coverage.
        fn fill_rect(&mut self, x0: f64, y0: f64, x1: f64, y1: f64, paint: &Paint, alpha: f32) {
            let (x0, x1) = (x0.min(x1), x0.max(x1));
            let (y0, y1) = (y0.min(y1), y0.max(y1));
            let (i0, i1) = Self::span(x0, x1, self.w);
            let (j0, j1) = Self::span(y0, y1, self.h);
            for j in j0..j1 {
                let cy = (y1.min(j as f64 + 1.0) - y0.max(j as f64)).clamp(0.0, 1.0);
                for i in i0..i1 {
                    let cx = (x1.min(i as f64 + 1.0) - x0.max(i as f64)).clamp(0.0, 1.0);
                    let c = match paint {
                        Paint::Solid(c) => *c,
                        Paint::Gradient(g, b) => {
                            let (u, v) = (
                                (i as f64 + 0.5 - b[0]) / (b[2] - b[0]).max(1e-9),
                                (j as f64 + 0.5 - b[1]) / (b[3] - b[1]).max(1e-9),
                            );
                            let (dx, dy) = (g.x2 - g.x1, g.y2 - g.y1);
                            let len2 = (dx * dx + dy * dy).max(1e-12);
                            g.at(((u - g.x1) * dx + (v - g.y1) * dy) / len2)
                        }
                    };
                    self.blend(i, j, c, (cx * cy) as f32 * alpha);
                }
            }
        }

        /// Adds the coverage of a round-capped segment of width `w` to `mask` (maximum).
        fn capsule(&self, mask: &mut HashMap<usize, f32>, a: (f64, f64), b: (f64, f64), w: f64) {
            let r = w / 2.0;
            let (i0, i1) = Self::span(a.0.min(b.0) - r - 1.0, a.0.max(b.0) + r + 1.0, self.w);
            let (j0, j1) = Self::span(a.1.min(b.1) - r - 1.0, a.1.max(b.1) + r + 1.0, self.h);
            let (dx, dy) = (b.0 - a.0, b.1 - a.1);
            let len2 = dx * dx + dy * dy;
            for j in j0..j1 {
                for i in i0..i1 {
                    let (px, py) = (i as f64 + 0.5, j as f64 + 0.5);
                    let t = if len2 > 0.0 {
                        (((px - a.0) * dx + (py - a.1) * dy) / len2).clamp(0.0, 1.0)
                    } else {
                        0.0
                    };
                    let d = ((px - a.0 - t * dx).powi(2) + (py - a.1 - t * dy).powi(2)).sqrt();
                    // Thin lines keep their weight: coverage is capped by the width.
                    let cov = ((r + 0.5 - d).clamp(0.0, 1.0) * w.min(1.0)) as f32;
                    if cov > 0.0 {
                        let e = mask.entry(j * self.w + i).or_insert(0.0);
                        *e = e.max(cov);
                    }
                }
            }
        }

        fn apply_mask(&mut self, mask: &HashMap<usize, f32>, c: Rgb, alpha: f32) {
            for (&k, &a) in mask {
                self.blend(k % self.w, k / self.w, c, a * alpha);
            }
        }

        /// A line through `points` (one stroke: overlapping parts are not darkened twice).
        fn stroke_path(&mut self, points: &[(f64, f64)], w: f64, c: Rgb, alpha: f32) {
            let mut mask = HashMap::new();
            if points.len() == 1 {
                self.capsule(&mut mask, points[0], points[0], w);
            }
            for s in points.windows(2) {
                self.capsule(&mut mask, s[0], s[1], w);
            }
            self.apply_mask(&mask, c, alpha);
        }

        /// A straight line; axis-aligned ones are drawn as crisp rectangles (butt caps).
        fn stroke_line(&mut self, a: (f64, f64), b: (f64, f64), w: f64, c: Rgb, dash: &[f64]) {
            let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
            let segs: Vec<((f64, f64), (f64, f64))> = if dash.len() >= 2 && len > 0.0 {
                let period: f64 = dash.iter().sum();
                let mut out = Vec::new();
                let (mut s, mut k) = (0.0, 0);
                while s < len && period > 0.0 {
                    let e = (s + dash[k % dash.len()]).min(len);
                    if k % 2 == 0 {
                        let p = |t: f64| (a.0 + (b.0 - a.0) * t / len, a.1 + (b.1 - a.1) * t / len);
                        out.push((p(s), p(e)));
                    }
                    s = e;
                    k += 1;
                }
                out
            } else {
                vec![(a, b)]
            };
            for (p, q) in segs {
                if p.1 == q.1 {
                    let h = w / 2.0;
                    self.fill_rect(p.0, p.1 - h, q.0, q.1 + h, &Paint::Solid(c), 1.0);
                } else if p.0 == q.0 {
                    let h = w / 2.0;
                    self.fill_rect(p.0 - h, p.1, q.0 + h, q.1, &Paint::Solid(c), 1.0);
                } else {
                    self.stroke_path(&[p, q], w, c, 1.0);
                }
            }
        }

        fn circle(&mut self, c: (f64, f64), r: f64, fill: Option<Rgb>, stroke: Option<(Rgb, f64)>) {
            let ext = r + stroke.map_or(0.0, |s| s.1) + 1.0;
            let (i0, i1) = Self::span(c.0 - ext, c.0 + ext, self.w);
            let (j0, j1) = Self::span(c.1 - ext, c.1 + ext, self.h);
            for j in j0..j1 {
                for i in i0..i1 {
                    let d =
                        ((i as f64 + 0.5 - c.0).powi(2) + (j as f64 + 0.5 - c.1).powi(2)).sqrt();
                    if let Some(f) = fill {
                        self.blend(i, j, f, (r + 0.5 - d).clamp(0.0, 1.0) as f32);
                    }
                    if let Some((s, w)) = stroke {
                        let cov = (w / 2.0 + 0.5 - (d - r).abs()).clamp(0.0, 1.0) * w.min(1.0);
                        self.blend(i, j, s, cov as f32);
                    }
                }
            }
        }
    }

    // -----------------------------------------------------------------------------------------
    // Text

    const HEIGHTS: [RasterHeight; 4] = [
        RasterHeight::Size16,
        RasterHeight::Size20,
        RasterHeight::Size24,
        RasterHeight::Size32,
    ];

    /// Raster height of the Noto Sans Mono glyphs per em (the crate rasterises 0.6 em wide
    /// cells 0.45 raster heights wide: 9 px at height 20).
    const HEIGHT_PER_EM: f64 = 4.0 / 3.0;

    fn glyph(c: char, h: RasterHeight) -> Option<RasterizedChar> {
        let c = match c {
            '\u{2212}' | '\u{2013}' | '\u{2014}' => '-',
            '\u{2009}' | '\u{202f}' | '\u{00a0}' => ' ',
            c => c,
        };
        get_raster(c, FontWeight::Regular, h).or_else(|| get_raster('?', FontWeight::Regular, h))
    }

    /// Rows from the top of a glyph cell to the baseline (the bottom of `H`).
    fn baseline(h: RasterHeight) -> f64 {
        let Some(g) = get_raster('H', FontWeight::Regular, h) else {
            return h.val() as f64 * 0.75;
        };
        let last = g
            .rows()
            .enumerate()
            .rev()
            .find(|(_, r)| r.iter().any(|&v| v > 100))
            .map(|(i, _)| i)
            .unwrap_or(g.height() * 3 / 4);
        last as f64 + 1.0
    }

    /// A text rendered to a coverage mask, with the anchor point (on the baseline) at
    /// `(ax, ay)` in mask pixels.
    struct TextMask {
        w: usize,
        h: usize,
        a: Vec<f32>,
        ax: f64,
        ay: f64,
    }

    fn render_text(text: &str, em_px: f64, anchor: &str, bold: bool) -> TextMask {
        let want = em_px * HEIGHT_PER_EM;
        // The smallest raster at least as tall as wanted (downscaling keeps detail), else the
        // largest.
        let h = HEIGHTS
            .iter()
            .copied()
            .find(|h| h.val() as f64 >= want * 0.95)
            .unwrap_or(RasterHeight::Size32);
        let k = want / h.val() as f64;
        let cell_w = glyph('M', h).map_or(h.val() as f64 * 0.45, |g| g.width() as f64);
        let n = text.chars().count();
        let adv = cell_w * k;
        let extra = usize::from(bold);
        let w = (adv * n as f64).ceil() as usize + 2 + extra;
        let mh = (h.val() as f64 * k).ceil() as usize + 2;
        let mut a = vec![0.0f32; w * mh];
        for (ci, ch) in text.chars().enumerate() {
            let Some(g) = glyph(ch, h) else { continue };
            let (gw, gh) = (g.width(), g.height());
            let x0 = ci as f64 * adv;
            let i0 = x0.floor() as usize;
            let i1 = ((x0 + gw as f64 * k).ceil() as usize + 1).min(w);
            for j in 0..mh {
                for i in i0..i1 {
                    // Bilinear sample at the destination pixel centre.
                    let sx = (i as f64 + 0.5 - x0) / k - 0.5;
                    let sy = (j as f64 + 0.5) / k - 0.5;
                    let (fx, fy) = (sx.floor(), sy.floor());
                    let (tx, ty) = ((sx - fx) as f32, (sy - fy) as f32);
                    let at = |x: f64, y: f64| -> f32 {
                        if x < 0.0 || y < 0.0 || x >= gw as f64 || y >= gh as f64 {
                            0.0
                        } else {
                            g.pixel(x as usize, y as usize)
                                .map_or(0.0, |v| f32::from(v) / 255.0)
                        }
                    };
                    let v = at(fx, fy) * (1.0 - tx) * (1.0 - ty)
                        + at(fx + 1.0, fy) * tx * (1.0 - ty)
                        + at(fx, fy + 1.0) * (1.0 - tx) * ty
                        + at(fx + 1.0, fy + 1.0) * tx * ty;
                    let p = &mut a[j * w + i];
                    *p = p.max(v);
                }
            }
        }
        if bold {
            for j in 0..mh {
                for i in (1..w).rev() {
                    let left = a[j * w + i - 1];
                    let p = &mut a[j * w + i];
                    *p = p.max(left);
                }
            }
        }
        let width = adv * n as f64;
        let ax = match anchor {
            "middle" => width / 2.0,
            "end" => width,
            _ => 0.0,
        };
        TextMask {
            w,
            h: mh,
            a,
            ax,
            ay: baseline(h) * k,
        }
    }

    /// Draws `m` with its anchor at (x, y), rotated by `quarter_turns` × 90° clockwise.
    fn blit_text(cv: &mut Canvas, m: &TextMask, x: f64, y: f64, quarter_turns: i32, c: Rgb) {
        let (ox, oy) = ((x - m.ax).round() as i64, (y - m.ay).round() as i64);
        let (cx, cy) = (x.round() as i64, y.round() as i64);
        let (ax, ay) = (m.ax.round() as i64, m.ay.round() as i64);
        for j in 0..m.h {
            for i in 0..m.w {
                let v = m.a[j * m.w + i];
                if v <= 0.0 {
                    continue;
                }
                let (du, dv) = (i as i64 - ax, j as i64 - ay);
                let (px, py) = match quarter_turns.rem_euclid(4) {
                    0 => (ox + i as i64, oy + j as i64),
                    1 => (cx - dv, cy + du),
                    2 => (cx - du, cy - dv),
                    _ => (cx + dv, cy - du),
                };
                if px >= 0 && py >= 0 {
                    cv.blend(px as usize, py as usize, c, v);
                }
            }
        }
    }

    // -----------------------------------------------------------------------------------------
    // The SVG subset

    /// One start (or empty-element) tag: its name and attributes.
    struct Tag {
        name: String,
        attrs: Vec<(String, String)>,
        empty: bool,
    }

    impl Tag {
        fn get(&self, k: &str) -> Option<&str> {
            self.attrs
                .iter()
                .find(|(n, _)| n == k)
                .map(|(_, v)| v.as_str())
        }

        fn num(&self, k: &str) -> f64 {
            self.get(k)
                .and_then(|v| v.trim().trim_end_matches("px").parse().ok())
                .unwrap_or(0.0)
        }
    }

    fn unescape(s: &str) -> String {
        if !s.contains('&') {
            return s.to_string();
        }
        let mut out = String::with_capacity(s.len());
        let mut rest = s;
        while let Some(i) = rest.find('&') {
            out.push_str(&rest[..i]);
            rest = &rest[i..];
            let Some(end) = rest.find(';') else { break };
            let ent = &rest[1..end];
            let ch = match ent {
                "amp" => Some('&'),
                "lt" => Some('<'),
                "gt" => Some('>'),
                "quot" => Some('"'),
                "apos" => Some('\''),
                e if e.starts_with("#x") => u32::from_str_radix(&e[2..], 16)
                    .ok()
                    .and_then(char::from_u32),
                e if e.starts_with('#') => e[1..].parse().ok().and_then(char::from_u32),
                _ => None,
            };
            match ch {
                Some(c) => {
                    out.push(c);
                    rest = &rest[end + 1..];
                }
                None => {
                    out.push('&');
                    rest = &rest[1..];
                }
            }
        }
        out.push_str(rest);
        out
    }

    fn parse_tag(body: &str) -> Tag {
        let empty = body.ends_with('/');
        let body = body.trim_end_matches('/');
        let name_end = body.find(|c: char| c.is_whitespace()).unwrap_or(body.len());
        let name = body[..name_end].to_string();
        let mut attrs = Vec::new();
        let mut rest = &body[name_end..];
        loop {
            rest = rest.trim_start();
            let Some(eq) = rest.find('=') else { break };
            let key = rest[..eq].trim().to_string();
            let after = rest[eq + 1..].trim_start();
            let Some(q) = after.chars().next().filter(|c| *c == '"' || *c == '\'') else {
                break;
            };
            let Some(close) = after[1..].find(q) else {
                break;
            };
            attrs.push((key, unescape(&after[1..1 + close])));
            rest = &after[close + 2..];
        }
        Tag { name, attrs, empty }
    }

    fn colour(s: &str) -> Option<Rgb> {
        let s = s.trim();
        let hex = |h: &str| u8::from_str_radix(h, 16).ok().map(|v| f32::from(v) / 255.0);
        match s {
            "none" | "transparent" => None,
            "white" => Some([1.0; 3]),
            "black" => Some([0.0; 3]),
            s if s.len() == 7 && s.starts_with('#') => {
                Some([hex(&s[1..3])?, hex(&s[3..5])?, hex(&s[5..7])?])
            }
            s if s.len() == 4 && s.starts_with('#') => {
                let d = |k: usize| hex(&s[k..=k].repeat(2));
                Some([d(1)?, d(2)?, d(3)?])
            }
            _ => Some([0.0; 3]),
        }
    }

    fn numbers(s: &str) -> Vec<f64> {
        s.split(|c: char| c == ',' || c == '(' || c == ')' || c.is_whitespace())
            .filter_map(|t| t.parse().ok())
            .collect()
    }

    /// Renders the SVG text `svg` (as written by this crate) at `scale` pixels per unit.
    fn rasterise(svg: &str, scale: f64) -> Result<Canvas, String> {
        let mut canvas: Option<Canvas> = None;
        let mut gradients: HashMap<String, Gradient> = HashMap::new();
        let mut current_gradient: Option<String> = None;
        let mut rest = svg;
        while let Some(lt) = rest.find('<') {
            rest = &rest[lt + 1..];
            if rest.starts_with('/') || rest.starts_with('?') || rest.starts_with('!') {
                let Some(gt) = rest.find('>') else { break };
                if rest.starts_with("/linearGradient") {
                    current_gradient = None;
                }
                rest = &rest[gt + 1..];
                continue;
            }
            let Some(gt) = rest.find('>') else {
                return Err("unterminated tag".to_string());
            };
            let tag = parse_tag(&rest[..gt]);
            rest = &rest[gt + 1..];
            let content = |rest: &mut &str, name: &str| -> String {
                let close = format!("</{name}>");
                let end = rest.find(&close).unwrap_or(rest.len());
                let text = unescape(&rest[..end]);
                *rest = &rest[(end + close.len()).min(rest.len())..];
                text
            };
            if tag.name == "svg" {
                let (w, h) = (tag.num("width") * scale, tag.num("height") * scale);
                if !(w >= 1.0 && h >= 1.0 && w * h <= 1e8) {
                    return Err(format!("cannot rasterise an image of {w} × {h} pixels"));
                }
                canvas = Some(Canvas::new(w.ceil() as usize, h.ceil() as usize));
                continue;
            }
            match tag.name.as_str() {
                "title" => {
                    if !tag.empty {
                        let _ = content(&mut rest, "title");
                    }
                    continue;
                }
                "linearGradient" => {
                    let id = tag.get("id").unwrap_or("").to_string();
                    let g = Gradient {
                        x1: tag.get("x1").map_or(0.0, |_| tag.num("x1")),
                        y1: tag.num("y1"),
                        x2: tag.get("x2").map_or(1.0, |_| tag.num("x2")),
                        y2: tag.num("y2"),
                        stops: Vec::new(),
                    };
                    gradients.insert(id.clone(), g);
                    if !tag.empty {
                        current_gradient = Some(id);
                    }
                    continue;
                }
                "stop" => {
                    if let Some(g) = current_gradient
                        .as_ref()
                        .and_then(|id| gradients.get_mut(id))
                    {
                        let c = tag.get("stop-color").and_then(colour).unwrap_or([0.0; 3]);
                        g.stops.push((tag.num("offset"), c));
                    }
                    continue;
                }
                _ => {}
            }
            let Some(cv) = canvas.as_mut() else {
                return Err("drawing before the <svg> element".to_string());
            };
            let s = |v: f64| v * scale;
            let stroke = tag.get("stroke").and_then(colour);
            let sw = tag
                .get("stroke-width")
                .map_or(1.0, |_| tag.num("stroke-width"))
                * scale;
            match tag.name.as_str() {
                "rect" => {
                    let (x, y, w, h) = (
                        s(tag.num("x")),
                        s(tag.num("y")),
                        s(tag.num("width")),
                        s(tag.num("height")),
                    );
                    let alpha = tag
                        .get("fill-opacity")
                        .map_or(1.0, |_| tag.num("fill-opacity"));
                    // Fills snap to whole pixels (crisp edges): neighbouring heat-map cells
                    // then meet without a lighter seam of two partial coverages.
                    let (fx0, fy0, fx1, fy1) =
                        (x.round(), y.round(), (x + w).round(), (y + h).round());
                    let fill = tag.get("fill").unwrap_or("black");
                    if let Some(id) = fill.strip_prefix("url(#").and_then(|f| f.strip_suffix(')')) {
                        if let Some(g) = gradients.get(id) {
                            let b = [fx0, fy0, fx1, fy1];
                            cv.fill_rect(fx0, fy0, fx1, fy1, &Paint::Gradient(g, b), 1.0);
                        }
                    } else if let Some(c) = colour(fill) {
                        cv.fill_rect(fx0, fy0, fx1, fy1, &Paint::Solid(c), alpha as f32);
                    }
                    if let Some(c) = stroke {
                        let hw = sw / 2.0;
                        let p = Paint::Solid(c);
                        cv.fill_rect(x - hw, y - hw, x + w + hw, y + hw, &p, 1.0);
                        cv.fill_rect(x - hw, y + h - hw, x + w + hw, y + h + hw, &p, 1.0);
                        cv.fill_rect(x - hw, y + hw, x + hw, y + h - hw, &p, 1.0);
                        cv.fill_rect(x + w - hw, y + hw, x + w + hw, y + h - hw, &p, 1.0);
                    }
                }
                "line" => {
                    if let Some(c) = stroke {
                        let dash: Vec<f64> = tag
                            .get("stroke-dasharray")
                            .map(numbers)
                            .unwrap_or_default()
                            .into_iter()
                            .map(s)
                            .collect();
                        cv.stroke_line(
                            (s(tag.num("x1")), s(tag.num("y1"))),
                            (s(tag.num("x2")), s(tag.num("y2"))),
                            sw,
                            c,
                            &dash,
                        );
                    }
                }
                "polyline" => {
                    if let Some(c) = stroke {
                        let v = numbers(tag.get("points").unwrap_or(""));
                        let pts: Vec<(f64, f64)> =
                            v.chunks_exact(2).map(|p| (s(p[0]), s(p[1]))).collect();
                        cv.stroke_path(&pts, sw, c, 1.0);
                    }
                }
                "circle" => {
                    let fill = tag.get("fill").map_or(Some([0.0; 3]), colour);
                    cv.circle(
                        (s(tag.num("cx")), s(tag.num("cy"))),
                        s(tag.num("r")),
                        fill,
                        stroke.map(|c| (c, sw)),
                    );
                }
                "text" => {
                    let text = if tag.empty {
                        String::new()
                    } else {
                        content(&mut rest, "text")
                    };
                    let size = tag.get("font-size").map_or(12.0, |_| tag.num("font-size"));
                    let bold = tag.get("font-weight").is_some_and(|w| w == "bold");
                    let anchor = tag.get("text-anchor").unwrap_or("start");
                    let fill = tag.get("fill").map_or(Some([0.0; 3]), colour);
                    let turns = tag
                        .get("transform")
                        .filter(|t| t.trim_start().starts_with("rotate"))
                        .and_then(|t| numbers(t).first().copied())
                        .map_or(0, |deg| (deg / 90.0).round() as i32);
                    if let Some(c) = fill {
                        let m = render_text(&text, s(size), anchor, bold);
                        blit_text(cv, &m, s(tag.num("x")), s(tag.num("y")), turns, c);
                    }
                }
                _ => {}
            }
        }
        canvas.ok_or_else(|| "no <svg> element".to_string())
    }

    // -----------------------------------------------------------------------------------------
    // PNG

    fn crc32(bytes: &[u8]) -> u32 {
        let mut crc = 0xffff_ffffu32;
        for &b in bytes {
            crc ^= u32::from(b);
            for _ in 0..8 {
                let mask = (crc & 1).wrapping_neg();
                crc = (crc >> 1) ^ (0xedb8_8320 & mask);
            }
        }
        !crc
    }

    fn chunk(out: &mut Vec<u8>, kind: &[u8; 4], data: &[u8]) {
        let len = u32::try_from(data.len()).unwrap_or(u32::MAX);
        out.extend_from_slice(&len.to_be_bytes());
        let start = out.len();
        out.extend_from_slice(kind);
        out.extend_from_slice(data);
        let crc = crc32(&out[start..]);
        out.extend_from_slice(&crc.to_be_bytes());
    }

    fn encode_png(cv: &Canvas) -> Vec<u8> {
        let mut raw = Vec::with_capacity((cv.w * 3 + 1) * cv.h);
        for row in cv.px.chunks_exact(cv.w) {
            raw.push(0); // filter: none
            for p in row {
                raw.extend(p.map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8));
            }
        }
        let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
        let mut ihdr = Vec::with_capacity(13);
        ihdr.extend_from_slice(&u32::try_from(cv.w).unwrap_or(0).to_be_bytes());
        ihdr.extend_from_slice(&u32::try_from(cv.h).unwrap_or(0).to_be_bytes());
        ihdr.extend_from_slice(&[8, 2, 0, 0, 0]); // 8-bit RGB, deflate, no interlace
        chunk(&mut out, b"IHDR", &ihdr);
        chunk(
            &mut out,
            b"IDAT",
            &miniz_oxide::deflate::compress_to_vec_zlib(&raw, 6),
        );
        chunk(&mut out, b"IEND", &[]);
        out
    }

    pub(crate) fn svg_to_png(svg: &str, scale: f64) -> Result<Vec<u8>, String> {
        Ok(encode_png(&rasterise(svg, scale)?))
    }

    #[cfg(test)]
    mod tests {
        use super::*;

        #[test]
        fn crc_matches_reference() {
            assert_eq!(crc32(b"IEND"), 0xae42_6082);
            assert_eq!(crc32(b"123456789"), 0xcbf4_3926);
        }

        #[test]
        fn draws_rects_lines_and_text() {
            let svg = "<svg width=\"40\" height=\"20\"><title>t &amp; u</title>\
                <rect x=\"0\" y=\"0\" width=\"10\" height=\"10\" fill=\"#ff0000\"/>\
                <line x1=\"20\" y1=\"0\" x2=\"20\" y2=\"20\" stroke=\"black\" stroke-width=\"2\"/>\
                <text x=\"30\" y=\"15\" font-size=\"12\">H</text></svg>";
            let cv = rasterise(svg, 1.0).expect("rasterise");
            assert_eq!((cv.w, cv.h), (40, 20));
            assert_eq!(cv.px[5 * 40 + 5], [1.0, 0.0, 0.0]);
            assert_eq!(cv.px[5 * 40 + 19], [0.0; 3]);
            assert_eq!(cv.px[15 * 40 + 15], [1.0; 3]);
            let inked = (30..40)
                .flat_map(|i| (0..20).map(move |j| (i, j)))
                .filter(|&(i, j)| cv.px[j * 40 + i][0] < 0.5)
                .count();
            assert!(inked > 10, "text drew {inked} dark pixels");
        }
    }
}

/// Rasterises an SVG written by this crate's plot functions to PNG bytes, at `scale` pixels per
/// SVG unit.
///
/// # Errors
/// A message if the SVG has no `<svg>` element, its size is not drawable, or PNG support (the
/// `png` feature) was not compiled in.
#[cfg(feature = "png")]
pub fn svg_to_png(svg: &str, scale: f64) -> Result<Vec<u8>, String> {
    imp::svg_to_png(svg, scale)
}

/// Rasterises an SVG written by this crate's plot functions to PNG bytes, at `scale` pixels per
/// SVG unit.
///
/// # Errors
/// Always, in this build: PNG support is the `png` feature of caudal-io, which was not enabled.
#[cfg(not(feature = "png"))]
pub fn svg_to_png(_svg: &str, _scale: f64) -> Result<Vec<u8>, String> {
    Err("PNG output needs caudal-io's `png` cargo feature, which this build was compiled without; write .svg instead".to_string())
}
