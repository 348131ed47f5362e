//! The participant: handshake, the strict lockstep loop of the paper (section 2.3, Fig. 8),
//! coordinated checkpoints, over any [`Transport`].
//!
//! A solver plugs in through [`FdmSide`] or [`DemSide`] and knows nothing of sockets (the
//! adapter shape of preCICE). At every step n:
//!
//! 1. FDM: `state()` gives x_n, v_n of the coupling points; sent as `StepState(n)`.
//! 2. DEM: `set_interface(x_n, v_n)` places the wall segments; `advance()` computes every
//!    contact at that configuration and advances the bodies to n+1; `interface_contacts()`
//!    gives the wall contacts of that force computation; [`segment_forces_to_points`] maps
//!    them to F_n (lever rule, / slice thickness); sent as `StepForces(n)`.
//! 3. FDM: `apply_forces(F_n)`, `advance()` to n+1.
//!
//! Nothing overlaps: every number is the strict loop's, whatever the transport.

use crate::mapping::{segment_forces_to_points, SegmentContact};
use crate::transport::{
    mem_pair, TcpOptions, TcpServer, TcpTransport, Transport, PRE_AUTH_MAX_PAYLOAD,
};
use crate::{CouplingError, SideError, TransportError};
use proto::handshake::{check_hello, Expected, HandshakeError};
use proto::{
    Checkpoint, Hello, InterfaceDescription, Message, Role, StepForces, StepState,
    PROTOCOL_VERSION, UNITS_SI,
};
use std::net::SocketAddr;
use std::time::{Duration, Instant};

/// The continuum side (the paper's FLAC): owns the coupling points.
pub trait FdmSide {
    /// The coupling points (ids, coordinates) and the wall segments between them.
    fn interface(&self) -> InterfaceDescription;
    /// Steps completed (0 fresh; n after restoring checkpoint n).
    fn step(&self) -> u64;
    /// Simulated time (s) after `step()` steps.
    fn time(&self) -> f64;
    /// Coordinates x_n and velocities v_n of the coupling points, in interface order.
    fn state(&self) -> (Vec<[f64; 2]>, Vec<[f64; 2]>);
    /// Nodal forces F_n (N per metre out of plane) to apply during the next `advance`.
    fn apply_forces(&mut self, forces: &[[f64; 2]]);
    /// One explicit step, n -> n+1.
    fn advance(&mut self) -> Result<(), SideError>;
    /// Saves the full state under `tag` (a restart from it must be bit-identical).
    fn checkpoint(&mut self, tag: &str) -> Result<(), SideError>;
    /// Restores the state saved under `tag`.
    fn restore(&mut self, tag: &str) -> Result<(), SideError>;
}

/// The discrete side (the paper's PFC): moves its interface walls, returns contact forces.
pub trait DemSide {
    /// Steps completed (0 fresh; n after restoring checkpoint n).
    fn step(&self) -> u64;
    /// Creates the interface walls, one per segment (called once, after the handshake).
    fn set_up_interface(&mut self, desc: &InterfaceDescription) -> Result<(), SideError>;
    /// Places the walls at x_n with velocities v_n (interface order).
    fn set_interface(&mut self, coords: &[[f64; 2]], velocities: &[[f64; 2]]);
    /// Computes every contact at the current configuration and advances the bodies, n -> n+1.
    fn advance(&mut self) -> Result<(), SideError>;
    /// The contacts with interface segments from the force computation of the last
    /// `advance` (force exerted by the bodies on the walls, N for the whole slice).
    fn interface_contacts(&self) -> Vec<SegmentContact>;
    fn checkpoint(&mut self, tag: &str) -> Result<(), SideError>;
    fn restore(&mut self, tag: &str) -> Result<(), SideError>;
}

/// What a side states in its hello and requires of its peer.
#[derive(Debug, Clone)]
pub struct SideConfig {
    pub solver_name: String,
    /// Time step (s); must equal the peer's bit for bit.
    pub dt: f64,
    /// DEM slice thickness (m), from the scenario; both sides state the same value.
    pub slice_thickness: f64,
    /// The run's token.
    pub token: String,
    /// Payload cap after the handshake.
    pub max_payload: u32,
}

