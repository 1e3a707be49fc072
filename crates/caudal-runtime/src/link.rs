//! The UDP link between the host that runs the gait and the on-board [agent](crate::agent)
//! that owns the servo bus: a small versioned binary packet format.
//!
//! Two packets, both little-endian, one per datagram:
//!
//! * host → agent, [`Goals`]: a sequence number, a torque flag, one goal position per servo;
//! * agent → host, [`Telemetry`]: the sequence number of the goals it answers, the agent's
//!   watchdog state and counters, and per servo the feedback of
//!   [`ServoBus::read_feedback`](crate::ServoBus::read_feedback).
//!
//! | bytes | field | values |
//! |---|---|---|
//! | 0–1 | magic | `C1 F5` |
//! | 2 | version | [`VERSION`] (1) |
//! | 3 | kind | 1 goals, 2 telemetry |
//! | 4 | auth | 0 CRC-32 trailer (no token), 1 HMAC-SHA256 tag (token) |
//! | 5 | servo count n | 1 ..= [`MAX_SERVOS`] |
//! | 6–13 | sequence | u64; telemetry echoes the goals' |
//! | goals 14 | flags | bit 0 torque on, bit 1 goals present (else: keep holding) |
//! | goals 15… | goals | n × f32, rad |
//! | telemetry 14 | watchdog | 0 active, 1 holding, 2 torque off |
//! | telemetry 15 | flags | bit 0 torque on, bit 1 the bus failed on this packet |
//! | telemetry 16–63 | counters | 6 × u64: packets_ok, dropped_malformed, dropped_auth, dropped_replay, watchdog_trips, bus_errors |
//! | telemetry 64… | servos | n × (id u8, error status u8, position rad, velocity rad/s, current A, voltage V, temperature °C: 5 × f32) |
//! | last 4 or 32 | trailer | CRC-32 (IEEE) or HMAC-SHA256 of every byte before it |
//!
//! With a shared [`Token`] every packet carries an HMAC-SHA256 tag over all its bytes
//! (checked in constant time); without one a CRC-32 catches corruption only. A receiver with a
//! token refuses packets without a tag and a receiver without one refuses tagged packets
//! ([`LinkError::is_auth`]); a packet of the wrong length, version, kind, CRC or field value is
//! malformed; a packet whose sequence number is not above the last one accepted is a replay
//! ([`ReplayGuard`]). Decoding allocates nothing: packets decode into fixed arrays of
//! [`MAX_SERVOS`] entries; encoding reuses the caller's buffer.

use hmac::{Hmac, Mac};
use sha2::Sha256;

use crate::bus::ServoFeedback;

/// The first two bytes of every packet.
pub const MAGIC: [u8; 2] = [0xC1, 0xF5];
/// The packet format's version.
pub const VERSION: u8 = 1;
/// The most servos one packet carries.
pub const MAX_SERVOS: usize = 32;
/// Bytes of the common header (magic … sequence).
pub const HEADER_LEN: usize = 14;
/// Bytes of an HMAC-SHA256 tag.
pub const TAG_LEN: usize = 32;
/// Bytes of a CRC-32 trailer.
pub const CRC_LEN: usize = 4;
/// Bytes of one servo's entry in a telemetry packet.
pub const SERVO_LEN: usize = 2 + 5 * 4;
/// Bytes of the telemetry fields before the servo entries.
const TELEMETRY_FIXED: usize = HEADER_LEN + 2 + 6 * 8;
/// The largest packet: telemetry of [`MAX_SERVOS`] servos with a tag.
pub const MAX_PACKET: usize = TELEMETRY_FIXED + MAX_SERVOS * SERVO_LEN + TAG_LEN;
/// The agent's UDP port unless told otherwise.
pub const DEFAULT_PORT: u16 = 7450;
/// Shortest token accepted, bytes.
pub const MIN_TOKEN: usize = 16;
/// Longest token accepted, bytes.
pub const MAX_TOKEN: usize = 1024;

const KIND_GOALS: u8 = 1;
const KIND_TELEMETRY: u8 = 2;
const AUTH_CRC: u8 = 0;
const AUTH_HMAC: u8 = 1;
const FLAG_TORQUE: u8 = 1;
const FLAG_GOALS: u8 = 2;
const FLAG_BUS_ERROR: u8 = 2;

