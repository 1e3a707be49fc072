//! OptiTrack Motive CSV exports: rigid bodies and markers, converted to the planar pool frame.
//!
//! # Format read
//!
//! The layout of Motive's CSV export with *Header information* on (export format versions
//! 1.2x, written by Motive 2.x and 3.x), as documented by OptiTrack ("Data Export: CSV",
//! section *CSV Header*) and as found in real exports:
//!
//! ```text
//! Format Version,1.23,Take Name,run_07,Take Notes,,Capture Frame Rate,120.000000,Export Frame Rate,120.000000,Capture Start Time,2024-05-02 03.14.07.512 PM,Total Frames in Take,3,Total Exported Frames,3,Rotation Type,Quaternion,Length Units,Millimeters,Coordinate Space,Global
//!
//! ,Type,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body Marker,Rigid Body Marker,Rigid Body Marker,Rigid Body Marker,Marker,Marker,Marker
//! ,Name,head,head,head,head,head,head,head,head,head:Marker1,head:Marker1,head:Marker1,head:Marker1,fin_tip,fin_tip,fin_tip
//! ,ID,"5A1B…","5A1B…",…
//! ,,Rotation,Rotation,Rotation,Rotation,Position,Position,Position,Mean Marker Error,Position,Position,Position,Marker Quality,Position,Position,Position
//! Frame,Time (Seconds),X,Y,Z,W,X,Y,Z,,X,Y,Z,,X,Y,Z
//! 0,0.000000,0.000000,0.258819,0.000000,0.965926,1000.0,50.0,-500.0,0.0002,…
//! 1,0.008333,,,,,,,,,…                                   (a dropped frame: empty cells)
//! ```
//!
//! - **Line 1**, the first non-blank line: `key,value` pairs, the first key `Format
//!   Version`. Read: `Export Frame Rate` (else `Capture Frame Rate`), Hz; `Rotation Type`:
//!   `Quaternion` or an Euler order `XYZ`, `XZY`, `YXZ`, `YZX`, `ZXY`, `ZYX`; `Length Units`:
//!   `Meters`, `Centimeters` or `Millimeters` (required: positions are scaled to m); and
//!   `Up Axis`: `Y` or `Z`, a pair caudal's writer adds (Motive does not write it, and Motive's
//!   default frame is Y-up). Other pairs (Take Name, Capture Start Time, Total Frames…, Coordinate
//!   Space) are not used. A frame rate of 0 means unknown; the rate is then estimated from the
//!   time stamps.
//! - **Header rows**, after optional blank lines, each starting with an empty field and named
//!   by its second field: `Type` (required), `Name` (required), `ID`, `Parent` (Motive 3.x),
//!   and the unnamed row whose second field is empty: the kind of each column (`Rotation`,
//!   `Position`, `Mean Marker Error`, `Marker Quality`, …). Rows with another name are ignored;
//!   a known row may appear once.
//! - **The column row** `Frame,Time (Seconds),X,Y,Z,W,…`: the first field `Frame`, the second
//!   starting with `Time`; the rest name the axis of each column. It sets the width: every
//!   header and data row has as many fields (further fields must be empty).
//! - Fields may be quoted (`"…"`, with `""` for a quote), as Motive quotes IDs.
//! - **Columns** from the third on are grouped by (Type, Name, ID):
//!   - `Rigid Body` → a [`PoseTrack`]: `Rotation` X, Y, Z, W (quaternion, as Motive writes it:
//!     vector part then scalar) or X, Y, Z (Euler angles in degrees, the columns matched by
//!     their axis label), and `Position` X, Y, Z, all required;
//!   - `Marker` and `Rigid Body Marker` → a [`PointTrack`]: `Position` X, Y, Z, required. A
//!     Rigid Body Marker (the solved marker-constraint position) whose name is also a
//!     physical Marker's is named `NAME (constraint)`.
//!   - Other kinds of column (`Mean Marker Error`, `Marker Quality`, …) and other types
//!     (`Bone`, `Bone Marker`, skeletons…) are ignored, but their cells must still be numbers
//!     or empty. Columns with an empty Type (such as Motive 3's `TimeCode`) are skipped
//!     unchecked.
//! - **Data rows**: every further non-blank line. `Frame` and `Time (Seconds)` must be finite
//!   numbers, the time increasing strictly. An empty cell, or `NaN` (any case), is a dropped
//!   sample; any other cell must be a finite decimal number (`inf` and other text are
//!   refused).
//!
//! # Conversion to the pool frame
//!
//! Positions are scaled to metres by `Length Units`. With Y up (Motive's default, pool in the
//! X–Z plane): `x = X`, `y = −Z` (right-handed with z up = +Y); with Z up: `x = X`, `y = Y`.
//! The vertical coordinate is not kept. An empty X cell gives `x = NaN`, and so on.
//!
//! Yaw is the heading of the body's local x axis projected on the pool plane, `atan2` of its
//! components (so small pitch and roll do not disturb it), in (−π, π]. It is `NaN` when any
//! rotation cell is empty, and when the local x axis is within about 1e-9 of the vertical.
//!
//! Euler angles: Motive's `XYZ` is read as *rotating* (intrinsic) axes, x then y′ then z″,
//! i.e. `R = Rx(θx)·Ry(θy)·Rz(θz)` (body to world), and likewise for the other orders
//! (`ZYX`: `R = Rz·Ry·Rx`). This is the convention of NaturalPoint's own NatNet samples,
//! which convert Motive quaternions to Euler angles with Shoemake's `EulOrdXYZr` ("Motive
//! coordinate conventions: X(Pitch), Y(Yaw), Z(Roll), Relative, RHS"); OptiTrack's export
//! documentation says only that "the XYZ order indicates pitch is degree about the X axis,
//! yaw is degree about the Y axis, and roll is degree about the Z axis" in a right-handed
//! system. For a body that only turns about the vertical, every order gives the same yaw;
//! quaternion exports are free of this ambiguity and are to be preferred.
//!
//! # Sources
//!
//! - OptiTrack, *Motive documentation, Data Export: CSV* (docs.optitrack.com, versions 2.3 to
//!   3.x): the header rows (1st general information, 2nd empty, 3rd type, 4th name, 5th ID,
//!   6th and 7th kind and axis), blank cells for occluded markers, the rotation types, and
//!   Rigid Body Markers as solved marker-constraint positions beside the physical Markers.
//! - Real exports (e.g. the format 1.23 example data of the `pathviewr` R package): `Take
//!   Notes,,` with an empty value, quoted 32-digit hex IDs, a `Mean Marker Error` column with an
//!   empty axis label after each rigid body, and dropped frames as runs of empty cells.
//! - Format 1.24 and 1.25 exports (Motive 3.x) as loaders of them describe: a `,Parent,…`
//!   header row, and a `TimeCode` column with an empty Type after the time.
//! - NaturalPoint's NatNet SDK samples for the Euler convention (above).
//!
//! # Writing
//!
//! [`write_motive`] writes the same layout (format version 1.23: line 1, blank line, `Type`,
//! `Name`, `ID`, kind and column rows) with `Rigid Body` columns (rotation then position) for
//! each body and `Marker` columns for each marker, planar data lifted to 3-D with
//! [`MotiveWriteOptions`]: the vertical coordinate is `height_m`, yaw a rotation about the
//! vertical axis, and dropped samples empty cells. It adds the pair `Up Axis,Y` or `Up Axis,Z`
//! to line 1, which other readers ignore and [`parse_motive`] uses.

