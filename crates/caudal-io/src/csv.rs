//! CSV, the one reader and writer of every CSV file caudal reads or writes, on the `csv` crate.
//!
//! Layout written: comma-separated, lines end with `\n`, fields quoted (RFC 4180: `"…"` with
//! `""` for a quote) only when they hold a comma, a quote or a line break. Numbers are written
//! by [`format_f64`] in Rust's shortest round-trip form, so reading a file back gives
//! bit-identical values (NaN is written `NaN`, infinities `inf` and `-inf`); very small or very
//! large magnitudes use exponent notation (`1.5e-7`), which every common CSV reader (pandas,
//! numpy, spreadsheets) understands.
//!
//! Layout read ([`CsvReader`]): `\n`, `\r\n` or `\r` line ends, a UTF-8 byte-order mark,
//! blank lines (skipped), quoted fields that may span lines, and rows of any width (the caller
//! checks widths, since only it knows what to say). Fields are returned as written, not
//! trimmed. The `csv` crate is lenient about quotes; this reader is not: a quoted field that is
//! not closed, or text after a closing quote other than `,` or the end of the row, is a
//! [`CsvSyntaxError`] naming the line and column, so that a broken file is refused where it
//! breaks rather than read as one long field. With [`CsvReader::with_comments`], a line whose
//! first non-blank character is `#` is a comment, handed to the caller as such.
//!
//! [`write_csv`] / [`read_csv`] write and read a numeric [`Table`]; the frame readers and
//! writers of [`crate::Frame`], the lab importers, the sweep's `results.csv` and the CLI's
//! mixed tables are built on [`CsvWriter`] and [`CsvReader`].

use std::fmt::Write as _;
use std::io::{Cursor, Write};
use std::path::Path;

use crate::atomic::{read_err, write_atomic, write_err};
use crate::{IoError, Table};

/// Appends `x` in a shortest form that parses back to exactly the same `f64`.
pub(crate) fn push_f64(out: &mut String, x: f64) {
    let a = x.abs();
    // `{}` and `{:e}` of f64 both print the shortest digits that round-trip; `{}` never uses an
    // exponent, which would make 1e-300 three hundred characters long.
    let r = if x == 0.0 || !x.is_finite() || (1e-5..1e16).contains(&a) {
        write!(out, "{x}")
    } else {
        write!(out, "{x:e}")
    };
    debug_assert!(r.is_ok(), "writing to a String cannot fail");
}

/// `x` in the shortest text that parses back to exactly the same `f64` (`0.1`, `1.5e-7`,
/// `NaN`, `-inf`).
#[must_use]
pub fn format_f64(x: f64) -> String {
    let mut s = String::new();
    push_f64(&mut s, x);
    s
}

/// One field of a row given to [`CsvWriter::write_row`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Cell<'a> {
    /// A number, written by [`format_f64`].
    Num(f64),
    /// A number, or an empty field where it is not finite (a missing sample).
    FiniteOrEmpty(f64),
    /// An integer (a case index, a count).
    Int(i64),
    /// Text, quoted where needed.
    Text(&'a str),
}

/// Writes CSV rows to any [`Write`]: the layout in the [module documentation](self).
///
/// Rows may differ in width (the Motive export's first line does). Errors are the writer's
/// [`std::io::Error`]s.
pub struct CsvWriter<W: Write> {
    inner: ::csv::Writer<W>,
    buf: String,
}

impl<W: Write> CsvWriter<W> {
    /// A writer on `w` (buffered internally; call [`CsvWriter::flush`] or
    /// [`CsvWriter::into_inner`] at the end).
    pub fn new(w: W) -> Self {
        let inner = ::csv::WriterBuilder::new()
            .flexible(true)
            .terminator(::csv::Terminator::Any(b'\n'))
            .quote_style(::csv::QuoteStyle::Necessary)
            .from_writer(w);
        Self {
            inner,
            buf: String::with_capacity(32),
        }
    }