/// Why a packet was refused, or could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum LinkError {
    /// Shorter than its header, or not the length its kind and servo count give.
    #[error("packet length {got} bytes, {expected} expected")]
    Length {
        /// Bytes received.
        got: usize,
        /// Bytes the header implies (or the header's length).
        expected: usize,
    },
    /// The first two bytes are not [`MAGIC`].
    #[error("magic {got:02x?}, {MAGIC:02x?} expected")]
    Magic {
        /// The bytes received.
        got: [u8; 2],
    },
    /// A format version this build does not speak.
    #[error("version {got}, {VERSION} expected")]
    Version {
        /// The version byte.
        got: u8,
    },
    /// Not the packet kind expected here (1 goals, 2 telemetry).
    #[error("kind {got}, {expected} expected (1 goals, 2 telemetry)")]
    Kind {
        /// The kind byte.
        got: u8,
        /// The kind expected.
        expected: u8,
    },
    /// The auth byte is neither 0 (CRC) nor 1 (HMAC).
    #[error("auth {got}, 0 (CRC-32) or 1 (HMAC-SHA256) expected")]
    AuthMode {
        /// The auth byte.
        got: u8,
    },
    /// The servo count is 0 or above [`MAX_SERVOS`].
    #[error("servo count {got} is out of range 1..={MAX_SERVOS}")]
    Count {
        /// The count given.
        got: usize,
    },
    /// The CRC-32 trailer does not match the bytes.
    #[error("CRC-32 {got:#010x}, {computed:#010x} computed")]
    Crc {
        /// The trailer.
        got: u32,
        /// The CRC of the bytes.
        computed: u32,
    },
    /// A field holds a value outside its range (reserved flag bits, watchdog state, NaN…).
    #[error("field {field} = {value} is out of range {range}")]
    Field {
        /// The field's name (with its servo index where it has one).
        field: &'static str,
        /// The value, as text.
        value: String,
        /// The values allowed.
        range: &'static str,
    },
    /// A token is configured and the packet has no tag.
    #[error("packet not signed, and a token is configured")]
    Unsigned,
    /// The packet carries a tag and no token is configured.
    #[error("packet signed, and no token is configured")]
    UnexpectedTag,
    /// The HMAC-SHA256 tag does not match (other token, or the packet was changed).
    #[error("HMAC-SHA256 tag does not match")]
    Tag,
    /// The sequence number is not above the last one accepted.
    #[error("sequence {seq} replayed: the last accepted is {last}")]
    Replay {
        /// The packet's sequence number.
        seq: u64,
        /// The last sequence number accepted.
        last: u64,
    },
    /// A token shorter than [`MIN_TOKEN`] or longer than [`MAX_TOKEN`] bytes.
    #[error("token of {got} bytes is out of range {MIN_TOKEN}..={MAX_TOKEN}")]
    TokenLength {
        /// Its length.
        got: usize,
    },
}

/// Which counter a refused packet goes to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DropClass {
    /// Wrong length, magic, version, kind, CRC or field value.
    Malformed,
    /// Failed authentication (tag missing, unexpected or wrong).
    Auth,
    /// Sequence number not above the last accepted.
    Replay,
}

impl LinkError {
    /// Whether the packet failed authentication (as opposed to being malformed or replayed).
    pub fn is_auth(&self) -> bool {
        matches!(
            self,
            LinkError::Unsigned | LinkError::UnexpectedTag | LinkError::Tag
        )
    }

    /// The counter this error goes to.
    pub fn class(&self) -> DropClass {
        if self.is_auth() {
            DropClass::Auth
        } else if matches!(self, LinkError::Replay { .. }) {
            DropClass::Replay
        } else {
            DropClass::Malformed
        }
    }
}

/// A shared secret both ends hold: the HMAC-SHA256 key of every packet.
#[derive(Clone)]
pub struct Token {
    mac: Hmac<Sha256>,
}

impl std::fmt::Debug for Token {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // Never print the key.
        f.write_str("Token(..)")
    }
}