use std::collections::HashMap;
use std::path::Path;

use crate::data::{MotionTake, PointTrack, PoseTrack};
use crate::detect::csv;
use crate::error::LabError;

/// An Euler rotation order, as Motive names it (`Rotation Type,XYZ` etc.; angles in degrees).
///
/// `XYZ` means rotating axes x, then y′, then z″: `R = Rx(θx)·Ry(θy)·Rz(θz)` (see the
/// [module documentation](self)).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum EulerOrder {
    /// x, y′, z″.
    XYZ,
    /// x, z′, y″.
    XZY,
    /// y, x′, z″.
    YXZ,
    /// y, z′, x″.
    YZX,
    /// z, x′, y″.
    ZXY,
    /// z, y′, x″.
    ZYX,
}

impl EulerOrder {
    /// Every order.
    pub const ALL: [EulerOrder; 6] = [
        EulerOrder::XYZ,
        EulerOrder::XZY,
        EulerOrder::YXZ,
        EulerOrder::YZX,
        EulerOrder::ZXY,
        EulerOrder::ZYX,
    ];

    /// Motive's name of the order (`"XYZ"`, …).
    pub fn name(self) -> &'static str {
        match self {
            EulerOrder::XYZ => "XYZ",
            EulerOrder::XZY => "XZY",
            EulerOrder::YXZ => "YXZ",
            EulerOrder::YZX => "YZX",
            EulerOrder::ZXY => "ZXY",
            EulerOrder::ZYX => "ZYX",
        }
    }

    /// The axes (0 = x, 1 = y, 2 = z) in the order of the product `R = R_a·R_b·R_c`.
    fn axes(self) -> [usize; 3] {
        match self {
            EulerOrder::XYZ => [0, 1, 2],
            EulerOrder::XZY => [0, 2, 1],
            EulerOrder::YXZ => [1, 0, 2],
            EulerOrder::YZX => [1, 2, 0],
            EulerOrder::ZXY => [2, 0, 1],
            EulerOrder::ZYX => [2, 1, 0],
        }
    }
}

/// How a Motive export gives orientation (`Rotation Type` in line 1).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum RotationType {
    /// Quaternion, columns X, Y, Z, W (vector part, then scalar).
    Quaternion,
    /// Euler angles in degrees, columns X, Y, Z, in the given order.
    Euler(EulerOrder),
}

impl RotationType {
    /// Motive's name (`"Quaternion"`, `"XYZ"`, …).
    pub fn name(self) -> &'static str {
        match self {
            RotationType::Quaternion => "Quaternion",
            RotationType::Euler(o) => o.name(),
        }
    }

    fn parse(s: &str) -> Option<Self> {
        if s.eq_ignore_ascii_case("Quaternion") {
            return Some(RotationType::Quaternion);
        }
        EulerOrder::ALL
            .into_iter()
            .find(|o| s.eq_ignore_ascii_case(o.name()))
            .map(RotationType::Euler)
    }
}