    /// Writes one row.
    ///
    /// # Errors
    /// The underlying writer's error.
    pub fn write_row<'c, I>(&mut self, cells: I) -> std::io::Result<()>
    where
        I: IntoIterator<Item = Cell<'c>>,
    {
        for c in cells {
            self.buf.clear();
            let field: &str = match c {
                Cell::Num(x) => {
                    push_f64(&mut self.buf, x);
                    &self.buf
                }
                Cell::FiniteOrEmpty(x) if x.is_finite() => {
                    push_f64(&mut self.buf, x);
                    &self.buf
                }
                Cell::FiniteOrEmpty(_) => "",
                Cell::Int(i) => {
                    let _ = write!(self.buf, "{i}");
                    &self.buf
                }
                Cell::Text(s) => s,
            };
            self.inner.write_field(field).map_err(csv_io_error)?;
        }
        self.inner.write_record(None::<&[u8]>).map_err(csv_io_error)
    }

    /// Writes one row of text fields (a header).
    ///
    /// # Errors
    /// The underlying writer's error.
    pub fn write_texts<'c, I>(&mut self, fields: I) -> std::io::Result<()>
    where
        I: IntoIterator<Item = &'c str>,
    {
        self.write_row(fields.into_iter().map(Cell::Text))
    }

    /// Flushes the rows written so far to the underlying writer.
    ///
    /// # Errors
    /// The underlying writer's error.
    pub fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }

    /// Flushes and returns the underlying writer.
    ///
    /// # Errors
    /// The underlying writer's error.
    pub fn into_inner(self) -> std::io::Result<W> {
        self.inner.into_inner().map_err(|e| e.into_error())
    }
}

/// Rows written to a `String` (for formats whose text is handed on rather than written to a
/// file).
#[must_use]
pub fn csv_string<'c, R, I>(rows: R) -> String
where
    R: IntoIterator<Item = I>,
    I: IntoIterator<Item = Cell<'c>>,
{
    let mut w = CsvWriter::new(Vec::new());
    for row in rows {
        // Writing to a Vec cannot fail.
        let _ = w.write_row(row);
    }
    let bytes = w.into_inner().unwrap_or_default();
    // Every field was a &str or a formatted number: the bytes are UTF-8.
    String::from_utf8(bytes).unwrap_or_default()
}

fn csv_io_error(e: ::csv::Error) -> std::io::Error {
    match e.into_kind() {
        ::csv::ErrorKind::Io(e) => e,
        other => std::io::Error::other(format!("{other:?}")),
    }
}

/// What is wrong with a malformed CSV row.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum CsvSyntaxKind {
    /// A quoted field is not closed: it runs to the end of the text.
    #[error("a quoted field is not closed (a `\"` is missing)")]
    UnclosedQuote,
    /// Something other than `,` or the end of the row follows a closing quote.
    #[error("text after the closing `\"` of a quoted field (expected `,`)")]
    TextAfterQuote,
}

/// A malformed CSV row: where, and what is wrong.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("line {line}, column {column}: {kind}")]
pub struct CsvSyntaxError {
    /// The line the row starts on, counting from 1.
    pub line: usize,
    /// The field, counting from 1.
    pub column: usize,
    /// The byte offset in the text where the row starts.
    pub byte: usize,
    /// What is wrong.
    pub kind: CsvSyntaxKind,
}

/// One row read by [`CsvReader`]: its fields and the line it starts on.
#[derive(Debug, Clone)]
pub struct CsvRecord<'a> {
    line: usize,
    raw: &'a str,
    span: std::ops::Range<usize>,
    fields: ::csv::StringRecord,
}

impl<'a> CsvRecord<'a> {
    /// The line the row starts on, counting from 1.
    #[must_use]
    pub fn line(&self) -> usize {
        self.line
    }

    /// The number of fields.
    #[must_use]
    pub fn len(&self) -> usize {
        self.fields.len()
    }

