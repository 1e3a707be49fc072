//! Recognise a file's format from its content (not its name) and read it.
//!
//! [`sniff`] looks at the first lines only:
//!
//! | format | recognised by |
//! |---|---|
//! | [`Format::Motive`] | the first non-blank line's first field is `Format Version` (a Motive CSV export, see [`crate::motive`]) |
//! | [`Format::Track`] | the header (first line that is neither blank nor a `#` comment) has a time column (`t_s`, `time_s`, `t`) and an `x_m` or `x_mm` column (see [`crate::track`]) |
//! | [`Format::LoadCell`] | the header has a time column and a `force_n` or `force_kgf` column (see [`crate::loadcell`]) |
//! | [`Format::Power`] | the header has a time column and a `current_<motor>_a` column (see [`crate::power`]) |
//!
//! The rules are tried in that order, and the first that matches decides: a file that is
//! recognised but malformed is refused with the [`LabError::Format`] of its importer, not
//! reported as unrecognised. Header names are compared without regard to ASCII case or
//! surrounding spaces; a UTF-8 byte-order mark at the start is ignored.
//!
//! [`parse_recording`] and [`read_recording`] sniff and then call the importer;
//! [`LabError::Unrecognised`] lists what was tried when nothing matches.

use std::path::Path;

use crate::data::{MotionTake, Recording};
use crate::error::LabError;
use crate::{loadcell, motive, power, track};

/// A file format caudal reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Format {
    /// OptiTrack Motive CSV export ([`crate::motive`]).
    Motive,
    /// Plain pose CSV: time, x, y, yaw ([`crate::track`]).
    Track,
    /// Load-cell log: time, force and the lever ratio ([`crate::loadcell`]).
    LoadCell,
    /// Power log: time, voltage and current per motor ([`crate::power`]).
    Power,
}

impl Format {
    /// Every format, in the order [`sniff`] tries them.
    pub const ALL: [Format; 4] = [
        Format::Motive,
        Format::Track,
        Format::LoadCell,
        Format::Power,
    ];

    /// Short lower-case name: `"motive"`, `"track"`, `"loadcell"`, `"power"`.
    pub fn name(self) -> &'static str {
        match self {
            Format::Motive => "motive",
            Format::Track => "track",
            Format::LoadCell => "loadcell",
            Format::Power => "power",
        }
    }

    /// What a file of this format starts with (for messages).
    fn signature(self) -> &'static str {
        match self {
            Format::Motive => "first line `Format Version,…` of a Motive CSV export",
            Format::Track => "header `t_s,x_m,y_m,yaw_deg`",
            Format::LoadCell => "header `t_s,force_n`",
            Format::Power => {
                "header `t_s,voltage_1_v,current_1_a,…` or `t_s,voltage_v,current_1_a,…`"
            }
        }
    }
}