/// The length unit of a Motive export (`Length Units` in line 1).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum LengthUnit {
    /// m.
    Meters,
    /// cm.
    Centimeters,
    /// mm.
    Millimeters,
}

impl LengthUnit {
    /// Every unit.
    pub const ALL: [LengthUnit; 3] = [
        LengthUnit::Meters,
        LengthUnit::Centimeters,
        LengthUnit::Millimeters,
    ];

    /// Motive's name (`"Meters"`, `"Centimeters"`, `"Millimeters"`).
    pub fn name(self) -> &'static str {
        match self {
            LengthUnit::Meters => "Meters",
            LengthUnit::Centimeters => "Centimeters",
            LengthUnit::Millimeters => "Millimeters",
        }
    }

    /// How many of this unit make a metre.
    pub fn per_meter(self) -> f64 {
        match self {
            LengthUnit::Meters => 1.0,
            LengthUnit::Centimeters => 100.0,
            LengthUnit::Millimeters => 1000.0,
        }
    }

    fn parse(s: &str) -> Option<Self> {
        LengthUnit::ALL
            .into_iter()
            .find(|u| s.eq_ignore_ascii_case(u.name()))
    }
}

/// Which Motive axis is vertical.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum UpAxis {
    /// Y up (Motive's default): the pool is the X–Z plane, `x = X`, `y = −Z`.
    #[default]
    Y,
    /// Z up: the pool is the X–Y plane, `x = X`, `y = Y`.
    Z,
}

impl UpAxis {
    /// `"Y"` or `"Z"`.
    pub fn name(self) -> &'static str {
        match self {
            UpAxis::Y => "Y",
            UpAxis::Z => "Z",
        }
    }
}

/// Options of [`write_motive`].
#[derive(Clone, Debug, PartialEq)]
pub struct MotiveWriteOptions {
    /// Quaternion or an Euler order.
    pub rotation: RotationType,
    /// Unit of the positions in the file.
    pub length_unit: LengthUnit,
    /// Vertical axis of the file's frame.
    pub up_axis: UpAxis,
    /// `Take Name` in line 1.
    pub take_name: String,
    /// Vertical coordinate written for the planar data, m.
    pub height_m: f64,
}

impl Default for MotiveWriteOptions {
    /// Quaternion, millimetres, Y up, take `"synthetic"`, height 0.
    fn default() -> Self {
        MotiveWriteOptions {
            rotation: RotationType::Quaternion,
            length_unit: LengthUnit::Millimeters,
            up_axis: UpAxis::Y,
            take_name: "synthetic".to_string(),
            height_m: 0.0,
        }
    }
}

/// Read a Motive CSV export (format in the [module documentation](self)); the vertical axis
/// is the file's `Up Axis` pair if it has one, else Y (Motive's default).
pub fn parse_motive(text: &str) -> Result<MotionTake, LabError> {
    parse_motive_with(text, None)
}

