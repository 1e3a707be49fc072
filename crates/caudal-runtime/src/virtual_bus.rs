//! [`VirtualBus`]: simulated X-series servos on one end of a pseudo-terminal pair.
//!
//! [`VirtualBus::spawn`] opens a pseudo-terminal pair (serial2's `SerialPort::pair()`), keeps
//! both ends and answers, on a thread of its own, what a host writes to the other end, whose
//! path ([`VirtualBusHandle::path`], e.g. `/dev/pts/3`, found with `ptsname()` on the master)
//! any process can open like a USB–serial adapter: a [`DynamixelBus`](crate::DynamixelBus),
//! the ROBOTIS Dynamixel Wizard, a Python script. Holding the far end open too means a host
//! may close and reopen the path without the bus seeing a hang-up.
//!
//! # What the servos do
//!
//! Each servo has an X-series control table (addresses 0..=146, see
//! [`protocol::x_series`]) and answers Ping, Read, Write, Sync Read and Sync Write with status
//! packets as real servos do: a unicast instruction is answered by its servo; a Sync Read by
//! each listed servo in the order of the list; Sync Write and broadcast Write are not
//! answered. Undefined instructions are answered with an instruction error, reads beyond the
//! table and writes to read-only registers with an access error, writes to the EEPROM area
//! (below 64) while torque is on likewise. Packets with a bad CRC are dropped and counted.
//!
//! The motion model is made up, just enough for a control loop to close on:
//!
//! * torque on: the position follows the goal through a first-order lag,
//!   `dθ/dt = (θ_goal − θ) / τ` (τ = [`VirtualConfig::time_constant`], 30 ms by default),
//!   solved exactly between requests with [`Instant`] time, so it runs in real time;
//!   the present velocity is that rate, `(θ_goal − θ) / τ`;
//! * torque off: the position holds and the velocity is 0;
//! * current = [`idle_current_a`](VirtualConfig::idle_current_a) +
//!   [`current_per_rad_a`](VirtualConfig::current_per_rad_a) · |θ_goal − θ|, at most
//!   [`max_current_a`](VirtualConfig::max_current_a), with torque on; 0 with torque off;
//! * input voltage and temperature are constants (12.0 V, 30 °C by default); the hardware
//!   error status is 0 unless a test sets it.
//!
//! # Faults for tests
//!
//! [`drop_replies_from`](VirtualBusHandle::drop_replies_from) silences a servo (it still
//! executes what it hears), [`set_error`](VirtualBusHandle::set_error) sets its Hardware Error
//! Status (and with it the alert bit of its status packets, as a real servo does; this model
//! does not shut the torque off),
//! [`set_instruction_error`](VirtualBusHandle::set_instruction_error) makes it refuse every
//! instruction with an error number, and [`inject_garbage`](VirtualBusHandle::inject_garbage)
//! puts noise on the line before the next reply.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use serial2::SerialPort;

use crate::bus::{check_ids, BusError};
use crate::protocol::{self, status_error, x_series, Decoder, Instruction, Packet, BROADCAST_ID};

/// Control-table bytes a virtual servo has: addresses 0 to Present Temperature (146).
pub const TABLE_LEN: usize = x_series::PRESENT_TEMPERATURE as usize + 1;

/// How long the bus thread waits for input before it looks at its stop flag.
const POLL: Duration = Duration::from_millis(5);

/// Settings of the simulated servos (all of them alike).
#[derive(Debug, Clone, PartialEq)]
pub struct VirtualConfig {
    /// Time constant τ of the position's first-order lag behind the goal (30 ms).
    pub time_constant: Duration,
    /// Current with torque on and no position error, A (0.05).
    pub idle_current_a: f64,
    /// Extra current per rad of position error, A/rad (1.5).
    pub current_per_rad_a: f64,
    /// Largest current, A (2.3, about the XM430-W350's stall current at 12 V).
    pub max_current_a: f64,
    /// Present input voltage, V (12.0).
    pub voltage_v: f64,
    /// Present temperature, °C (30).
    pub temperature_c: f64,
    /// Model number answered to Ping (1020, the XM430-W350).
    pub model_number: u16,
    /// Firmware version answered to Ping (48).
    pub firmware: u8,
    /// Position of every servo at start, rad (0, the centre); the goal starts there too.
    pub initial_position_rad: f64,
}

