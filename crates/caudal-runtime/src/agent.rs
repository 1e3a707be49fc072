//! The on-board agent: owns the servo bus (on the robot's Raspberry Pi) and serves the host's
//! goals over the UDP [link](crate::link).
//!
//! Every valid [`Goals`] packet is forwarded to the bus
//! ([`write_goals`](ServoBus::write_goals), and [`set_torque`](ServoBus::set_torque) when its
//! torque flag differs from the servos' state) and answered with one [`Telemetry`] packet from
//! [`read_feedback`](ServoBus::read_feedback), sent to the packet's source address. Packets
//! that are malformed, fail authentication or replay an old sequence number are dropped, never
//! answered, and counted apart ([`AgentCounters`]).
//!
//! # Watchdog
//!
//! With no valid goal for [`hold`](AgentConfig::hold) the agent reports
//! [`WatchdogState::Holding`] and changes nothing: the servos hold the last goal. After
//! [`torque_off`](AgentConfig::torque_off) (0.1 s) it turns the torque off. The torque-off
//! write is started [`TRIP_MARGIN`] early so that the servos are off by `torque_off` after
//! the last valid goal, not merely asked to be. A later valid goal turns the torque back on
//! only if its torque flag says so. Any bus error turns the torque off too, and is counted and
//! reported in the telemetry's bus-error flag. The agent starts with the torque off and turns
//! it off when it stops ([`StopHandle`], or Ctrl-C in `caudal agent`).
//!
//! # Binding
//!
//! The agent binds loopback (127.0.0.1) unless told otherwise, and refuses to bind any other
//! address without a [`Token`]: on a network, an unauthenticated agent would move the robot
//! for anyone who can send it a datagram.

use std::net::{IpAddr, Ipv4Addr, SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::bus::{BusError, ServoBus, ServoFeedback};
use crate::link::{
    self, AgentCounters, DropClass, Goals, LinkError, ReplayGuard, Telemetry, Token, WatchdogState,
    DEFAULT_PORT, MAX_PACKET, MAX_SERVOS,
};

/// How long the torque-off write is started before the torque-off deadline.
pub const TRIP_MARGIN: Duration = Duration::from_millis(10);
/// The longest the agent sleeps in one receive before it looks at its stop flag.
const POLL: Duration = Duration::from_millis(20);
/// How close to the torque-off deadline the agent stops blocking in the socket and polls it
/// (more than two kernel ticks at 100 Hz).
const FINE: Duration = Duration::from_millis(25);

/// Settings of an [`Agent`].
#[derive(Debug, Clone)]
pub struct AgentConfig {
    /// Address to listen on (127.0.0.1:7450 by default; port 0 picks a free one).
    pub listen: SocketAddr,
    /// Shared token; required to listen on anything but loopback.
    pub token: Option<Token>,
    /// No valid goal for this long: report holding (0.05 s).
    pub hold: Duration,
    /// No valid goal for this long: torque off (0.1 s).
    pub torque_off: Duration,
}

impl Default for AgentConfig {
    fn default() -> Self {
        AgentConfig {
            listen: SocketAddr::new(IpAddr::V4(Ipv4Addr::LOCALHOST), DEFAULT_PORT),
            token: None,
            hold: Duration::from_millis(50),
            torque_off: Duration::from_millis(100),
        }
    }
}

/// Why the agent could not start or had to stop.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum AgentError {
    /// A non-loopback address without a token.
    #[error("refusing to listen on {addr} without a token: only loopback (127.0.0.1, ::1) may go unauthenticated")]
    NoToken {
        /// The address asked for.
        addr: SocketAddr,
    },
    /// The socket could not be bound.
    #[error("binding UDP {addr}: {source}")]
    Bind {
        /// The address asked for.
        addr: SocketAddr,
        /// What the system said.
        source: std::io::Error,
    },
    /// The socket failed while serving.
    #[error("UDP socket: {0}")]
    Socket(#[from] std::io::Error),
    /// A setting out of range.
    #[error("{field} = {value} s is out of range {range}")]
    Config {
        /// The setting.
        field: &'static str,
        /// Its value, s.
        value: f64,
        /// The values allowed.
        range: &'static str,
    },
    /// The bus has more servos than a packet carries.
    #[error("{got} servos on the bus, a link packet carries 1..={MAX_SERVOS}")]
    TooManyServos {
        /// The bus's servo count.
        got: usize,
    },
    /// The bus failed while the agent started or stopped (turning the torque off).
    #[error("servo bus: {0}")]
    Bus(#[from] BusError),
}

/// What the agent has done so far.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct AgentStats {
    /// The counters telemetry carries.
    pub counters: AgentCounters,
    /// The watchdog's state.
    pub watchdog: WatchdogState,
    /// Whether the torque is on.
    pub torque_on: bool,
    /// Time from the last valid goal's arrival to the end of the torque-off write, at the last
    /// watchdog trip.
    pub last_trip_latency: Option<Duration>,
    /// The last bus error, as text.
    pub last_bus_error: Option<String>,
}

/// Stops a running agent from another thread.
#[derive(Debug, Clone)]
pub struct StopHandle(Arc<AtomicBool>);

impl StopHandle {
    /// Asks the agent to stop: it turns the torque off and returns within 20 ms.
    pub fn stop(&self) {
        self.0.store(true, Ordering::Release);
    }
}

/// The on-board agent; see the [module docs](self).
pub struct Agent {
    bus: Box<dyn ServoBus>,
    socket: UdpSocket,
    config: AgentConfig,
    ids: Vec<u8>,
    guard: ReplayGuard,
    last_valid: Option<Instant>,
    stats: AgentStats,
    shared: Arc<Mutex<AgentStats>>,
    stop: Arc<AtomicBool>,
    polling: bool,
    goals: Vec<f64>,
    feedback: Vec<ServoFeedback>,
    rx: Vec<u8>,
    tx: Vec<u8>,
}

impl std::fmt::Debug for Agent {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Agent")
            .field("listen", &self.socket.local_addr().ok())
            .field("ids", &self.ids)
            .field("stats", &self.stats)
            .finish_non_exhaustive()
    }
}

