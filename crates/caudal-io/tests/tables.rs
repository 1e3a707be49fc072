//! Round trips of tables through CSV and Parquet, and the errors the readers and writers report.

use std::path::{Path, PathBuf};

use caudal_io::{
    read_csv, read_parquet, write_csv, write_json_atomic, write_parquet, IoError, Table,
};

/// A fresh, empty directory for one test.
fn dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("tables-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("create test dir");
    d
}

/// The names of the files in `dir`, sorted: what a writer left there (no temporary files).
fn files_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .expect("list dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// Awkward values: signed zeros, subnormals, extremes, non-finite, values with long digits.
fn edge_values() -> Vec<f64> {
    vec![
        0.0,
        -0.0,
        1.0,
        -1.5,
        0.1 + 0.2,
        1.0 / 3.0,
        std::f64::consts::PI,
        1e-300,
        5e-324,
        f64::MIN_POSITIVE,
        f64::MAX,
        f64::MIN,
        f64::EPSILON,
        1e16,
        1e15 + 0.3,
        123_456_789.123_456_78,
        9.999_999_999_999_999e-6,
        1e-5,
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ]
}

/// Deterministic pseudo-random bit patterns reinterpreted as f64 (NaNs other than the canonical
/// one are replaced, since their payload is not a number to round-trip).
fn random_values(n: usize, seed: u64) -> Vec<f64> {
    let mut s = seed;
    (0..n)
        .map(|_| {
            s = s
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            let v = f64::from_bits(s ^ (s >> 29));
            if v.is_nan() {
                f64::NAN
            } else {
                v
            }
        })
        .collect()
}

fn sample_table() -> Table {
    let edge = edge_values();
    let n = edge.len();
    let mut t = Table::new();
    t.push("t_s", (0..n).map(|i| i as f64 * 0.01).collect());
    t.push("edge_1", edge);
    t.push("random_1", random_values(n, 7));
    t.push(
        "head_x_m",
        (0..n).map(|i| (i as f64 * 0.3).sin() * 0.05).collect(),
    );
    t
}

fn assert_bit_identical(a: &Table, b: &Table) {
    assert_eq!(a.columns.len(), b.columns.len(), "column count");
    for (ca, cb) in a.columns.iter().zip(&b.columns) {
        assert_eq!(ca.name, cb.name);
        assert_eq!(ca.values.len(), cb.values.len(), "rows of {}", ca.name);
        for (i, (x, y)) in ca.values.iter().zip(&cb.values).enumerate() {
            assert_eq!(
                x.to_bits(),
                y.to_bits(),
                "column {} row {i}: wrote {x:e}, read {y:e}",
                ca.name
            );
        }
    }
}

#[test]
fn table_basics() {
    let t = Table::new()
        .with("a_m", vec![1.0, 2.0])
        .with("b_s", vec![3.0, 4.0]);
    assert_eq!(t.len(), 2);
    assert!(!t.is_empty());
    assert_eq!(t.width(), 2);
    assert_eq!(t.column("b_s"), Some(&[3.0, 4.0][..]));
    assert_eq!(t.column("c"), None);
    assert_eq!(t.names().collect::<Vec<_>>(), ["a_m", "b_s"]);
    assert!(Table::new().is_empty());
}

#[test]
fn csv_round_trip_is_bit_identical() {
    let d = dir("csv-round-trip");
    let path = d.join("run.csv");
    let table = sample_table();
    write_csv(&path, &table).expect("write csv");
    assert_eq!(files_in(&d), ["run.csv"], "temporary file left behind");
    let text = std::fs::read_to_string(&path).expect("read text");
    assert!(text.starts_with("t_s,edge_1,random_1,head_x_m\n"), "{text}");
    assert!(text.contains("NaN") && text.contains("-inf"));
    assert!(
        text.lines().all(|l| l.len() < 120),
        "unreasonably long line (exponent form not used?)"
    );
    let back = read_csv(&path).expect("read csv");
    assert_eq!(back.len(), table.len());
    assert_bit_identical(&table, &back);
}

#[test]
fn csv_random_bits_round_trip() {
    let d = dir("csv-random");
    let path = d.join("random.csv");
    let table = Table::new()
        .with("a", random_values(5000, 1))
        .with("b", random_values(5000, 2));
    write_csv(&path, &table).expect("write");
    assert_bit_identical(&table, &read_csv(&path).expect("read"));
}

#[test]
fn csv_reader_is_lenient_about_layout() {
    let d = dir("csv-lenient");
    let path = d.join("in.csv");
    std::fs::write(&path, "\u{feff}\"t_s\",x_m\r\n0, 1.5\r\n\r\n1e-3,\n").expect("write");
    let t = read_csv(&path).expect("read");
    assert_eq!(t.names().collect::<Vec<_>>(), ["t_s", "x_m"]);
    assert_eq!(t.column("t_s"), Some(&[0.0, 1e-3][..]));
    let x = t.column("x_m").expect("x_m");
    assert_eq!(x[0], 1.5);
    assert!(x[1].is_nan(), "empty field reads as NaN");
}

#[test]
fn empty_tables() {
    let d = dir("empty");
    // No columns: an empty CSV file, which reads back as an empty table.
    let p = d.join("none.csv");
    write_csv(&p, &Table::new()).expect("write");
    assert_eq!(read_csv(&p).expect("read"), Table::new());
    // Columns but no rows keep their names in both formats.
    let t = Table::new().with("t_s", vec![]).with("x_m", vec![]);
    let p = d.join("header.csv");
    write_csv(&p, &t).expect("write");
    assert_eq!(read_csv(&p).expect("read"), t);
    let p = d.join("header.parquet");
    write_parquet(&p, &t).expect("write");
    assert_eq!(read_parquet(&p).expect("read"), t);
}

#[test]
fn parquet_round_trip_is_bit_identical() {
    let d = dir("parquet-round-trip");
    let path = d.join("run.parquet");
    let table = sample_table();
    write_parquet(&path, &table).expect("write parquet");
    assert_eq!(files_in(&d), ["run.parquet"], "temporary file left behind");
    let bytes = std::fs::read(&path).expect("bytes");
    assert_eq!(&bytes[..4], b"PAR1");
    assert_eq!(&bytes[bytes.len() - 4..], b"PAR1");
    let back = read_parquet(&path).expect("read parquet");
    assert_eq!(back.len(), table.len(), "row count");
    assert_eq!(
        back.names().collect::<Vec<_>>(),
        ["t_s", "edge_1", "random_1", "head_x_m"]
    );
    assert_bit_identical(&table, &back);
}

#[test]
fn parquet_many_row_groups() {
    let d = dir("parquet-big");
    let path = d.join("big.parquet");
    let n = caudal_io::ROW_GROUP_ROWS + 1234;
    let table = Table::new().with("v", random_values(n, 3));
    write_parquet(&path, &table).expect("write");
    let back = read_parquet(&path).expect("read");
    assert_eq!(back.len(), n);
    assert_bit_identical(&table, &back);
}

#[test]
fn writes_replace_existing_files() {
    let d = dir("replace");
    let path = d.join("t.csv");
    write_csv(&path, &Table::new().with("a", vec![1.0, 2.0, 3.0])).expect("first");
    write_csv(&path, &Table::new().with("b", vec![4.0])).expect("second");
    assert_eq!(std::fs::read_to_string(&path).expect("read"), "b\n4\n");
    let path = d.join("t.parquet");
    write_parquet(&path, &Table::new().with("a", vec![1.0, 2.0, 3.0])).expect("first");
    write_parquet(&path, &Table::new().with("b", vec![4.0])).expect("second");
    assert_eq!(
        read_parquet(&path).expect("read"),
        Table::new().with("b", vec![4.0])
    );
}

#[test]
fn json_is_written_atomically() {
    let d = dir("json");
    let path = d.join("summary.json");
    let v = serde_json::json!({"speed_m_per_s": 0.25, "name": "tuna"});
    write_json_atomic(&path, &v).expect("write json");
    let text = std::fs::read_to_string(&path).expect("read");
    assert!(text.ends_with("}\n"));
    let back: serde_json::Value = serde_json::from_str(&text).expect("parse");
    assert_eq!(back, v);
    assert_eq!(files_in(&d), ["summary.json"], "temporary file left behind");
}

// ----------------------------------------------------------------------------------------------
// Errors

#[test]
fn reading_a_missing_file_names_the_path() {
    let d = dir("missing");
    for path in [d.join("nope.csv"), d.join("nope.parquet")] {
        let err = if path.extension().is_some_and(|e| e == "csv") {
            read_csv(&path)
        } else {
            read_parquet(&path)
        }
        .expect_err("missing file must fail");
        assert!(matches!(err, IoError::Read { .. }), "{err:?}");
        assert_eq!(err.path(), path);
        let msg = err.to_string();
        assert!(msg.contains(&path.display().to_string()), "{msg}");
    }
}

#[test]
fn mismatched_column_lengths_are_rejected() {
    let d = dir("mismatch");
    let t = Table::new()
        .with("t_s", vec![0.0, 1.0, 2.0])
        .with("x_m", vec![0.0, 1.0]);
    let csv = d.join("bad.csv");
    let parquet = d.join("bad.parquet");
    for (path, result) in [
        (&csv, write_csv(&csv, &t)),
        (&parquet, write_parquet(&parquet, &t)),
    ] {
        let err = result.expect_err("must be rejected");
        match &err {
            IoError::ColumnLength {
                column,
                len,
                first,
                expected,
                ..
            } => {
                assert_eq!((column.as_str(), *len), ("x_m", 2));
                assert_eq!((first.as_str(), *expected), ("t_s", 3));
            }
            other => panic!("unexpected error {other:?}"),
        }
        let msg = err.to_string();
        assert!(
            msg.contains("\"x_m\" has 2 rows") && msg.contains("\"t_s\" has 3"),
            "{msg}"
        );
        assert!(msg.contains(&path.display().to_string()), "{msg}");
        assert!(!path.exists() && files_in(&d).is_empty(), "nothing written");
    }
}

#[test]
fn invalid_names_are_rejected() {
    let d = dir("names");
    let dup = Table::new().with("a", vec![1.0]).with("a", vec![2.0]);
    let err = write_csv(&d.join("dup.csv"), &dup).expect_err("duplicate");
    assert!(matches!(err, IoError::InvalidTable { .. }), "{err:?}");
    let err = write_parquet(&d.join("dup.parquet"), &dup).expect_err("duplicate");
    assert!(matches!(err, IoError::InvalidTable { .. }), "{err:?}");
    let comma = Table::new().with("a,b", vec![1.0]);
    let err = write_csv(&d.join("comma.csv"), &comma).expect_err("comma");
    assert!(err.to_string().contains("a,b"), "{err}");
    let err = write_parquet(&d.join("none.parquet"), &Table::new()).expect_err("no columns");
    assert!(matches!(err, IoError::InvalidTable { .. }), "{err:?}");
}

#[test]
fn bad_number_names_line_and_column() {
    let d = dir("bad-number");
    let path = d.join("bad.csv");
    std::fs::write(&path, "t_s,x_m\n0,1\n0.1,1.2.3\n").expect("write");
    let err = read_csv(&path).expect_err("bad number");
    match &err {
        IoError::BadNumber {
            line,
            column,
            name,
            text,
            ..
        } => {
            assert_eq!((*line, *column), (3, 2));
            assert_eq!(name, "x_m");
            assert_eq!(text, "1.2.3");
        }
        other => panic!("unexpected error {other:?}"),
    }
    let msg = err.to_string();
    assert!(
        msg.contains("line 3") && msg.contains("column 2") && msg.contains("x_m"),
        "{msg}"
    );
    assert!(msg.contains(&path.display().to_string()), "{msg}");
}

#[test]
fn wrong_field_count_names_the_line() {
    let d = dir("field-count");
    let path = d.join("ragged.csv");
    std::fs::write(&path, "a,b\n1,2\n3\n").expect("write");
    let err = read_csv(&path).expect_err("ragged");
    assert!(matches!(err, IoError::Format { .. }), "{err:?}");
    assert!(err.to_string().contains("line 3 has 1 fields"), "{err}");
    std::fs::write(&path, "a,b\n1,2,3\n").expect("write");
    let err = read_csv(&path).expect_err("ragged");
    assert!(err.to_string().contains("line 2 has 3 fields"), "{err}");
}

#[test]
fn non_parquet_file_is_a_parquet_error() {
    let d = dir("not-parquet");
    let path = d.join("fake.parquet");
    std::fs::write(&path, "t_s\n1\n").expect("write");
    let err = read_parquet(&path).expect_err("not parquet");
    assert!(matches!(err, IoError::Parquet { .. }), "{err:?}");
    assert!(err.to_string().contains("fake.parquet"), "{err}");
}

#[test]
fn writing_into_a_missing_directory_names_the_path() {
    let d = dir("no-dir");
    let path = d.join("does/not/exist.csv");
    let err = write_csv(&path, &Table::new().with("a", vec![1.0])).expect_err("no dir");
    assert!(matches!(err, IoError::Write { .. }), "{err:?}");
    assert!(err.to_string().contains("exist.csv"), "{err}");
}

/// Regression: the temporary file of an atomic write was `<path>.tmp`, shared by two writers of
/// the same path, so one could rename the other's half-written file into place. Each writer
/// now has a temporary file of its own: concurrent writes all succeed, the file ends up as one
/// of them whole, and no temporary file is left.
#[test]
fn concurrent_atomic_writes_do_not_share_a_temporary_file() {
    let d = dir("concurrent");
    let path = d.join("same.csv");
    let rows = 20_000;
    std::thread::scope(|s| {
        for k in 0..4 {
            let path = &path;
            s.spawn(move || {
                let t = Table::new().with("k", vec![f64::from(k); rows]);
                for _ in 0..3 {
                    write_csv(path, &t).expect("write");
                }
            });
        }
    });
    let back = read_csv(&path).expect("read");
    let v = back.column("k").expect("k");
    assert_eq!(v.len(), rows);
    assert!(v.iter().all(|x| *x == v[0]), "rows of two writers mixed");
    assert_eq!(files_in(&d), ["same.csv"], "temporary file left behind");
}

/// Regression: files written through `tempfile` were readable by their owner only (its
/// temporary files are created 0o600); an output file gets the mode `File::create` gives.
#[cfg(unix)]
#[test]
fn written_files_have_the_usual_mode() {
    use std::os::unix::fs::PermissionsExt as _;
    let d = dir("mode");
    let plain = d.join("plain.txt");
    std::fs::write(&plain, "x").expect("plain");
    let path = d.join("t.csv");
    write_csv(&path, &Table::new().with("a", vec![1.0])).expect("write");
    let mode = |p: &Path| std::fs::metadata(p).expect("meta").permissions().mode() & 0o777;
    assert_eq!(mode(&path), mode(&plain));
}