impl Default for VirtualConfig {
    fn default() -> Self {
        VirtualConfig {
            time_constant: Duration::from_millis(30),
            idle_current_a: 0.05,
            current_per_rad_a: 1.5,
            max_current_a: 2.3,
            voltage_v: 12.0,
            temperature_c: 30.0,
            model_number: 1020,
            firmware: 48,
            initial_position_rad: 0.0,
        }
    }
}

/// Counters of a virtual bus.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct VirtualStats {
    /// Valid packets received (any instruction, any id).
    pub packets_received: u64,
    /// Status packets sent.
    pub packets_answered: u64,
    /// Byte runs that looked like packets but were not (bad CRC or length), dropped.
    pub bad_packets: u64,
    /// Bytes the decoder dropped (noise and false headers).
    pub dropped_bytes: u64,
}

/// A snapshot of one simulated servo, advanced to the moment it is taken.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VirtualServoState {
    /// Its id.
    pub id: u8,
    /// Torque Enable.
    pub torque_on: bool,
    /// Goal position, rad.
    pub goal_rad: f64,
    /// Position, rad (not rounded to ticks).
    pub position_rad: f64,
    /// Velocity, rad/s.
    pub velocity_rad_s: f64,
    /// Current, A.
    pub current_a: f64,
    /// Hardware Error Status.
    pub hardware_error: u8,
}

/// Simulated X-series servos behind a pseudo-terminal; see the [module docs](self).
#[derive(Debug)]
pub struct VirtualBus;

impl VirtualBus {
    /// Starts servos with the given ids on a new pseudo-terminal, answered by a thread that
    /// runs until [`VirtualBusHandle::stop`] or the handle is dropped.
    pub fn spawn(ids: Vec<u8>, config: VirtualConfig) -> Result<VirtualBusHandle, BusError> {
        check_ids(&ids)?;
        let (mut master, slave) = SerialPort::pair()?;
        let path = rustix::pty::ptsname(&master, Vec::new())
            .map_err(std::io::Error::from)?
            .into_string()
            .map_err(|_| std::io::Error::other("pseudo-terminal path is not UTF-8"))?;
        master.set_read_timeout(POLL)?;
        master.set_write_timeout(Duration::from_millis(100))?;
        let now = Instant::now();
        let servos = ids
            .iter()
            .map(|&id| VServo::new(id, &config, now))
            .collect();
        let shared = Arc::new(Shared {
            stop: AtomicBool::new(false),
            state: Mutex::new(BusState {
                servos,
                config,
                stats: VirtualStats::default(),
                garbage: Vec::new(),
            }),
        });
        let thread_shared = Arc::clone(&shared);
        let thread = std::thread::Builder::new()
            .name(format!("virtual-bus {path}"))
            .spawn(move || serve(master, slave, &thread_shared))?;
        Ok(VirtualBusHandle {
            path,
            shared,
            thread: Some(thread),
        })
    }
}

/// The running virtual bus: its device path, its counters and the fault switches.
#[derive(Debug)]
pub struct VirtualBusHandle {
    path: String,
    shared: Arc<Shared>,
    thread: Option<JoinHandle<()>>,
}

impl VirtualBusHandle {
    /// The device path a host opens, e.g. `/dev/pts/3`.
    pub fn path(&self) -> &str {
        &self.path
    }

    /// Counters so far.
    pub fn stats(&self) -> VirtualStats {
        self.shared.lock().stats
    }

    /// The state of servo `id` now, or `None` if there is no such servo.
    pub fn servo(&self, id: u8) -> Option<VirtualServoState> {
        let mut state = self.shared.lock();
        let now = Instant::now();
        let BusState { servos, config, .. } = &mut *state;
        let servo = servos.iter_mut().find(|s| s.id() == id)?;
        servo.advance(now, config);
        Some(VirtualServoState {
            id,
            torque_on: servo.torque_on(),
            goal_rad: servo.goal_rad(),
            position_rad: servo.position,
            velocity_rad_s: servo.velocity,
            current_a: servo.current(config),
            hardware_error: servo.hardware_error,
        })
    }

    /// Servo `id` stops answering (it still executes instructions): the host times out.
    /// Returns whether the servo exists.
    pub fn drop_replies_from(&self, id: u8) -> bool {
        self.with_servo(id, |s| s.mute = true)
    }

