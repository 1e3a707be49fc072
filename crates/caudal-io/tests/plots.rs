//! The SVG plots are well-formed XML with the expected elements.

use std::path::{Path, PathBuf};

use caudal_io::{plot_heatmap, plot_panels, plot_snapshots, IoError, Panel, Series, Snapshot};

fn dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("plots-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("create test dir");
    d
}

/// A small XML well-formedness check: tags balance, attributes are quoted, `&` starts an entity,
/// no stray `<` or `>` in text. Returns the root element's name.
fn check_well_formed(svg: &str) -> String {
    let mut stack: Vec<String> = Vec::new();
    let mut root = None;
    let mut rest = svg;
    while let Some(lt) = rest.find('<') {
        check_text(&rest[..lt]);
        rest = &rest[lt..];
        if let Some(after) = rest.strip_prefix("<!--") {
            let end = after.find("-->").expect("unterminated comment");
            rest = &after[end + 3..];
            continue;
        }
        let gt = rest.find('>').expect("unterminated tag");
        let tag = &rest[1..gt];
        rest = &rest[gt + 1..];
        if let Some(name) = tag.strip_prefix('/') {
            let open = stack.pop().expect("closing tag without opening tag");
            assert_eq!(open, name.trim(), "mismatched closing tag");
            if stack.is_empty() {
                assert!(rest.trim().is_empty(), "content after the root element");
            }
            continue;
        }
        let self_closing = tag.ends_with('/');
        let body = tag.trim_end_matches('/');
        let name = body
            .split_whitespace()
            .next()
            .expect("tag name")
            .to_string();
        assert!(
            name.chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == ':'),
            "bad tag name {name:?}"
        );
        check_attributes(&body[name.len()..]);
        if root.is_none() {
            root = Some(name.clone());
        } else {
            assert!(!stack.is_empty(), "second root element {name}");
        }
        if !self_closing {
            stack.push(name);
        }
    }
    assert!(stack.is_empty(), "unclosed elements {stack:?}");
    root.expect("no root element")
}

fn check_text(text: &str) {
    assert!(!text.contains('>'), "stray '>' in text {text:?}");
    check_entities(text);
}

fn check_entities(text: &str) {
    for (i, _) in text.match_indices('&') {
        let ent = &text[i..];
        assert!(
            ["&amp;", "&lt;", "&gt;", "&quot;", "&apos;"]
                .iter()
                .any(|e| ent.starts_with(e)),
            "bare '&' in {text:?}"
        );
    }
}

fn check_attributes(mut attrs: &str) {
    loop {
        attrs = attrs.trim_start();
        if attrs.is_empty() {
            return;
        }
        let eq = attrs.find('=').expect("attribute without value");
        let name = attrs[..eq].trim();
        assert!(
            !name.is_empty() && !name.contains(char::is_whitespace),
            "bad attribute {name:?}"
        );
        let value = attrs[eq + 1..]
            .strip_prefix('"')
            .expect("unquoted attribute");
        let end = value.find('"').expect("unterminated attribute");
        assert!(!value[..end].contains('<'), "'<' in attribute");
        check_entities(&value[..end]);
        attrs = &value[end + 1..];
    }
}

fn count(svg: &str, element: &str) -> usize {
    svg.matches(&format!("<{element} ")).count()
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).expect("read svg")
}

fn assert_basic(svg: &str, title_escaped: &str) {
    assert!(svg.starts_with("<svg"), "{}", &svg[..40.min(svg.len())]);
    assert!(svg.trim_end().ends_with("</svg>"));
    assert_eq!(check_well_formed(svg), "svg");
    assert!(svg.contains(title_escaped), "title missing");
}

#[test]
fn checker_rejects_malformed_input() {
    for bad in [
        "<svg><g></svg>",
        "<svg a=b/>",
        "<svg>a & b</svg>",
        "<svg/><svg/>",
    ] {
        assert!(
            std::panic::catch_unwind(|| check_well_formed(bad)).is_err(),
            "accepted {bad}"
        );
    }
}