/// Read a Motive CSV export with the vertical axis given (`None`: the file's `Up Axis` pair,
/// else Y). Use `Some(UpAxis::Z)` for a take exported with a Z-up axis convention.
pub fn parse_motive_with(text: &str, up_axis: Option<UpAxis>) -> Result<MotionTake, LabError> {
    let mut lines = csv::rows(text);
    let Some(first) = lines.next().transpose()? else {
        return Err(LabError::format(
            1,
            0,
            "the file is empty (a Motive export starts with `Format Version,…`)",
        ));
    };
    let meta = read_meta(&csv::fields(&first), first.line())?;
    let up = up_axis.or(meta.up_axis).unwrap_or_default();

    // Header rows up to the column row.
    let mut rows: HashMap<&'static str, (usize, Vec<String>)> = HashMap::new();
    let mut frame_row: Option<(usize, Vec<String>)> = None;
    for rec in lines.by_ref() {
        let rec = rec?;
        let line_no = rec.line();
        let fields = rec.to_vec();
        if fields.iter().all(|f| f.trim().is_empty()) {
            continue;
        }
        let head = fields[0].trim();
        if head.eq_ignore_ascii_case("Frame") {
            let time = fields.get(1).map_or("", |f| f.trim());
            if !time.to_ascii_lowercase().starts_with("time") {
                return Err(LabError::format(
                    line_no,
                    2,
                    format!(
                        "expected `Time (Seconds)` in the column row, found `{}`",
                        csv::shorten(time, 40)
                    ),
                ));
            }
            frame_row = Some((line_no, fields));
            break;
        }
        if !head.is_empty() {
            return Err(LabError::format(
                line_no,
                1,
                format!(
                    "expected a header row (`,Type,…`, `,Name,…`, `,ID,…`, `,,Position,…`) or \
                     the column row `Frame,Time (Seconds),…`, found `{}`",
                    csv::shorten(head, 40)
                ),
            ));
        }
        let label = fields.get(1).map_or("", |f| f.trim()).to_ascii_lowercase();
        let key = match label.as_str() {
            "type" => "type",
            "name" => "name",
            "id" => "id",
            "parent" => "parent",
            "" => "kind",
            _ => continue,
        };
        if let Some((prev, _)) = rows.get(key) {
            return Err(LabError::format(
                line_no,
                2,
                format!("a second `{key}` header row (the first is on line {prev})"),
            ));
        }
        rows.insert(key, (line_no, fields));
    }
    let Some((frame_line, axes)) = frame_row else {
        return Err(LabError::format(
            csv::end_line(text),
            0,
            "the header ends before the column row `Frame,Time (Seconds),…` (truncated file?)",
        ));
    };
    let width = axes.len();
    let what = format!("the column row on line {frame_line}");
    for (line_no, fields) in rows.values() {
        csv::check_width(fields, width, *line_no, &what)?;
    }
    let row = |key: &str| rows.get(key).map(|(_, f)| f.as_slice());
    let (types, names) = match (row("type"), row("name")) {
        (Some(t), Some(n)) => (t, n),
        _ if width <= 2 => (&[][..], &[][..]),
        (None, _) => {
            return Err(LabError::format(
                frame_line,
                0,
                "no `,Type,…` header row before the column row",
            ))
        }
        (Some(_), None) => {
            return Err(LabError::format(
                frame_line,
                0,
                "no `,Name,…` header row before the column row",
            ))
        }
    };
    let ids = row("id");
    let kinds = row("kind");
    let layout = Layout::build(types, names, ids, kinds, &axes, frame_line)?;
    if !layout.bodies.is_empty() && meta.rotation.is_none() {
        return Err(LabError::format(
            first.line(),
            0,
            "the file has rigid bodies but line 1 gives no `Rotation Type`",
        ));
    }
    let rotation = meta.rotation.map_or(RotationType::Quaternion, |(r, _)| r);
    for b in &layout.bodies {
        b.check(rotation, frame_line)?;
    }
    let Some((unit, _)) = meta.length_unit else {
        return Err(LabError::format(
            first.line(),
            0,
            "line 1 gives no `Length Units` (Meters, Centimeters or Millimeters)",
        ));
    };
    let scale = unit.per_meter();

    let mut take = MotionTake {
        frame_rate_hz: 0.0,
        bodies: layout
            .bodies
            .iter()
            .map(|b| PoseTrack {
                name: b.name.clone(),
                ..PoseTrack::default()
            })
            .collect(),
        markers: layout
            .markers
            .iter()
            .map(|m| PointTrack {
                name: m.name.clone(),
                ..PointTrack::default()
            })
            .collect(),
    };
    let mut times = Vec::new();
    let mut order = csv::TimeOrder::default();
    let mut cells = vec![f64::NAN; width];
    let (h, v) = match up {
        UpAxis::Y => (2, -1.0),
        UpAxis::Z => (1, 1.0),
    };
    for rec in lines {
        let rec = rec?;
        let line_no = rec.line();
        let fields = csv::fields(&rec);
        csv::check_width(&fields, width, line_no, &what)?;
        csv::required_number(fields[0], line_no, 1, "the frame number")?;
        let t = csv::required_number(fields[1], line_no, 2, "the time")?;
        let t = csv::physical(t, csv::MAX_TIME_S, line_no, 2, "the time", "s")?;
        order.check(t, line_no, 2)?;
        for &c in &layout.numeric {
            cells[c] = csv::number(fields[c], line_no, c + 1)?;
        }
        times.push(t);
        for c in layout
            .bodies
            .iter()
            .flat_map(|b| b.pos)
            .chain(layout.markers.iter().flat_map(|m| m.pos))
            .flatten()
        {
            csv::physical(
                cells[c] / scale,
                csv::MAX_POSITION_M,
                line_no,
                c + 1,
                "a position",
                "m",
            )?;
        }
        for (b, track) in layout.bodies.iter().zip(take.bodies.iter_mut()) {
            let [px, py, pz] = b.pos.map(|c| c.map_or(f64::NAN, |c| cells[c]));
            let p = [px, py, pz];
            track.t.push(t);
            track.x.push(p[0] / scale);
            track.y.push(v * p[h] / scale);
            track.yaw.push(b.yaw(&cells, rotation, up, line_no)?);
        }
        for (m, track) in layout.markers.iter().zip(take.markers.iter_mut()) {
            let p = m.pos.map(|c| c.map_or(f64::NAN, |c| cells[c]));
            track.t.push(t);
            track.x.push(p[0] / scale);
            track.y.push(v * p[h] / scale);
        }
    }
    take.frame_rate_hz = match meta.frame_rate {
        Some(r) if r > 0.0 => r,
        _ => csv::rate_from_times(&times),
    };
    Ok(take)
}

/// Read the Motive export in the file at `path` (see [`parse_motive`]).
pub fn read_motive(path: &Path) -> Result<MotionTake, LabError> {
    let text = csv::read_text(path)?;
    parse_motive(&text).map_err(|e| e.in_file(path))
}

/// Read the Motive export in the file at `path` with the vertical axis given (see
/// [`parse_motive_with`]).
pub fn read_motive_with(path: &Path, up_axis: Option<UpAxis>) -> Result<MotionTake, LabError> {
    let text = csv::read_text(path)?;
    parse_motive_with(&text, up_axis).map_err(|e| e.in_file(path))
}

