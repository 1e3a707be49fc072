//! The servo-bus layer of the caudal robot runtime.
//!
//! The runtime's control loop (100–500 Hz) talks to the fish's servos through the
//! [`ServoBus`] trait: one goal write and one feedback read per cycle, in SI units, for a
//! fixed list of servo ids. This crate knows servo ids only, nothing of robots, so it stands
//! apart from the rest of caudal.
//!
//! * [`protocol`]: a Dynamixel Protocol 2.0 codec (packets, CRC-16, byte stuffing, a
//!   streaming [`Decoder`](protocol::Decoder) that survives noise), the X-series control-table
//!   addresses and the conversions between register values and SI units;
//! * [`bus`]: the [`ServoBus`] trait, [`ServoFeedback`] and [`BusError`];
//! * [`dynamixel`]: [`DynamixelBus`], X-series servos on a serial port (a U2D2 or any
//!   USB–RS485 adapter).

pub mod bus;
pub mod dynamixel;
pub mod protocol;

pub use bus::{BusError, ServoBus, ServoFeedback};
pub use dynamixel::{DynamixelBus, HostStats, PingInfo};