    /// Whether the row has no fields (never, for a row the reader returns).
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.fields.is_empty()
    }

    /// Field `i` (from 0), unquoted, not trimmed.
    #[must_use]
    pub fn get(&self, i: usize) -> Option<&str> {
        self.fields.get(i)
    }

    /// The fields in order.
    pub fn iter(&self) -> impl Iterator<Item = &str> {
        self.fields.iter()
    }

    /// The fields as owned strings.
    #[must_use]
    pub fn to_vec(&self) -> Vec<String> {
        self.fields.iter().map(str::to_string).collect()
    }

    /// The row's text as it stands in the input, without its line break.
    #[must_use]
    pub fn raw(&self) -> &'a str {
        self.raw.trim_end_matches(['\r', '\n'])
    }

    /// The byte range of the row in the text given to [`CsvReader::new`], its line break
    /// included.
    #[must_use]
    pub fn span(&self) -> std::ops::Range<usize> {
        self.span.clone()
    }

    /// Whether a line break ends the row (not so for the last row of a file cut short).
    #[must_use]
    pub fn is_terminated(&self) -> bool {
        self.raw.ends_with(['\n', '\r'])
    }
}

/// What [`CsvReader`] yields: a row, or (with [`CsvReader::with_comments`]) a comment line.
#[derive(Debug, Clone)]
pub enum CsvItem<'a> {
    /// A row of fields.
    Record(CsvRecord<'a>),
    /// A line whose first non-blank character is `#`, as it stands (without its line break;
    /// a comment ends at `\n` only, so a lone `\r` inside it is kept).
    Comment {
        /// Its line, counting from 1.
        line: usize,
        /// Its text.
        text: &'a str,
    },
}

/// Reads rows from CSV text: the layout in the [module documentation](self).
///
/// An iterator of [`CsvItem`]s; stops after the first [`CsvSyntaxError`].
pub struct CsvReader<'a> {
    text: &'a str,
    /// Bytes dropped before `text` (a byte-order mark).
    offset: usize,
    inner: ::csv::Reader<Cursor<&'a [u8]>>,
    comments: bool,
    /// Lines counted up to this byte: (byte, line number at it).
    counted: (usize, usize),
    failed: bool,
}

impl<'a> CsvReader<'a> {
    /// A reader of `text` (a leading byte-order mark is dropped).
    #[must_use]
    pub fn new(text: &'a str) -> Self {
        let full = text.len();
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let inner = ::csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .from_reader(Cursor::new(text.as_bytes()));
        Self {
            text,
            offset: full - text.len(),
            inner,
            comments: false,
            counted: (0, 1),
            failed: false,
        }
    }

    /// Hands lines whose first non-blank character is `#` to the caller as
    /// [`CsvItem::Comment`] instead of reading them as rows.
    #[must_use]
    pub fn with_comments(mut self) -> Self {
        self.comments = true;
        self
    }