impl Token {
    /// A token from its bytes, [`MIN_TOKEN`] to [`MAX_TOKEN`] of them.
    pub fn new(secret: &[u8]) -> Result<Token, LinkError> {
        if !(MIN_TOKEN..=MAX_TOKEN).contains(&secret.len()) {
            return Err(LinkError::TokenLength { got: secret.len() });
        }
        let mac = Hmac::<Sha256>::new_from_slice(secret)
            .map_err(|_| LinkError::TokenLength { got: secret.len() })?;
        Ok(Token { mac })
    }

    fn tag(&self, bytes: &[u8]) -> [u8; TAG_LEN] {
        let mut mac = self.mac.clone();
        mac.update(bytes);
        mac.finalize().into_bytes().into()
    }

    fn verify(&self, bytes: &[u8], tag: &[u8]) -> bool {
        let mut mac = self.mac.clone();
        mac.update(bytes);
        mac.verify_slice(tag).is_ok()
    }
}

/// The agent's counters, as telemetry carries them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct AgentCounters {
    /// Valid goal packets accepted.
    pub packets_ok: u64,
    /// Packets dropped as malformed (length, version, CRC, field values, servo count).
    pub dropped_malformed: u64,
    /// Packets dropped for failing authentication.
    pub dropped_auth: u64,
    /// Packets dropped as replays (sequence not above the last accepted).
    pub dropped_replay: u64,
    /// Times the watchdog turned the torque off.
    pub watchdog_trips: u64,
    /// Servo-bus operations that failed (each turned the torque off).
    pub bus_errors: u64,
}

/// Where the agent's watchdog stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum WatchdogState {
    /// Goals arrive in time.
    Active,
    /// No goal for the hold time: the servos hold the last goal.
    Holding,
    /// No goal for the torque-off time (or never any): the torque is off.
    #[default]
    TorqueOff,
}

impl WatchdogState {
    fn code(self) -> u8 {
        match self {
            WatchdogState::Active => 0,
            WatchdogState::Holding => 1,
            WatchdogState::TorqueOff => 2,
        }
    }

    fn from_code(code: u8) -> Option<Self> {
        match code {
            0 => Some(WatchdogState::Active),
            1 => Some(WatchdogState::Holding),
            2 => Some(WatchdogState::TorqueOff),
            _ => None,
        }
    }
}

/// Host → agent: goals for every servo.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Goals {
    /// Sequence number, above every earlier one of this host.
    pub seq: u64,
    /// Whether the servos' torque should be on.
    pub torque: bool,
    /// Whether the goals are to be written; if not, the servos keep their goals (a torque
    /// switch or a poll for telemetry).
    pub has_goals: bool,
    count: u8,
    goals: [f32; MAX_SERVOS],
}

impl Goals {
    /// Goals for `goals_rad.len()` servos (1 ..= [`MAX_SERVOS`], all finite).
    pub fn new(seq: u64, torque: bool, goals_rad: &[f64]) -> Result<Goals, LinkError> {
        let mut g = Goals::hold(seq, torque, goals_rad.len())?;
        for (i, &v) in goals_rad.iter().enumerate() {
            if !v.is_finite() {
                return Err(field("goal", v, "finite rad"));
            }
            g.goals[i] = v as f32;
        }
        g.has_goals = true;
        Ok(g)
    }

    /// A packet for `count` servos that carries no goals: the torque flag only.
    pub fn hold(seq: u64, torque: bool, count: usize) -> Result<Goals, LinkError> {
        check_count(count)?;
        Ok(Goals {
            seq,
            torque,
            has_goals: false,
            count: count as u8,
            goals: [0.0; MAX_SERVOS],
        })
    }

    /// The number of servos.
    pub fn count(&self) -> usize {
        usize::from(self.count)
    }

    /// The goals, rad, one per servo (zeros when [`has_goals`](Goals::has_goals) is false).
    pub fn goals(&self) -> &[f32] {
        &self.goals[..self.count()]
    }
}

