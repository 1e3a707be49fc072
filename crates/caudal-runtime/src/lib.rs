//! The servo-bus layer of the caudal robot runtime.
//!
//! * [`protocol`]: a Dynamixel Protocol 2.0 codec (packets, CRC-16, byte stuffing, a
//!   streaming [`Decoder`](protocol::Decoder) that survives noise), the X-series control-table
//!   addresses and the conversions between register values and SI units.

pub mod protocol;