    /// Servo `id` answers again. Returns whether the servo exists.
    pub fn resume_replies_from(&self, id: u8) -> bool {
        self.with_servo(id, |s| s.mute = false)
    }

    /// Sets servo `id`'s Hardware Error Status (0 clears it); while it is not 0 the servo's
    /// status packets carry the alert bit. Returns whether the servo exists.
    pub fn set_error(&self, id: u8, status: u8) -> bool {
        self.with_servo(id, |s| s.hardware_error = status)
    }

    /// Servo `id` refuses every instruction with this error number
    /// (see [`protocol::status_error`]; 0 makes it obey again). Returns whether it exists.
    pub fn set_instruction_error(&self, id: u8, error_number: u8) -> bool {
        self.with_servo(id, |s| {
            s.instruction_error = error_number & !status_error::ALERT
        })
    }

    /// Writes `bytes` to the line just before the next reply the bus sends.
    pub fn inject_garbage(&self, bytes: &[u8]) {
        self.shared.lock().garbage.extend_from_slice(bytes);
    }

    /// Stops the bus thread and returns the final counters.
    pub fn stop(mut self) -> VirtualStats {
        self.shutdown();
        self.stats()
    }

    fn with_servo(&self, id: u8, f: impl FnOnce(&mut VServo)) -> bool {
        let mut state = self.shared.lock();
        match state.servos.iter_mut().find(|s| s.id() == id) {
            Some(servo) => {
                f(servo);
                true
            }
            None => false,
        }
    }

    fn shutdown(&mut self) {
        self.shared.stop.store(true, Ordering::Release);
        if let Some(thread) = self.thread.take() {
            // A panic in the bus thread has already been reported on stderr.
            let _ = thread.join();
        }
    }
}

impl Drop for VirtualBusHandle {
    fn drop(&mut self) {
        self.shutdown();
    }
}

