//! [`DynamixelBus`]: X-series Dynamixel servos on a serial port, through our own Protocol 2.0
//! codec.
//!
//! Every control cycle is one Sync Write of Goal Position (116, no reply) and one Sync Read
//! of the contiguous block Present Current (126) … Present Temperature (146), 21 bytes per
//! servo, each servo answering with its own status packet. Replies are matched to servos by
//! id, not by order, and the whole read has one deadline: a servo that stays silent gives
//! [`BusError::Timeout`] naming it, after at most the configured timeout, and does not cost
//! the servos after it their replies. A status packet with the alert bit (a hardware error)
//! still carries valid data; only then is Hardware Error Status (70) read, with a second
//! sync read of the alerted servos, so a healthy cycle stays one write and one read.
//!
//! # Why not the `dynamixel2` crate
//!
//! dynamixel2 0.9.1 (the newest release) has the sync read and sync write this needs, but
//! three things in its read path rule it out here, two of them checked on a pseudo-terminal
//! pair on this machine:
//!
//! * its unstuffing misses a stuffed `FD` after `FF FF FF FD` (its pattern matcher restarts
//!   instead of keeping the last two `FF`), so a correctly stuffed reply with data
//!   `FF FF FF FD` came back as five bytes. Such bytes occur in ordinary feedback (a small
//!   negative current followed by a velocity whose low byte is `FD`);
//! * a length field below 2 in noise that looks like a header makes it subtract with
//!   overflow: a panic in debug builds on bytes from the line;
//! * the reply timeout is fixed (transfer time + 34 ms per reply, the caller cannot set it)
//!   and sync-read replies are taken strictly in order, so one silent servo turns into a
//!   wrong-id error for it and a timeout for the next.
//!
//! The virtual bus needs the device side of the protocol anyway, so one codec
//! ([`crate::protocol`]) serves both ends, directly over [`serial2::SerialPort`].

use std::time::{Duration, Instant};

use serial2::SerialPort;

use crate::bus::{check_ids, BusError, ServoBus, ServoFeedback};
use crate::protocol::{self, status_error, x_series, Decoder, Instruction, Packet, BROADCAST_ID};

/// What a servo answers to a Ping.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PingInfo {
    /// Model number (e.g. 1020 for the XM430-W350).
    pub model_number: u16,
    /// Firmware version.
    pub firmware: u8,
}

/// Counters of a [`DynamixelBus`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct HostStats {
    /// Requests sent.
    pub requests: u64,
    /// Status packets received from expected servos.
    pub replies: u64,
    /// Expected replies that did not come before the deadline.
    pub missing_replies: u64,
    /// Bytes on the line that looked like packets but were not (bad CRC or length).
    pub bad_packets: u64,
    /// Bytes the decoder dropped (noise, false headers, stale input).
    pub dropped_bytes: u64,
}

/// Servos on a Dynamixel Protocol 2.0 serial bus (X series control table).
#[derive(Debug)]
pub struct DynamixelBus {
    link: Link,
    ids: Vec<u8>,
    replies: Vec<Option<Packet>>,
    alerted: Vec<u8>,
    /// Whether torque may be on (asked on, not yet off): dropping the bus turns it off.
    torque_on: bool,
}

/// The serial port and codec state, apart from the id list so both can be borrowed at once.
#[derive(Debug)]
struct Link {
    port: SerialPort,
    timeout: Duration,
    decoder: Decoder,
    tx: Vec<u8>,
    rx: Vec<u8>,
    stats: HostStats,
}

impl DynamixelBus {
    /// Opens the serial port at `path` (8N1, raw) with `baud` and drives the servos `ids`;
    /// every request waits at most `timeout` for its replies.
    pub fn open(
        path: &str,
        baud: u32,
        ids: Vec<u8>,
        timeout: Duration,
    ) -> Result<DynamixelBus, BusError> {
        check_ids(&ids)?;
        let port = SerialPort::open(path, baud)?;
        DynamixelBus::from_port(port, ids, timeout)
    }

    /// Drives the servos `ids` on a port already opened and configured.
    pub fn from_port(
        port: SerialPort,
        ids: Vec<u8>,
        timeout: Duration,
    ) -> Result<DynamixelBus, BusError> {
        check_ids(&ids)?;
        Ok(DynamixelBus {
            link: Link {
                port,
                timeout,
                // Each request sets the limit for its reply (see `Link::send`).
                decoder: Decoder::new(),
                tx: Vec::with_capacity(64),
                rx: vec![0; 512],
                stats: HostStats::default(),
            },
            replies: Vec::with_capacity(ids.len()),
            alerted: Vec::new(),
            torque_on: false,
            ids,
        })
    }

