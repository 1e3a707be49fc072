//! A small codec for Dynamixel Protocol 2.0 packets, used by both ends of the bus.
//!
//! A packet on the wire is
//!
//! ```text
//! FF FF FD 00 | ID | LEN_L LEN_H | INST | PARAM ... | CRC_L CRC_H
//! ```
//!
//! where `LEN` counts the bytes after itself (instruction, stuffed parameters and the CRC) and
//! the CRC-16 (polynomial 0x8005, not reflected, initial value 0; the table of the ROBOTIS
//! manual) covers everything from the header to the last parameter. A status packet
//! (instruction [`Instruction::Status`], 0x55) carries the servo's error byte as its first
//! parameter. Inside instruction and parameters, every `FF FF FD` is followed by a stuffing
//! byte `FD` so that a header never appears inside a packet.
//!
//! [`Packet::encode_into`] writes a packet; [`Decoder`] reads a byte stream that may be cut
//! anywhere and carry noise: it skips to the next header, checks lengths and CRC and counts the
//! bytes it had to drop. The X-series (XM430 / XL430) control-table addresses the runtime uses
//! and the conversions between raw register values and SI units are here too.

use std::f64::consts::TAU;

/// The four bytes that start every Protocol 2.0 packet.
pub const HEADER: [u8; 4] = [0xFF, 0xFF, 0xFD, 0x00];

/// The broadcast id: every servo executes the instruction; only Ping, SyncRead and BulkRead
/// are answered (each servo answers for itself).
pub const BROADCAST_ID: u8 = 0xFE;

/// The largest id a servo can have (253 is reserved, 254 is [`BROADCAST_ID`]).
pub const MAX_SERVO_ID: u8 = 252;

/// Bytes before the instruction: header, id and the two length bytes.
const PREFIX_LEN: usize = 7;

/// The largest value of the length field [`Decoder::new`] accepts: a sync write of goal
/// positions to all 253 possible servos is 1 + 4 + 253 × 5 + 2 = 1272 bytes, stuffing aside.
pub const DEFAULT_MAX_LENGTH: u16 = 2048;

/// The Protocol 2.0 status error numbers (the low 7 bits of a status packet's error byte).
pub mod status_error {
    /// The instruction failed.
    pub const RESULT_FAIL: u8 = 0x01;
    /// Undefined instruction, or Action without Reg Write.
    pub const INSTRUCTION: u8 = 0x02;
    /// The packet's CRC did not match.
    pub const CRC: u8 = 0x03;
    /// The value to write is outside the register's range.
    pub const DATA_RANGE: u8 = 0x04;
    /// The data is shorter or longer than the register.
    pub const DATA_LENGTH: u8 = 0x05;
    /// The value is outside the configured limits.
    pub const DATA_LIMIT: u8 = 0x06;
    /// Write to a read-only or undefined address, or read of an undefined one.
    pub const ACCESS: u8 = 0x07;
    /// The alert bit: the servo has a hardware error (see register
    /// [`HARDWARE_ERROR_STATUS`](super::x_series::HARDWARE_ERROR_STATUS)); the instruction
    /// itself was executed.
    pub const ALERT: u8 = 0x80;
}

/// Control-table addresses of the X series (XM430, XL430) in Protocol 2.0.
pub mod x_series {
    /// Model Number, 2 bytes, read only.
    pub const MODEL_NUMBER: u16 = 0;
    /// Firmware Version, 1 byte, read only.
    pub const FIRMWARE_VERSION: u16 = 6;
    /// ID, 1 byte.
    pub const ID: u16 = 7;
    /// Torque Enable, 1 byte (0 off, 1 on).
    pub const TORQUE_ENABLE: u16 = 64;
    /// LED, 1 byte.
    pub const LED: u16 = 65;
    /// Hardware Error Status, 1 byte, read only (bit 0 input voltage, 2 overheating,
    /// 3 motor encoder, 4 electrical shock, 5 overload).
    pub const HARDWARE_ERROR_STATUS: u16 = 70;
    /// Goal Position, 4 bytes, signed, [`TICKS_PER_REV`](super::TICKS_PER_REV) per turn.
    pub const GOAL_POSITION: u16 = 116;
    /// Present Current, 2 bytes, signed, [`CURRENT_UNIT_A`](super::CURRENT_UNIT_A).
    pub const PRESENT_CURRENT: u16 = 126;
    /// Present Velocity, 4 bytes, signed, [`VELOCITY_UNIT_RPM`](super::VELOCITY_UNIT_RPM).
    pub const PRESENT_VELOCITY: u16 = 128;
    /// Present Position, 4 bytes, signed, centre [`CENTRE_TICKS`](super::CENTRE_TICKS).
    pub const PRESENT_POSITION: u16 = 132;
    /// Velocity Trajectory, 4 bytes.
    pub const VELOCITY_TRAJECTORY: u16 = 136;
    /// Position Trajectory, 4 bytes.
    pub const POSITION_TRAJECTORY: u16 = 140;
    /// Present Input Voltage, 2 bytes, [`VOLTAGE_UNIT_V`](super::VOLTAGE_UNIT_V).
    pub const PRESENT_INPUT_VOLTAGE: u16 = 144;
    /// Present Temperature, 1 byte, °C.
    pub const PRESENT_TEMPERATURE: u16 = 146;
    /// Start of the feedback block one sync read fetches (Present Current).
    pub const FEEDBACK_START: u16 = PRESENT_CURRENT;
    /// Length of the feedback block: Present Current (126) to Present Temperature (146).
    pub const FEEDBACK_LEN: u16 = PRESENT_TEMPERATURE + 1 - PRESENT_CURRENT;
}

