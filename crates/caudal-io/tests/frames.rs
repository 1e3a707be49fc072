//! Frames (numeric and text columns) through CSV and Parquet, as `caudal sweep` writes its
//! results with an `error` column; x–y plots; PNG output of the plots.

use std::path::{Path, PathBuf};

use caudal_io::{
    plot_heatmap, plot_xy, read_csv, read_csv_frame, read_frame, read_parquet_frame,
    write_csv_frame, write_parquet, write_parquet_frame, Frame, IoError, Table, TextColumn,
    XySeries,
};

fn dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("frames-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("create test dir");
    d
}

fn sample() -> Frame {
    Frame {
        table: Table::new()
            .with("case", vec![0.0, 1.0, 2.0])
            .with("fin.length_m", vec![0.1, 0.2, 0.3])
            .with("speed_m_s", vec![0.05, f64::NAN, -1e-300]),
        text: vec![TextColumn {
            name: "error".into(),
            values: vec![
                String::new(),
                "servo \"limit\", at 3 Hz\nsecond line".into(),
                "  padded ".into(),
            ],
        }],
    }
}

fn same_frame(a: &Frame, b: &Frame) {
    assert_eq!(a.text, b.text);
    assert_eq!(a.table.width(), b.table.width());
    for (x, y) in a.table.columns.iter().zip(&b.table.columns) {
        assert_eq!(x.name, y.name);
        let bits = |v: &[f64]| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&x.values), bits(&y.values), "{}", x.name);
    }
}

#[test]
fn csv_frames_round_trip() {
    let d = dir("csv");
    let p = d.join("results.csv");
    write_csv_frame(&p, &sample()).expect("write");
    let back = read_csv_frame(&p).expect("read");
    same_frame(&sample(), &back);
    assert_eq!(back.len(), 3);
    assert_eq!(back.text_column("error").expect("error")[0], "");
    // The numeric reader refuses the text column; the frame reader is the way in.
    assert!(matches!(
        read_csv(&p),
        Err(IoError::BadNumber { .. }) | Err(IoError::Format { .. })
    ));
}

#[test]
fn csv_frames_read_the_sweep_format() {
    // As caudal sweep appends rows: the error last, quoted when present, empty otherwise.
    let d = dir("sweep");
    let p = d.join("results.csv");
    std::fs::write(
        &p,
        "case,frequency_hz,speed_m_s,error\r\n0,1.5,0.12,\n1,2,NaN,\"servos cannot reach 2 Hz, max 1.8\"\n\n2,2.5,,\n",
    )
    .expect("write");
    let f = read_frame(&p).expect("read");
    assert_eq!(
        f.table.names().collect::<Vec<_>>(),
        ["case", "frequency_hz", "speed_m_s"]
    );
    let speed = f.table.column("speed_m_s").expect("speed");
    assert_eq!(speed[0], 0.12);
    assert!(speed[1].is_nan() && speed[2].is_nan());
    assert_eq!(
        f.text_column("error").expect("error"),
        ["", "servos cannot reach 2 Hz, max 1.8", ""]
    );

    // An error column that is empty throughout carries no numbers: it stays text.
    std::fs::write(&p, "case,speed_m_s,error\n0,0.1,\n1,0.2,\n").expect("write");
    let f = read_csv_frame(&p).expect("read");
    assert_eq!(f.table.width(), 2);
    assert_eq!(f.text_column("error").expect("error"), ["", ""]);

    std::fs::write(&p, "a,b\n1,2,3\n").expect("write");
    let e = read_csv_frame(&p).expect_err("ragged");
    assert!(e.to_string().contains("line 2 has 3 fields"), "{e}");
    std::fs::write(&p, "a,b\n1,\"open\n").expect("write");
    assert!(read_csv_frame(&p).is_err());
}