impl Agent {
    /// Binds the socket and turns the servos' torque off; serve with [`run`](Agent::run) or
    /// [`spawn`](Agent::spawn).
    pub fn bind(mut bus: Box<dyn ServoBus>, config: AgentConfig) -> Result<Agent, AgentError> {
        let secs = |d: Duration| d.as_secs_f64();
        if config.hold.is_zero() || config.hold > Duration::from_secs(60) {
            return Err(AgentError::Config {
                field: "hold",
                value: secs(config.hold),
                range: "0 < hold ≤ 60",
            });
        }
        if config.torque_off < config.hold || config.torque_off > Duration::from_secs(60) {
            return Err(AgentError::Config {
                field: "torque_off",
                value: secs(config.torque_off),
                range: "hold ≤ torque_off ≤ 60",
            });
        }
        if !config.listen.ip().is_loopback() && config.token.is_none() {
            return Err(AgentError::NoToken {
                addr: config.listen,
            });
        }
        let ids = bus.ids().to_vec();
        if ids.is_empty() || ids.len() > MAX_SERVOS {
            return Err(AgentError::TooManyServos { got: ids.len() });
        }
        let socket = UdpSocket::bind(config.listen).map_err(|source| AgentError::Bind {
            addr: config.listen,
            source,
        })?;
        bus.set_torque(false)?;
        let n = ids.len();
        Ok(Agent {
            bus,
            socket,
            config,
            guard: ReplayGuard::new(),
            last_valid: None,
            stats: AgentStats::default(),
            shared: Arc::new(Mutex::new(AgentStats::default())),
            stop: Arc::new(AtomicBool::new(false)),
            polling: false,
            goals: vec![0.0; n],
            feedback: vec![ServoFeedback::default(); n],
            rx: vec![0; MAX_PACKET + 1],
            tx: Vec::with_capacity(MAX_PACKET),
            ids,
        })
    }

    /// The address the agent listens on (with the port picked, if 0 was asked).
    pub fn local_addr(&self) -> Result<SocketAddr, AgentError> {
        Ok(self.socket.local_addr()?)
    }

