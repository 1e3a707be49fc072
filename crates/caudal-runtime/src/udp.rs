//! [`UdpBus`]: the host's side of the UDP [link](crate::link), a [`ServoBus`] whose servos
//! sit behind an on-board [agent](crate::agent).
//!
//! [`write_goals`](ServoBus::write_goals) sends one [`Goals`] packet;
//! [`read_feedback`](ServoBus::read_feedback) waits for the agent's [`Telemetry`] answering
//! it (sending a goal-less poll first if no goals are pending), and
//! [`set_torque`](ServoBus::set_torque) sends a goal-less packet with the torque flag and
//! waits for its answer. Telemetry that answers an older packet is dropped as stale; packets
//! that fail their checks are dropped and counted ([`UdpStats`]). No answer within the
//! timeout gives [`BusError::AgentTimeout`]; an answer saying the agent's bus failed gives
//! [`BusError::AgentBus`].
//!
//! Sequence numbers start at the wall clock's microseconds since 1970, so a restarted host
//! keeps numbering above what a running agent has accepted.

use std::net::{IpAddr, Ipv4Addr, Ipv6Addr, SocketAddr, UdpSocket};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use crate::bus::{check_ids, BusError, ServoBus, ServoFeedback};
use crate::link::{
    self, AgentCounters, DropClass, Goals, ReplayGuard, Telemetry, Token, WatchdogState,
    MAX_PACKET, MAX_SERVOS,
};

/// Counters of a [`UdpBus`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct UdpStats {
    /// Packets sent.
    pub sent: u64,
    /// Telemetry packets accepted.
    pub received: u64,
    /// Telemetry answering an older packet, dropped.
    pub stale: u64,
    /// Packets dropped as malformed.
    pub dropped_malformed: u64,
    /// Packets dropped for failing authentication.
    pub dropped_auth: u64,
    /// Waits for telemetry that timed out.
    pub timeouts: u64,
}

/// What the agent last said about itself.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AgentStatus {
    /// Its watchdog's state.
    pub watchdog: WatchdogState,
    /// Whether the servos' torque is on.
    pub torque_on: bool,
    /// Its counters.
    pub counters: AgentCounters,
}

/// Servos behind an on-board agent, over UDP; see the [module docs](self).
#[derive(Debug)]
pub struct UdpBus {
    socket: UdpSocket,
    agent: SocketAddr,
    ids: Vec<u8>,
    token: Option<Token>,
    timeout: Duration,
    next_seq: u64,
    torque: bool,
    pending: Option<u64>,
    guard: ReplayGuard,
    stats: UdpStats,
    status: Option<AgentStatus>,
    tx: Vec<u8>,
    rx: Vec<u8>,
}

impl UdpBus {
    /// A bus of the servos `ids` behind the agent at `agent`; every wait for telemetry lasts
    /// at most `timeout`. Nothing is sent yet.
    pub fn connect(
        agent: SocketAddr,
        ids: Vec<u8>,
        token: Option<Token>,
        timeout: Duration,
    ) -> Result<UdpBus, BusError> {
        check_ids(&ids)?;
        if ids.len() > MAX_SERVOS {
            return Err(BusError::InvalidIds(format!(
                "{} servos, a link packet carries 1..={MAX_SERVOS}",
                ids.len()
            )));
        }
        let udp = |source| BusError::Udp { agent, source };
        let local: IpAddr = match (agent.ip(), agent.ip().is_loopback()) {
            (IpAddr::V4(_), true) => Ipv4Addr::LOCALHOST.into(),
            (IpAddr::V4(_), false) => Ipv4Addr::UNSPECIFIED.into(),
            (IpAddr::V6(_), true) => Ipv6Addr::LOCALHOST.into(),
            (IpAddr::V6(_), false) => Ipv6Addr::UNSPECIFIED.into(),
        };
        let socket = UdpSocket::bind(SocketAddr::new(local, 0)).map_err(udp)?;
        // Connected: datagrams from anyone but the agent are not even received.
        socket.connect(agent).map_err(udp)?;
        let micros = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(1, |d| d.as_micros() as u64);
        Ok(UdpBus {
            socket,
            agent,
            ids,
            token,
            timeout,
            next_seq: micros.max(1),
            torque: false,
            pending: None,
            guard: ReplayGuard::new(),
            stats: UdpStats::default(),
            status: None,
            tx: Vec::with_capacity(MAX_PACKET),
            rx: vec![0; MAX_PACKET + 1],
        })
    }

    /// The agent's address.
    pub fn agent(&self) -> SocketAddr {
        self.agent
    }