    /// The reply timeout.
    pub fn timeout(&self) -> Duration {
        self.link.timeout
    }

    /// Sets the reply timeout.
    pub fn set_timeout(&mut self, timeout: Duration) {
        self.link.timeout = timeout;
    }

    /// Counters since the bus was opened.
    pub fn stats(&self) -> HostStats {
        HostStats {
            dropped_bytes: self.link.decoder.dropped_bytes(),
            ..self.link.stats
        }
    }

    /// Pings one servo (it need not be in the id list).
    pub fn ping(&mut self, id: u8) -> Result<PingInfo, BusError> {
        let data = self
            .link
            .single(&Packet::ping(id), 3, id, &mut self.replies)?;
        match data[..] {
            [lo, hi, firmware] => Ok(PingInfo {
                model_number: u16::from_le_bytes([lo, hi]),
                firmware,
            }),
            _ => Err(BusError::BadReply {
                id,
                expected: 3,
                got: data.len(),
            }),
        }
    }

    /// Reads `length` bytes of one servo's control table from `address`.
    pub fn read(&mut self, id: u8, address: u16, length: u16) -> Result<Vec<u8>, BusError> {
        let data = self.link.single(
            &Packet::read(id, address, length),
            length,
            id,
            &mut self.replies,
        )?;
        if data.len() != usize::from(length) {
            return Err(BusError::BadReply {
                id,
                expected: usize::from(length),
                got: data.len(),
            });
        }
        Ok(data)
    }

    /// Writes `data` to one servo's control table from `address` and waits for its reply.
    pub fn write(&mut self, id: u8, address: u16, data: &[u8]) -> Result<(), BusError> {
        self.link
            .single(&Packet::write(id, address, data), 0, id, &mut self.replies)?;
        Ok(())
    }
}

/// A bus dropped with torque on (a panic, an early return) turns it off: servos never stay
/// powered behind a runtime that has gone.
impl Drop for DynamixelBus {
    fn drop(&mut self) {
        if self.torque_on {
            let _ = self.set_torque(false);
        }
    }
}

impl ServoBus for DynamixelBus {
    fn ids(&self) -> &[u8] {
        &self.ids
    }

    /// One Write of Torque Enable per servo, each answered, so a missing servo shows here.
    fn set_torque(&mut self, on: bool) -> Result<(), BusError> {
        if on {
            self.torque_on = true;
        }
        for i in 0..self.ids.len() {
            let id = self.ids[i];
            self.write(id, x_series::TORQUE_ENABLE, &[u8::from(on)])?;
        }
        self.torque_on = on;
        Ok(())
    }

    fn write_goals(&mut self, goals_rad: &[f64]) -> Result<(), BusError> {
        if goals_rad.len() != self.ids.len() {
            return Err(BusError::WrongCount {
                expected: self.ids.len(),
                got: goals_rad.len(),
            });
        }
        if let Some((index, &value)) = goals_rad.iter().enumerate().find(|(_, g)| !g.is_finite()) {
            return Err(BusError::NonFiniteGoal { index, value });
        }
        let mut params = Vec::with_capacity(4 + 5 * self.ids.len());
        params.extend_from_slice(&x_series::GOAL_POSITION.to_le_bytes());
        params.extend_from_slice(&4u16.to_le_bytes());
        for (&id, &goal) in self.ids.iter().zip(goals_rad) {
            params.push(id);
            params.extend_from_slice(&protocol::rad_to_ticks(goal).to_le_bytes());
        }
        let packet = Packet::new(BROADCAST_ID, Instruction::SyncWrite, params);
        self.link.send(&packet, 0)
    }