#[derive(Debug)]
struct Shared {
    stop: AtomicBool,
    state: Mutex<BusState>,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, BusState> {
        self.state.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

/// The bus thread: reads requests from the master end, answers them.
fn serve(master: SerialPort, slave: SerialPort, shared: &Shared) {
    // The far end stays open for the thread's lifetime, so the master never reads a hang-up
    // while no host has the path open.
    let _slave = slave;
    let mut decoder = Decoder::new();
    let mut rx = vec![0u8; 1024];
    let mut tx = Vec::new();
    while !shared.stop.load(Ordering::Acquire) {
        match master.read(&mut rx) {
            Ok(0) => std::thread::sleep(Duration::from_millis(1)),
            Ok(n) => decoder.push(&rx[..n]),
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::TimedOut
                        | std::io::ErrorKind::WouldBlock
                        | std::io::ErrorKind::Interrupted
                ) =>
            {
                // A line quiet for a poll period ends any packet in progress, as a servo's
                // packet timeout does: a false header cannot swallow the next request.
                if decoder.buffered() > 0 {
                    decoder.clear();
                    shared.lock().stats.dropped_bytes = decoder.dropped_bytes();
                }
                continue;
            }
            // EIO and the like: nothing sensible to read now; keep serving.
            Err(_) => std::thread::sleep(Duration::from_millis(1)),
        }
        {
            let mut state = shared.lock();
            while let Some(next) = decoder.next_packet() {
                match next {
                    Ok(packet) => {
                        state.stats.packets_received += 1;
                        state.handle(&packet, Instant::now(), &mut tx);
                    }
                    Err(_) => state.stats.bad_packets += 1,
                }
            }
            state.stats.dropped_bytes = decoder.dropped_bytes();
        }
        if !tx.is_empty() {
            // A host that went away just misses its replies.
            let _ = master.write_all(&tx);
            tx.clear();
        }
    }
}

#[derive(Debug)]
struct BusState {
    servos: Vec<VServo>,
    config: VirtualConfig,
    stats: VirtualStats,
    garbage: Vec<u8>,
}

impl BusState {
    /// Executes one packet; replies are appended to `tx`.
    fn handle(&mut self, packet: &Packet, now: Instant, tx: &mut Vec<u8>) {
        let broadcast = packet.id == BROADCAST_ID;
        let params = &packet.params[..];
        match packet.instruction {
            Instruction::Status => {}
            Instruction::Ping => {
                let mut order: Vec<usize> = (0..self.servos.len())
                    .filter(|&i| broadcast || self.servos[i].id() == packet.id)
                    .collect();
                order.sort_by_key(|&i| self.servos[i].id());
                for i in order {
                    let [lo, hi] = self.config.model_number.to_le_bytes();
                    let data = [lo, hi, self.config.firmware];
                    self.answer(i, Ok(&data), tx);
                }
            }
            Instruction::Read if !broadcast => {
                let Some(i) = self.find(packet.id) else {
                    return;
                };
                let result = match params {
                    [a0, a1, l0, l1] => self.servos[i].read(
                        u16::from_le_bytes([*a0, *a1]),
                        u16::from_le_bytes([*l0, *l1]),
                        now,
                        &self.config,
                    ),
                    _ => Err(status_error::DATA_LENGTH),
                };
                self.answer_data(i, result, tx);
            }
            Instruction::Write => {
                let targets: Vec<usize> = (0..self.servos.len())
                    .filter(|&i| broadcast || self.servos[i].id() == packet.id)
                    .collect();
                for i in targets {
                    let result = match params {
                        [a0, a1, data @ ..] => self.servos[i].write(
                            u16::from_le_bytes([*a0, *a1]),
                            data,
                            now,
                            &self.config,
                        ),
                        _ => Err(status_error::DATA_LENGTH),
                    };
                    if !broadcast {
                        self.answer(i, result.map(|()| &[][..]), tx);
                    }
                }
            }
            Instruction::SyncRead if broadcast => {
                let [a0, a1, l0, l1, ids @ ..] = params else {
                    return;
                };
                let address = u16::from_le_bytes([*a0, *a1]);
                let length = u16::from_le_bytes([*l0, *l1]);
                for &id in ids {
                    if let Some(i) = self.find(id) {
                        let result = self.servos[i].read(address, length, now, &self.config);
                        self.answer_data(i, result, tx);
                    }
                }
            }
            Instruction::SyncWrite if broadcast => {
                let [a0, a1, l0, l1, entries @ ..] = params else {
                    return;
                };
                let address = u16::from_le_bytes([*a0, *a1]);
                let stride = 1 + usize::from(u16::from_le_bytes([*l0, *l1]));
                if entries.len() % stride != 0 {
                    return; // malformed: a real servo ignores it
                }
                for entry in entries.chunks_exact(stride) {
                    if let Some((&id, data)) = entry.split_first() {
                        if let Some(i) = self.find(id) {
                            // No reply, so a refused write goes unnoticed, as on real servos.
                            let _ = self.servos[i].write(address, data, now, &self.config);
                        }
                    }
                }
            }
            Instruction::Other(_) if !broadcast => {
                if let Some(i) = self.find(packet.id) {
                    self.answer(i, Err(status_error::INSTRUCTION), tx);
                }
            }
            // Broadcast Read, unicast Sync Read / Sync Write, broadcast unknown instructions:
            // not answered by real servos either.
            _ => {}
        }
    }

    fn find(&self, id: u8) -> Option<usize> {
        self.servos.iter().position(|s| s.id() == id)
    }

    fn answer_data(&mut self, i: usize, result: Result<Vec<u8>, u8>, tx: &mut Vec<u8>) {
        match result {
            Ok(data) => self.answer(i, Ok(&data), tx),
            Err(e) => self.answer(i, Err(e), tx),
        }
    }