#[test]
fn panels_are_well_formed() {
    let d = dir("panels");
    let path = d.join("speed_power.svg");
    let n = 200;
    let t: Vec<f64> = (0..n).map(|i| i as f64 * 0.01).collect();
    let speed: Vec<f64> = t.iter().map(|t| 0.3 * (1.0 - (-t).exp())).collect();
    let model: Vec<f64> = t.iter().map(|t| 0.29 * (1.0 - (-1.1 * t).exp())).collect();
    let power: Vec<f64> = t.iter().map(|t| 2.0 + (6.0 * t).sin()).collect();
    let panels = [
        Panel::new(
            "speed (m/s)",
            vec![
                Series::new("simulated", speed),
                Series::new("model <fit>", model),
            ],
        ),
        Panel::new("power (W)", vec![Series::new("shaft", power)]),
    ];
    plot_panels(
        &path,
        "Tuna & friends: speed and power",
        "t (s)",
        &t,
        &panels,
    )
    .expect("plot");
    let svg = read(&path);
    assert_basic(&svg, "Tuna &amp; friends: speed and power");
    assert_eq!(count(&svg, "polyline"), 3, "one polyline per series");
    assert!(svg.contains("model &lt;fit&gt;"), "legend label escaped");
    assert!(svg.contains("speed (m/s)") && svg.contains("power (W)") && svg.contains("t (s)"));
    // Nice numeric tick labels on the shared x axis.
    assert!(
        svg.contains(">0.4</text>") && svg.contains(">1.8</text>"),
        "x tick labels"
    );
    let height: f64 = svg
        .split("height=\"")
        .nth(1)
        .and_then(|s| s.split('"').next())
        .and_then(|s| s.parse().ok())
        .expect("height");
    assert!(
        (500.0..700.0).contains(&height),
        "two panels of ~260 px: {height}"
    );
}

#[test]
fn non_finite_values_break_the_line() {
    let d = dir("panels-gaps");
    let path = d.join("gaps.svg");
    let x: Vec<f64> = (0..10).map(f64::from).collect();
    let mut y: Vec<f64> = x.iter().map(|v| v * v).collect();
    y[4] = f64::NAN; // splits 0..=3 from 5..=9
    let mut z = x.clone();
    z[1] = f64::INFINITY; // leaves z[0] alone: drawn as a dot
    let panels = [Panel::new(
        "y",
        vec![Series::new("a", y), Series::new("b", z)],
    )];
    plot_panels(&path, "gaps", "x", &x, &panels).expect("plot");
    let svg = read(&path);
    assert_basic(&svg, "gaps");
    assert_eq!(count(&svg, "polyline"), 3);
    assert!(!svg.contains("NaN") && !svg.contains("inf"));
}

#[test]
fn panels_reject_wrong_lengths() {
    let d = dir("panels-bad");
    let path = d.join("bad.svg");
    let panels = [Panel::new("y", vec![Series::new("short", vec![1.0])])];
    let err = plot_panels(&path, "t", "x", &[0.0, 1.0], &panels).expect_err("length");
    assert!(matches!(err, IoError::InvalidPlot { .. }), "{err:?}");
    assert!(err.to_string().contains("short") && err.to_string().contains("bad.svg"));
    assert!(!path.exists());
}

#[test]
fn degenerate_panels_still_render() {
    let d = dir("panels-degenerate");
    let path = d.join("flat.svg");
    let panels = [
        Panel::new("constant", vec![Series::new("c", vec![2.0; 3])]),
        Panel::new("nothing", vec![Series::new("n", vec![f64::NAN; 3])]),
    ];
    plot_panels(&path, "flat", "x", &[1.0, 1.0, 1.0], &panels).expect("plot");
    let svg = read(&path);
    assert_basic(&svg, "flat");
    assert!(!svg.contains("NaN") && !svg.contains("inf"));
    plot_panels(&path, "empty", "x", &[], &[]).expect("plot empty");
    assert_basic(&read(&path), "empty");
}

fn fish(phase: f64, n: usize) -> Vec<[f64; 2]> {
    let length = 0.3;
    (0..n)
        .map(|i| {
            let s = i as f64 / (n - 1) as f64;
            let amp = 0.1 * length * s * s;
            [
                -s * length,
                amp * (2.0 * std::f64::consts::PI * (s - phase)).sin(),
            ]
        })
        .collect()
}

#[test]
fn snapshots_are_well_formed() {
    let d = dir("snapshots");
    let path = d.join("strip.svg");
    let frames: Vec<Snapshot> = (0..4)
        .map(|k| {
            Snapshot::new(
                format!("t = {:.2} T", k as f64 * 0.25),
                fish(k as f64 * 0.25, 21),
            )
        })
        .collect();
    plot_snapshots(&path, "Body shapes over one tail beat", &frames, 0.01).expect("plot");
    let svg = read(&path);
    assert_basic(&svg, "Body shapes over one tail beat");
    assert_eq!(count(&svg, "polyline"), 4, "one polyline per frame");
    assert_eq!(count(&svg, "circle"), 4, "one head per frame");
    for k in 0..4 {
        assert!(svg.contains(&format!("t = {:.2} T", k as f64 * 0.25)));
    }
    assert!(svg.contains(" m</text>"), "scale bar label");
}