/// Position ticks per revolution of the X series.
pub const TICKS_PER_REV: f64 = 4096.0;
/// The tick value of the servo's centre (0 rad).
pub const CENTRE_TICKS: i32 = 2048;
/// Unit of Present Velocity, rev/min.
pub const VELOCITY_UNIT_RPM: f64 = 0.229;
/// Unit of Present Current, A.
pub const CURRENT_UNIT_A: f64 = 2.69e-3;
/// Unit of Present Input Voltage, V.
pub const VOLTAGE_UNIT_V: f64 = 0.1;

/// Position in rad (0 = centre) to ticks, rounded to the nearest tick.
///
/// The result is not limited to one turn (extended position mode takes it as is; in position
/// mode the servo itself limits it); values beyond `i32` saturate and NaN gives the centre.
pub fn rad_to_ticks(rad: f64) -> i32 {
    let ticks = (f64::from(CENTRE_TICKS) + rad * TICKS_PER_REV / TAU).round();
    // `as` saturates at the i32 range and maps NaN to 0.
    if ticks.is_nan() {
        CENTRE_TICKS
    } else {
        ticks as i32
    }
}

/// Position in ticks to rad (0 = centre).
pub fn ticks_to_rad(ticks: i32) -> f64 {
    f64::from(ticks - CENTRE_TICKS) * TAU / TICKS_PER_REV
}

/// Raw Present Velocity to rad/s.
pub fn velocity_raw_to_rad_s(raw: i32) -> f64 {
    f64::from(raw) * VELOCITY_UNIT_RPM * TAU / 60.0
}

/// Velocity in rad/s to the raw register value (rounded, saturating).
pub fn rad_s_to_velocity_raw(rad_s: f64) -> i32 {
    (rad_s * 60.0 / (VELOCITY_UNIT_RPM * TAU)).round() as i32
}

/// Raw Present Current to A.
pub fn current_raw_to_a(raw: i16) -> f64 {
    f64::from(raw) * CURRENT_UNIT_A
}

/// Current in A to the raw register value (rounded, saturating).
pub fn a_to_current_raw(amps: f64) -> i16 {
    (amps / CURRENT_UNIT_A).round() as i16
}

/// Raw Present Input Voltage to V.
pub fn voltage_raw_to_v(raw: u16) -> f64 {
    f64::from(raw) * VOLTAGE_UNIT_V
}

/// Voltage in V to the raw register value (rounded, saturating).
pub fn v_to_voltage_raw(volts: f64) -> u16 {
    (volts / VOLTAGE_UNIT_V).round() as u16
}

/// The CRC table of the ROBOTIS manual (CRC-16, polynomial 0x8005), built at compile time.
pub const CRC_TABLE: [u16; 256] = crc_table();

const fn crc_table() -> [u16; 256] {
    let mut table = [0u16; 256];
    let mut i = 0;
    while i < 256 {
        let mut crc = (i as u16) << 8;
        let mut bit = 0;
        while bit < 8 {
            crc = if crc & 0x8000 != 0 {
                (crc << 1) ^ 0x8005
            } else {
                crc << 1
            };
            bit += 1;
        }
        table[i] = crc;
        i += 1;
    }
    table
}

/// CRC-16 of `bytes` as Protocol 2.0 computes it (`update_crc` of the manual, initial value 0).
pub fn crc16(bytes: &[u8]) -> u16 {
    bytes.iter().fold(0u16, |crc, &b| {
        (crc << 8) ^ CRC_TABLE[usize::from(((crc >> 8) as u8) ^ b)]
    })
}

/// Appends `data` to `out` with byte stuffing: `FF FF FD` is followed by an extra `FD`.
pub fn stuff_into(data: &[u8], out: &mut Vec<u8>) {
    stuff_bytes(data.iter().copied(), out);
}