/// What line 1 says.
#[derive(Default)]
struct Meta {
    frame_rate: Option<f64>,
    rotation: Option<(RotationType, usize)>,
    length_unit: Option<(LengthUnit, usize)>,
    up_axis: Option<UpAxis>,
}

fn read_meta(fields: &[&str], line_no: usize) -> Result<Meta, LabError> {
    if !fields[0].trim().eq_ignore_ascii_case("Format Version") {
        return Err(LabError::format(
            line_no,
            1,
            format!(
                "a Motive export starts with `Format Version`, found `{}`",
                csv::shorten(fields[0].trim(), 40)
            ),
        ));
    }
    let mut meta = Meta::default();
    let mut capture_rate = None;
    let mut export_rate = None;
    let mut seen: HashMap<String, usize> = HashMap::new();
    for (k, pair) in fields.chunks(2).enumerate() {
        let key = pair[0].trim();
        let value = pair.get(1).map_or("", |v| v.trim());
        let vcol = 2 * k + 2;
        if key.is_empty() {
            if value.is_empty() {
                continue;
            }
            return Err(LabError::format(
                line_no,
                vcol,
                format!("value `{}` without a key", csv::shorten(value, 40)),
            ));
        }
        if let Some(prev) = seen.insert(key.to_ascii_lowercase(), vcol - 1) {
            return Err(LabError::format(
                line_no,
                vcol - 1,
                format!(
                    "`{}` is given twice (first in column {prev})",
                    csv::shorten(key, 40)
                ),
            ));
        }
        let bad = |what: &str| {
            LabError::format(
                line_no,
                vcol,
                format!(
                    "{key}: expected {what}, found `{}`",
                    csv::shorten(value, 40)
                ),
            )
        };
        match key.to_ascii_lowercase().as_str() {
            "format version" if value.is_empty() => {
                return Err(bad("a version such as 1.23"));
            }
            "capture frame rate" | "export frame rate" => {
                let r = csv::required_number(value, line_no, vcol, key)?;
                if r < 0.0 {
                    return Err(bad("a frame rate ≥ 0 Hz"));
                }
                if key.eq_ignore_ascii_case("export frame rate") {
                    export_rate = Some(r);
                } else {
                    capture_rate = Some(r);
                }
            }
            "rotation type" => {
                let r = RotationType::parse(value)
                    .ok_or_else(|| bad("Quaternion, XYZ, XZY, YXZ, YZX, ZXY or ZYX"))?;
                meta.rotation = Some((r, vcol));
            }
            "length units" => {
                let u = LengthUnit::parse(value)
                    .ok_or_else(|| bad("Meters, Centimeters or Millimeters"))?;
                meta.length_unit = Some((u, vcol));
            }
            "up axis" => {
                meta.up_axis = Some(match value {
                    v if v.eq_ignore_ascii_case("y") => UpAxis::Y,
                    v if v.eq_ignore_ascii_case("z") => UpAxis::Z,
                    _ => return Err(bad("Y or Z")),
                });
            }
            _ => {}
        }
    }
    meta.frame_rate = match (export_rate, capture_rate) {
        (Some(e), _) if e > 0.0 => Some(e),
        (_, Some(c)) => Some(c),
        (e, None) => e,
    };
    Ok(meta)
}

/// Where a rigid body's columns are (field indices).
struct BodyCols {
    name: String,
    first: usize,
    /// X, Y, Z, W.
    rot: [Option<usize>; 4],
    pos: [Option<usize>; 3],
}

/// Where a marker's columns are.
struct MarkerCols {
    name: String,
    constraint: bool,
    pos: [Option<usize>; 3],
}

struct Layout {
    bodies: Vec<BodyCols>,
    markers: Vec<MarkerCols>,
    /// Every column that must hold numbers (typed columns from the third on).
    numeric: Vec<usize>,
}

fn axis_index(a: &str) -> Option<usize> {
    match a {
        "X" | "x" => Some(0),
        "Y" | "y" => Some(1),
        "Z" | "z" => Some(2),
        "W" | "w" => Some(3),
        _ => None,
    }
}