#[test]
fn snapshots_handle_odd_input() {
    let d = dir("snapshots-odd");
    let path = d.join("odd.svg");
    let frames = [
        Snapshot::new("empty", vec![]),
        Snapshot::new("straight", vec![[0.0, 0.0], [-0.1, 0.0], [-0.2, 0.0]]),
        Snapshot::new(
            "gap",
            vec![[0.0, 0.0], [f64::NAN, 0.0], [-0.1, 0.01], [-0.2, 0.0]],
        ),
    ];
    plot_snapshots(&path, "odd", &frames, 0.0).expect("plot");
    let svg = read(&path);
    assert_basic(&svg, "odd");
    assert_eq!(count(&svg, "polyline"), 2);
    assert!(!svg.contains("NaN") && !svg.contains("inf"));
    plot_snapshots(&path, "none", &[], 0.01).expect("no frames");
    assert_basic(&read(&path), "none");
    let err = plot_snapshots(&path, "bad", &frames, -1.0).expect_err("negative radius");
    assert!(matches!(err, IoError::InvalidPlot { .. }), "{err:?}");
}

#[test]
fn heatmap_is_well_formed() {
    let d = dir("heatmap");
    let path = d.join("sweep.svg");
    let x: Vec<f64> = (0..12).map(|j| 0.5 + j as f64 * 0.25).collect(); // frequency (Hz)
    let y = vec![0.02, 0.04, 0.08, 0.16, 0.32]; // uneven amplitude spacing
    let mut z: Vec<Vec<f64>> = y
        .iter()
        .map(|a| x.iter().map(|f| a * f * 3.0).collect())
        .collect();
    z[2][3] = f64::NAN;
    plot_heatmap(
        &path,
        "Speed over the (f, A) sweep",
        "f (Hz)",
        &x,
        "A (m)",
        &y,
        &z,
        "U (m/s)",
    )
    .expect("plot");
    let svg = read(&path);
    assert_basic(&svg, "Speed over the (f, A) sweep");
    assert_eq!(count(&svg, "polyline"), 0);
    // One rect per cell, plus background, frame and colour bar.
    assert_eq!(count(&svg, "rect"), 12 * 5 + 3);
    assert!(
        svg.contains("#440154") && svg.contains("#fde725"),
        "ends of the colour scale"
    );
    assert!(svg.contains("#d9d9d9"), "missing cell drawn grey");
    assert!(svg.contains("linearGradient"));
    assert!(svg.contains("class=\"zmin\">0.03</text>"), "min label");
    assert!(svg.contains("class=\"zmax\">3.12</text>"), "max label");
    for label in ["f (Hz)", "A (m)", "U (m/s)"] {
        assert!(svg.contains(label), "{label}");
    }
}

#[test]
fn heatmap_rejects_bad_grids() {
    let d = dir("heatmap-bad");
    let path = d.join("bad.svg");
    let x = [0.0, 1.0];
    let y = [0.0, 1.0];
    let ragged = vec![vec![1.0, 2.0], vec![3.0]];
    let err = plot_heatmap(&path, "t", "x", &x, "y", &y, &ragged, "z").expect_err("ragged");
    assert!(err.to_string().contains("z[1] has 1 values"), "{err}");
    let err = plot_heatmap(
        &path,
        "t",
        "x",
        &[1.0, 0.0, 2.0],
        "y",
        &y,
        &vec![vec![0.0; 3]; 2],
        "z",
    )
    .expect_err("not monotonic");
    assert!(err.to_string().contains("monotonic"), "{err}");
    let err = plot_heatmap(&path, "t", "x", &x, "y", &y, &[vec![0.0; 2]], "z").expect_err("rows");
    assert!(err.to_string().contains("1 rows"), "{err}");
    assert!(!path.exists());
    // A single cell and decreasing axes are fine.
    plot_heatmap(
        &path,
        "one",
        "x",
        &[3.0],
        "y",
        &[2.0, 1.0],
        &[vec![5.0], vec![5.0]],
        "z",
    )
    .expect("single column");
    assert_basic(&read(&path), "one");
}