impl SideConfig {
    pub fn new(solver_name: &str, dt: f64, slice_thickness: f64, token: &str) -> SideConfig {
        SideConfig {
            solver_name: solver_name.into(),
            dt,
            slice_thickness,
            token: token.into(),
            max_payload: proto::DEFAULT_MAX_PAYLOAD,
        }
    }

    fn hello(&self, role: Role, step: u64) -> Hello {
        Hello {
            role,
            protocol_version: PROTOCOL_VERSION,
            step,
            dt: self.dt,
            slice_thickness: self.slice_thickness,
            solver_name: self.solver_name.clone(),
            units: UNITS_SI.into(),
            token: self.token.clone(),
        }
    }

    fn expected(&self, peer_role: Role, step: u64) -> Expected<'_> {
        Expected {
            peer_role,
            dt: self.dt,
            slice_thickness: self.slice_thickness,
            token: &self.token,
            step,
        }
    }
}

/// The FDM server's schedule: how far to run and where to checkpoint.
#[derive(Debug, Clone, Default)]
pub struct Schedule {
    /// Run until this many steps are completed.
    pub end_step: u64,
    /// Steps at which both sides save their state (before StepState of that step is sent).
    pub checkpoint_at: Vec<u64>,
}

/// The tag both sides save a checkpoint at step `n` under.
pub fn checkpoint_tag(n: u64) -> String {
    format!("step-{n:010}")
}

/// What a finished run reports.
#[derive(Debug, Clone)]
pub struct RunSummary {
    /// The peer's hello (solver name, dt, ...).
    pub peer: Hello,
    /// Steps completed at the end.
    pub end_step: u64,
    /// Checkpoints taken, in order.
    pub checkpoints: Vec<Checkpoint>,
    /// Where this side's wall time of the stepping loop went.
    pub timings: Timings,
}

/// Wall time of one side's stepping loop, split in two (STYLE: each stage timed). In the
/// strict loop one step takes T = T_fdm + T_dem + T_comm; each side measures its own solver
/// time, and `wire` includes waiting for the peer's solver, so the communication share of a
/// coupled step is (fdm.wire - dem.solver) / (fdm.solver + fdm.wire).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Timings {
    /// Inside the solver's calls (state, forces, advance; for the DEM also the mapping).
    pub solver: Duration,
    /// Sending and receiving the step's frames, including waiting for the peer.
    pub wire: Duration,
    /// Steps timed.
    pub steps: u64,
}

fn kind_name(m: &Message) -> &'static str {
    m.kind().name()
}

fn transport(step: u64, what: &'static str) -> impl FnOnce(TransportError) -> CouplingError {
    move |source| CouplingError::Transport { step, what, source }
}

/// Sends `Abort` with the error's text (best effort) unless the peer is the one that aborted
/// or is gone, then returns the error.
fn abort<T: Transport>(t: &mut T, e: CouplingError) -> CouplingError {
    let peer_gone = matches!(
        e,
        CouplingError::PeerAborted { .. }
            | CouplingError::Transport {
                source: TransportError::Closed,
                ..
            }
    );
    if !peer_gone {
        let _ = t.send(&Message::Abort {
            step: e.step().unwrap_or(0),
            reason: e.to_string(),
        });
    }
    e
}

/// Receives the peer's hello and checks it.
fn receive_hello<T: Transport>(
    t: &mut T,
    cfg: &SideConfig,
    peer_role: Role,
    step: u64,
) -> Result<Hello, CouplingError> {
    t.set_max_payload(PRE_AUTH_MAX_PAYLOAD);
    let m = t
        .recv()
        .map_err(transport(step, "waiting for the peer's Hello"))?;
    let hello = match m {
        Message::Hello(h) => h,
        Message::Abort { step: s, reason } => {
            return Err(CouplingError::PeerAborted { step: s, reason })
        }
        other => {
            return Err(CouplingError::Unexpected {
                step,
                expected: "Hello",
                got: kind_name(&other),
            })
        }
    };
    check_hello(&hello, &cfg.expected(peer_role, step))
        .map_err(|source| CouplingError::Handshake { step, source })?;
    t.set_max_payload(cfg.max_payload);
    Ok(hello)
}