fn stuff_bytes(data: impl Iterator<Item = u8>, out: &mut Vec<u8>) {
    let mut run = 0u8; // how much of FF FF FD the data has just shown
    for b in data {
        out.push(b);
        run = advance_run(run, b);
        if run == 3 {
            out.push(0xFD);
            run = 0;
        }
    }
}

/// Removes byte stuffing (the inverse of [`stuff_into`]), appending to `out`.
///
/// After every `FF FF FD` of the unstuffed data a stuffing `FD` is expected and dropped; a
/// sender that did not stuff (the byte after is not `FD`) is tolerated.
pub fn unstuff_into(data: &[u8], out: &mut Vec<u8>) {
    let mut run = 0u8;
    let mut skip_next_fd = false;
    for &b in data {
        if skip_next_fd {
            skip_next_fd = false;
            if b == 0xFD {
                continue;
            }
        }
        out.push(b);
        run = advance_run(run, b);
        if run == 3 {
            skip_next_fd = true;
            run = 0;
        }
    }
}

/// One step of the matcher for `FF FF FD`: `run` is how many of its bytes end the data so far.
fn advance_run(run: u8, b: u8) -> u8 {
    match (run, b) {
        (0, 0xFF) | (1, 0xFF) => run + 1,
        (2, 0xFF) => 2, // FF FF FF: the last two still start the pattern
        (2, 0xFD) => 3,
        _ => 0,
    }
}

/// A Protocol 2.0 instruction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Instruction {
    /// Ping (0x01): the servo answers with model number and firmware version.
    Ping,
    /// Read (0x02): address (2 bytes), length (2 bytes).
    Read,
    /// Write (0x03): address (2 bytes), data.
    Write,
    /// Sync Read (0x82): address, length, then the ids that answer, in that order.
    SyncRead,
    /// Sync Write (0x83): address, length, then per servo its id and `length` data bytes.
    SyncWrite,
    /// Status (0x55): a servo's answer; the first parameter is its error byte.
    Status,
    /// Any other instruction byte (Reg Write, Action, Reboot, Bulk Read, ...), kept as is.
    Other(u8),
}

impl Instruction {
    /// The instruction's byte on the wire.
    pub fn code(self) -> u8 {
        match self {
            Instruction::Ping => 0x01,
            Instruction::Read => 0x02,
            Instruction::Write => 0x03,
            Instruction::SyncRead => 0x82,
            Instruction::SyncWrite => 0x83,
            Instruction::Status => 0x55,
            Instruction::Other(code) => code,
        }
    }

    /// The instruction for a byte on the wire.
    pub fn from_code(code: u8) -> Instruction {
        match code {
            0x01 => Instruction::Ping,
            0x02 => Instruction::Read,
            0x03 => Instruction::Write,
            0x82 => Instruction::SyncRead,
            0x83 => Instruction::SyncWrite,
            0x55 => Instruction::Status,
            other => Instruction::Other(other),
        }
    }
}

/// Why a packet could not be encoded.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum EncodeError {
    /// The stuffed packet does not fit the 16-bit length field.
    #[error("packet too long: {length} bytes after the length field (at most 65535)")]
    TooLong {
        /// Bytes after the length field (instruction, stuffed parameters, CRC).
        length: usize,
    },
    /// A sync write entry's data is not the packet's data length.
    #[error("sync write data for servo {id} has {got} bytes, the packet says {expected}")]
    SyncWriteLength {
        /// The servo the entry is for.
        id: u8,
        /// The packet's data length.
        expected: usize,
        /// The entry's length.
        got: usize,
    },
}

/// Why bytes on the line were not a packet. The decoder has already skipped past them.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum DecodeError {
    /// The length field is too small to hold an instruction and a CRC (or, for a status
    /// packet, its error byte).
    #[error("packet length {length} too short")]
    TooShort {
        /// The length field.
        length: u16,
    },
    /// The length field is beyond the decoder's limit.
    #[error("packet length {length} over the limit {max}")]
    TooLong {
        /// The length field.
        length: u16,
        /// The decoder's limit.
        max: u16,
    },
    /// The CRC does not match the packet's bytes.
    #[error("CRC mismatch: packet says {received:#06x}, bytes give {computed:#06x}")]
    Crc {
        /// The CRC in the packet.
        received: u16,
        /// The CRC of the packet's bytes.
        computed: u16,
    },
}

/// A decoded (unstuffed) packet.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Packet {
    /// The servo id (or [`BROADCAST_ID`]).
    pub id: u8,
    /// The instruction.
    pub instruction: Instruction,
    /// The parameters, unstuffed; for a status packet the error byte comes first.
    pub params: Vec<u8>,
}