/// Agent → host: the answer to one [`Goals`] packet.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Telemetry {
    /// The sequence number of the goals answered.
    pub seq: u64,
    /// The watchdog's state.
    pub watchdog: WatchdogState,
    /// Whether the servos' torque is on.
    pub torque_on: bool,
    /// Whether a bus operation failed on this packet (the agent then turned the torque off).
    pub bus_error: bool,
    /// The agent's counters.
    pub counters: AgentCounters,
    count: u8,
    ids: [u8; MAX_SERVOS],
    feedback: [ServoFeedback; MAX_SERVOS],
}

impl Telemetry {
    /// Telemetry of the servos `ids` with their `feedback` (parallel slices, 1 ..=
    /// [`MAX_SERVOS`] entries; values are sent as f32).
    pub fn new(
        seq: u64,
        watchdog: WatchdogState,
        torque_on: bool,
        bus_error: bool,
        counters: AgentCounters,
        ids: &[u8],
        feedback: &[ServoFeedback],
    ) -> Result<Telemetry, LinkError> {
        check_count(ids.len())?;
        if feedback.len() != ids.len() {
            return Err(LinkError::Count {
                got: feedback.len(),
            });
        }
        let mut t = Telemetry {
            seq,
            watchdog,
            torque_on,
            bus_error,
            counters,
            count: ids.len() as u8,
            ids: [0; MAX_SERVOS],
            feedback: [ServoFeedback::default(); MAX_SERVOS],
        };
        t.ids[..ids.len()].copy_from_slice(ids);
        for (slot, f) in t.feedback.iter_mut().zip(feedback) {
            // What the wire carries (f32), so a decoded packet equals this one.
            *slot = ServoFeedback {
                position_rad: f64::from(f.position_rad as f32),
                velocity_rad_s: f64::from(f.velocity_rad_s as f32),
                current_a: f64::from(f.current_a as f32),
                voltage_v: f64::from(f.voltage_v as f32),
                temperature_c: f64::from(f.temperature_c as f32),
                error_status: f.error_status,
            };
        }
        Ok(t)
    }

    /// The servo ids, in order.
    pub fn ids(&self) -> &[u8] {
        &self.ids[..usize::from(self.count)]
    }

    /// The feedback, one per id.
    pub fn feedback(&self) -> &[ServoFeedback] {
        &self.feedback[..usize::from(self.count)]
    }
}

/// Remembers the last sequence number accepted and refuses any not above it.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ReplayGuard {
    last: Option<u64>,
}

impl ReplayGuard {
    /// A guard that has accepted nothing yet.
    pub fn new() -> Self {
        ReplayGuard::default()
    }

    /// The last sequence number accepted.
    pub fn last(&self) -> Option<u64> {
        self.last
    }

    /// Accepts `seq` if it is above the last accepted one.
    pub fn accept(&mut self, seq: u64) -> Result<(), LinkError> {
        match self.last {
            Some(last) if seq <= last => Err(LinkError::Replay { seq, last }),
            _ => {
                self.last = Some(seq);
                Ok(())
            }
        }
    }
}

/// Encodes `goals` into `out` (cleared first), signed with `token` if there is one.
pub fn encode_goals(goals: &Goals, token: Option<&Token>, out: &mut Vec<u8>) {
    out.clear();
    header(out, KIND_GOALS, token, goals.count, goals.seq);
    let flags = (u8::from(goals.torque) * FLAG_TORQUE) | (u8::from(goals.has_goals) * FLAG_GOALS);
    out.push(flags);
    for g in goals.goals() {
        out.extend_from_slice(&g.to_le_bytes());
    }
    trailer(out, token);
}

/// Encodes `telemetry` into `out` (cleared first), signed with `token` if there is one.
pub fn encode_telemetry(telemetry: &Telemetry, token: Option<&Token>, out: &mut Vec<u8>) {
    out.clear();
    header(out, KIND_TELEMETRY, token, telemetry.count, telemetry.seq);
    out.push(telemetry.watchdog.code());
    let flags = (u8::from(telemetry.torque_on) * FLAG_TORQUE)
        | (u8::from(telemetry.bus_error) * FLAG_BUS_ERROR);
    out.push(flags);
    let c = &telemetry.counters;
    for v in [
        c.packets_ok,
        c.dropped_malformed,
        c.dropped_auth,
        c.dropped_replay,
        c.watchdog_trips,
        c.bus_errors,
    ] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    for (id, f) in telemetry.ids().iter().zip(telemetry.feedback()) {
        out.push(*id);
        out.push(f.error_status);
        for v in [
            f.position_rad,
            f.velocity_rad_s,
            f.current_a,
            f.voltage_v,
            f.temperature_c,
        ] {
            out.extend_from_slice(&(v as f32).to_le_bytes());
        }
    }
    trailer(out, token);
}

