//! PNG output of the plots: the SVG the plot functions write, rendered by `resvg` (on
//! `tiny-skia`) and encoded as PNG.
//!
//! Text is set in Noto Sans (SIL Open Font License; the regular and bold faces shipped as bytes
//! by the `notosans` crate), loaded once into resvg's font database and used for every family
//! the plots ask for (`Helvetica, Arial, sans-serif`). System fonts are never read, so the
//! output is the same on every machine.

/// Why an SVG could not be turned into a PNG.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PngError {
    /// The text is not an SVG document resvg reads.
    #[error("not a drawable SVG: {0}")]
    Svg(String),
    /// The image would have no pixels, or too many.
    #[error("an image of {width} × {height} px cannot be drawn")]
    Size {
        /// Width, px.
        width: f64,
        /// Height, px.
        height: f64,
    },
    /// The PNG encoder failed.
    #[error("PNG encoding failed: {0}")]
    Encode(String),
    /// This build has no PNG support.
    #[error("PNG output needs caudal-io's `png` cargo feature, which this build was compiled without; write .svg instead")]
    Disabled,
}

#[cfg(feature = "png")]
mod imp {
    use std::sync::{Arc, OnceLock};

    use resvg::tiny_skia;
    use resvg::usvg::{self, fontdb};

    use super::PngError;

    /// The family name of the bundled font, as its name table gives it.
    const FAMILY: &str = "Noto Sans";

    /// The font database: the bundled faces only, built once.
    fn fonts() -> Arc<fontdb::Database> {
        static DB: OnceLock<Arc<fontdb::Database>> = OnceLock::new();
        DB.get_or_init(|| {
            let mut db = fontdb::Database::new();
            for face in [notosans::REGULAR_TTF, notosans::BOLD_TTF] {
                db.load_font_source(fontdb::Source::Binary(Arc::new(face)));
            }
            for set in [
                fontdb::Database::set_sans_serif_family,
                fontdb::Database::set_serif_family,
                fontdb::Database::set_monospace_family,
                fontdb::Database::set_cursive_family,
                fontdb::Database::set_fantasy_family,
            ] {
                set(&mut db, FAMILY);
            }
            Arc::new(db)
        })
        .clone()
    }

    pub(crate) fn svg_to_png(svg: &str, scale: f64) -> Result<Vec<u8>, PngError> {
        let opt = usvg::Options {
            font_family: FAMILY.to_string(),
            fontdb: fonts(),
            ..usvg::Options::default()
        };
        let tree = usvg::Tree::from_str(svg, &opt).map_err(|e| PngError::Svg(e.to_string()))?;
        let size = tree.size();
        let (w, h) = (
            (f64::from(size.width()) * scale).ceil(),
            (f64::from(size.height()) * scale).ceil(),
        );
        let too_big = !(w >= 1.0 && h >= 1.0 && w * h <= 1e9);
        let pixmap = if too_big {
            None
        } else {
            tiny_skia::Pixmap::new(w as u32, h as u32)
        };
        let Some(mut pixmap) = pixmap else {
            return Err(PngError::Size {
                width: w,
                height: h,
            });
        };
        let s = scale as f32;
        resvg::render(
            &tree,
            tiny_skia::Transform::from_scale(s, s),
            &mut pixmap.as_mut(),
        );
        pixmap
            .encode_png()
            .map_err(|e| PngError::Encode(e.to_string()))
    }
}

/// Renders an SVG (as this crate's plot functions write it) to PNG bytes, at `scale` pixels
/// per SVG unit.
///
/// # Errors
/// [`PngError`] if the text is not an SVG document, its size is not drawable, or PNG support
/// (the `png` feature) was not compiled in.
#[cfg(feature = "png")]
pub fn svg_to_png(svg: &str, scale: f64) -> Result<Vec<u8>, PngError> {
    imp::svg_to_png(svg, scale)
}

/// Renders an SVG to PNG bytes: not in this build.
///
/// # Errors
/// Always [`PngError::Disabled`]: PNG support is the `png` feature of caudal-io, which was not
/// enabled.
#[cfg(not(feature = "png"))]
pub fn svg_to_png(_svg: &str, _scale: f64) -> Result<Vec<u8>, PngError> {
    Err(PngError::Disabled)
}

#[cfg(all(test, feature = "png"))]
mod tests {
    use super::*;

    /// Decodes our own PNG output back into RGBA pixels (width, height, pixels).
    fn decode(png: &[u8]) -> (u32, u32, Vec<u8>) {
        let p = resvg::tiny_skia::Pixmap::decode_png(png).expect("decode");
        (p.width(), p.height(), p.data().to_vec())
    }

    #[test]
    fn draws_rects_lines_and_text() {
        let svg = "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"40\" height=\"20\" font-family=\"Helvetica, Arial, sans-serif\"><title>t &amp; u</title>\
            <rect x=\"0\" y=\"0\" width=\"40\" height=\"20\" fill=\"white\"/>\
            <rect x=\"0\" y=\"0\" width=\"10\" height=\"10\" fill=\"#ff0000\"/>\
            <line x1=\"20\" y1=\"0\" x2=\"20\" y2=\"20\" stroke=\"black\" stroke-width=\"2\"/>\
            <text x=\"26\" y=\"15\" font-size=\"12\" font-weight=\"bold\">H</text></svg>";
        let (w, h, px) = decode(&svg_to_png(svg, 1.0).expect("png"));
        assert_eq!((w, h), (40, 20));
        let at = |i: usize, j: usize| &px[4 * (j * 40 + i)..4 * (j * 40 + i) + 3];
        assert_eq!(at(5, 5), [255, 0, 0]);
        assert_eq!(at(19, 5), [0, 0, 0]);
        assert_eq!(at(15, 15), [255, 255, 255]);
        // The bundled font draws the glyph: dark pixels where the H stands.
        let inked = (26..40)
            .flat_map(|i| (0..20).map(move |j| (i, j)))
            .filter(|&(i, j)| at(i, j)[0] < 128)
            .count();
        assert!(inked > 10, "text drew {inked} dark pixels");
        // Twice the scale, twice the size.
        let (w, h, _) = decode(&svg_to_png(svg, 2.0).expect("png"));
        assert_eq!((w, h), (80, 40));
    }

    #[test]
    fn refuses_what_is_not_svg() {
        assert!(matches!(svg_to_png("hello", 1.0), Err(PngError::Svg(_))));
    }
}