impl Packet {
    /// A packet of any instruction.
    pub fn new(id: u8, instruction: Instruction, params: Vec<u8>) -> Packet {
        Packet {
            id,
            instruction,
            params,
        }
    }

    /// Ping of one servo (or of all, with [`BROADCAST_ID`]).
    pub fn ping(id: u8) -> Packet {
        Packet::new(id, Instruction::Ping, Vec::new())
    }

    /// Read of `length` bytes from `address`.
    pub fn read(id: u8, address: u16, length: u16) -> Packet {
        let mut params = Vec::with_capacity(4);
        params.extend_from_slice(&address.to_le_bytes());
        params.extend_from_slice(&length.to_le_bytes());
        Packet::new(id, Instruction::Read, params)
    }

    /// Write of `data` from `address`.
    pub fn write(id: u8, address: u16, data: &[u8]) -> Packet {
        let mut params = Vec::with_capacity(2 + data.len());
        params.extend_from_slice(&address.to_le_bytes());
        params.extend_from_slice(data);
        Packet::new(id, Instruction::Write, params)
    }

    /// Sync read of `length` bytes from `address` of the servos `ids`, which answer in turn.
    pub fn sync_read(address: u16, length: u16, ids: &[u8]) -> Packet {
        let mut params = Vec::with_capacity(4 + ids.len());
        params.extend_from_slice(&address.to_le_bytes());
        params.extend_from_slice(&length.to_le_bytes());
        params.extend_from_slice(ids);
        Packet::new(BROADCAST_ID, Instruction::SyncRead, params)
    }

    /// Sync write of `length` bytes from `address`: one `(id, data)` per servo.
    pub fn sync_write<'a>(
        address: u16,
        length: u16,
        entries: impl IntoIterator<Item = (u8, &'a [u8])>,
    ) -> Result<Packet, EncodeError> {
        let mut params = Vec::new();
        params.extend_from_slice(&address.to_le_bytes());
        params.extend_from_slice(&length.to_le_bytes());
        for (id, data) in entries {
            if data.len() != usize::from(length) {
                return Err(EncodeError::SyncWriteLength {
                    id,
                    expected: usize::from(length),
                    got: data.len(),
                });
            }
            params.push(id);
            params.extend_from_slice(data);
        }
        Ok(Packet::new(BROADCAST_ID, Instruction::SyncWrite, params))
    }

    /// A servo's status packet: its error byte, then the data.
    pub fn status(id: u8, error: u8, data: &[u8]) -> Packet {
        let mut params = Vec::with_capacity(1 + data.len());
        params.push(error);
        params.extend_from_slice(data);
        Packet::new(id, Instruction::Status, params)
    }

    /// The error byte of a status packet (`None` for other instructions).
    pub fn status_error(&self) -> Option<u8> {
        match self.instruction {
            Instruction::Status => self.params.first().copied(),
            _ => None,
        }
    }

    /// The data of a status packet after its error byte (empty for other instructions).
    pub fn status_data(&self) -> &[u8] {
        match self.instruction {
            Instruction::Status => self.params.get(1..).unwrap_or(&[]),
            _ => &[],
        }
    }

    /// The packet on the wire: header, id, length, stuffed instruction and parameters, CRC.
    pub fn encode(&self) -> Result<Vec<u8>, EncodeError> {
        let mut out = Vec::with_capacity(PREFIX_LEN + 3 + self.params.len());
        self.encode_into(&mut out)?;
        Ok(out)
    }

    /// Like [`Packet::encode`], but appends to `out` (which keeps its allocation between
    /// packets). On error `out` is left as it was.
    pub fn encode_into(&self, out: &mut Vec<u8>) -> Result<(), EncodeError> {
        let start = out.len();
        out.extend_from_slice(&HEADER);
        out.push(self.id);
        out.extend_from_slice(&[0, 0]); // length, filled in below
        let body_start = out.len();
        // Instruction and parameters are stuffed as one run of bytes.
        let body = std::iter::once(self.instruction.code()).chain(self.params.iter().copied());
        stuff_bytes(body, out);
        let length = out.len() - body_start + 2;
        let Ok(length16) = u16::try_from(length) else {
            out.truncate(start);
            return Err(EncodeError::TooLong { length });
        };
        out[body_start - 2..body_start].copy_from_slice(&length16.to_le_bytes());
        let crc = crc16(&out[start..]);
        out.extend_from_slice(&crc.to_le_bytes());
        Ok(())
    }
}

/// A streaming Protocol 2.0 decoder: push bytes as they arrive, take packets out.
///
/// Bytes before a header are dropped (and counted); a header whose length is out of bounds or
/// whose CRC does not match gives one error and the search resumes one byte after that
/// header's start, so a true packet hidden behind a false header is still found. Nothing here
/// panics on any input.
#[derive(Debug, Clone)]
pub struct Decoder {
    buf: Vec<u8>,
    max_length: u16,
    dropped: u64,
    scratch: Vec<u8>,
}