/// Decodes a goals packet, checking its integrity (CRC, or the tag with `token`). The
/// sequence number is not checked here: see [`ReplayGuard`].
pub fn decode_goals(bytes: &[u8], token: Option<&Token>) -> Result<Goals, LinkError> {
    let (count, seq, body) = open(bytes, KIND_GOALS, token)?;
    let flags = body[0];
    if flags & !(FLAG_TORQUE | FLAG_GOALS) != 0 {
        return Err(field("flags", flags, "bits 0 (torque) and 1 (goals) only"));
    }
    let mut g = Goals::hold(seq, flags & FLAG_TORQUE != 0, count)?;
    g.has_goals = flags & FLAG_GOALS != 0;
    for (i, chunk) in body[1..].chunks_exact(4).enumerate() {
        let v = f32::from_le_bytes([chunk[0], chunk[1], chunk[2], chunk[3]]);
        if !v.is_finite() {
            return Err(field("goal", v, "finite rad"));
        }
        g.goals[i] = v;
    }
    Ok(g)
}

/// Decodes a telemetry packet, checking its integrity (CRC, or the tag with `token`).
pub fn decode_telemetry(bytes: &[u8], token: Option<&Token>) -> Result<Telemetry, LinkError> {
    let (count, seq, body) = open(bytes, KIND_TELEMETRY, token)?;
    let watchdog = WatchdogState::from_code(body[0]).ok_or_else(|| {
        field(
            "watchdog",
            body[0],
            "0 (active), 1 (holding), 2 (torque off)",
        )
    })?;
    let flags = body[1];
    if flags & !(FLAG_TORQUE | FLAG_BUS_ERROR) != 0 {
        return Err(field(
            "flags",
            flags,
            "bits 0 (torque) and 1 (bus error) only",
        ));
    }
    let mut counters = [0u64; 6];
    for (c, chunk) in counters.iter_mut().zip(body[2..50].chunks_exact(8)) {
        let mut b = [0u8; 8];
        b.copy_from_slice(chunk);
        *c = u64::from_le_bytes(b);
    }
    let [packets_ok, dropped_malformed, dropped_auth, dropped_replay, watchdog_trips, bus_errors] =
        counters;
    let mut t = Telemetry {
        seq,
        watchdog,
        torque_on: flags & FLAG_TORQUE != 0,
        bus_error: flags & FLAG_BUS_ERROR != 0,
        counters: AgentCounters {
            packets_ok,
            dropped_malformed,
            dropped_auth,
            dropped_replay,
            watchdog_trips,
            bus_errors,
        },
        count: count as u8,
        ids: [0; MAX_SERVOS],
        feedback: [ServoFeedback::default(); MAX_SERVOS],
    };
    for (i, s) in body[50..].chunks_exact(SERVO_LEN).enumerate() {
        let f = |k: usize| {
            let o = 2 + 4 * k;
            f32::from_le_bytes([s[o], s[o + 1], s[o + 2], s[o + 3]])
        };
        let values = [f(0), f(1), f(2), f(3), f(4)];
        if let Some(v) = values.iter().find(|v| !v.is_finite()) {
            return Err(field("servo feedback", v, "finite numbers"));
        }
        t.ids[i] = s[0];
        t.feedback[i] = ServoFeedback {
            position_rad: f64::from(values[0]),
            velocity_rad_s: f64::from(values[1]),
            current_a: f64::from(values[2]),
            voltage_v: f64::from(values[3]),
            temperature_c: f64::from(values[4]),
            error_status: s[1],
        };
    }
    Ok(t)
}

/// The length of a packet of `kind` for `count` servos, with a tag or a CRC.
pub fn packet_len(telemetry: bool, count: usize, signed: bool) -> usize {
    let body = if telemetry {
        TELEMETRY_FIXED - HEADER_LEN + count * SERVO_LEN
    } else {
        1 + 4 * count
    };
    HEADER_LEN + body + if signed { TAG_LEN } else { CRC_LEN }
}