fn check_finite(step: u64, what: &'static str, v: &[[f64; 2]]) -> Result<(), CouplingError> {
    match v
        .iter()
        .position(|p| !(p[0].is_finite() && p[1].is_finite()))
    {
        None => Ok(()),
        Some(point) => Err(CouplingError::NonFinite {
            step,
            what,
            point,
            value: v[point],
        }),
    }
}

/// The FDM server's handshake: the DEM client's hello first, then ours.
pub fn fdm_handshake<S: FdmSide + ?Sized, T: Transport>(
    side: &S,
    t: &mut T,
    cfg: &SideConfig,
) -> Result<Hello, CouplingError> {
    let step = side.step();
    let r = receive_hello(t, cfg, Role::DemClient, step).and_then(|peer| {
        t.send(&Message::Hello(cfg.hello(Role::FdmServer, step)))
            .map_err(transport(step, "sending Hello"))?;
        Ok(peer)
    });
    r.map_err(|e| abort(t, e))
}

/// The FDM server's loop after the handshake: interface, steps, checkpoints, finish.
pub fn fdm_loop<S: FdmSide + ?Sized, T: Transport>(
    side: &mut S,
    t: &mut T,
    peer: Hello,
    sched: &Schedule,
) -> Result<RunSummary, CouplingError> {
    let r = fdm_loop_inner(side, t, peer, sched);
    r.map_err(|e| abort(t, e))
}