impl Default for Decoder {
    fn default() -> Self {
        Decoder::new()
    }
}

impl Decoder {
    /// A decoder that accepts length fields up to [`DEFAULT_MAX_LENGTH`].
    pub fn new() -> Decoder {
        Decoder::with_max_length(DEFAULT_MAX_LENGTH)
    }

    /// A decoder that rejects length fields above `max_length` (a host that expects short
    /// status packets sets it low, so a false header cannot make it wait for a long packet).
    pub fn with_max_length(max_length: u16) -> Decoder {
        Decoder {
            buf: Vec::new(),
            max_length,
            dropped: 0,
            scratch: Vec::new(),
        }
    }

    /// Changes the length limit (a host sets it to the reply it expects next).
    pub fn set_max_length(&mut self, max_length: u16) {
        self.max_length = max_length;
    }

    /// The length limit.
    pub fn max_length(&self) -> u16 {
        self.max_length
    }

    /// Appends bytes received from the line.
    pub fn push(&mut self, bytes: &[u8]) {
        self.buf.extend_from_slice(bytes);
    }

    /// The next packet, an error for bytes that looked like a packet but were not one, or
    /// `None` when the buffered bytes hold no complete packet yet.
    pub fn next_packet(&mut self) -> Option<Result<Packet, DecodeError>> {
        let start = self.sync_to_header();
        if start > 0 {
            self.drop_front(start);
        }
        if self.buf.len() < PREFIX_LEN {
            return None;
        }
        let length = u16::from_le_bytes([self.buf[5], self.buf[6]]);
        if length < 3 {
            self.drop_front(1);
            return Some(Err(DecodeError::TooShort { length }));
        }
        if length > self.max_length {
            self.drop_front(1);
            return Some(Err(DecodeError::TooLong {
                length,
                max: self.max_length,
            }));
        }
        let total = PREFIX_LEN + usize::from(length);
        if self.buf.len() < total {
            return None;
        }
        let crc_at = total - 2;
        let received = u16::from_le_bytes([self.buf[crc_at], self.buf[crc_at + 1]]);
        let computed = crc16(&self.buf[..crc_at]);
        if received != computed {
            self.drop_front(1);
            return Some(Err(DecodeError::Crc { received, computed }));
        }
        self.scratch.clear();
        unstuff_into(&self.buf[PREFIX_LEN..crc_at], &mut self.scratch);
        let id = self.buf[4];
        let Some((&code, params)) = self.scratch.split_first() else {
            // Unreachable with length >= 3, but an empty body is simply not a packet.
            self.drop_front(1);
            return Some(Err(DecodeError::TooShort { length }));
        };
        let instruction = Instruction::from_code(code);
        if instruction == Instruction::Status && params.is_empty() {
            self.drop_front(1);
            return Some(Err(DecodeError::TooShort { length }));
        }
        let packet = Packet::new(id, instruction, params.to_vec());
        self.buf.drain(..total);
        Some(Ok(packet))
    }

    /// Bytes dropped so far: noise before headers and the first byte of every false header.
    pub fn dropped_bytes(&self) -> u64 {
        self.dropped
    }

    /// Bytes waiting for the rest of a packet.
    pub fn buffered(&self) -> usize {
        self.buf.len()
    }

    /// Forgets buffered bytes (counted as dropped), e.g. before a new request on the bus.
    pub fn clear(&mut self) {
        let n = self.buf.len();
        self.drop_front(n);
    }

    /// Where the first (possibly partial, at the end) header starts.
    fn sync_to_header(&self) -> usize {
        let buf = &self.buf;
        (0..buf.len())
            .find(|&i| {
                let n = HEADER.len().min(buf.len() - i);
                buf[i..i + n] == HEADER[..n]
            })
            .unwrap_or(buf.len())
    }

