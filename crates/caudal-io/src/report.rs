//! A self-contained HTML report: headings, paragraphs, tables and inline SVG figures in one
//! file with its style sheet, no scripts and no external resources, so that it opens anywhere
//! and can be mailed to a colleague or printed to PDF from a browser.
//!
//! ```
//! use caudal_io::{Block, Report, Section};
//! let mut r = Report::new("tadpole-n3");
//! r.sections.push(Section::new("Parameters").with(Block::KeyValues(vec![
//!     ("head.length_m".into(), "0.25".into()),
//! ])));
//! let html = r.to_html();
//! assert!(html.contains("<h2>Parameters</h2>") && html.contains("head.length_m"));
//! ```

use std::fmt::Write;

/// A report: a title, a line under it, and sections in order.
#[derive(Clone, Debug, Default)]
pub struct Report {
    /// Title (the robot's name, say).
    pub title: String,
    /// One line under the title (what, when, which version).
    pub subtitle: String,
    /// Sections in order.
    pub sections: Vec<Section>,
}

/// One section of a [`Report`].
#[derive(Clone, Debug, Default)]
pub struct Section {
    /// Heading.
    pub heading: String,
    /// Content in order.
    pub blocks: Vec<Block>,
}

/// A piece of content.
#[derive(Clone, Debug)]
pub enum Block {
    /// A paragraph of plain text (escaped).
    Text(String),
    /// Name–value pairs, shown as a two-column table.
    KeyValues(Vec<(String, String)>),
    /// A table with a caption, a header row and body rows (cells are plain text).
    Table {
        /// Caption above the table.
        caption: String,
        /// Column headings.
        header: Vec<String>,
        /// Rows of cells.
        rows: Vec<Vec<String>>,
    },
    /// An SVG figure (the text of an `<svg>` element, e.g. from [`crate::svg_panels`]).
    Figure {
        /// Caption under the figure.
        caption: String,
        /// SVG text.
        svg: String,
    },
    /// Preformatted text (a robot file, a command line).
    Code(String),
}

impl Report {
    /// An empty report with a title.
    pub fn new(title: impl Into<String>) -> Self {
        Report {
            title: title.into(),
            ..Default::default()
        }
    }

    /// The whole HTML document.
    pub fn to_html(&self) -> String {
        let mut h = String::with_capacity(64 * 1024);
        let _ = write!(
            h,
            "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
             <title>{}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n<h1>{}</h1>\n",
            esc(&self.title),
            esc(&self.title)
        );
        if !self.subtitle.is_empty() {
            let _ = writeln!(h, "<p class=\"sub\">{}</p>", esc(&self.subtitle));
        }
        if self.sections.len() > 1 {
            h.push_str("<nav><ol>\n");
            for (k, s) in self.sections.iter().enumerate() {
                let _ = writeln!(h, "<li><a href=\"#s{k}\">{}</a></li>", esc(&s.heading));
            }
            h.push_str("</ol></nav>\n");
        }
        for (k, s) in self.sections.iter().enumerate() {
            let _ = writeln!(h, "<section id=\"s{k}\">\n<h2>{}</h2>", esc(&s.heading));
            for b in &s.blocks {
                block_html(&mut h, b);
            }
            h.push_str("</section>\n");
        }
        h.push_str("</body>\n</html>\n");
        h
    }
}

impl Section {
    /// An empty section.
    pub fn new(heading: impl Into<String>) -> Self {
        Section {
            heading: heading.into(),
            blocks: Vec::new(),
        }
    }

    /// The section with one more block.
    pub fn with(mut self, b: Block) -> Self {
        self.blocks.push(b);
        self
    }
}

fn block_html(h: &mut String, b: &Block) {
    match b {
        Block::Text(t) => {
            let _ = writeln!(h, "<p>{}</p>", esc(t));
        }
        Block::KeyValues(kv) => {
            h.push_str("<table class=\"kv\">\n");
            for (k, v) in kv {
                let _ = writeln!(h, "<tr><th>{}</th><td>{}</td></tr>", esc(k), esc(v));
            }
            h.push_str("</table>\n");
        }
        Block::Table {
            caption,
            header,
            rows,
        } => {
            h.push_str("<table>\n");
            if !caption.is_empty() {
                let _ = writeln!(h, "<caption>{}</caption>", esc(caption));
            }
            h.push_str("<thead><tr>");
            for c in header {
                let _ = write!(h, "<th>{}</th>", esc(c));
            }
            h.push_str("</tr></thead>\n<tbody>\n");
            for r in rows {
                h.push_str("<tr>");
                for c in r {
                    let _ = write!(h, "<td>{}</td>", esc(c));
                }
                h.push_str("</tr>\n");
            }
            h.push_str("</tbody>\n</table>\n");
        }
        Block::Figure { caption, svg } => {
            // An XML declaration is not allowed inside HTML: keep the <svg> element only.
            let start = svg.find("<svg").unwrap_or(0);
            let _ = writeln!(
                h,
                "<figure>\n{}\n<figcaption>{}</figcaption>\n</figure>",
                &svg[start..],
                esc(caption)
            );
        }
        Block::Code(c) => {
            let _ = writeln!(h, "<pre>{}</pre>", esc(c));
        }
    }
}

/// Escape text for HTML element content and attribute values.
fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            c => o.push(c),
        }
    }
    o
}

const STYLE: &str = "body{font-family:system-ui,sans-serif;max-width:960px;margin:2em auto;\
padding:0 1em;color:#222;line-height:1.45}h1{margin-bottom:0}p.sub{color:#666;margin-top:.2em}\
h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:2em}\
table{border-collapse:collapse;margin:1em 0;font-size:.92em}\
th,td{border:1px solid #ccc;padding:.25em .6em;text-align:right}\
th{background:#f3f3f3}table.kv th,table.kv td{text-align:left}\
caption{caption-side:top;text-align:left;font-weight:600;padding-bottom:.3em}\
figure{margin:1em 0}figure svg{max-width:100%;height:auto}\
figcaption{color:#555;font-size:.9em}pre{background:#f6f6f6;padding:.8em;overflow:auto;\
font-size:.85em}nav ol{columns:2}@media print{nav{display:none}}";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_escaped_and_svg_is_inlined_without_declaration() {
        let mut r = Report::new("a <b> & c");
        r.sections.push(
            Section::new("s")
                .with(Block::Text("x < y".into()))
                .with(Block::Figure {
                    caption: "f".into(),
                    svg:
                        "<?xml version=\"1.0\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\"></svg>"
                            .into(),
                }),
        );
        let h = r.to_html();
        assert!(h.contains("<h1>a &lt;b&gt; &amp; c</h1>"));
        assert!(h.contains("<p>x &lt; y</p>"));
        assert!(h.contains("<svg xmlns"));
        assert!(!h.contains("<?xml"));
        assert!(!h.contains("<script"));
    }
}