fn fdm_loop_inner<S: FdmSide + ?Sized, T: Transport>(
    side: &mut S,
    t: &mut T,
    peer: Hello,
    sched: &Schedule,
) -> Result<RunSummary, CouplingError> {
    let start = side.step();
    if sched.end_step < start {
        return Err(CouplingError::Config(format!(
            "end step {} is before the model's step {start}",
            sched.end_step
        )));
    }
    let desc = side.interface();
    let n_points = desc.ids.len();
    t.send(&Message::InterfaceDescription(desc))
        .map_err(transport(start, "sending InterfaceDescription"))?;
    let mut checkpoints = Vec::new();
    let mut timings = Timings::default();
    let mut n = start;
    loop {
        if sched.checkpoint_at.contains(&n) {
            let tag = checkpoint_tag(n);
            let c = Checkpoint { step: n, tag };
            t.send(&Message::CheckpointRequest(c.clone()))
                .map_err(transport(n, "sending CheckpointRequest"))?;
            side.checkpoint(&c.tag)
                .map_err(|source| CouplingError::Solver {
                    step: n,
                    side: Role::FdmServer,
                    during: "checkpoint",
                    source,
                })?;
            match t
                .recv()
                .map_err(transport(n, "waiting for CheckpointAck"))?
            {
                Message::CheckpointAck(a) if a == c => {}
                Message::CheckpointAck(a) => {
                    return Err(CouplingError::CheckpointMismatch {
                        step: n,
                        got_step: a.step,
                        got_tag: a.tag,
                        want_tag: c.tag,
                    })
                }
                Message::Abort { step, reason } => {
                    return Err(CouplingError::PeerAborted { step, reason })
                }
                other => {
                    return Err(CouplingError::Unexpected {
                        step: n,
                        expected: "CheckpointAck",
                        got: kind_name(&other),
                    })
                }
            }
            checkpoints.push(c);
        }
        if n == sched.end_step {
            break;
        }
        let t_a = Instant::now();
        let (coords, velocities) = side.state();
        if coords.len() != n_points || velocities.len() != n_points {
            return Err(CouplingError::Config(format!(
                "step {n}: the FDM side gives {} coordinates and {} velocities for {n_points} coupling points",
                coords.len(),
                velocities.len()
            )));
        }
        check_finite(n, "the FDM coupling-point coordinates", &coords)?;
        check_finite(n, "the FDM coupling-point velocities", &velocities)?;
        let time = side.time();
        let t_b = Instant::now();
        t.send(&Message::StepState(StepState {
            step: n,
            time,
            coords,
            velocities,
        }))
        .map_err(transport(n, "sending StepState"))?;
        let forces = match t.recv().map_err(transport(n, "waiting for StepForces"))? {
            Message::StepForces(f) => f,
            Message::Abort { step, reason } => {
                return Err(CouplingError::PeerAborted { step, reason })
            }
            other => {
                return Err(CouplingError::Unexpected {
                    step: n,
                    expected: "StepForces",
                    got: kind_name(&other),
                })
            }
        };
        if forces.step != n {
            return Err(CouplingError::StepMismatch {
                step: n,
                got: forces.step,
                what: "StepForces",
            });
        }
        if forces.forces.len() != n_points {
            return Err(CouplingError::PointCount {
                step: n,
                what: "StepForces",
                got: forces.forces.len(),
                expected: n_points,
            });
        }
        let t_c = Instant::now();
        side.apply_forces(&forces.forces);
        side.advance().map_err(|source| CouplingError::Solver {
            step: n,
            side: Role::FdmServer,
            during: "advance",
            source,
        })?;
        let t_d = Instant::now();
        timings.solver += (t_b - t_a) + (t_d - t_c);
        timings.wire += t_c - t_b;
        timings.steps += 1;
        n += 1;
    }
    t.send(&Message::Finish { step: n })
        .map_err(transport(n, "sending Finish"))?;
    match t
        .recv()
        .map_err(transport(n, "waiting for the client's Finish"))?
    {
        Message::Finish { step } if step == n => {}
        Message::Finish { step } => {
            return Err(CouplingError::StepMismatch {
                step: n,
                got: step,
                what: "Finish",
            })
        }
        Message::Abort { step, reason } => return Err(CouplingError::PeerAborted { step, reason }),
        other => {
            return Err(CouplingError::Unexpected {
                step: n,
                expected: "Finish",
                got: kind_name(&other),
            })
        }
    }
    Ok(RunSummary {
        peer,
        end_step: n,
        checkpoints,
        timings,
    })
}

/// The whole FDM server run over a connected transport.
pub fn run_fdm<S: FdmSide + ?Sized, T: Transport>(
    side: &mut S,
    t: &mut T,
    cfg: &SideConfig,
    sched: &Schedule,
) -> Result<RunSummary, CouplingError> {
    let peer = fdm_handshake(side, t, cfg)?;
    fdm_loop(side, t, peer, sched)
}

/// The FDM server over TCP: accepts connections until one presents the run's token (a
/// stranger, or a peer whose first frame is not a valid hello, is refused with an Abort and
/// the server keeps listening, up to the connect timeout); then runs the coupling with it.
/// Once the token is accepted every later refusal (dt, role, ...) ends the run.
pub fn serve_fdm_tcp<S: FdmSide + ?Sized>(
    server: &TcpServer,
    side: &mut S,
    cfg: &SideConfig,
    sched: &Schedule,
) -> Result<RunSummary, CouplingError> {
    let step = side.step();
    let deadline = Instant::now() + server.options().connect_timeout;
    let mut last_refusal = String::from("no connection");
    loop {
        let mut t = match server.accept_until(deadline) {
            Ok(t) => t,
            Err(TransportError::Timeout(d)) => {
                return Err(CouplingError::Transport {
                    step,
                    what: "waiting for a DEM client with the run's token",
                    source: TransportError::Setup(format!(
                        "none within {d:?} (last refusal: {last_refusal})"
                    )),
                })
            }
            Err(e) => return Err(transport(step, "accepting a DEM client")(e)),
        };
        match fdm_handshake(side, &mut t, cfg) {
            Ok(peer) => return fdm_loop(side, &mut t, peer, sched),
            Err(
                e @ CouplingError::Handshake {
                    source: HandshakeError::TokenMismatch,
                    ..
                },
            )
            | Err(
                e @ CouplingError::Transport {
                    source:
                        TransportError::Proto(_) | TransportError::Timeout(_) | TransportError::Closed,
                    ..
                },
            ) => {
                // not (yet) our client: a wrong token, a first frame that is not a valid
                // hello, silence or a hang-up before the hello; drop it and keep listening
                last_refusal = e.to_string();
            }
            Err(e) => return Err(e),
        }
    }
}