    fn read_feedback(&mut self, out: &mut [ServoFeedback]) -> Result<(), BusError> {
        if out.len() != self.ids.len() {
            return Err(BusError::WrongCount {
                expected: self.ids.len(),
                got: out.len(),
            });
        }
        let request =
            Packet::sync_read(x_series::FEEDBACK_START, x_series::FEEDBACK_LEN, &self.ids);
        self.link.send(&request, x_series::FEEDBACK_LEN)?;
        self.link.collect(&self.ids, &mut self.replies)?;
        self.alerted.clear();
        for ((&id, reply), fb) in self.ids.iter().zip(&self.replies).zip(out.iter_mut()) {
            let Some(reply) = reply else {
                return Err(BusError::Timeout { id }); // collect() already reported this
            };
            let status = reply.status_error().unwrap_or(0);
            *fb = decode_feedback(id, reply.status_data())?;
            if status & status_error::ALERT != 0 {
                self.alerted.push(id);
            }
        }
        if !self.alerted.is_empty() {
            let request = Packet::sync_read(x_series::HARDWARE_ERROR_STATUS, 1, &self.alerted);
            self.link.send(&request, 1)?;
            self.link.collect(&self.alerted, &mut self.replies)?;
            for (&id, reply) in self.alerted.iter().zip(&self.replies) {
                let data = reply.as_ref().map_or(&[][..], Packet::status_data);
                let [hw] = data[..] else {
                    return Err(BusError::BadReply {
                        id,
                        expected: 1,
                        got: data.len(),
                    });
                };
                if let Some(i) = self.ids.iter().position(|&x| x == id) {
                    out[i].error_status = hw;
                }
            }
        }
        Ok(())
    }
}

/// The feedback block (126..=146) of one servo in SI units (error status left 0).
fn decode_feedback(id: u8, data: &[u8]) -> Result<ServoFeedback, BusError> {
    let block: &[u8; x_series::FEEDBACK_LEN as usize] =
        data.try_into().map_err(|_| BusError::BadReply {
            id,
            expected: usize::from(x_series::FEEDBACK_LEN),
            got: data.len(),
        })?;
    let at = |address: u16| usize::from(address - x_series::FEEDBACK_START);
    let i16_at = |a: u16| i16::from_le_bytes([block[at(a)], block[at(a) + 1]]);
    let u16_at = |a: u16| u16::from_le_bytes([block[at(a)], block[at(a) + 1]]);
    let i32_at = |a: u16| {
        let i = at(a);
        i32::from_le_bytes([block[i], block[i + 1], block[i + 2], block[i + 3]])
    };
    Ok(ServoFeedback {
        position_rad: protocol::ticks_to_rad(i32_at(x_series::PRESENT_POSITION)),
        velocity_rad_s: protocol::velocity_raw_to_rad_s(i32_at(x_series::PRESENT_VELOCITY)),
        current_a: protocol::current_raw_to_a(i16_at(x_series::PRESENT_CURRENT)),
        voltage_v: protocol::voltage_raw_to_v(u16_at(x_series::PRESENT_INPUT_VOLTAGE)),
        temperature_c: f64::from(block[at(x_series::PRESENT_TEMPERATURE)]),
        error_status: 0,
    })
}

/// The largest length field of a status packet with `data_len` data bytes: instruction,
/// error byte and data, each three bytes possibly stuffed with a fourth, and the CRC.
fn max_status_length(data_len: u16) -> u16 {
    let body = data_len.saturating_add(2);
    body.saturating_add(body / 3 + 1).saturating_add(2)
}

impl Link {
    /// Sends a request, after dropping whatever is still on the line from earlier ones.
    ///
    /// The decoder then accepts status packets of up to `reply_len` data bytes only, so noise
    /// that looks like the header of a longer packet is refused at once instead of swallowing
    /// the replies behind it until the deadline.
    fn send(&mut self, packet: &Packet, reply_len: u16) -> Result<(), BusError> {
        self.port.discard_input_buffer()?;
        self.decoder.clear();
        self.decoder.set_max_length(max_status_length(reply_len));
        self.tx.clear();
        packet.encode_into(&mut self.tx)?;
        self.port.write_all(&self.tx)?;
        self.stats.requests += 1;
        Ok(())
    }

    /// A request to one servo and its reply's data.
    fn single(
        &mut self,
        packet: &Packet,
        reply_len: u16,
        id: u8,
        replies: &mut Vec<Option<Packet>>,
    ) -> Result<Vec<u8>, BusError> {
        self.send(packet, reply_len)?;
        self.collect(&[id], replies)?;
        match replies.first_mut().and_then(Option::take) {
            Some(mut reply) => {
                reply.params.remove(0); // the error byte, checked by collect()
                Ok(reply.params)
            }
            None => Err(BusError::Timeout { id }),
        }
    }