    /// The only rows, their comments dropped: for formats without comments, where every
    /// item is a record.
    pub fn records(self) -> impl Iterator<Item = Result<CsvRecord<'a>, CsvSyntaxError>> {
        self.filter_map(|item| match item {
            Ok(CsvItem::Record(r)) => Some(Ok(r)),
            Ok(CsvItem::Comment { .. }) => None,
            Err(e) => Some(Err(e)),
        })
    }

    /// The line number at byte `at` (at or after the last one asked for).
    fn line_at(&mut self, at: usize) -> usize {
        let (from, line) = self.counted;
        let at = at.max(from);
        let more = self.text.as_bytes()[from..at]
            .iter()
            .filter(|&&b| b == b'\n')
            .count();
        self.counted = (at, line + more);
        line + more
    }

    /// The first byte at or after `at` that is not a line break.
    fn skip_breaks(&self, at: usize) -> usize {
        let b = self.text.as_bytes();
        let mut i = at;
        while i < b.len() && matches!(b[i], b'\r' | b'\n') {
            i += 1;
        }
        i
    }

    /// With comments on: if the line starting at `start` is a comment, its end (before the
    /// line break).
    fn comment_end(&self, start: usize) -> Option<usize> {
        // A comment runs to the next `\n`: a lone `\r` inside it is text.
        let rest = &self.text[start..];
        let end = rest.find('\n').map_or(self.text.len(), |e| start + e);
        self.text[start..end]
            .trim_start()
            .starts_with('#')
            .then_some(end)
    }

    fn next_item(&mut self) -> Option<Result<CsvItem<'a>, CsvSyntaxError>> {
        loop {
            let pos = usize::try_from(self.inner.position().byte()).unwrap_or(usize::MAX);
            let start = self.skip_breaks(pos.min(self.text.len()));
            if self.comments {
                if let Some(end) = self.comment_end(start) {
                    let line = self.line_at(start);
                    let mut p = ::csv::Position::new();
                    p.set_byte(end as u64);
                    // Seeking in memory cannot fail; if it did, the rest could not be read.
                    self.inner.seek(p).ok()?;
                    return Some(Ok(CsvItem::Comment {
                        line,
                        text: self.text[start..end].trim_end_matches('\r'),
                    }));
                }
            }
            let mut fields = ::csv::StringRecord::new();
            let line = self.line_at(start);
            // The text is a &str, so the only errors (invalid UTF-8, I/O) cannot occur.
            if !self.inner.read_record(&mut fields).unwrap_or(false) {
                return None;
            }
            let end = usize::try_from(self.inner.position().byte())
                .unwrap_or(usize::MAX)
                .min(self.text.len());
            let raw = self.text.get(start..end).unwrap_or("");
            if let Err((column, kind)) = check_quotes(raw.as_bytes()) {
                return Some(Err(CsvSyntaxError {
                    line,
                    column,
                    byte: self.offset + start,
                    kind,
                }));
            }
            if raw.trim().is_empty() {
                continue; // a line of spaces
            }
            let span = self.offset + start..self.offset + end;
            return Some(Ok(CsvItem::Record(CsvRecord {
                line,
                raw,
                span,
                fields,
            })));
        }
    }
}

impl<'a> Iterator for CsvReader<'a> {
    type Item = Result<CsvItem<'a>, CsvSyntaxError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.failed {
            return None;
        }
        let item = self.next_item();
        if matches!(item, Some(Err(_))) {
            self.failed = true;
        }
        item
    }
}

/// Checks the quoting of one row as the `csv` crate parsed it (a quote opens a quoted field
/// only at the start of a field): every quoted field is closed, and only `,` or the end of the
/// row follows its closing quote. Returns the column at fault.
fn check_quotes(raw: &[u8]) -> Result<(), (usize, CsvSyntaxKind)> {
    if !raw.contains(&b'"') {
        return Ok(());
    }
    let mut column = 1;
    let mut i = 0;
    let mut field_start = true;
    while i < raw.len() {
        let b = raw[i];
        if field_start && b == b'"' {
            i += 1;
            loop {
                match raw.get(i) {
                    None => return Err((column, CsvSyntaxKind::UnclosedQuote)),
                    Some(b'"') if raw.get(i + 1) == Some(&b'"') => i += 2,
                    Some(b'"') => {
                        i += 1;
                        break;
                    }
                    Some(_) => i += 1,
                }
            }
            match raw.get(i) {
                None | Some(b'\r' | b'\n') => return Ok(()),
                Some(b',') => {
                    column += 1;
                    i += 1;
                    continue;
                }
                Some(_) => return Err((column, CsvSyntaxKind::TextAfterQuote)),
            }
        }
        field_start = false;
        match b {
            b',' => {
                column += 1;
                field_start = true;
            }
            b'\r' | b'\n' => return Ok(()),
            _ => {}
        }
        i += 1;
    }
    Ok(())
}

/// The text of a CSV file, for the readers: [`IoError::Read`] if it cannot be read,
/// [`IoError::Format`] if it is not UTF-8.
pub(crate) fn read_text(path: &Path) -> Result<String, IoError> {
    let bytes = std::fs::read(path).map_err(read_err(path))?;
    String::from_utf8(bytes).map_err(|e| IoError::Format {
        path: path.to_path_buf(),
        reason: format!("not UTF-8 text (byte {})", e.utf8_error().valid_up_to()),
    })
}