/// Binds `addr` and serves one coupled run (a convenience for the `fdm-server serve` mode).
pub fn listen_and_serve_fdm<S: FdmSide + ?Sized>(
    addr: SocketAddr,
    opts: TcpOptions,
    side: &mut S,
    cfg: &SideConfig,
    sched: &Schedule,
) -> Result<RunSummary, CouplingError> {
    let server = TcpServer::bind(addr, opts).map_err(transport(side.step(), "listening"))?;
    serve_fdm_tcp(&server, side, cfg, sched)
}

/// The whole DEM client run over a connected transport: runs until the server's Finish.
pub fn run_dem<S: DemSide + ?Sized, T: Transport>(
    side: &mut S,
    t: &mut T,
    cfg: &SideConfig,
) -> Result<RunSummary, CouplingError> {
    let r = run_dem_inner(side, t, cfg);
    r.map_err(|e| abort(t, e))
}

fn run_dem_inner<S: DemSide + ?Sized, T: Transport>(
    side: &mut S,
    t: &mut T,
    cfg: &SideConfig,
) -> Result<RunSummary, CouplingError> {
    let start = side.step();
    t.send(&Message::Hello(cfg.hello(Role::DemClient, start)))
        .map_err(transport(start, "sending Hello"))?;
    let peer = receive_hello(t, cfg, Role::FdmServer, start)?;
    let desc = match t
        .recv()
        .map_err(transport(start, "waiting for InterfaceDescription"))?
    {
        Message::InterfaceDescription(d) => d,
        Message::Abort { step, reason } => return Err(CouplingError::PeerAborted { step, reason }),
        other => {
            return Err(CouplingError::Unexpected {
                step: start,
                expected: "InterfaceDescription",
                got: kind_name(&other),
            })
        }
    };
    side.set_up_interface(&desc)
        .map_err(|source| CouplingError::Solver {
            step: start,
            side: Role::DemClient,
            during: "setting up the interface walls",
            source,
        })?;
    let n_points = desc.ids.len();
    let mut forces = vec![[0.0; 2]; n_points];
    let mut checkpoints = Vec::new();
    let mut timings = Timings::default();
    let mut n = start;
    loop {
        let t_0 = Instant::now();
        match t.recv().map_err(transport(n, "waiting for StepState"))? {
            Message::StepState(s) => {
                let t_1 = Instant::now();
                if s.step != n {
                    return Err(CouplingError::StepMismatch {
                        step: n,
                        got: s.step,
                        what: "StepState",
                    });
                }
                if s.coords.len() != n_points {
                    return Err(CouplingError::PointCount {
                        step: n,
                        what: "StepState",
                        got: s.coords.len(),
                        expected: n_points,
                    });
                }
                side.set_interface(&s.coords, &s.velocities);
                side.advance().map_err(|source| CouplingError::Solver {
                    step: n,
                    side: Role::DemClient,
                    during: "advance",
                    source,
                })?;
                let contacts = side.interface_contacts();
                segment_forces_to_points(
                    &contacts,
                    &s.coords,
                    &desc.segments,
                    cfg.slice_thickness,
                    &mut forces,
                )
                .map_err(|e| CouplingError::Mapping {
                    step: n,
                    reason: e.to_string(),
                })?;
                check_finite(n, "the DEM interface forces", &forces)?;
                let t_2 = Instant::now();
                t.send(&Message::StepForces(StepForces {
                    step: n,
                    forces: forces.clone(),
                }))
                .map_err(transport(n, "sending StepForces"))?;
                timings.solver += t_2 - t_1;
                timings.wire += (t_1 - t_0) + t_2.elapsed();
                timings.steps += 1;
                n += 1;
            }
            Message::CheckpointRequest(c) => {
                if c.step != n {
                    return Err(CouplingError::StepMismatch {
                        step: n,
                        got: c.step,
                        what: "CheckpointRequest",
                    });
                }
                side.checkpoint(&c.tag)
                    .map_err(|source| CouplingError::Solver {
                        step: n,
                        side: Role::DemClient,
                        during: "checkpoint",
                        source,
                    })?;
                t.send(&Message::CheckpointAck(c.clone()))
                    .map_err(transport(n, "sending CheckpointAck"))?;
                checkpoints.push(c);
            }
            Message::Finish { step } => {
                if step != n {
                    return Err(CouplingError::StepMismatch {
                        step: n,
                        got: step,
                        what: "Finish",
                    });
                }
                t.send(&Message::Finish { step: n })
                    .map_err(transport(n, "sending Finish"))?;
                return Ok(RunSummary {
                    peer,
                    end_step: n,
                    checkpoints,
                    timings,
                });
            }
            Message::Abort { step, reason } => {
                return Err(CouplingError::PeerAborted { step, reason })
            }
            other => {
                return Err(CouplingError::Unexpected {
                    step: n,
                    expected: "StepState, CheckpointRequest or Finish",
                    got: kind_name(&other),
                })
            }
        }
    }
}