    /// Counters so far.
    pub fn stats(&self) -> UdpStats {
        self.stats
    }

    /// What the last telemetry said about the agent.
    pub fn agent_status(&self) -> Option<AgentStatus> {
        self.status
    }

    /// Sends a packet; returns its sequence number.
    fn send(&mut self, goals: &Goals) -> Result<u64, BusError> {
        link::encode_goals(goals, self.token.as_ref(), &mut self.tx);
        self.socket.send(&self.tx).map_err(|source| BusError::Udp {
            agent: self.agent,
            source,
        })?;
        self.stats.sent += 1;
        Ok(goals.seq)
    }

    fn take_seq(&mut self) -> u64 {
        let s = self.next_seq;
        self.next_seq += 1;
        s
    }

    /// Waits for the telemetry answering packet `seq`.
    fn wait(&mut self, seq: u64) -> Result<Telemetry, BusError> {
        let deadline = Instant::now() + self.timeout;
        loop {
            let now = Instant::now();
            if now >= deadline {
                self.stats.timeouts += 1;
                return Err(BusError::AgentTimeout {
                    agent: self.agent,
                    waited_ms: self.timeout.as_millis() as u64,
                });
            }
            let left = (deadline - now).max(Duration::from_micros(100));
            let udp = |source| BusError::Udp {
                agent: self.agent,
                source,
            };
            self.socket.set_read_timeout(Some(left)).map_err(udp)?;
            let n = match self.socket.recv(&mut self.rx) {
                Ok(n) => n,
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock
                            | std::io::ErrorKind::TimedOut
                            | std::io::ErrorKind::Interrupted
                    ) =>
                {
                    continue
                }
                Err(e) => return Err(udp(e)),
            };
            let t = match link::decode_telemetry(&self.rx[..n], self.token.as_ref()) {
                Ok(t) => t,
                Err(e) => {
                    match e.class() {
                        DropClass::Auth => self.stats.dropped_auth += 1,
                        _ => self.stats.dropped_malformed += 1,
                    }
                    continue;
                }
            };
            if t.seq != seq || self.guard.accept(t.seq).is_err() {
                // An answer to an earlier packet (or a replay of one).
                self.stats.stale += 1;
                continue;
            }
            self.stats.received += 1;
            self.status = Some(AgentStatus {
                watchdog: t.watchdog,
                torque_on: t.torque_on,
                counters: t.counters,
            });
            if t.ids() != self.ids.as_slice() {
                return Err(BusError::AgentServos {
                    agent: self.agent,
                    expected: self.ids.clone(),
                    got: t.ids().to_vec(),
                });
            }
            if t.bus_error {
                return Err(BusError::AgentBus { agent: self.agent });
            }
            return Ok(t);
        }
    }
}

/// A link dropped with torque on (a panic, an early return) asks the agent to turn it off
/// (the agent's watchdog would within 100 ms anyway).
impl Drop for UdpBus {
    fn drop(&mut self) {
        if self.torque {
            let _ = self.set_torque(false);
        }
    }
}

impl ServoBus for UdpBus {
    fn ids(&self) -> &[u8] {
        &self.ids
    }

    fn set_torque(&mut self, on: bool) -> Result<(), BusError> {
        self.torque = on;
        let seq = self.take_seq();
        let packet = Goals::hold(seq, on, self.ids.len()).map_err(link_ids)?;
        self.pending = None;
        let seq = self.send(&packet)?;
        self.wait(seq).map(|_| ())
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
        let seq = self.take_seq();
        let packet = Goals::new(seq, self.torque, goals_rad).map_err(link_ids)?;
        self.pending = Some(self.send(&packet)?);
        Ok(())
    }

    fn read_feedback(&mut self, out: &mut [ServoFeedback]) -> Result<(), BusError> {
        if out.len() != self.ids.len() {
            return Err(BusError::WrongCount {
                expected: self.ids.len(),
                got: out.len(),
            });
        }
        let seq = match self.pending.take() {
            Some(seq) => seq,
            None => {
                let seq = self.take_seq();
                let poll = Goals::hold(seq, self.torque, self.ids.len()).map_err(link_ids)?;
                self.send(&poll)?
            }
        };
        let t = self.wait(seq)?;
        out.copy_from_slice(t.feedback());
        Ok(())
    }
}

/// A packet the checked id list could not make (cannot happen: `connect` checked the count).
fn link_ids(e: link::LinkError) -> BusError {
    BusError::InvalidIds(e.to_string())
}