impl std::fmt::Display for Format {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The format of `text`, judged from its first lines; `None` if it is none caudal reads.
pub fn sniff(text: &str) -> Option<Format> {
    let first = csv::lines(text).find(|l| !l.text.trim().is_empty())?;
    // Textual test, so that a Motive export with a broken quote later in line 1 is still
    // recognised (and then refused with the line and column at fault).
    let head = first.text.split(',').next().unwrap_or("").trim();
    if head
        .trim_matches('"')
        .eq_ignore_ascii_case("Format Version")
    {
        return Some(Format::Motive);
    }
    // Plain CSV formats: the first line that is not a comment is the header.
    let header = csv::rows(text).next()?.ok()?;
    let names: Vec<String> = header
        .iter()
        .map(|f| f.trim().to_ascii_lowercase())
        .collect();
    if !names.iter().any(|n| csv::is_time_column(n)) {
        return None;
    }
    if names.iter().any(|n| track::is_x_column(n)) {
        Some(Format::Track)
    } else if names.iter().any(|n| loadcell::is_force_column(n)) {
        Some(Format::LoadCell)
    } else if names.iter().any(|n| power::is_current_column(n)) {
        Some(Format::Power)
    } else {
        None
    }
}

/// Recognise the format of `text` and read it.
///
/// `lever_ratio` is passed to [`loadcell::parse_loadcell`] for a load-cell log and ignored
/// otherwise. A [`Format::Track`] file becomes a [`MotionTake`] with one body and no markers,
/// its frame rate estimated from the time stamps.
pub fn parse_recording(
    text: &str,
    lever_ratio: Option<f64>,
) -> Result<(Format, Recording), LabError> {
    let Some(format) = sniff(text) else {
        return Err(unrecognised(text));
    };
    let recording = match format {
        Format::Motive => Recording::Motion(motive::parse_motive(text)?),
        Format::Track => {
            let body = track::parse_track(text)?;
            Recording::Motion(MotionTake {
                frame_rate_hz: csv::rate_from_times(&body.t),
                bodies: vec![body],
                markers: Vec::new(),
            })
        }
        Format::LoadCell => Recording::Force(loadcell::parse_loadcell(text, lever_ratio)?),
        Format::Power => Recording::Power(power::parse_power(text)?),
    };
    Ok((format, recording))
}

/// Read the file at `path`, recognise its format and read it (see [`parse_recording`]).
pub fn read_recording(
    path: &Path,
    lever_ratio: Option<f64>,
) -> Result<(Format, Recording), LabError> {
    let text = csv::read_text(path)?;
    parse_recording(&text, lever_ratio).map_err(|e| e.in_file(path))
}

/// The error for text no importer recognises: what it looked like and what was tried.
fn unrecognised(text: &str) -> LabError {
    let first = csv::lines(text)
        .map(|l| l.text.trim())
        .find(|l| !l.is_empty());
    let looked = match first {
        None => "the file is empty".to_string(),
        Some(l) => format!("first line `{}`", csv::shorten(l, 80)),
    };
    let tried: Vec<String> = Format::ALL
        .iter()
        .map(|f| format!("{} ({})", f.name(), f.signature()))
        .collect();
    LabError::Unrecognised {
        path: std::path::PathBuf::new(),
        message: format!("{looked}; tried {}", tried.join(", ")),
    }
}

/// Text helpers shared by the importers: lines, CSV fields, numbers, time stamps.
pub(crate) mod csv {
    use std::path::Path;

    pub(crate) use caudal_io::{csv_string, Cell, CsvItem, CsvRecord};
    use caudal_io::{CsvReader, CsvSyntaxError};

    use crate::error::LabError;

    /// One line of the input, numbered from 1, without its line break.
    #[derive(Clone, Copy, Debug)]
    pub(crate) struct Line<'a> {
        /// Line number, from 1.
        pub no: usize,
        /// The text, without `\n` or a trailing `\r`.
        pub text: &'a str,
    }