/// The DEM client over TCP (a convenience for the `dem-server connect` mode).
pub fn connect_and_run_dem<S: DemSide + ?Sized>(
    addr: SocketAddr,
    opts: &TcpOptions,
    side: &mut S,
    cfg: &SideConfig,
) -> Result<RunSummary, CouplingError> {
    let mut t = TcpTransport::connect(addr, opts)
        .map_err(transport(side.step(), "connecting to the FDM server"))?;
    run_dem(side, &mut t, cfg)
}

/// Both sides in one process over the in-memory channel (the FDM side on a scoped thread).
/// Returns (FDM result, DEM result).
pub fn run_in_process<F: FdmSide + Send + ?Sized, D: DemSide + ?Sized>(
    fdm: &mut F,
    dem: &mut D,
    fdm_cfg: &SideConfig,
    dem_cfg: &SideConfig,
    sched: &Schedule,
    timeout: Duration,
) -> (
    Result<RunSummary, CouplingError>,
    Result<RunSummary, CouplingError>,
) {
    let (mut tf, mut td) = mem_pair(timeout);
    std::thread::scope(|s| {
        let h = s.spawn(move || run_fdm(fdm, &mut tf, fdm_cfg, sched));
        let d = run_dem(dem, &mut td, dem_cfg);
        drop(td);
        let f = h
            .join()
            .unwrap_or_else(|_| Err(CouplingError::Config("the FDM side panicked".into())));
        (f, d)
    })
}

/// A fresh run token: 32 hex digits from the operating system's random source. The launcher
/// makes one per run and hands it to both sides (DESIGN.md), e.g. in an environment variable.
pub fn random_token() -> std::io::Result<String> {
    use std::io::Read;
    let mut b = [0u8; 16];
    std::fs::File::open("/dev/urandom")?.read_exact(&mut b)?;
    Ok(b.iter().map(|x| format!("{x:02x}")).collect())
}

#[cfg(test)]
mod tests {
    #[test]
    fn tokens_differ_and_are_hex() {
        let (a, b) = (
            super::random_token().unwrap(),
            super::random_token().unwrap(),
        );
        assert_eq!(a.len(), 32);
        assert!(a.bytes().all(|c| c.is_ascii_hexdigit()));
        assert_ne!(a, b);
    }
}