    fn drop_front(&mut self, n: usize) {
        let n = n.min(self.buf.len());
        self.buf.drain(..n);
        self.dropped += n as u64;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn decode_all(bytes: &[u8]) -> (Vec<Packet>, Vec<DecodeError>, Decoder) {
        let mut dec = Decoder::new();
        dec.push(bytes);
        let mut packets = Vec::new();
        let mut errors = Vec::new();
        while let Some(r) = dec.next_packet() {
            match r {
                Ok(p) => packets.push(p),
                Err(e) => errors.push(e),
            }
        }
        (packets, errors, dec)
    }

    fn encoded(p: &Packet) -> Vec<u8> {
        p.encode().expect("small packets encode")
    }

    #[test]
    fn crc_table_matches_the_manual() {
        // First and last entries of the table printed in the ROBOTIS Protocol 2.0 manual.
        assert_eq!(
            CRC_TABLE[..8],
            [0x0000, 0x8005, 0x800F, 0x000A, 0x801B, 0x001E, 0x0014, 0x8011]
        );
        assert_eq!(
            CRC_TABLE[248..],
            [0x8213, 0x0216, 0x021C, 0x8219, 0x0208, 0x820D, 0x8207, 0x0202]
        );
    }

    #[test]
    fn crc_of_the_manual_ping() {
        let ping = [0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01];
        assert_eq!(crc16(&ping), 0x4E19);
        assert_eq!(
            encoded(&Packet::ping(1)),
            [0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01, 0x19, 0x4E]
        );
    }

    #[test]
    fn manual_read_example() {
        // Read Present Position (132, 4 bytes) of id 1, from the manual's Read example.
        assert_eq!(
            encoded(&Packet::read(1, 132, 4)),
            [0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x07, 0x00, 0x02, 0x84, 0x00, 0x04, 0x00, 0x1D, 0x15]
        );
    }

    #[test]
    fn every_instruction_round_trips() {
        let packets = vec![
            Packet::ping(1),
            Packet::ping(BROADCAST_ID),
            Packet::read(7, x_series::PRESENT_POSITION, 4),
            Packet::write(3, x_series::GOAL_POSITION, &2048i32.to_le_bytes()),
            Packet::sync_read(x_series::FEEDBACK_START, x_series::FEEDBACK_LEN, &[1, 2, 3]),
            Packet::sync_write(
                x_series::GOAL_POSITION,
                4,
                [(1, &[0u8, 8, 0, 0][..]), (2, &[0xFF, 0xFF, 0xFD, 0xFF][..])],
            )
            .expect("lengths match"),
            Packet::status(1, 0, &[0x06, 0x04, 0x26]),
            Packet::status(2, status_error::ALERT | status_error::ACCESS, &[]),
            Packet::new(4, Instruction::Other(0x08), Vec::new()),
        ];
        for p in &packets {
            let bytes = encoded(p);
            let (back, errors, dec) = decode_all(&bytes);
            assert!(errors.is_empty(), "{p:?}: {errors:?}");
            assert_eq!(back, vec![p.clone()]);
            assert_eq!(dec.dropped_bytes(), 0);
            assert_eq!(dec.buffered(), 0);
            assert_eq!(Instruction::from_code(p.instruction.code()), p.instruction);
        }
        // All of them back to back, in one stream.
        let stream: Vec<u8> = packets.iter().flat_map(encoded).collect();
        let (back, errors, _) = decode_all(&stream);
        assert!(errors.is_empty());
        assert_eq!(back, packets);
    }

    #[test]
    fn status_accessors() {
        let p = Packet::status(5, 0x80, &[1, 2]);
        assert_eq!(p.status_error(), Some(0x80));
        assert_eq!(p.status_data(), &[1, 2]);
        let q = Packet::ping(5);
        assert_eq!(q.status_error(), None);
        assert!(q.status_data().is_empty());
    }

    #[test]
    fn sync_write_checks_data_length() {
        let err = Packet::sync_write(116, 4, [(9, &[1u8, 2][..])]).unwrap_err();
        assert_eq!(
            err,
            EncodeError::SyncWriteLength {
                id: 9,
                expected: 4,
                got: 2
            }
        );
    }

    #[test]
    fn byte_stuffing_on_the_wire() {
        let p = Packet::write(1, 0x1234, &[0xFF, 0xFF, 0xFD, 0x01]);
        let bytes = encoded(&p);
        // instruction 03, address 34 12, then FF FF FD FD 01: one stuffing byte.
        assert_eq!(
            &bytes[7..bytes.len() - 2],
            &[0x03, 0x34, 0x12, 0xFF, 0xFF, 0xFD, 0xFD, 0x01]
        );
        assert_eq!(u16::from_le_bytes([bytes[5], bytes[6]]), 8 + 2);
        let (back, errors, _) = decode_all(&bytes);
        assert!(errors.is_empty());
        assert_eq!(back, vec![p]);
        // The header pattern never appears inside the stuffed packet.
        assert!(!bytes[1..].windows(4).any(|w| w == HEADER));
    }

    #[test]
    fn stuffing_handles_overlapping_patterns() {
        let mut out = Vec::new();
        stuff_into(&[0xFF, 0xFF, 0xFF, 0xFD], &mut out);
        assert_eq!(out, [0xFF, 0xFF, 0xFF, 0xFD, 0xFD]);
        out.clear();
        stuff_into(&[0xFF, 0xFF, 0xFD, 0xFD], &mut out);
        assert_eq!(out, [0xFF, 0xFF, 0xFD, 0xFD, 0xFD]);
        out.clear();
        unstuff_into(&[0xFF, 0xFF, 0xFF, 0xFD, 0xFD], &mut out);
        assert_eq!(out, [0xFF, 0xFF, 0xFF, 0xFD]);
    }

    #[test]
    fn stuffing_round_trips_every_short_sequence() {
        // All sequences of up to 8 bytes over the alphabet that matters.
        let alphabet = [0xFF, 0xFD, 0x00];
        let mut data = Vec::new();
        let mut stuffed = Vec::new();
        let mut back = Vec::new();
        for len in 0..=8u32 {
            for mut n in 0..3usize.pow(len) {
                data.clear();
                for _ in 0..len {
                    data.push(alphabet[n % 3]);
                    n /= 3;
                }
                stuffed.clear();
                stuff_into(&data, &mut stuffed);
                back.clear();
                unstuff_into(&stuffed, &mut back);
                assert_eq!(back, data, "stuffed {stuffed:02X?}");
            }
        }
    }

    #[test]
    fn stuffed_packets_hold_no_header() {
        // Every 4-byte parameter over the critical alphabet, behind each instruction byte.
        let alphabet = [0xFF, 0xFD, 0x00];
        for n in 0..81usize {
            let mut m = n;
            let params: Vec<u8> = (0..4)
                .map(|_| {
                    let b = alphabet[m % 3];
                    m /= 3;
                    b
                })
                .collect();
            for inst in [0x01u8, 0x55, 0xFF] {
                let p = Packet::new(1, Instruction::from_code(inst), params.clone());
                let bytes = encoded(&p);
                let body = &bytes[7..bytes.len() - 2];
                // FF FF FD is always followed by FD inside the body.
                for i in 0..body.len().saturating_sub(2) {
                    if body[i..i + 3] == [0xFF, 0xFF, 0xFD] {
                        assert_eq!(body.get(i + 3), Some(&0xFD), "{body:02X?}");
                    }
                }
                let (back, errors, _) = decode_all(&bytes);
                assert!(errors.is_empty(), "{params:02X?}");
                assert_eq!(back, vec![p]);
            }
        }
    }

    #[test]
    fn garbage_before_a_packet_is_skipped_and_counted() {
        let mut bytes = vec![0x00, 0x13, 0xFF, 0xFF, 0x42, 0xFF, 0xFD, 0xFF];
        let garbage = bytes.len() as u64;
        let p = Packet::status(3, 0, &[1, 2, 3, 4]);
        bytes.extend(encoded(&p));
        let (back, errors, dec) = decode_all(&bytes);
        assert!(errors.is_empty());
        assert_eq!(back, vec![p]);
        assert_eq!(dec.dropped_bytes(), garbage);
    }

    #[test]
    fn a_packet_split_anywhere_decodes() {
        let p = Packet::sync_read(126, 21, &[1, 2, 3, 4]);
        let bytes = encoded(&p);
        for cut in 0..=bytes.len() {
            let mut dec = Decoder::new();
            dec.push(&bytes[..cut]);
            if cut < bytes.len() {
                assert_eq!(dec.next_packet(), None, "cut at {cut}");
            }
            dec.push(&bytes[cut..]);
            assert_eq!(dec.next_packet(), Some(Ok(p.clone())));
            assert_eq!(dec.next_packet(), None);
        }
    }

    #[test]
    fn truncated_packets_wait_and_then_give_way() {
        let p = Packet::status(1, 0, &[0xAA; 21]);
        let bytes = encoded(&p);
        for cut in 0..bytes.len() {
            let (back, errors, dec) = decode_all(&bytes[..cut]);
            assert!(back.is_empty() && errors.is_empty(), "cut at {cut}");
            assert_eq!(dec.dropped_bytes(), 0);
        }
        // A truncated packet followed by a whole one: the whole one is found.
        let q = Packet::status(2, 0, &[0x55; 21]);
        let mut stream = bytes[..12].to_vec();
        stream.extend(encoded(&q));
        let (back, errors, _) = decode_all(&stream);
        assert_eq!(back, vec![q]);
        assert!(errors.len() <= 1, "{errors:?}");
    }

    #[test]
    fn crc_corruption_is_rejected() {
        let p = Packet::status(1, 0, &[10, 20, 30]);
        let good = encoded(&p);
        for i in 4..good.len() {
            let mut bad = good.clone();
            bad[i] ^= 0x01;
            let (back, errors, dec) = decode_all(&bad);
            assert!(back.is_empty(), "flip at {i} gave {back:?}");
            // A longer length makes the decoder wait for more bytes; anything else is an error.
            let waits = (5..=6).contains(&i) && dec.buffered() > 0;
            assert!(waits || !errors.is_empty(), "flip at {i} gave no error");
        }
        let mut bad = good.clone();
        let n = bad.len();
        bad[n - 1] ^= 0xFF;
        let (_, errors, _) = decode_all(&bad);
        assert!(matches!(errors[..], [DecodeError::Crc { .. }]));
        // A corrupted packet, then a good one: the good one survives.
        bad.extend(&good);
        let (back, _, _) = decode_all(&bad);
        assert_eq!(back, vec![p]);
    }

    #[test]
    fn bad_lengths_are_rejected_without_waiting() {
        // Length 0xFFFF: over the limit.
        let mut bytes = vec![0xFF, 0xFF, 0xFD, 0x00, 0x01, 0xFF, 0xFF];
        let p = Packet::ping(1);
        bytes.extend(encoded(&p));
        let (back, errors, _) = decode_all(&bytes);
        assert_eq!(
            errors,
            vec![DecodeError::TooLong {
                length: 0xFFFF,
                max: DEFAULT_MAX_LENGTH
            }]
        );
        assert_eq!(back, vec![p.clone()]);
        // Length 1: too short.
        let mut bytes = vec![0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x01, 0x00];
        bytes.extend(encoded(&p));
        let (back, errors, _) = decode_all(&bytes);
        assert_eq!(errors, vec![DecodeError::TooShort { length: 1 }]);
        assert_eq!(back, vec![p]);
        // A status packet without its error byte.
        let mut raw = vec![0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x55];
        let crc = crc16(&raw);
        raw.extend(crc.to_le_bytes());
        let (back, errors, _) = decode_all(&raw);
        assert!(back.is_empty());
        assert_eq!(errors, vec![DecodeError::TooShort { length: 3 }]);
    }

    #[test]
    fn encode_rejects_oversized_packets() {
        let p = Packet::new(1, Instruction::Write, vec![0; 70_000]);
        let mut out = vec![1, 2, 3];
        assert!(matches!(
            p.encode_into(&mut out),
            Err(EncodeError::TooLong { .. })
        ));
        assert_eq!(out, [1, 2, 3]);
    }

    #[test]
    fn clear_drops_buffered_bytes() {
        let mut dec = Decoder::new();
        dec.push(&encoded(&Packet::ping(1))[..6]);
        assert_eq!(dec.next_packet(), None);
        assert_eq!(dec.buffered(), 6);
        dec.clear();
        assert_eq!(dec.buffered(), 0);
        assert_eq!(dec.dropped_bytes(), 6);
    }

    #[test]
    fn position_conversions() {
        assert_eq!(rad_to_ticks(0.0), 2048);
        assert_eq!(rad_to_ticks(std::f64::consts::PI), 4096);
        assert_eq!(rad_to_ticks(-std::f64::consts::PI), 0);
        assert_eq!(rad_to_ticks(std::f64::consts::FRAC_PI_2), 3072);
        assert_eq!(rad_to_ticks(f64::NAN), CENTRE_TICKS);
        assert_eq!(rad_to_ticks(1e300), i32::MAX);
        assert_eq!(ticks_to_rad(2048), 0.0);
        assert!((ticks_to_rad(3072) - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        for ticks in [-5000, 0, 1, 2047, 2048, 2049, 4095, 100_000] {
            assert_eq!(rad_to_ticks(ticks_to_rad(ticks)), ticks);
        }
        // Rounding: within half a tick.
        for i in -100..=100 {
            let rad = f64::from(i) * 0.0317;
            let err = ticks_to_rad(rad_to_ticks(rad)) - rad;
            assert!(err.abs() <= 0.5 * TAU / TICKS_PER_REV + 1e-12);
        }
    }

    #[test]
    fn unit_conversions() {
        // 1 raw velocity unit = 0.229 rpm = 0.02398 rad/s.
        assert!((velocity_raw_to_rad_s(1) - 0.229 * TAU / 60.0).abs() < 1e-15);
        assert!((velocity_raw_to_rad_s(-100) + 2.398).abs() < 1e-3);
        for raw in [-1000, -1, 0, 1, 1023] {
            assert_eq!(rad_s_to_velocity_raw(velocity_raw_to_rad_s(raw)), raw);
        }
        assert!((current_raw_to_a(1000) - 2.69).abs() < 1e-12);
        assert!((current_raw_to_a(-1) + 0.00269).abs() < 1e-15);
        for raw in [-1193i16, -1, 0, 1, 1193] {
            assert_eq!(a_to_current_raw(current_raw_to_a(raw)), raw);
        }
        assert!((voltage_raw_to_v(120) - 12.0).abs() < 1e-12);
        assert_eq!(v_to_voltage_raw(12.0), 120);
        assert_eq!(x_series::FEEDBACK_LEN, 21);
    }
}