impl Layout {
    fn build(
        types: &[String],
        names: &[String],
        ids: Option<&[String]>,
        kinds: Option<&[String]>,
        axes: &[String],
        frame_line: usize,
    ) -> Result<Layout, LabError> {
        let mut layout = Layout {
            bodies: Vec::new(),
            markers: Vec::new(),
            numeric: Vec::new(),
        };
        let mut index: HashMap<(u8, &str, &str), usize> = HashMap::new();
        fn get(r: Option<&[String]>, c: usize) -> &str {
            r.and_then(|r| r.get(c)).map_or("", |s| s.as_str())
        }
        for c in 2..axes.len() {
            let ty = get(Some(types), c).trim();
            if ty.is_empty() {
                continue;
            }
            layout.numeric.push(c);
            let class = if ty.eq_ignore_ascii_case("Rigid Body") {
                0u8
            } else if ty.eq_ignore_ascii_case("Marker") {
                1
            } else if ty.eq_ignore_ascii_case("Rigid Body Marker") {
                2
            } else {
                continue;
            };
            let name = get(Some(names), c);
            let id = get(ids, c);
            let kind = get(kinds, c).trim();
            let axis = axes[c].trim();
            let position = kind.eq_ignore_ascii_case("Position");
            let rotation = kind.eq_ignore_ascii_case("Rotation");
            if !(position || (class == 0 && rotation)) {
                continue;
            }
            let a = axis_index(axis)
                .filter(|&a| a < 3 || rotation)
                .ok_or_else(|| {
                    LabError::format(
                        frame_line,
                        c + 1,
                        format!(
                            "expected the axis of a {kind} column (X, Y, Z{}), found `{}`",
                            if rotation { " or W" } else { "" },
                            csv::shorten(axis, 40)
                        ),
                    )
                })?;
            let next = if class == 0 {
                layout.bodies.len()
            } else {
                layout.markers.len()
            };
            let k = *index.entry((class, name, id)).or_insert(next);
            if k == next {
                if class == 0 {
                    layout.bodies.push(BodyCols {
                        name: name.to_string(),
                        first: c,
                        rot: [None; 4],
                        pos: [None; 3],
                    });
                } else {
                    layout.markers.push(MarkerCols {
                        name: name.to_string(),
                        constraint: class == 2,
                        pos: [None; 3],
                    });
                }
            }
            let slot = match class {
                0 if rotation => &mut layout.bodies[k].rot[a],
                0 => &mut layout.bodies[k].pos[a],
                _ => &mut layout.markers[k].pos[a],
            };
            if slot.replace(c).is_some() {
                return Err(LabError::format(
                    frame_line,
                    c + 1,
                    format!(
                        "a second {kind} {axis} column for {ty} `{}`",
                        csv::shorten(name, 40)
                    ),
                ));
            }
        }
        for m in &layout.markers {
            if let Some(a) = m.pos.iter().position(|p| p.is_none()) {
                let first = m.pos.iter().flatten().min().copied().unwrap_or(0);
                return Err(LabError::format(
                    frame_line,
                    first + 1,
                    format!(
                        "marker `{}` has no Position {} column",
                        csv::shorten(&m.name, 40),
                        ["X", "Y", "Z"][a]
                    ),
                ));
            }
        }
        // A solved constraint named like a physical marker gets a distinct name.
        let physical: std::collections::HashSet<String> = layout
            .markers
            .iter()
            .filter(|m| !m.constraint)
            .map(|m| m.name.clone())
            .collect();
        for m in layout.markers.iter_mut() {
            if m.constraint && physical.contains(&m.name) {
                m.name.push_str(" (constraint)");
            }
        }
        Ok(layout)
    }
}

impl BodyCols {
    fn check(&self, rotation: RotationType, frame_line: usize) -> Result<(), LabError> {
        let err = |what: String| {
            LabError::format(
                frame_line,
                self.first + 1,
                format!("rigid body `{}` {what}", csv::shorten(&self.name, 40)),
            )
        };
        if let Some(a) = self.pos.iter().position(|p| p.is_none()) {
            return Err(err(format!(
                "has no Position {} column",
                ["X", "Y", "Z"][a]
            )));
        }
        let needed = match rotation {
            RotationType::Quaternion => 4,
            RotationType::Euler(_) => 3,
        };
        if let Some(a) = self.rot[..needed].iter().position(|p| p.is_none()) {
            return Err(err(format!(
                "has no Rotation {} column (Rotation Type {})",
                ["X", "Y", "Z", "W"][a],
                rotation.name()
            )));
        }
        if let (RotationType::Euler(_), Some(w)) = (rotation, self.rot[3]) {
            return Err(LabError::format(
                frame_line,
                w + 1,
                format!(
                    "rigid body `{}` has a Rotation W column, but Rotation Type {} is Euler \
                     angles (X, Y, Z)",
                    csv::shorten(&self.name, 40),
                    rotation.name()
                ),
            ));
        }
        Ok(())
    }

    /// Yaw from this row's cells; `NaN` if a rotation cell is empty.
    fn yaw(
        &self,
        cells: &[f64],
        rotation: RotationType,
        up: UpAxis,
        line_no: usize,
    ) -> Result<f64, LabError> {
        let r = self.rot.map(|c| c.map_or(f64::NAN, |c| cells[c]));
        let axis = match rotation {
            RotationType::Quaternion => {
                if r.iter().any(|v| v.is_nan()) {
                    return Ok(f64::NAN);
                }
                match quaternion_x_axis(r[0], r[1], r[2], r[3]) {
                    Some(a) => a,
                    None => {
                        return Err(LabError::format(
                            line_no,
                            self.rot[0].map_or(0, |c| c + 1),
                            format!(
                                "the quaternion of rigid body `{}` is zero (not a rotation)",
                                csv::shorten(&self.name, 40)
                            ),
                        ))
                    }
                }
            }
            RotationType::Euler(order) => {
                if r[..3].iter().any(|v| v.is_nan()) {
                    return Ok(f64::NAN);
                }
                euler_x_axis(order, [r[0], r[1], r[2]])
            }
        };
        Ok(heading(axis, up))
    }
}