fn field(name: &'static str, value: impl std::fmt::Display, range: &'static str) -> LinkError {
    LinkError::Field {
        field: name,
        value: value.to_string(),
        range,
    }
}

fn check_count(count: usize) -> Result<(), LinkError> {
    if (1..=MAX_SERVOS).contains(&count) {
        Ok(())
    } else {
        Err(LinkError::Count { got: count })
    }
}

fn header(out: &mut Vec<u8>, kind: u8, token: Option<&Token>, count: u8, seq: u64) {
    out.extend_from_slice(&MAGIC);
    out.push(VERSION);
    out.push(kind);
    out.push(if token.is_some() { AUTH_HMAC } else { AUTH_CRC });
    out.push(count);
    out.extend_from_slice(&seq.to_le_bytes());
}

fn trailer(out: &mut Vec<u8>, token: Option<&Token>) {
    match token {
        Some(t) => {
            let tag = t.tag(out);
            out.extend_from_slice(&tag);
        }
        None => {
            let crc = crc32(out);
            out.extend_from_slice(&crc.to_le_bytes());
        }
    }
}

/// Checks the header, length and trailer; returns the servo count, the sequence number and
/// the body (between header and trailer).
fn open<'a>(
    bytes: &'a [u8],
    kind: u8,
    token: Option<&Token>,
) -> Result<(usize, u64, &'a [u8]), LinkError> {
    if bytes.len() < HEADER_LEN {
        return Err(LinkError::Length {
            got: bytes.len(),
            expected: HEADER_LEN,
        });
    }
    if bytes[0..2] != MAGIC {
        return Err(LinkError::Magic {
            got: [bytes[0], bytes[1]],
        });
    }
    if bytes[2] != VERSION {
        return Err(LinkError::Version { got: bytes[2] });
    }
    if bytes[3] != kind {
        return Err(LinkError::Kind {
            got: bytes[3],
            expected: kind,
        });
    }
    let signed = match bytes[4] {
        AUTH_CRC => false,
        AUTH_HMAC => true,
        got => return Err(LinkError::AuthMode { got }),
    };
    let count = usize::from(bytes[5]);
    check_count(count)?;
    let expected = packet_len(kind == KIND_TELEMETRY, count, signed);
    if bytes.len() != expected {
        return Err(LinkError::Length {
            got: bytes.len(),
            expected,
        });
    }
    let mut s = [0u8; 8];
    s.copy_from_slice(&bytes[6..14]);
    let seq = u64::from_le_bytes(s);
    let trailer_len = if signed { TAG_LEN } else { CRC_LEN };
    let (signed_part, trailer) = bytes.split_at(bytes.len() - trailer_len);
    match (token, signed) {
        (Some(t), true) => {
            if !t.verify(signed_part, trailer) {
                return Err(LinkError::Tag);
            }
        }
        (Some(_), false) => return Err(LinkError::Unsigned),
        (None, true) => return Err(LinkError::UnexpectedTag),
        (None, false) => {
            let got = u32::from_le_bytes([trailer[0], trailer[1], trailer[2], trailer[3]]);
            let computed = crc32(signed_part);
            if got != computed {
                return Err(LinkError::Crc { got, computed });
            }
        }
    }
    Ok((count, seq, &signed_part[HEADER_LEN..]))
}

