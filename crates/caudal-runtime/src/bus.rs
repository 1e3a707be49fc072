//! The servo-bus interface the runtime drives, and its error type.
//!
//! A [`ServoBus`] is a fixed set of servos (its [`ids`](ServoBus::ids), in order) that the
//! runtime's control loop, at 100–500 Hz, commands with one [`write_goals`](ServoBus::write_goals)
//! and samples with one [`read_feedback`](ServoBus::read_feedback) per cycle. Values are SI
//! (rad, rad/s, A, V, °C) and slices run parallel to `ids()`. The trait is object safe, so a
//! runtime can hold a `Box<dyn ServoBus>` and not care whether real servos
//! ([`DynamixelBus`](crate::DynamixelBus)) or simulated ones sit behind it.

use crate::protocol::{DecodeError, EncodeError};

/// What one servo reports in one feedback cycle, in SI units.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ServoFeedback {
    /// Present position, rad, 0 at the servo's centre.
    pub position_rad: f64,
    /// Present velocity, rad/s.
    pub velocity_rad_s: f64,
    /// Present current, A (signed as the servo reports it).
    pub current_a: f64,
    /// Present input voltage, V.
    pub voltage_v: f64,
    /// Present temperature, °C.
    pub temperature_c: f64,
    /// Hardware Error Status register (0 = no error; bit 0 input voltage, bit 2 overheating,
    /// bit 3 motor encoder, bit 4 electrical shock, bit 5 overload).
    pub error_status: u8,
}

/// Why a bus operation failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BusError {
    /// The serial port failed (open, configure, read or write).
    #[error("serial port: {0}")]
    Io(#[from] std::io::Error),
    /// A servo did not answer before the deadline.
    #[error("servo {id} did not answer in time")]
    Timeout {
        /// The servo that stayed silent.
        id: u8,
    },
    /// Bytes on the line were not a valid packet (bad CRC, impossible length) and the reply
    /// expected did not come.
    #[error("bad packet on the bus: {0}")]
    BadPacket(#[from] DecodeError),
    /// A request could not be encoded (too long for one packet).
    #[error("request not encodable: {0}")]
    Encode(#[from] EncodeError),
    /// A servo answered with a reply of the wrong size.
    #[error("servo {id} answered with {got} data bytes, {expected} expected")]
    BadReply {
        /// The servo.
        id: u8,
        /// Data bytes asked for.
        expected: usize,
        /// Data bytes received.
        got: usize,
    },
    /// A servo answered with an error number in its status byte (the instruction failed).
    #[error("servo {id} reported error status {status:#04x}")]
    Servo {
        /// The servo.
        id: u8,
        /// The status packet's error byte (see [`protocol::status_error`](crate::protocol::status_error)).
        status: u8,
    },
    /// A slice of goals or feedback does not have one entry per servo.
    #[error("{got} values for {expected} servos")]
    WrongCount {
        /// The number of servos.
        expected: usize,
        /// The slice's length.
        got: usize,
    },
    /// A goal is NaN or infinite.
    #[error("goal {index} is not finite: {value}")]
    NonFiniteGoal {
        /// Its index in the goals slice.
        index: usize,
        /// The value.
        value: f64,
    },
    /// The servo id list is not usable (empty, duplicate, or not a servo id).
    #[error("invalid servo ids: {0}")]
    InvalidIds(String),
    /// The UDP socket to an on-board agent failed (see [`UdpBus`](crate::UdpBus)).
    #[error("UDP link to the agent at {agent}: {source}")]
    Udp {
        /// The agent's address.
        agent: std::net::SocketAddr,
        /// What the system said.
        source: std::io::Error,
    },
    /// The agent did not answer in time.
    #[error("no telemetry from the agent at {agent} within {waited_ms} ms (is it running, with the same token and servo count?)")]
    AgentTimeout {
        /// The agent's address.
        agent: std::net::SocketAddr,
        /// How long the host waited, ms.
        waited_ms: u64,
    },
    /// The agent reports that its servo bus failed (it turned the torque off).
    #[error(
        "the agent at {agent} reports a servo-bus error and turned the torque off (see its log)"
    )]
    AgentBus {
        /// The agent's address.
        agent: std::net::SocketAddr,
    },
    /// The agent drives other servos than the host expects.
    #[error("the agent at {agent} drives servos {got:?}, {expected:?} expected")]
    AgentServos {
        /// The agent's address.
        agent: std::net::SocketAddr,
        /// The host's ids.
        expected: Vec<u8>,
        /// The agent's ids.
        got: Vec<u8>,
    },
}