/// The body's local x axis in the world frame for the quaternion (x, y, z, w), up to a
/// positive factor; `None` for the zero quaternion.
fn quaternion_x_axis(x: f64, y: f64, z: f64, w: f64) -> Option<[f64; 3]> {
    let m = x.abs().max(y.abs()).max(z.abs()).max(w.abs());
    if m == 0.0 || !m.is_finite() {
        return None;
    }
    let (x, y, z, w) = (x / m, y / m, z / m, w / m);
    // First column of the rotation matrix of q, times |q|².
    Some([
        w * w + x * x - y * y - z * z,
        2.0 * (x * y + w * z),
        2.0 * (x * z - w * y),
    ])
}

/// Rotate `v` about axis `axis` (0 = x, 1 = y, 2 = z) by `angle` rad (right-handed).
fn rotate(v: [f64; 3], axis: usize, angle: f64) -> [f64; 3] {
    let (s, c) = angle.sin_cos();
    let [x, y, z] = v;
    match axis {
        0 => [x, c * y - s * z, s * y + c * z],
        1 => [c * x + s * z, y, -s * x + c * z],
        _ => [c * x - s * y, s * x + c * y, z],
    }
}

/// The body's local x axis for Euler angles (degrees, about X, Y, Z) in `order`.
fn euler_x_axis(order: EulerOrder, deg: [f64; 3]) -> [f64; 3] {
    // R = R_a·R_b·R_c: apply R_c first to the body's x axis.
    order
        .axes()
        .iter()
        .rev()
        .fold([1.0, 0.0, 0.0], |v, &a| rotate(v, a, deg[a].to_radians()))
}

/// Yaw in the pool frame of a direction given in the Motive frame; `NaN` when it is vertical.
fn heading(d: [f64; 3], up: UpAxis) -> f64 {
    let (px, py) = match up {
        UpAxis::Y => (d[0], -d[2]),
        UpAxis::Z => (d[0], d[1]),
    };
    let norm = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    // (Also NaN when the norm is: no direction at all.)
    if px.hypot(py).partial_cmp(&(1e-9 * norm)) != Some(std::cmp::Ordering::Greater) {
        return f64::NAN;
    }
    let yaw = py.atan2(px);
    // atan2 gives [−π, π]; the pool frame keeps (−π, π].
    if yaw <= -std::f64::consts::PI {
        std::f64::consts::PI
    } else {
        yaw
    }
}