#[test]
fn parquet_frames_round_trip() {
    let d = dir("parquet");
    let p = d.join("results.parquet");
    write_parquet_frame(&p, &sample()).expect("write");
    same_frame(&sample(), &read_parquet_frame(&p).expect("read"));
    same_frame(&sample(), &read_frame(&p).expect("read by extension"));

    // A numeric-only file (as write_parquet writes it) reads as a frame without text.
    let q = d.join("numeric.parquet");
    write_parquet(&q, &sample().table).expect("write numeric");
    let f = read_frame(&q).expect("read");
    same_frame(
        &Frame {
            table: sample().table,
            text: Vec::new(),
        },
        &f,
    );

    let e = write_parquet_frame(&p, &Frame::default()).expect_err("no columns");
    assert!(matches!(e, IoError::InvalidTable { .. }), "{e}");
}

#[test]
fn xy_plot_marks_points() {
    let d = dir("xy");
    let p = d.join("xy.svg");
    let series = [
        XySeries::new("a", vec![1.0, 2.0, 4.0], vec![0.1, 0.3, 0.2]),
        XySeries::new("b & c", vec![1.5, 3.0, 3.5], vec![0.2, f64::NAN, 0.25]),
    ];
    plot_xy(&p, "t", "x (m)", "y (m/s)", &series).expect("plot");
    let svg = std::fs::read_to_string(&p).expect("read");
    assert!(svg.starts_with("<svg ") && svg.trim_end().ends_with("</svg>"));
    assert_eq!(svg.matches("class=\"marker\"").count(), 5);
    assert!(svg.contains("data-label=\"b &amp; c\""));
    assert!(svg.contains(">x (m)</text>") && svg.contains(">y (m/s)</text>"));
    let bad = [XySeries::new("a", vec![1.0], vec![])];
    assert!(matches!(
        plot_xy(&p, "t", "x", "y", &bad),
        Err(IoError::InvalidPlot { .. })
    ));
}

/// PNG output (the default `png` feature).
#[cfg(feature = "png")]
mod png {
    use super::*;

    /// Width and height from a PNG's IHDR chunk.
    fn png_size(bytes: &[u8]) -> (u32, u32) {
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        assert_eq!(&bytes[12..16], b"IHDR");
        let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
        (be(&bytes[16..20]), be(&bytes[20..24]))
    }

    #[test]
    fn png_follows_the_extension() {
        let d = dir("png");
        let t: Vec<f64> = (0..5000).map(|i| f64::from(i) * 1e-3).collect();
        let y: Vec<f64> = t.iter().map(|t| (7.0 * t).sin()).collect();
        let p = d.join("panels.PNG");
        let started = std::time::Instant::now();
        caudal_io::plot_panels(
            &p,
            "speed °",
            "t (s)",
            &t,
            &[caudal_io::Panel::new(
                "v (m/s)",
                vec![caudal_io::Series::new("v", y)],
            )],
        )
        .expect("plot");
        assert!(started.elapsed().as_secs_f64() < 5.0, "PNG too slow");
        let bytes = std::fs::read(&p).expect("read");
        assert_eq!(png_size(&bytes), (1800, 680));

        let h = d.join("heat.png");
        let z = vec![vec![1.0, 2.0], vec![3.0, f64::NAN]];
        plot_heatmap(&h, "z", "x", &[0.0, 1.0], "y", &[0.0, 1.0], &z, "z (W)").expect("heat");
        assert_eq!(png_size(&std::fs::read(&h).expect("read")), (1800, 1140));
        let mut left: Vec<String> = std::fs::read_dir(&d)
            .expect("list")
            .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
            .collect();
        left.sort();
        assert_eq!(
            left,
            ["heat.png", "panels.PNG"],
            "temporary file left behind"
        );
    }
}

/// Without the `png` feature a `.png` path is refused with a message naming the feature.
#[cfg(not(feature = "png"))]
#[test]
fn png_needs_the_feature() {
    let d = dir("no-png");
    let z = vec![vec![1.0]];
    let e =
        plot_heatmap(&d.join("h.png"), "z", "x", &[0.0], "y", &[0.0], &z, "z").expect_err("no png");
    assert!(e.to_string().contains("`png`"), "{e}");
}
