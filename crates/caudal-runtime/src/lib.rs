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
//!   USB–RS485 adapter);
//! * [`link`]: the UDP packet format between the host and the on-board agent (goals,
//!   telemetry, HMAC-SHA256 with a shared token, replay protection);
//! * [`agent`]: [`Agent`], the on-board side: owns a [`ServoBus`], serves goals over UDP,
//!   with a watchdog that turns the torque off;
//! * [`udp`]: [`UdpBus`], the host side: a [`ServoBus`] whose servos sit behind an agent;
//! * [`virtual_bus`] (Unix): [`VirtualBus`], simulated X-series servos on a pseudo-terminal,
//!   for tests and for running the runtime without hardware.
//!
//! ```no_run
//! use caudal_runtime::{DynamixelBus, ServoBus, ServoFeedback};
//! use std::time::Duration;
//!
//! # fn main() -> Result<(), caudal_runtime::BusError> {
//! let mut bus = DynamixelBus::open("/dev/ttyUSB0", 1_000_000, vec![1, 2, 3], Duration::from_millis(10))?;
//! bus.set_torque(true)?;
//! let mut feedback = [ServoFeedback::default(); 3];
//! bus.write_goals(&[0.0, 0.2, -0.2])?;
//! bus.read_feedback(&mut feedback)?;
//! println!("servo 1 at {:.3} rad", feedback[0].position_rad);
//! # Ok(())
//! # }
//! ```

pub mod agent;
pub mod bus;
pub mod dynamixel;
pub mod link;
pub mod protocol;
pub mod udp;
#[cfg(unix)]
pub mod virtual_bus;

pub use agent::{Agent, AgentConfig, AgentError, AgentHandle, AgentStats, StopHandle};
pub use bus::{BusError, ServoBus, ServoFeedback};
pub use dynamixel::{DynamixelBus, HostStats, PingInfo};
pub use link::{LinkError, Token};
pub use udp::{UdpBus, UdpStats};
#[cfg(unix)]
pub use virtual_bus::{
    VirtualBus, VirtualBusHandle, VirtualConfig, VirtualServoState, VirtualStats,
};