/// CRC-32 (IEEE 802.3, reflected, as zlib's), table-driven.
pub fn crc32(bytes: &[u8]) -> u32 {
    const TABLE: [u32; 256] = {
        let mut t = [0u32; 256];
        let mut i = 0;
        while i < 256 {
            let mut c = i as u32;
            let mut k = 0;
            while k < 8 {
                c = if c & 1 != 0 {
                    0xEDB8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
                k += 1;
            }
            t[i] = c;
            i += 1;
        }
        t
    };
    let mut crc = !0u32;
    for &b in bytes {
        crc = TABLE[((crc ^ u32::from(b)) & 0xFF) as usize] ^ (crc >> 8);
    }
    !crc
}

#[cfg(test)]
mod tests {
    use super::*;

    fn token(s: &str) -> Token {
        Token::new(s.as_bytes()).expect("long enough")
    }

    fn telemetry() -> Telemetry {
        let fb = [
            ServoFeedback {
                position_rad: 0.25,
                velocity_rad_s: -1.5,
                current_a: 0.125,
                voltage_v: 12.0,
                temperature_c: 31.0,
                error_status: 0,
            },
            ServoFeedback {
                position_rad: -0.5,
                velocity_rad_s: 2.0,
                current_a: -0.25,
                voltage_v: 11.5,
                temperature_c: 40.0,
                error_status: 0x20,
            },
        ];
        let counters = AgentCounters {
            packets_ok: 7,
            dropped_malformed: 1,
            dropped_auth: 2,
            dropped_replay: 3,
            watchdog_trips: 4,
            bus_errors: 5,
        };
        Telemetry::new(
            42,
            WatchdogState::Holding,
            true,
            false,
            counters,
            &[3, 9],
            &fb,
        )
        .expect("two servos")
    }

    #[test]
    fn crc32_is_the_ieee_one() {
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(crc32(b""), 0);
    }

    #[test]
    fn goals_and_telemetry_round_trip_with_and_without_a_token() {
        let t = token("a shared secret of some length");
        let goals = Goals::new(17, true, &[0.1, -0.2, 0.3]).expect("valid");
        for tok in [None, Some(&t)] {
            let mut wire = Vec::new();
            encode_goals(&goals, tok, &mut wire);
            assert_eq!(wire.len(), packet_len(false, 3, tok.is_some()));
            let back = decode_goals(&wire, tok).expect("decodes");
            assert_eq!(back, goals);
            assert_eq!(back.goals(), &[0.1f32, -0.2, 0.3]);
            let tel = telemetry();
            encode_telemetry(&tel, tok, &mut wire);
            assert_eq!(wire.len(), packet_len(true, 2, tok.is_some()));
            let back = decode_telemetry(&wire, tok).expect("decodes");
            assert_eq!(back, tel);
            assert_eq!(back.ids(), &[3, 9]);
            assert_eq!(back.feedback()[1].error_status, 0x20);
            assert_eq!(back.counters.bus_errors, 5);
            // A goals decoder refuses telemetry, and the other way round.
            assert!(matches!(
                decode_goals(&wire, tok),
                Err(LinkError::Kind { got: 2, .. })
            ));
        }
        let hold = Goals::hold(18, false, 3).expect("valid");
        let mut wire = Vec::new();
        encode_goals(&hold, None, &mut wire);
        let back = decode_goals(&wire, None).expect("decodes");
        assert!(!back.has_goals && !back.torque);
    }

    #[test]
    fn every_changed_bit_is_caught_by_the_tag_or_the_crc() {
        let t = token("a shared secret of some length");
        let goals = Goals::new(5, true, &[0.5, 0.5]).expect("valid");
        for tok in [None, Some(&t)] {
            let mut wire = Vec::new();
            encode_goals(&goals, tok, &mut wire);
            for byte in 0..wire.len() {
                for bit in 0..8 {
                    let mut bad = wire.clone();
                    bad[byte] ^= 1 << bit;
                    let e = decode_goals(&bad, tok).expect_err("tampered");
                    if byte >= 6 {
                        // Past the header's checked fields: only the trailer can tell.
                        let expected = if tok.is_some() {
                            DropClass::Auth
                        } else {
                            DropClass::Malformed
                        };
                        assert_eq!(e.class(), expected, "byte {byte} bit {bit}: {e}");
                    }
                }
            }
        }
        // Another token's packets fail authentication, as do unsigned and unexpected ones.
        let mut wire = Vec::new();
        encode_goals(&goals, Some(&token("another secret, as long")), &mut wire);
        assert_eq!(decode_goals(&wire, Some(&t)), Err(LinkError::Tag));
        assert_eq!(decode_goals(&wire, None), Err(LinkError::UnexpectedTag));
        encode_goals(&goals, None, &mut wire);
        assert_eq!(decode_goals(&wire, Some(&t)), Err(LinkError::Unsigned));
    }

    #[test]
    fn truncated_and_extended_packets_are_malformed() {
        let mut wire = Vec::new();
        encode_telemetry(&telemetry(), None, &mut wire);
        for len in 0..wire.len() {
            let e = decode_telemetry(&wire[..len], None).expect_err("truncated");
            assert!(
                matches!(e, LinkError::Length { got, .. } if got == len),
                "{e}"
            );
            assert_eq!(e.class(), DropClass::Malformed);
        }
        wire.push(0);
        assert!(matches!(
            decode_telemetry(&wire, None),
            Err(LinkError::Length { .. })
        ));
    }

    #[test]
    fn bad_fields_name_themselves() {
        let mut wire = Vec::new();
        encode_goals(
            &Goals::new(1, false, &[0.0]).expect("valid"),
            None,
            &mut wire,
        );
        let mut v2 = wire.clone();
        v2[2] = 2;
        assert_eq!(decode_goals(&v2, None), Err(LinkError::Version { got: 2 }));
        let mut c0 = wire.clone();
        c0[5] = 0;
        assert_eq!(decode_goals(&c0, None), Err(LinkError::Count { got: 0 }));
        // A reserved flag bit, with a valid CRC.
        let n = wire.len();
        let mut f = wire[..n - CRC_LEN].to_vec();
        f[HEADER_LEN] |= 0x80;
        let crc = crc32(&f);
        f.extend_from_slice(&crc.to_le_bytes());
        let e = decode_goals(&f, None).expect_err("reserved bit");
        assert!(e.to_string().contains("field flags = 130"), "{e}");
        assert!(Goals::new(1, true, &[f64::NAN]).is_err());
        assert!(Goals::new(1, true, &[0.0; MAX_SERVOS + 1]).is_err());
        assert_eq!(
            Token::new(b"short").map(|_| ()),
            Err(LinkError::TokenLength { got: 5 })
        );
        assert_eq!(
            format!("{:?}", token("do not print this secret")),
            "Token(..)"
        );
    }

    #[test]
    fn replays_are_refused() {
        let mut guard = ReplayGuard::new();
        assert!(guard.accept(10).is_ok());
        assert!(guard.accept(11).is_ok());
        let e = guard.accept(11).expect_err("same again");
        assert_eq!(e, LinkError::Replay { seq: 11, last: 11 });
        assert_eq!(e.class(), DropClass::Replay);
        assert!(guard.accept(3).is_err());
        assert!(guard.accept(1000).is_ok());
        assert_eq!(guard.last(), Some(1000));
    }

    /// xorshift64*, enough to throw bytes at the decoders.
    fn xorshift(state: &mut u64) -> u64 {
        *state ^= *state >> 12;
        *state ^= *state << 25;
        *state ^= *state >> 27;
        state.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    #[test]
    fn random_bytes_never_panic_and_what_decodes_re_encodes_to_itself() {
        let t = token("a shared secret of some length");
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        let mut valid = Vec::new();
        encode_telemetry(&telemetry(), None, &mut valid);
        let mut again = Vec::new();
        for round in 0..20_000 {
            // Half random lengths, half mutations of a valid packet (which reach the body).
            let mut bytes: Vec<u8> = if round % 2 == 0 {
                let len = (xorshift(&mut state) % 200) as usize;
                (0..len).map(|_| xorshift(&mut state) as u8).collect()
            } else {
                let mut b = valid.clone();
                let flips = 1 + xorshift(&mut state) % 4;
                for _ in 0..flips {
                    let i = (xorshift(&mut state) as usize) % b.len();
                    b[i] = xorshift(&mut state) as u8;
                }
                b
            };
            if round % 7 == 0 {
                bytes.truncate((xorshift(&mut state) as usize) % (bytes.len() + 1));
            }
            for tok in [None, Some(&t)] {
                if let Ok(g) = decode_goals(&bytes, tok) {
                    encode_goals(&g, tok, &mut again);
                    assert_eq!(again, bytes);
                }
                if let Ok(tel) = decode_telemetry(&bytes, tok) {
                    encode_telemetry(&tel, tok, &mut again);
                    assert_eq!(again, bytes);
                }
            }
        }
    }
}