    /// A handle that stops [`run`](Agent::run) from another thread.
    pub fn stop_handle(&self) -> StopHandle {
        StopHandle(Arc::clone(&self.stop))
    }

    /// The counters and state now.
    pub fn stats(&self) -> AgentStats {
        self.stats.clone()
    }

    /// Serves until stopped, then turns the torque off; returns the final stats.
    pub fn run(&mut self) -> Result<AgentStats, AgentError> {
        let served = self.serve();
        // Whatever ended the loop, the servos stop.
        let stopped = self.bus.set_torque(false);
        self.stats.torque_on = false;
        self.stats.watchdog = WatchdogState::TorqueOff;
        self.publish();
        served?;
        stopped?;
        Ok(self.stats.clone())
    }

    /// Serves on a thread of its own.
    pub fn spawn(mut self) -> Result<AgentHandle, AgentError> {
        let addr = self.local_addr()?;
        let stop = self.stop_handle();
        let shared = Arc::clone(&self.shared);
        let thread = std::thread::Builder::new()
            .name(format!("caudal agent {addr}"))
            .spawn(move || self.run())?;
        Ok(AgentHandle {
            addr,
            stop,
            shared,
            thread: Some(thread),
        })
    }

    fn publish(&self) {
        *self.shared.lock().unwrap_or_else(PoisonError::into_inner) = self.stats.clone();
    }