/// A [`CsvSyntaxError`] of the file at `path` as an [`IoError::Format`].
pub(crate) fn syntax_err(path: &Path) -> impl Fn(CsvSyntaxError) -> IoError + '_ {
    move |e| IoError::Format {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

/// Refuses a column name that no reader would read back as written.
pub(crate) fn check_names<'n>(
    path: &Path,
    names: impl IntoIterator<Item = &'n str>,
) -> Result<(), IoError> {
    for n in names {
        if n.contains([',', '"', '\n', '\r']) || n.trim() != n {
            return Err(IoError::InvalidTable {
                path: path.to_path_buf(),
                reason: format!(
                    "column name {n:?} contains a comma, quote, line break or surrounding spaces"
                ),
            });
        }
    }
    Ok(())
}

/// Writes `table` to `path` as CSV: a header row of column names, then one line per row.
///
/// The file is written atomically. A table with no columns gives an empty file.
///
/// # Errors
/// [`IoError::ColumnLength`] if the columns differ in length, [`IoError::InvalidTable`] if a
/// name is empty, repeated or contains `,`, `"`, a line break or surrounding spaces,
/// [`IoError::Write`] if the file cannot be written.
pub fn write_csv(path: &Path, table: &Table) -> Result<(), IoError> {
    let rows = table.validate(path)?;
    check_names(path, table.names())?;
    write_atomic(path, |w| {
        if table.columns.is_empty() {
            return Ok(());
        }
        let mut csv = CsvWriter::new(w);
        csv.write_texts(table.names()).map_err(write_err(path))?;
        for i in 0..rows {
            csv.write_row(table.columns.iter().map(|c| Cell::Num(c.values[i])))
                .map_err(write_err(path))?;
        }
        csv.flush().map_err(write_err(path))
    })
}

/// Writes a CSV file atomically, row by row: `fill` writes the rows (header included) with a
/// [`CsvWriter`] on the temporary file. For tables that mix text and numbers in an order of
/// their own.
///
/// # Errors
/// [`IoError::Write`] if the file cannot be written (or `fill` fails).
pub fn write_csv_with<F>(path: &Path, fill: F) -> Result<(), IoError>
where
    F: FnOnce(&mut CsvWriter<&mut dyn Write>) -> std::io::Result<()>,
{
    write_atomic(path, |w| {
        let mut csv = CsvWriter::new(w as &mut dyn Write);
        fill(&mut csv).map_err(write_err(path))?;
        csv.flush().map_err(write_err(path))
    })
}