    /// Appends servo `i`'s status packet (data, or an error number without data).
    fn answer(&mut self, i: usize, result: Result<&[u8], u8>, tx: &mut Vec<u8>) {
        let servo = &self.servos[i];
        if servo.mute {
            return;
        }
        let alert = if servo.hardware_error != 0 {
            status_error::ALERT
        } else {
            0
        };
        let (error, data) = match result {
            _ if servo.instruction_error != 0 => (servo.instruction_error, &[][..]),
            Ok(data) => (0, data),
            Err(e) => (e, &[][..]),
        };
        let status = Packet::status(servo.id(), error | alert, data);
        tx.append(&mut self.garbage);
        if status.encode_into(tx).is_ok() {
            self.stats.packets_answered += 1;
        }
    }
}

/// One simulated servo.
#[derive(Debug)]
struct VServo {
    /// The stored registers (present values are computed when read).
    table: [u8; TABLE_LEN],
    position: f64,
    velocity: f64,
    last: Instant,
    hardware_error: u8,
    mute: bool,
    instruction_error: u8,
}

impl VServo {
    fn new(id: u8, config: &VirtualConfig, now: Instant) -> VServo {
        let mut table = [0u8; TABLE_LEN];
        let put = |table: &mut [u8; TABLE_LEN], address: u16, bytes: &[u8]| {
            let a = usize::from(address);
            table[a..a + bytes.len()].copy_from_slice(bytes);
        };
        put(
            &mut table,
            x_series::MODEL_NUMBER,
            &config.model_number.to_le_bytes(),
        );
        put(&mut table, x_series::FIRMWARE_VERSION, &[config.firmware]);
        put(&mut table, x_series::ID, &[id]);
        put(&mut table, 8, &[3]); // Baud Rate: 1 Mbps
        put(&mut table, 9, &[250]); // Return Delay Time: 500 µs
        put(&mut table, 11, &[3]); // Operating Mode: position control
        put(&mut table, 68, &[2]); // Status Return Level: answer everything
        let start = protocol::rad_to_ticks(config.initial_position_rad);
        put(&mut table, x_series::GOAL_POSITION, &start.to_le_bytes());
        VServo {
            table,
            position: config.initial_position_rad,
            velocity: 0.0,
            last: now,
            hardware_error: 0,
            mute: false,
            instruction_error: 0,
        }
    }

    fn id(&self) -> u8 {
        self.table[usize::from(x_series::ID)]
    }

    fn torque_on(&self) -> bool {
        self.table[usize::from(x_series::TORQUE_ENABLE)] != 0
    }

    fn goal_ticks(&self) -> i32 {
        let a = usize::from(x_series::GOAL_POSITION);
        let b = &self.table[a..a + 4];
        i32::from_le_bytes([b[0], b[1], b[2], b[3]])
    }

    fn goal_rad(&self) -> f64 {
        protocol::ticks_to_rad(self.goal_ticks())
    }

    fn current(&self, config: &VirtualConfig) -> f64 {
        if self.torque_on() {
            let error = (self.goal_rad() - self.position).abs();
            (config.idle_current_a + config.current_per_rad_a * error).min(config.max_current_a)
        } else {
            0.0
        }
    }

    /// Moves the servo from its last update to `now`.
    fn advance(&mut self, now: Instant, config: &VirtualConfig) {
        let dt = now.saturating_duration_since(self.last).as_secs_f64();
        self.last = self.last.max(now);
        if !self.torque_on() {
            self.velocity = 0.0;
            return;
        }
        let goal = self.goal_rad();
        let tau = config.time_constant.as_secs_f64();
        if tau > 0.0 {
            self.position = goal + (self.position - goal) * (-dt / tau).exp();
            self.velocity = (goal - self.position) / tau;
        } else {
            self.position = goal;
            self.velocity = 0.0;
        }
    }

    /// The control table with the present values filled in.
    fn image(&self, config: &VirtualConfig) -> [u8; TABLE_LEN] {
        let mut t = self.table;
        let mut put = |address: u16, bytes: &[u8]| {
            let a = usize::from(address);
            t[a..a + bytes.len()].copy_from_slice(bytes);
        };
        put(x_series::HARDWARE_ERROR_STATUS, &[self.hardware_error]);
        let current = protocol::a_to_current_raw(self.current(config));
        put(x_series::PRESENT_CURRENT, &current.to_le_bytes());
        let velocity = protocol::rad_s_to_velocity_raw(self.velocity);
        put(x_series::PRESENT_VELOCITY, &velocity.to_le_bytes());
        let position = protocol::rad_to_ticks(self.position);
        put(x_series::PRESENT_POSITION, &position.to_le_bytes());
        // The profile is off (no trajectory generator): the trajectory is the goal itself.
        put(x_series::VELOCITY_TRAJECTORY, &0i32.to_le_bytes());
        put(
            x_series::POSITION_TRAJECTORY,
            &self.goal_ticks().to_le_bytes(),
        );
        let voltage = protocol::v_to_voltage_raw(config.voltage_v);
        put(x_series::PRESENT_INPUT_VOLTAGE, &voltage.to_le_bytes());
        let temperature = config.temperature_c.round().clamp(0.0, 255.0) as u8;
        put(x_series::PRESENT_TEMPERATURE, &[temperature]);
        t
    }