/// Write `take` as a Motive CSV export (format version 1.23 layout, see the
/// [module documentation](self)).
///
/// The rows follow the time stamps of the longest track; every track is taken to share that
/// time base, and a shorter track's missing samples are empty cells. A sample with `x` or `y`
/// `NaN` leaves the vertical cell empty too; a `NaN` yaw leaves the rotation cells empty. The
/// frame rate is `take.frame_rate_hz`, or estimated from the time stamps when that is not a
/// finite positive number (0 when it cannot be).
pub fn write_motive(take: &MotionTake, opts: &MotiveWriteOptions) -> String {
    let times: &[f64] = take
        .bodies
        .iter()
        .map(|b| b.t.as_slice())
        .chain(take.markers.iter().map(|m| m.t.as_slice()))
        .max_by_key(|t| t.len())
        .unwrap_or(&[]);
    let rate = if take.frame_rate_hz.is_finite() && take.frame_rate_hz > 0.0 {
        take.frame_rate_hz
    } else {
        csv::rate_from_times(times)
    };
    let rate_text = {
        let six = format!("{rate:.6}");
        if six.parse::<f64>().ok() == Some(rate) {
            six
        } else {
            format!("{rate}")
        }
    };
    let n = times.len();
    let n_text = n.to_string();
    let line1 = [
        "Format Version",
        "1.23",
        "Take Name",
        &opts.take_name,
        "Take Notes",
        "",
        "Capture Frame Rate",
        &rate_text,
        "Export Frame Rate",
        &rate_text,
        "Capture Start Time",
        "2000-01-01 12.00.00.000 AM",
        "Total Frames in Take",
        &n_text,
        "Total Exported Frames",
        &n_text,
        "Rotation Type",
        opts.rotation.name(),
        "Length Units",
        opts.length_unit.name(),
        "Coordinate Space",
        "Global",
        "Up Axis",
        opts.up_axis.name(),
    ];
    // Line 1, then the blank line Motive writes.
    let mut out = csv::csv_string([line1.map(csv::Cell::Text)]);
    out.push('\n');

    let rot_axes: &[&str] = match opts.rotation {
        RotationType::Quaternion => &["X", "Y", "Z", "W"],
        RotationType::Euler(_) => &["X", "Y", "Z"],
    };
    let mut type_row = vec!["".to_string(), "Type".to_string()];
    let mut name_row = vec!["".to_string(), "Name".to_string()];
    let mut id_row = vec!["".to_string(), "ID".to_string()];
    let mut kind_row = vec!["".to_string(), "".to_string()];
    let mut axis_row = vec!["Frame".to_string(), "Time (Seconds)".to_string()];
    let mut id = 0usize;
    let mut columns = |ty: &str, name: &str, groups: &[(&str, &[&str])]| {
        id += 1;
        for (kind, axes) in groups {
            for a in axes.iter() {
                type_row.push(ty.to_string());
                name_row.push(name.to_string());
                id_row.push(id.to_string());
                kind_row.push(kind.to_string());
                axis_row.push(a.to_string());
            }
        }
    };
    for b in &take.bodies {
        columns(
            "Rigid Body",
            &b.name,
            &[("Rotation", rot_axes), ("Position", &["X", "Y", "Z"])],
        );
    }
    for m in &take.markers {
        columns("Marker", &m.name, &[("Position", &["X", "Y", "Z"])]);
    }
    let header = [type_row, name_row, id_row, kind_row, axis_row];
    out.push_str(&csv::csv_string(
        header
            .iter()
            .map(|r| r.iter().map(|f| csv::Cell::Text(f)).collect::<Vec<_>>()),
    ));

    let s = opts.length_unit.per_meter();
    let get = |v: &[f64], k: usize| v.get(k).copied().unwrap_or(f64::NAN);
    // Planar (x, y) and height to Motive (X, Y, Z), in the file's unit.
    let lift = |x: f64, y: f64| -> [f64; 3] {
        let hgt = if x.is_nan() || y.is_nan() {
            f64::NAN
        } else {
            opts.height_m * s
        };
        match opts.up_axis {
            UpAxis::Y => [x * s, hgt, -y * s],
            UpAxis::Z => [x * s, y * s, hgt],
        }
    };
    let vertical = match opts.up_axis {
        UpAxis::Y => 1,
        UpAxis::Z => 2,
    };
    let rows = times.iter().enumerate().map(|(k, &t)| {
        let frame = i64::try_from(k).unwrap_or(i64::MAX);
        let mut row = vec![csv::Cell::Int(frame), csv::time_cell(t)];
        for b in &take.bodies {
            let yaw = get(&b.yaw, k);
            let rot: Vec<f64> = match opts.rotation {
                RotationType::Quaternion => {
                    let (sn, cs) = (0.5 * yaw).sin_cos();
                    let mut q = [0.0, 0.0, 0.0, cs];
                    q[vertical] = sn;
                    q.to_vec()
                }
                RotationType::Euler(_) => {
                    let mut e = [0.0; 3];
                    e[vertical] = yaw.to_degrees();
                    e.to_vec()
                }
            };
            // No rotation at all where the yaw is missing.
            row.extend(
                rot.into_iter()
                    .map(|r| csv::cell(if yaw.is_finite() { r } else { f64::NAN })),
            );
            row.extend(lift(get(&b.x, k), get(&b.y, k)).map(csv::cell));
        }
        for m in &take.markers {
            row.extend(lift(get(&m.x, k), get(&m.y, k)).map(csv::cell));
        }
        row
    });
    out.push_str(&csv::csv_string(rows));
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn euler_orders_agree_on_a_pure_turn() {
        for order in EulerOrder::ALL {
            let a = euler_x_axis(order, [0.0, 30.0, 0.0]);
            assert!(
                (heading(a, UpAxis::Y) - PI / 6.0).abs() < 1e-12,
                "{order:?}"
            );
            let a = euler_x_axis(order, [0.0, 0.0, 30.0]);
            assert!(
                (heading(a, UpAxis::Z) - PI / 6.0).abs() < 1e-12,
                "{order:?}"
            );
        }
    }

    #[test]
    fn euler_xyz_is_rotating_axes() {
        // R = Rx(90°)·Ry(90°): the body's x axis goes first to −z (by Ry), then Rx takes −z
        // to +y.
        let a = euler_x_axis(EulerOrder::XYZ, [90.0, 90.0, 0.0]);
        assert!((a[0]).abs() < 1e-12 && (a[1] - 1.0).abs() < 1e-12 && a[2].abs() < 1e-12);
        // R = Ry(90°)·Rx(90°) (order YXZ): Rx leaves x alone, Ry takes x to −z.
        let a = euler_x_axis(EulerOrder::YXZ, [90.0, 90.0, 0.0]);
        assert!(a[0].abs() < 1e-12 && a[1].abs() < 1e-12 && (a[2] + 1.0).abs() < 1e-12);
    }

    #[test]
    fn quaternion_matches_euler() {
        // 40° about Y as a quaternion and as Euler angles.
        let h = 40f64.to_radians() / 2.0;
        let q = quaternion_x_axis(0.0, h.sin(), 0.0, h.cos()).unwrap();
        let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).sqrt();
        let e = euler_x_axis(EulerOrder::ZYX, [0.0, 40.0, 0.0]);
        for k in 0..3 {
            assert!((q[k] / n - e[k]).abs() < 1e-12);
        }
        assert!(quaternion_x_axis(0.0, 0.0, 0.0, 0.0).is_none());
        // Overflowing components still give a direction.
        assert!(quaternion_x_axis(0.0, 1e300, 0.0, 1e300).is_some());
    }

    #[test]
    fn heading_is_nan_when_vertical() {
        assert!(heading([0.0, 1.0, 0.0], UpAxis::Y).is_nan());
        assert!(heading([0.0, 0.0, 1.0], UpAxis::Z).is_nan());
        assert_eq!(heading([-1.0, 0.0, -0.0], UpAxis::Y), PI);
    }
}