/// A set of servos the runtime commands and samples once per control cycle.
pub trait ServoBus: Send {
    /// The servo ids, in the order of every slice this trait takes.
    fn ids(&self) -> &[u8];

    /// Switches the torque of all servos on or off.
    fn set_torque(&mut self, on: bool) -> Result<(), BusError>;

    /// Sets the goal positions, rad (0 = the servo's centre), one per id in order, in one
    /// bus transaction.
    fn write_goals(&mut self, goals_rad: &[f64]) -> Result<(), BusError>;

    /// Reads every servo's feedback into `out` (one per id, in order) in one bus transaction.
    fn read_feedback(&mut self, out: &mut [ServoFeedback]) -> Result<(), BusError>;
}

impl<B: ServoBus + ?Sized> ServoBus for Box<B> {
    fn ids(&self) -> &[u8] {
        (**self).ids()
    }

    fn set_torque(&mut self, on: bool) -> Result<(), BusError> {
        (**self).set_torque(on)
    }

    fn write_goals(&mut self, goals_rad: &[f64]) -> Result<(), BusError> {
        (**self).write_goals(goals_rad)
    }

    fn read_feedback(&mut self, out: &mut [ServoFeedback]) -> Result<(), BusError> {
        (**self).read_feedback(out)
    }
}

/// Checks a servo id list: non-empty, no duplicates, every id in 0..=252.
pub fn check_ids(ids: &[u8]) -> Result<(), BusError> {
    if ids.is_empty() {
        return Err(BusError::InvalidIds("no servos".into()));
    }
    for (i, &id) in ids.iter().enumerate() {
        if id > crate::protocol::MAX_SERVO_ID {
            return Err(BusError::InvalidIds(format!(
                "{id} is not a servo id (0..=252)"
            )));
        }
        if ids[..i].contains(&id) {
            return Err(BusError::InvalidIds(format!("{id} appears twice")));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Fake(Vec<u8>);

    impl ServoBus for Fake {
        fn ids(&self) -> &[u8] {
            &self.0
        }
        fn set_torque(&mut self, _on: bool) -> Result<(), BusError> {
            Ok(())
        }
        fn write_goals(&mut self, goals_rad: &[f64]) -> Result<(), BusError> {
            if goals_rad.len() == self.0.len() {
                Ok(())
            } else {
                Err(BusError::WrongCount {
                    expected: self.0.len(),
                    got: goals_rad.len(),
                })
            }
        }
        fn read_feedback(&mut self, out: &mut [ServoFeedback]) -> Result<(), BusError> {
            out.fill(ServoFeedback::default());
            Ok(())
        }
    }

    #[test]
    fn the_trait_is_object_safe_and_boxes_are_buses() {
        let mut bus: Box<dyn ServoBus> = Box::new(Fake(vec![1, 2]));
        assert_eq!(bus.ids(), &[1, 2]);
        assert!(bus.set_torque(true).is_ok());
        assert!(matches!(
            bus.write_goals(&[0.0]),
            Err(BusError::WrongCount {
                expected: 2,
                got: 1
            })
        ));
        let mut boxed_twice: Box<Box<dyn ServoBus>> = Box::new(bus);
        let mut out = [ServoFeedback::default(); 2];
        assert!(boxed_twice.read_feedback(&mut out).is_ok());
        fn needs_send<T: Send>(_: &T) {}
        needs_send(&boxed_twice);
    }

    #[test]
    fn id_lists_are_checked() {
        assert!(check_ids(&[1, 2, 3]).is_ok());
        assert!(check_ids(&[0, 252]).is_ok());
        assert!(matches!(check_ids(&[]), Err(BusError::InvalidIds(_))));
        assert!(matches!(check_ids(&[1, 1]), Err(BusError::InvalidIds(_))));
        assert!(matches!(check_ids(&[254]), Err(BusError::InvalidIds(_))));
    }

    #[test]
    fn errors_read_well() {
        let e = BusError::Servo {
            id: 3,
            status: 0x87,
        };
        assert_eq!(e.to_string(), "servo 3 reported error status 0x87");
        let e = BusError::Timeout { id: 9 };
        assert_eq!(e.to_string(), "servo 9 did not answer in time");
    }
}