/// Reads a numeric CSV file with a header row into a [`Table`].
///
/// Accepted: the layout of the [module documentation](self); spaces around numbers and names,
/// and anything Rust's `f64` parser accepts (`1`, `-2.5e-3`, `NaN`, `inf`, ...). An empty field
/// reads as NaN, which is how pandas and many other tools write a missing value. An empty file
/// gives an empty table.
///
/// # Errors
/// [`IoError::Read`] if the file cannot be read, [`IoError::BadNumber`] (naming the line, the
/// column number and the column name) if a field is not a number, [`IoError::Format`] if the file
/// is not UTF-8, a quote is broken, or a line has a different number of fields from the header.
pub fn read_csv(path: &Path) -> Result<Table, IoError> {
    let text = read_text(path)?;
    let mut records = CsvReader::new(&text).records();
    let mut table = Table::new();
    let Some(header) = records.next().transpose().map_err(syntax_err(path))? else {
        return Ok(table);
    };
    for name in header.iter() {
        table.push(name.trim(), Vec::new());
    }
    let width = table.columns.len();
    for rec in records {
        let rec = rec.map_err(syntax_err(path))?;
        if rec.len() != width {
            return Err(IoError::Format {
                path: path.to_path_buf(),
                reason: format!(
                    "line {} has {} fields but the header has {width}",
                    rec.line(),
                    rec.len()
                ),
            });
        }
        for (j, (field, col)) in rec.iter().zip(&mut table.columns).enumerate() {
            let f = field.trim();
            let v = if f.is_empty() {
                f64::NAN
            } else {
                f.parse::<f64>().map_err(|_| IoError::BadNumber {
                    path: path.to_path_buf(),
                    line: rec.line(),
                    column: j + 1,
                    name: col.name.clone(),
                    text: f.to_string(),
                })?
            };
            col.values.push(v);
        }
    }
    Ok(table)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows(text: &str) -> Result<Vec<(usize, Vec<String>)>, CsvSyntaxError> {
        CsvReader::new(text)
            .records()
            .map(|r| r.map(|r| (r.line(), r.to_vec())))
            .collect()
    }

    #[test]
    fn records_follow_rfc4180() {
        let r = rows("a,b\n1,\"x, \"\"y\"\"\nz\"\n\n 2 , w\r\n").expect("parse");
        assert_eq!(r.len(), 3);
        assert_eq!(r[1], (2, vec!["1".to_string(), "x, \"y\"\nz".to_string()]));
        assert_eq!(r[2], (5, vec![" 2 ".to_string(), " w".to_string()]));
        assert!(rows("a\n\"open").is_err());
    }

    #[test]
    fn quotes_are_checked_with_line_and_column() {
        let f = rows(r#"a,"b,c","d""e",,"""""#).expect("parse");
        assert_eq!(f[0].1, vec!["a", "b,c", "d\"e", "", "\""]);
        let e = rows("x\ny\na,\"b").expect_err("open quote");
        assert_eq!((e.line, e.column), (3, 2));
        let e = rows("x\ny\na,\"b\"c\nd").expect_err("text after the quote");
        assert_eq!((e.line, e.column), (3, 2));
        // A quote inside an unquoted field is text.
        assert_eq!(rows("a\"b,c\n").expect("parse")[0].1, vec!["a\"b", "c"]);
    }

    #[test]
    fn blank_lines_bom_and_line_ends() {
        let r = rows("\u{feff}a\r\nb\n\n   \nc\rd").expect("parse");
        let lines: Vec<usize> = r.iter().map(|r| r.0).collect();
        assert_eq!(lines, [1, 2, 5, 5]);
        assert_eq!(r[0].1, ["a"]);
        assert!(rows("").expect("empty").is_empty());
        // Spans and line ends: the last row of a file cut short has no line break.
        let mut it = CsvReader::new("\u{feff}a,b\nc").records();
        let a = it.next().expect("a").expect("a");
        assert_eq!((a.span(), a.is_terminated(), a.raw()), (3..7, true, "a,b"));
        let c = it.next().expect("c").expect("c");
        assert_eq!((c.span(), c.is_terminated()), (7..8, false));
    }

    #[test]
    fn comments_are_handed_over() {
        let text = "# one, \"two\nt,x\n  # th\rree\r\n1,2\n#\n";
        let items: Vec<String> = CsvReader::new(text)
            .with_comments()
            .map(|i| match i.expect("parse") {
                CsvItem::Comment { line, text } => format!("{line}:{text}"),
                CsvItem::Record(r) => format!("{}={}", r.line(), r.to_vec().join("|")),
            })
            .collect();
        assert_eq!(
            items,
            ["1:# one, \"two", "2=t|x", "3:  # th\rree", "4=1|2", "5:#"]
        );
    }

    #[test]
    fn text_round_trips_through_the_writer() {
        let texts = [
            "plain",
            "a,b",
            "q\"q",
            " lead",
            "\"",
            "a\rb",
            "two\nlines",
            "",
            "#x",
        ];
        let text = csv_string([texts.map(Cell::Text)]);
        let back = rows(&text).expect("parse");
        assert_eq!(back[0].1, texts);
        let one = csv_string([[Cell::Text("")]]);
        assert_eq!(rows(&one).expect("parse")[0].1, [""]);
    }

    #[test]
    fn numbers_round_trip() {
        for x in [
            0.1,
            -0.0,
            1e-300,
            123456789e20,
            f64::MIN_POSITIVE,
            1.0 / 3.0,
        ] {
            assert_eq!(
                format_f64(x).parse::<f64>().expect("parse").to_bits(),
                x.to_bits()
            );
        }
        assert_eq!(format_f64(f64::NAN), "NaN");
        assert_eq!(
            csv_string([[Cell::FiniteOrEmpty(f64::NAN), Cell::Int(-3), Cell::Num(2.5)]]),
            ",-3,2.5\n"
        );
    }
}