    fn read(
        &mut self,
        address: u16,
        length: u16,
        now: Instant,
        config: &VirtualConfig,
    ) -> Result<Vec<u8>, u8> {
        let range = table_range(address, usize::from(length))?;
        self.advance(now, config);
        Ok(self.image(config)[range].to_vec())
    }

    fn write(
        &mut self,
        address: u16,
        data: &[u8],
        now: Instant,
        config: &VirtualConfig,
    ) -> Result<(), u8> {
        let range = table_range(address, data.len())?;
        let torque = usize::from(x_series::TORQUE_ENABLE);
        for a in range.clone() {
            let read_only = a <= usize::from(x_series::FIRMWARE_VERSION)
                || a == usize::from(x_series::HARDWARE_ERROR_STATUS)
                || a >= usize::from(x_series::GOAL_POSITION) + 4;
            if read_only || (a < torque && self.torque_on()) {
                return Err(status_error::ACCESS);
            }
        }
        if range.contains(&torque) && data[torque - range.start] > 1 {
            return Err(status_error::DATA_RANGE);
        }
        // The lag runs with the old goal and torque up to now, the new ones from now.
        self.advance(now, config);
        self.table[range].copy_from_slice(data);
        Ok(())
    }
}

/// The table bytes `address .. address + length`, or the error a servo gives.
fn table_range(address: u16, length: usize) -> Result<std::ops::Range<usize>, u8> {
    let start = usize::from(address);
    let end = start + length;
    if length == 0 {
        Err(status_error::DATA_LENGTH)
    } else if end > TABLE_LEN {
        Err(status_error::ACCESS)
    } else {
        Ok(start..end)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state(ids: &[u8]) -> (BusState, Instant) {
        let now = Instant::now();
        let config = VirtualConfig::default();
        let servos = ids
            .iter()
            .map(|&id| VServo::new(id, &config, now))
            .collect();
        let state = BusState {
            servos,
            config,
            stats: VirtualStats::default(),
            garbage: Vec::new(),
        };
        (state, now)
    }

    fn replies(tx: &[u8]) -> Vec<Packet> {
        let mut dec = Decoder::new();
        dec.push(tx);
        std::iter::from_fn(|| dec.next_packet())
            .map(|r| r.expect("the virtual bus sends valid packets"))
            .collect()
    }

    #[test]
    fn ping_read_write_and_sync_answers() {
        let (mut bus, now) = state(&[3, 1, 2]);
        let mut tx = Vec::new();
        bus.handle(&Packet::ping(BROADCAST_ID), now, &mut tx);
        let ids: Vec<u8> = replies(&tx).iter().map(|p| p.id).collect();
        assert_eq!(ids, [1, 2, 3], "broadcast ping answered in id order");

        tx.clear();
        bus.handle(
            &Packet::read(2, x_series::PRESENT_POSITION, 4),
            now,
            &mut tx,
        );
        let r = replies(&tx);
        assert_eq!(r, [Packet::status(2, 0, &2048i32.to_le_bytes())]);

        tx.clear();
        bus.handle(
            &Packet::write(2, x_series::TORQUE_ENABLE, &[1]),
            now,
            &mut tx,
        );
        assert_eq!(replies(&tx), [Packet::status(2, 0, &[])]);
        assert!(bus.servos[2].torque_on());

        tx.clear();
        let goals = [(1u8, &[0u8, 9, 0, 0][..]), (3, &[0, 10, 0, 0][..])];
        let sw = Packet::sync_write(x_series::GOAL_POSITION, 4, goals).expect("4 bytes each");
        bus.handle(&sw, now, &mut tx);
        assert!(tx.is_empty(), "sync write is not answered");
        assert_eq!(bus.servos[1].goal_ticks(), 0x0900);
        assert_eq!(bus.servos[0].goal_ticks(), 0x0A00);

        tx.clear();
        let sr = Packet::sync_read(x_series::GOAL_POSITION, 4, &[3, 1]);
        bus.handle(&sr, now, &mut tx);
        let r = replies(&tx);
        assert_eq!(r.len(), 2);
        assert_eq!((r[0].id, r[0].status_data()), (3, &[0, 10, 0, 0][..]));
        assert_eq!((r[1].id, r[1].status_data()), (1, &[0, 9, 0, 0][..]));
        assert_eq!(bus.stats.packets_answered, 3 + 1 + 1 + 2);
    }

    #[test]
    fn servo_errors_like_the_real_ones() {
        let (mut bus, now) = state(&[1]);
        let mut tx = Vec::new();
        let cases = [
            (Packet::read(1, 140, 8), status_error::ACCESS),
            (Packet::read(1, 0, 0), status_error::DATA_LENGTH),
            (
                Packet::write(1, x_series::PRESENT_POSITION, &[0]),
                status_error::ACCESS,
            ),
            (
                Packet::write(1, x_series::TORQUE_ENABLE, &[2]),
                status_error::DATA_RANGE,
            ),
            (
                Packet::new(1, Instruction::Other(0x42), vec![]),
                status_error::INSTRUCTION,
            ),
        ];
        for (request, error) in cases {
            tx.clear();
            bus.handle(&request, now, &mut tx);
            assert_eq!(replies(&tx), [Packet::status(1, error, &[])], "{request:?}");
        }
        // EEPROM is writable with torque off only.
        tx.clear();
        bus.handle(&Packet::write(1, 11, &[4]), now, &mut tx);
        assert_eq!(replies(&tx)[0].status_error(), Some(0));
        bus.handle(
            &Packet::write(1, x_series::TORQUE_ENABLE, &[1]),
            now,
            &mut tx,
        );
        tx.clear();
        bus.handle(&Packet::write(1, 11, &[3]), now, &mut tx);
        assert_eq!(replies(&tx)[0].status_error(), Some(status_error::ACCESS));
        // Unknown ids and broadcast reads are not answered.
        tx.clear();
        bus.handle(&Packet::ping(9), now, &mut tx);
        bus.handle(&Packet::read(BROADCAST_ID, 0, 1), now, &mut tx);
        assert!(tx.is_empty());
    }

    #[test]
    fn lag_tracks_the_goal_and_holds_without_torque() {
        let config = VirtualConfig::default();
        let t0 = Instant::now();
        let mut s = VServo::new(1, &config, t0);
        let goal = protocol::rad_to_ticks(1.0);
        s.write(x_series::GOAL_POSITION, &goal.to_le_bytes(), t0, &config)
            .expect("goal is writable");
        // Torque off: nothing moves.
        s.advance(t0 + Duration::from_millis(100), &config);
        assert_eq!(s.position, 0.0);
        s.write(
            x_series::TORQUE_ENABLE,
            &[1],
            t0 + Duration::from_millis(100),
            &config,
        )
        .expect("torque is writable");
        // One time constant later: 1 − e⁻¹ of the way, moving at (goal − θ) / τ.
        s.advance(t0 + Duration::from_millis(130), &config);
        let goal_rad = protocol::ticks_to_rad(goal);
        let expected = goal_rad * (1.0 - (-1.0f64).exp());
        assert!((s.position - expected).abs() < 1e-9, "{}", s.position);
        assert!((s.velocity - (goal_rad - expected) / 0.03).abs() < 1e-6);
        let current = s.current(&config);
        assert!((current - (0.05 + 1.5 * (goal_rad - expected))).abs() < 1e-9);
        // Torque off again: holds where it is.
        let t = t0 + Duration::from_millis(130);
        s.write(x_series::TORQUE_ENABLE, &[0], t, &config)
            .expect("writable");
        s.advance(t + Duration::from_millis(500), &config);
        assert!((s.position - expected).abs() < 1e-9);
        assert_eq!(s.velocity, 0.0);
        assert_eq!(s.current(&config), 0.0);
    }

    #[test]
    fn faults_change_the_replies() {
        let (mut bus, now) = state(&[1, 2]);
        let mut tx = Vec::new();
        bus.servos[0].mute = true;
        bus.servos[1].hardware_error = 0x20;
        bus.handle(
            &Packet::sync_read(x_series::HARDWARE_ERROR_STATUS, 1, &[1, 2]),
            now,
            &mut tx,
        );
        assert_eq!(replies(&tx), [Packet::status(2, 0x80, &[0x20])]);
        tx.clear();
        bus.servos[1].instruction_error = status_error::RESULT_FAIL;
        bus.garbage.extend([0x12, 0x34]);
        bus.handle(&Packet::ping(2), now, &mut tx);
        assert_eq!(&tx[..2], &[0x12, 0x34]);
        assert_eq!(replies(&tx), [Packet::status(2, 0x81, &[])]);
    }
}