    /// Waits until every servo of `expect` has answered or the timeout has passed;
    /// `replies[i]` is then the status packet of `expect[i]`.
    ///
    /// The first problem in `expect`'s order is the error: a silent servo is
    /// [`BusError::Timeout`] (or [`BusError::BadPacket`] if something unreadable came
    /// instead), an error number in a status byte is [`BusError::Servo`]. The alert bit alone
    /// is no error.
    fn collect(
        &mut self,
        expect: &[u8],
        replies: &mut Vec<Option<Packet>>,
    ) -> Result<(), BusError> {
        let deadline = Instant::now() + self.timeout;
        replies.clear();
        replies.resize(expect.len(), None);
        let mut missing = expect.len();
        let mut bad = None;
        loop {
            while let Some(next) = self.decoder.next_packet() {
                match next {
                    Ok(p) if p.instruction == Instruction::Status => {
                        if let Some(i) = expect.iter().position(|&id| id == p.id) {
                            if replies[i].is_none() {
                                replies[i] = Some(p);
                                missing -= 1;
                                self.stats.replies += 1;
                            }
                        }
                    }
                    // An echo of a request (some half-duplex adapters echo) or another host.
                    Ok(_) => {}
                    Err(e) => {
                        self.stats.bad_packets += 1;
                        bad.get_or_insert(e);
                    }
                }
            }
            if missing == 0 {
                break;
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                break;
            }
            // serial2 counts whole milliseconds: round up so a short wait does not spin.
            let wait_ms = u64::try_from(left.as_micros().div_ceil(1000)).unwrap_or(u64::MAX);
            self.port.set_read_timeout(Duration::from_millis(wait_ms))?;
            match self.port.read(&mut self.rx) {
                Ok(0) => std::thread::sleep(Duration::from_millis(1)),
                Ok(n) => self.decoder.push(&self.rx[..n]),
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::TimedOut
                            | std::io::ErrorKind::WouldBlock
                            | std::io::ErrorKind::Interrupted
                    ) => {}
                Err(e) => return Err(e.into()),
            }
        }
        self.stats.missing_replies += missing as u64;
        for (&id, reply) in expect.iter().zip(replies.iter()) {
            match reply {
                None => {
                    return Err(match bad {
                        Some(e) => BusError::BadPacket(e),
                        None => BusError::Timeout { id },
                    })
                }
                Some(p) => {
                    let status = p.status_error().unwrap_or(0);
                    if status & !status_error::ALERT != 0 {
                        return Err(BusError::Servo { id, status });
                    }
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn block(current: i16, velocity: i32, position: i32, voltage: u16, temp: u8) -> Vec<u8> {
        let mut b = Vec::new();
        b.extend(current.to_le_bytes());
        b.extend(velocity.to_le_bytes());
        b.extend(position.to_le_bytes());
        b.extend([0u8; 8]); // velocity and position trajectory
        b.extend(voltage.to_le_bytes());
        b.push(temp);
        b
    }

    #[test]
    fn feedback_block_decodes_to_si() {
        let fb = decode_feedback(1, &block(-100, 50, 3072, 121, 41)).expect("21 bytes");
        assert!((fb.current_a + 0.269).abs() < 1e-12);
        assert!((fb.velocity_rad_s - 50.0 * 0.229 * std::f64::consts::TAU / 60.0).abs() < 1e-12);
        assert!((fb.position_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!((fb.voltage_v - 12.1).abs() < 1e-12);
        assert_eq!(fb.temperature_c, 41.0);
        assert_eq!(fb.error_status, 0);
    }

    #[test]
    fn status_length_bound_covers_full_stuffing() {
        // Data that needs the most stuffing: FF FF FD repeated.
        for n in [0u16, 1, 3, 21, 256] {
            let data: Vec<u8> = [0xFF, 0xFF, 0xFD]
                .iter()
                .copied()
                .cycle()
                .take(n.into())
                .collect();
            for error in [0x00, 0xFF] {
                let bytes = Packet::status(1, error, &data).encode().expect("short");
                let length = u16::from_le_bytes([bytes[5], bytes[6]]);
                assert!(length <= max_status_length(n), "{n}: {length}");
            }
        }
    }

    #[test]
    fn short_feedback_block_is_a_bad_reply() {
        assert!(matches!(
            decode_feedback(4, &[0; 20]),
            Err(BusError::BadReply {
                id: 4,
                expected: 21,
                got: 20
            })
        ));
    }
}