    fn serve(&mut self) -> Result<(), AgentError> {
        let trip_after = if self.config.torque_off > 2 * TRIP_MARGIN {
            self.config.torque_off - TRIP_MARGIN
        } else {
            self.config.torque_off
        };
        while !self.stop.load(Ordering::Acquire) {
            let now = Instant::now();
            // The watchdog, and how long the next receive may wait.
            let mut wait = POLL;
            let mut trip_wait = None;
            if let Some(t) = self.last_valid {
                let quiet = now.saturating_duration_since(t);
                if self.stats.watchdog == WatchdogState::Active {
                    if quiet >= self.config.hold {
                        self.stats.watchdog = WatchdogState::Holding;
                        self.publish();
                    } else {
                        wait = wait.min(self.config.hold - quiet);
                    }
                }
                if self.stats.torque_on {
                    if quiet >= trip_after {
                        self.trip(t);
                    } else {
                        trip_wait = Some(trip_after - quiet);
                    }
                }
            }
            // Socket timeouts are rounded up to the kernel's tick (up to 20 ms late at 100 Hz):
            // far from the torque-off deadline the receive blocks with one, near it the socket
            // is polled every half millisecond, so the watchdog trips within a fraction of a
            // millisecond. (The hold deadline only changes what telemetry reports.)
            let fine = trip_wait.is_some_and(|w| w <= FINE);
            if let Some(w) = trip_wait {
                wait = if fine { w } else { wait.min(w - FINE) };
            }
            if fine != self.polling {
                self.socket.set_nonblocking(fine)?;
                self.polling = fine;
            }
            if !fine {
                // A zero timeout is an error for std's sockets.
                self.socket
                    .set_read_timeout(Some(wait.max(Duration::from_micros(100))))?;
            }
            match self.socket.recv_from(&mut self.rx) {
                Ok((n, from)) => self.handle(n, from),
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock
                            | std::io::ErrorKind::TimedOut
                            | std::io::ErrorKind::Interrupted
                            // An ICMP error from an earlier reply's host that went away.
                            | std::io::ErrorKind::ConnectionRefused
                            | std::io::ErrorKind::ConnectionReset
                    ) =>
                {
                    if fine {
                        std::thread::sleep(wait.min(Duration::from_micros(500)));
                    }
                }
                Err(e) => return Err(e.into()),
            }
        }
        Ok(())
    }

    /// The watchdog fires: torque off.
    fn trip(&mut self, last_valid: Instant) {
        self.stats.counters.watchdog_trips += 1;
        if let Err(e) = self.bus.set_torque(false) {
            self.bus_error(&e);
        }
        self.stats.last_trip_latency = Some(last_valid.elapsed());
        self.stats.torque_on = false;
        self.stats.watchdog = WatchdogState::TorqueOff;
        self.publish();
    }

    fn bus_error(&mut self, e: &BusError) {
        self.stats.counters.bus_errors += 1;
        self.stats.last_bus_error = Some(e.to_string());
        // The torque goes off; if that fails too, there is nothing more to try here.
        let _ = self.bus.set_torque(false);
        self.stats.torque_on = false;
    }

    fn handle(&mut self, n: usize, from: SocketAddr) {
        // The sequence number is taken only if all else is right.
        let bytes = &self.rx[..n.min(self.rx.len())];
        let checked = link::decode_goals(bytes, self.config.token.as_ref())
            .map_err(|e| e.class())
            .and_then(|g| {
                if g.count() == self.ids.len() {
                    Ok(g)
                } else {
                    Err(DropClass::Malformed)
                }
            })
            .and_then(|g| {
                self.guard
                    .accept(g.seq)
                    .map(|()| g)
                    .map_err(|e: LinkError| e.class())
            });
        let goals = match checked {
            Ok(g) => g,
            Err(class) => {
                let c = &mut self.stats.counters;
                match class {
                    DropClass::Malformed => c.dropped_malformed += 1,
                    DropClass::Auth => c.dropped_auth += 1,
                    DropClass::Replay => c.dropped_replay += 1,
                }
                self.publish();
                return;
            }
        };
        self.last_valid = Some(Instant::now());
        self.stats.counters.packets_ok += 1;
        self.stats.watchdog = WatchdogState::Active;
        let failed = self.apply(&goals).is_err();
        let telemetry = Telemetry::new(
            goals.seq,
            self.stats.watchdog,
            self.stats.torque_on,
            failed,
            self.stats.counters,
            &self.ids,
            &self.feedback,
        );
        // Published before the answer goes out, so a host that has its answer sees the stats.
        self.publish();
        if let Ok(t) = telemetry {
            link::encode_telemetry(&t, self.config.token.as_ref(), &mut self.tx);
            // A host that went away just misses its telemetry.
            let _ = self.socket.send_to(&self.tx, from);
        }
    }

    /// Forwards one accepted packet to the bus and reads the feedback.
    fn apply(&mut self, goals: &Goals) -> Result<(), ()> {
        let result = (|| {
            if !goals.torque && self.stats.torque_on {
                self.bus.set_torque(false)?;
                self.stats.torque_on = false;
            }
            if goals.has_goals {
                for (g, &v) in self.goals.iter_mut().zip(goals.goals()) {
                    *g = f64::from(v);
                }
                self.bus.write_goals(&self.goals)?;
            }
            if goals.torque && !self.stats.torque_on {
                self.bus.set_torque(true)?;
                self.stats.torque_on = true;
            }
            self.bus.read_feedback(&mut self.feedback)
        })();
        result.map_err(|e| self.bus_error(&e))
    }
}

/// An agent serving on its own thread.
#[derive(Debug)]
pub struct AgentHandle {
    addr: SocketAddr,
    stop: StopHandle,
    shared: Arc<Mutex<AgentStats>>,
    thread: Option<JoinHandle<Result<AgentStats, AgentError>>>,
}

impl AgentHandle {
    /// The address the agent listens on.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// The counters and state now.
    pub fn stats(&self) -> AgentStats {
        self.shared
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .clone()
    }

    /// Whether the agent's thread has ended (it stopped, or its socket failed).
    pub fn is_finished(&self) -> bool {
        self.thread.as_ref().is_none_or(|t| t.is_finished())
    }

    /// A handle that stops the agent.
    pub fn stop_handle(&self) -> StopHandle {
        self.stop.clone()
    }

    /// Stops the agent (torque off) and returns its final stats.
    pub fn stop(mut self) -> Result<AgentStats, AgentError> {
        self.stop.stop();
        match self.thread.take().map(JoinHandle::join) {
            Some(Ok(result)) => result,
            Some(Err(_)) => Err(AgentError::Socket(std::io::Error::other(
                "the agent's thread panicked",
            ))),
            None => Ok(self.stats()),
        }
    }
}

impl Drop for AgentHandle {
    fn drop(&mut self) {
        self.stop.stop();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