    /// The lines of `text` (split at `\n`, a trailing `\r` removed, a leading byte-order mark
    /// dropped). A final empty line after the last line break is not yielded.
    pub(crate) fn lines(text: &str) -> impl Iterator<Item = Line<'_>> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let body = text.strip_suffix('\n').unwrap_or(text);
        let empty = text.is_empty();
        body.split('\n')
            .enumerate()
            .filter(move |_| !empty)
            .map(|(k, l)| Line {
                no: k + 1,
                text: l.strip_suffix('\r').unwrap_or(l),
            })
    }

    /// The number of the line after the last one (for "the file ends here" errors).
    pub(crate) fn end_line(text: &str) -> usize {
        lines(text).last().map_or(1, |l| l.no + 1)
    }

    /// The rows and comment lines of `text`, read by caudal-io's CSV reader: fields may be
    /// quoted (`"…"`, `""` for a quote, line breaks allowed inside), a broken quote is an
    /// error at its line and column, and a line whose first non-blank character is `#` is a
    /// comment. Blank lines are skipped.
    pub(crate) fn items(text: &str) -> impl Iterator<Item = Result<CsvItem<'_>, LabError>> {
        CsvReader::new(text)
            .with_comments()
            .map(|i| i.map_err(syntax))
    }

    /// The rows of `text` (see [`items`]), comment lines left out.
    pub(crate) fn rows(text: &str) -> impl Iterator<Item = Result<CsvRecord<'_>, LabError>> {
        items(text).filter_map(|i| match i {
            Ok(CsvItem::Record(r)) => Some(Ok(r)),
            Ok(CsvItem::Comment { .. }) => None,
            Err(e) => Some(Err(e)),
        })
    }

    /// The fields of a row, unquoted.
    pub(crate) fn fields<'r>(rec: &'r CsvRecord<'_>) -> Vec<&'r str> {
        rec.iter().collect()
    }

    /// A CSV syntax error as the importers report it.
    fn syntax(e: CsvSyntaxError) -> LabError {
        LabError::format(e.line, e.column, e.kind.to_string())
    }

    /// Check that a row has `width` fields; extra fields are allowed only if empty (as
    /// spreadsheets pad rows). `what` names the row that set the width, for the message.
    pub(crate) fn check_width<S: AsRef<str>>(
        fields: &[S],
        width: usize,
        line_no: usize,
        what: &str,
    ) -> Result<(), LabError> {
        if fields.len() < width {
            return Err(LabError::format(
                line_no,
                fields.len() + 1,
                format!(
                    "expected {width} fields (as many as {what}), found {}",
                    fields.len()
                ),
            ));
        }
        if let Some(k) = fields[width..]
            .iter()
            .position(|f| !f.as_ref().trim().is_empty())
        {
            return Err(LabError::format(
                line_no,
                width + k + 1,
                format!(
                    "expected {width} fields (as many as {what}), found {}",
                    fields.len()
                ),
            ));
        }
        Ok(())
    }

    /// `s` cut to at most `max` characters (with `…` when cut), for messages.
    pub(crate) fn shorten(s: &str, max: usize) -> String {
        match s.char_indices().nth(max) {
            None => s.to_string(),
            Some((i, _)) => format!("{}…", &s[..i]),
        }
    }

    /// A data cell: empty or `NaN` (any case, optionally signed) is a missing sample (`NaN`);
    /// otherwise a finite decimal number. Infinite values and other text are refused.
    pub(crate) fn number(cell: &str, line_no: usize, column: usize) -> Result<f64, LabError> {
        let s = cell.trim();
        if s.is_empty() {
            return Ok(f64::NAN);
        }
        let unsigned = s.strip_prefix(['+', '-']).unwrap_or(s);
        if unsigned.eq_ignore_ascii_case("nan") {
            return Ok(f64::NAN);
        }
        parse_finite(s, line_no, column)
    }

    /// Largest |time stamp|, s: 10⁶ s (11.6 days) — no take or log runs longer.
    pub(crate) const MAX_TIME_S: f64 = 1e6;
    /// Largest |position|, m: 1 km, far beyond any pool or motion-capture volume.
    pub(crate) const MAX_POSITION_M: f64 = 1e3;
    /// Largest |force|, N: 10 kN, a hundred times any load cell of a robot fish.
    pub(crate) const MAX_FORCE_N: f64 = 1e4;
    /// Largest |voltage|, V, and |current|, A, of a servo supply log.
    pub(crate) const MAX_VOLTAGE_V: f64 = 1e3;
    /// Largest |current|, A.
    pub(crate) const MAX_CURRENT_A: f64 = 1e3;

    /// `v` (already in SI units) if it is missing (NaN) or within `±limit`; otherwise refused
    /// naming the line, the column and the physical range (docs/experiments.md).
    pub(crate) fn physical(
        v: f64,
        limit: f64,
        line_no: usize,
        column: usize,
        what: &str,
        unit: &str,
    ) -> Result<f64, LabError> {
        if v.is_nan() || v.abs() <= limit {
            Ok(v)
        } else {
            Err(LabError::format(
                line_no,
                column,
                format!(
                    "{what} {v:.4e} {unit} is outside its physical range (|{what}| ≤ {limit:e} {unit}; docs/experiments.md)"
                ),
            ))
        }
    }

    /// A cell that must hold a finite number (no gap allowed: time stamps, settings).
    pub(crate) fn required_number(
        cell: &str,
        line_no: usize,
        column: usize,
        what: &str,
    ) -> Result<f64, LabError> {
        let s = cell.trim();
        if s.is_empty() {
            return Err(LabError::format(
                line_no,
                column,
                format!("{what} is empty (it cannot be missing)"),
            ));
        }
        let v = parse_finite(s, line_no, column)?;
        if v.is_nan() {
            return Err(LabError::format(
                line_no,
                column,
                format!("{what} is NaN (it cannot be missing)"),
            ));
        }
        Ok(v)
    }

    fn parse_finite(s: &str, line_no: usize, column: usize) -> Result<f64, LabError> {
        // Only plain decimal notation: digits, sign, point, exponent. (Rust's parser would
        // also take "inf" and "infinity".)
        let plain = s
            .bytes()
            .all(|b| b.is_ascii_digit() || matches!(b, b'+' | b'-' | b'.' | b'e' | b'E'));
        let unsigned = s.strip_prefix(['+', '-']).unwrap_or(s);
        if unsigned.eq_ignore_ascii_case("nan") {
            return Ok(f64::NAN);
        }
        match s.parse::<f64>() {
            Ok(v) if plain && v.is_finite() => Ok(v),
            Ok(v) if plain && v.is_infinite() => Err(LabError::format(
                line_no,
                column,
                format!("`{}` is out of range for a number", shorten(s, 40)),
            )),
            _ => Err(LabError::format(
                line_no,
                column,
                format!("expected a number, found `{}`", shorten(s, 40)),
            )),
        }
    }

    /// Checks that time stamps increase strictly from row to row.
    #[derive(Default)]
    pub(crate) struct TimeOrder {
        last: Option<(f64, usize)>,
    }

    impl TimeOrder {
        /// Accept `t` (read at `line_no`, `column`) if it is later than the previous one.
        pub(crate) fn check(
            &mut self,
            t: f64,
            line_no: usize,
            column: usize,
        ) -> Result<(), LabError> {
            if let Some((prev, prev_line)) = self.last {
                if t <= prev {
                    return Err(LabError::format(
                        line_no,
                        column,
                        format!(
                            "time {t:?} s does not come after {prev:?} s (line {prev_line}): \
                             time stamps must increase"
                        ),
                    ));
                }
            }
            self.last = Some((t, line_no));
            Ok(())
        }
    }

    /// Whether a (trimmed, lower-case) header name is a time column: `t_s`, `time_s` or `t`.
    pub(crate) fn is_time_column(name: &str) -> bool {
        matches!(name, "t_s" | "time_s" | "t")
    }

    /// Mean sample rate of strictly increasing time stamps, Hz; 0 when fewer than two or when
    /// it is not finite.
    pub(crate) fn rate_from_times(t: &[f64]) -> f64 {
        match (t.first(), t.last()) {
            (Some(&a), Some(&b)) if t.len() >= 2 => {
                let rate = (t.len() - 1) as f64 / (b - a);
                if rate.is_finite() && rate > 0.0 {
                    rate
                } else {
                    0.0
                }
            }
            _ => 0.0,
        }
    }

    /// A number for a writer: shortest text that reads back to the same `f64`; empty for a
    /// non-finite value (a missing sample).
    pub(crate) fn cell(v: f64) -> Cell<'static> {
        Cell::FiniteOrEmpty(v)
    }

    /// A time stamp for a writer (always written, so a bad one is refused on reading).
    pub(crate) fn time_cell(t: f64) -> Cell<'static> {
        Cell::Num(t)
    }

    /// The text of the file at `path`. Bytes that are not UTF-8 (a Windows code page in a
    /// name, say) are replaced by U+FFFD rather than refused: they cannot be numbers anyway.
    pub(crate) fn read_text(path: &Path) -> Result<String, LabError> {
        let bytes = std::fs::read(path).map_err(|source| LabError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Ok(match String::from_utf8(bytes) {
            Ok(s) => s,
            Err(e) => String::from_utf8_lossy(e.as_bytes()).into_owned(),
        })
    }

    #[cfg(test)]
    mod tests {
        use super::*;

        /// The fields of the first row of `text`.
        fn split(text: &str) -> Result<Vec<String>, LabError> {
            rows(text).next().expect("a row").map(|r| r.to_vec())
        }

        #[test]
        fn split_handles_quotes() {
            let f = split(r#"a,"b,c","d""e",,"""""#).unwrap();
            assert_eq!(f, vec!["a", "b,c", "d\"e", "", "\""]);
            assert_eq!(split(",").unwrap(), vec!["", ""]);
            assert_eq!(split("\"x\"").unwrap(), vec!["x"]);
            // Quoted fields may now span lines.
            assert_eq!(split("\"x\ny\",z").unwrap(), vec!["x\ny", "z"]);
        }

        #[test]
        fn split_refuses_open_quote() {
            match split("# c\n\na,\"b") {
                Err(LabError::Format { line, column, .. }) => assert_eq!((line, column), (3, 2)),
                other => panic!("{other:?}"),
            }
            match split("# c\n\na,\"b\"c") {
                Err(LabError::Format { line, column, .. }) => assert_eq!((line, column), (3, 2)),
                other => panic!("{other:?}"),
            }
        }

        #[test]
        fn numbers() {
            assert!(number("", 1, 1).unwrap().is_nan());
            assert!(number(" NaN ", 1, 1).unwrap().is_nan());
            assert!(number("-nan", 1, 1).unwrap().is_nan());
            assert_eq!(number(" 1.5e3 ", 1, 1).unwrap(), 1500.0);
            assert!(number("inf", 1, 1).is_err());
            assert!(number("-Infinity", 1, 1).is_err());
            assert!(number("1e999", 1, 1).is_err());
            assert!(number("abc", 1, 1).is_err());
            assert!(number("0x10", 1, 1).is_err());
            assert!(required_number("", 1, 1, "time").is_err());
            assert!(required_number("nan", 1, 1, "time").is_err());
        }

        #[test]
        fn lines_strip_bom_and_cr() {
            let l: Vec<_> = lines("\u{feff}a\r\nb\n\nc")
                .map(|l| (l.no, l.text))
                .collect();
            assert_eq!(l, vec![(1, "a"), (2, "b"), (3, ""), (4, "c")]);
            assert_eq!(lines("").count(), 0);
            assert_eq!(lines("x\n").count(), 1);
            assert_eq!(end_line("x\ny\n"), 3);
        }

        #[test]
        fn text_fields_round_trip() {
            for s in ["plain", "a,b", "q\"q", " lead", "\"", "a\rb", "a\nb"] {
                let f = csv_string([[Cell::Text(s), Cell::Text("x")]]);
                assert_eq!(split(&f).unwrap(), vec![s, "x"], "{s:?} → {f:?}");
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sniffs_each_format() {
        assert_eq!(
            sniff("Format Version,1.23,Take Name,x\n"),
            Some(Format::Motive)
        );
        assert_eq!(
            sniff("# c\nt_s,x_m,y_m,yaw_deg\n0,1,2,3\n"),
            Some(Format::Track)
        );
        assert_eq!(
            sniff("# lever_ratio = 2\nt_s,force_n\n"),
            Some(Format::LoadCell)
        );
        assert_eq!(sniff("t_s,voltage_v,current_1_a\n"), Some(Format::Power));
        assert_eq!(sniff("hello world"), None);
        assert_eq!(sniff(""), None);
        assert_eq!(sniff("t_s,foo\n"), None);
    }

    #[test]
    fn names() {
        let names: Vec<_> = Format::ALL.iter().map(|f| f.to_string()).collect();
        assert_eq!(names, ["motive", "track", "loadcell", "power"]);
    }
}
