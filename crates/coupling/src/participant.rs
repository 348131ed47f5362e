//! The participant: handshake, the strict lockstep loop of the paper (section 2.3, Fig. 8),
//! coordinated checkpoints, over any [`Transport`].
//!
//! A solver either keeps its own loop and calls [`FdmParticipant`] / [`DemParticipant`] step by
//! step (preCICE's shape), or plugs in through [`FdmSide`] / [`DemSide`] and lets [`run_fdm`] /
//! [`run_dem`] drive it; either way it knows nothing of sockets. At every step n:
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

impl Schedule {
    /// `end_step` steps with a checkpoint every `every` steps after `start` (none for 0).
    pub fn every(start: u64, end_step: u64, every: u64) -> Schedule {
        let checkpoint_at = if every == 0 {
            Vec::new()
        } else {
            (start + 1..=end_step).filter(|n| n % every == 0).collect()
        };
        Schedule {
            end_step,
            checkpoint_at,
        }
    }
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

impl RunSummary {
    /// "N steps" for the closing line of a run, or "N steps (to step END)" for a restarted or
    /// resumed one, whose end step is not the number of steps it made.
    pub fn steps_done(&self) -> String {
        let (n, end) = (self.timings.steps, self.end_step);
        if n == end {
            format!("{n} steps")
        } else {
            format!("{n} steps (to step {end})")
        }
    }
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
        let mut reason = e.to_string();
        if reason.len() > MAX_REASON {
            // the text may quote peer-sent strings: keep the frame small, cut at a char boundary
            let cut = (0..=MAX_REASON)
                .rev()
                .find(|&i| reason.is_char_boundary(i))
                .unwrap_or(0);
            reason.truncate(cut);
        }
        let _ = t.send(&Message::Abort {
            step: e.step().unwrap_or(0),
            reason,
        });
    }
    e
}

/// Longest reason we put in an Abort (bytes).
const MAX_REASON: usize = 4096;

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

/// The FDM server's handshake: the DEM client's hello first, then ours. `step` is the step the
/// FDM model is at.
pub fn fdm_handshake<T: Transport>(
    t: &mut T,
    cfg: &SideConfig,
    step: u64,
) -> Result<Hello, CouplingError> {
    let r = receive_hello(t, cfg, Role::DemClient, step).and_then(|peer| {
        t.send(&Message::Hello(cfg.hello(Role::FdmServer, step)))
            .map_err(transport(step, "sending Hello"))?;
        Ok(peer)
    });
    r.map_err(|e| abort(t, e))
}

/// Splits a method's wall time between the solver (since the participant last returned) and
/// the wire (inside the method).
struct Clock {
    timings: Timings,
    last: Instant,
}

impl Clock {
    fn new() -> Clock {
        Clock {
            timings: Timings::default(),
            last: Instant::now(),
        }
    }
    /// Entering a participant method: the time since the last return was the solver's.
    fn enter(&mut self) {
        let now = Instant::now();
        self.timings.solver += now - self.last;
        self.last = now;
    }
    /// Leaving it: the time inside was the wire's.
    fn leave(&mut self) {
        let now = Instant::now();
        self.timings.wire += now - self.last;
        self.last = now;
    }
}

/// The FDM server's participant, step by step (preCICE's shape: the solver keeps its loop).
///
/// ```text
/// let mut p = FdmParticipant::initialize(transport, &cfg, model.interface(), model.step(), sched)?;
/// while p.is_coupling_ongoing() {
///     if p.checkpoint_due().is_some() { p.checkpoint(|tag| model.save(tag))?; }
///     let f = p.exchange(model.time(), x, v)?;      // sends x_n, v_n; returns F_n
///     model.apply(f); model.advance().map_err(|e| p.fail("advance", e))?;
/// }
/// if p.checkpoint_due().is_some() { p.checkpoint(|tag| model.save(tag))?; }
/// let summary = p.finalize()?;
/// ```
/// Every error it returns has already been told to the peer (an Abort with the reason),
/// unless the peer is the one that aborted or is gone.
pub struct FdmParticipant<T: Transport> {
    t: T,
    peer: Hello,
    n_points: usize,
    /// The next step to exchange (steps completed by the model, once it has advanced).
    next: u64,
    /// The step the model is working on (named in errors).
    working: u64,
    end_step: u64,
    checkpoint_at: Vec<u64>,
    checkpoints: Vec<Checkpoint>,
    forces: Vec<[f64; 2]>,
    clock: Clock,
}

impl<T: Transport> FdmParticipant<T> {
    /// Handshake, then the interface description. `step` is the step the model is at (0, or n
    /// after restoring checkpoint n); the run ends when `sched.end_step` steps are completed.
    pub fn initialize(
        mut t: T,
        cfg: &SideConfig,
        interface: InterfaceDescription,
        step: u64,
        sched: &Schedule,
    ) -> Result<Self, CouplingError> {
        let peer = fdm_handshake(&mut t, cfg, step)?;
        Self::after_handshake(t, peer, interface, step, sched)
    }

    /// For a transport whose handshake is done ([`fdm_handshake`]): sends the interface.
    pub fn after_handshake(
        mut t: T,
        peer: Hello,
        interface: InterfaceDescription,
        step: u64,
        sched: &Schedule,
    ) -> Result<Self, CouplingError> {
        if sched.end_step < step {
            let e = CouplingError::Config(format!(
                "end step {} is before the model's step {step}",
                sched.end_step
            ));
            return Err(abort(&mut t, e));
        }
        let n_points = interface.ids.len();
        if let Err(e) = t.send(&Message::InterfaceDescription(interface)) {
            let e = transport(step, "sending InterfaceDescription")(e);
            return Err(abort(&mut t, e));
        }
        Ok(FdmParticipant {
            t,
            peer,
            n_points,
            next: step,
            working: step,
            end_step: sched.end_step,
            checkpoint_at: {
                // sorted for a binary search per step (a long run has many checkpoints)
                let mut c = sched.checkpoint_at.clone();
                c.sort_unstable();
                c.dedup();
                c
            },
            checkpoints: Vec::new(),
            forces: vec![[0.0; 2]; n_points],
            clock: Clock::new(),
        })
    }

    /// The peer's hello.
    pub fn peer(&self) -> &Hello {
        &self.peer
    }

    /// The step the next exchange is for.
    pub fn step(&self) -> u64 {
        self.next
    }

    /// True while steps remain before the schedule's end.
    pub fn is_coupling_ongoing(&self) -> bool {
        self.next < self.end_step
    }

    /// The tag of a checkpoint scheduled at the current step and not yet taken.
    pub fn checkpoint_due(&self) -> Option<String> {
        let taken = self.checkpoints.last().map(|c| c.step) == Some(self.next);
        (self.checkpoint_at.binary_search(&self.next).is_ok() && !taken)
            .then(|| checkpoint_tag(self.next))
    }

    /// Coordinated checkpoint at the current step: asks the DEM side to save, calls `save`
    /// with the tag for our own state, and waits for the DEM side's acknowledgement.
    pub fn checkpoint(
        &mut self,
        save: impl FnOnce(&str) -> Result<(), SideError>,
    ) -> Result<(), CouplingError> {
        self.clock.enter();
        let n = self.next;
        self.working = n;
        let c = Checkpoint {
            step: n,
            tag: checkpoint_tag(n),
        };
        let r = (|| {
            self.t
                .send(&Message::CheckpointRequest(c.clone()))
                .map_err(transport(n, "sending CheckpointRequest"))?;
            save(&c.tag).map_err(|source| CouplingError::Solver {
                step: n,
                side: Role::FdmServer,
                during: "checkpoint",
                source,
            })?;
            match self
                .t
                .recv()
                .map_err(transport(n, "waiting for CheckpointAck"))?
            {
                Message::CheckpointAck(a) if a == c => Ok(()),
                Message::CheckpointAck(a) => Err(CouplingError::CheckpointMismatch {
                    step: n,
                    got_step: a.step,
                    got_tag: a.tag,
                    want_tag: c.tag.clone(),
                }),
                Message::Abort { step, reason } => Err(CouplingError::PeerAborted { step, reason }),
                other => Err(CouplingError::Unexpected {
                    step: n,
                    expected: "CheckpointAck",
                    got: kind_name(&other),
                }),
            }
        })();
        self.clock.leave();
        match r {
            Ok(()) => {
                self.checkpoints.push(c);
                Ok(())
            }
            Err(e) => Err(abort(&mut self.t, e)),
        }
    }

    /// Step n's exchange: sends x_n, v_n (checked finite, one per coupling point) and returns
    /// the DEM side's F_n (N/m, one per coupling point). Afterwards the model applies F_n and
    /// advances to n+1.
    pub fn exchange(
        &mut self,
        time: f64,
        coords: Vec<[f64; 2]>,
        velocities: Vec<[f64; 2]>,
    ) -> Result<&[[f64; 2]], CouplingError> {
        self.clock.enter();
        let r = self.exchange_inner(time, coords, velocities);
        self.clock.leave();
        match r {
            Ok(()) => {
                self.clock.timings.steps += 1;
                self.next += 1;
                Ok(&self.forces)
            }
            Err(e) => Err(abort(&mut self.t, e)),
        }
    }

    fn exchange_inner(
        &mut self,
        time: f64,
        coords: Vec<[f64; 2]>,
        velocities: Vec<[f64; 2]>,
    ) -> Result<(), CouplingError> {
        let (n, n_points) = (self.next, self.n_points);
        self.working = n;
        if n >= self.end_step {
            return Err(CouplingError::Config(format!(
                "exchange for step {n} after the schedule's end step {}",
                self.end_step
            )));
        }
        if coords.len() != n_points || velocities.len() != n_points {
            return Err(CouplingError::Config(format!(
                "step {n}: the FDM side gives {} coordinates and {} velocities for {n_points} coupling points",
                coords.len(),
                velocities.len()
            )));
        }
        check_finite(n, "the FDM coupling-point coordinates", &coords)?;
        check_finite(n, "the FDM coupling-point velocities", &velocities)?;
        self.t
            .send(&Message::StepState(StepState {
                step: n,
                time,
                coords,
                velocities,
            }))
            .map_err(transport(n, "sending StepState"))?;
        let f = match self
            .t
            .recv()
            .map_err(transport(n, "waiting for StepForces"))?
        {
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
        if f.step != n {
            return Err(CouplingError::StepMismatch {
                step: n,
                got: f.step,
                what: "StepForces",
            });
        }
        if f.forces.len() != n_points {
            return Err(CouplingError::PointCount {
                step: n,
                what: "StepForces",
                got: f.forces.len(),
                expected: n_points,
            });
        }
        self.forces = f.forces;
        Ok(())
    }

    /// Reports a failure of our solver during `during` (e.g. "advance"): tells the peer and
    /// returns the error, naming the step the model was working on.
    pub fn fail(&mut self, during: &'static str, source: SideError) -> CouplingError {
        let e = CouplingError::Solver {
            step: self.working,
            side: Role::FdmServer,
            during,
            source,
        };
        abort(&mut self.t, e)
    }

    /// Ends the run: Finish to the DEM side, and its Finish back.
    pub fn finalize(mut self) -> Result<RunSummary, CouplingError> {
        self.clock.enter();
        let n = self.next;
        let r = (|| {
            self.t
                .send(&Message::Finish { step: n })
                .map_err(transport(n, "sending Finish"))?;
            match self
                .t
                .recv()
                .map_err(transport(n, "waiting for the client's Finish"))?
            {
                Message::Finish { step } if step == n => Ok(()),
                Message::Finish { step } => Err(CouplingError::StepMismatch {
                    step: n,
                    got: step,
                    what: "Finish",
                }),
                Message::Abort { step, reason } => Err(CouplingError::PeerAborted { step, reason }),
                other => Err(CouplingError::Unexpected {
                    step: n,
                    expected: "Finish",
                    got: kind_name(&other),
                }),
            }
        })();
        self.clock.leave();
        match r {
            Ok(()) => Ok(RunSummary {
                peer: self.peer,
                end_step: n,
                checkpoints: self.checkpoints,
                timings: self.clock.timings,
            }),
            Err(e) => Err(abort(&mut self.t, e)),
        }
    }
}

/// Drives an [`FdmSide`] through a participant: the strict loop of the module docs.
fn drive_fdm<S: FdmSide + ?Sized, T: Transport>(
    side: &mut S,
    mut p: FdmParticipant<T>,
) -> Result<RunSummary, CouplingError> {
    loop {
        if p.checkpoint_due().is_some() {
            p.checkpoint(|tag| side.checkpoint(tag))?;
        }
        if !p.is_coupling_ongoing() {
            break;
        }
        let (coords, velocities) = side.state();
        let time = side.time();
        let forces = p.exchange(time, coords, velocities)?;
        side.apply_forces(forces);
        if let Err(e) = side.advance() {
            return Err(p.fail("advance", e));
        }
    }
    p.finalize()
}

/// The whole FDM server run over a connected transport.
pub fn run_fdm<S: FdmSide + ?Sized, T: Transport>(
    side: &mut S,
    t: T,
    cfg: &SideConfig,
    sched: &Schedule,
) -> Result<RunSummary, CouplingError> {
    let p = FdmParticipant::initialize(t, cfg, side.interface(), side.step(), sched)?;
    drive_fdm(side, p)
}

/// Waits on `server` for the DEM client: accepts connections until one presents the run's
/// token (a stranger, a first frame that is not a valid hello, silence or a hang-up before the
/// hello: refused with an Abort when possible, and the server keeps listening, up to the
/// connect timeout). Once the token is accepted every later refusal (dt, role, ...) is final.
pub fn accept_fdm(
    server: &TcpServer,
    cfg: &SideConfig,
    interface: InterfaceDescription,
    step: u64,
    sched: &Schedule,
) -> Result<FdmParticipant<TcpTransport>, CouplingError> {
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
        match fdm_handshake(&mut t, cfg, step) {
            Ok(peer) => return FdmParticipant::after_handshake(t, peer, interface, step, sched),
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
                // not (yet) our client; drop it and keep listening
                last_refusal = e.to_string();
            }
            Err(e) => return Err(e),
        }
    }
}

/// The FDM server over TCP on a bound `server` ([`accept_fdm`], then the strict loop).
pub fn serve_fdm_tcp<S: FdmSide + ?Sized>(
    server: &TcpServer,
    side: &mut S,
    cfg: &SideConfig,
    sched: &Schedule,
) -> Result<RunSummary, CouplingError> {
    let p = accept_fdm(server, cfg, side.interface(), side.step(), sched)?;
    drive_fdm(side, p)
}

/// Binds `addr` and serves one coupled run (the `fdm-server serve` mode in one call).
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

/// What the DEM participant received.
#[derive(Debug)]
pub enum DemEvent<'a> {
    /// Step n: place the walls at `coords` with `velocities`, compute the contacts, advance,
    /// then call [`DemParticipant::send_contacts`].
    Step(&'a StepState),
    /// Save the full state under the tag, then call [`DemParticipant::ack_checkpoint`].
    Checkpoint(&'a Checkpoint),
    /// The run is over (our Finish has been sent); take [`DemParticipant::into_summary`].
    Finish,
}

/// The DEM client's participant, step by step (preCICE's shape: the solver keeps its loop).
///
/// ```text
/// let mut p = DemParticipant::initialize(transport, &cfg, model.step())?;
/// model.make_walls(p.interface());
/// loop {
///     match p.next_event()? {
///         DemEvent::Step(s) => { model.place_walls(&s.coords, &s.velocities);
///                                model.advance().map_err(|e| p.fail("advance", e))?;
///                                p.send_contacts(&model.wall_contacts())?; }
///         DemEvent::Checkpoint(c) => { model.save(&c.tag)...; p.ack_checkpoint()?; }
///         DemEvent::Finish => break,
///     }
/// }
/// let summary = p.into_summary();
/// ```
pub struct DemParticipant<T: Transport> {
    t: T,
    peer: Hello,
    desc: InterfaceDescription,
    slice_thickness: f64,
    /// The step expected next.
    next: u64,
    state: Option<StepState>,
    checkpoint: Option<Checkpoint>,
    checkpoints: Vec<Checkpoint>,
    forces: Vec<[f64; 2]>,
    finished: bool,
    clock: Clock,
}

impl<T: Transport> DemParticipant<T> {
    /// Hello both ways, then the interface description. `step` is the step the model is at.
    pub fn initialize(mut t: T, cfg: &SideConfig, step: u64) -> Result<Self, CouplingError> {
        let r = (|| {
            t.send(&Message::Hello(cfg.hello(Role::DemClient, step)))
                .map_err(transport(step, "sending Hello"))?;
            let peer = receive_hello(&mut t, cfg, Role::FdmServer, step)?;
            match t
                .recv()
                .map_err(transport(step, "waiting for InterfaceDescription"))?
            {
                Message::InterfaceDescription(d) => Ok((peer, d)),
                Message::Abort { step, reason } => Err(CouplingError::PeerAborted { step, reason }),
                other => Err(CouplingError::Unexpected {
                    step,
                    expected: "InterfaceDescription",
                    got: kind_name(&other),
                }),
            }
        })();
        match r {
            Ok((peer, desc)) => {
                let n = desc.ids.len();
                Ok(DemParticipant {
                    t,
                    peer,
                    desc,
                    slice_thickness: cfg.slice_thickness,
                    next: step,
                    state: None,
                    checkpoint: None,
                    checkpoints: Vec::new(),
                    forces: vec![[0.0; 2]; n],
                    finished: false,
                    clock: Clock::new(),
                })
            }
            Err(e) => Err(abort(&mut t, e)),
        }
    }

    pub fn peer(&self) -> &Hello {
        &self.peer
    }

    /// The coupling points and wall segments.
    pub fn interface(&self) -> &InterfaceDescription {
        &self.desc
    }

    /// The step expected next.
    pub fn step(&self) -> u64 {
        self.next
    }

    /// Waits for the server's next message.
    pub fn next_event(&mut self) -> Result<DemEvent<'_>, CouplingError> {
        self.clock.enter();
        let r = self.next_inner();
        self.clock.leave();
        match r {
            Ok(()) if self.finished => Ok(DemEvent::Finish),
            Ok(()) if self.state.is_some() => {
                Ok(DemEvent::Step(self.state.as_ref().expect("state")))
            }
            Ok(()) => Ok(DemEvent::Checkpoint(
                self.checkpoint.as_ref().expect("checkpoint"),
            )),
            Err(e) => Err(abort(&mut self.t, e)),
        }
    }

    fn next_inner(&mut self) -> Result<(), CouplingError> {
        let n = self.next;
        if self.finished || self.state.is_some() || self.checkpoint.is_some() {
            return Err(CouplingError::Config(format!(
                "step {n}: next_event called before answering the previous event"
            )));
        }
        match self
            .t
            .recv()
            .map_err(transport(n, "waiting for StepState"))?
        {
            Message::StepState(s) => {
                if s.step != n {
                    return Err(CouplingError::StepMismatch {
                        step: n,
                        got: s.step,
                        what: "StepState",
                    });
                }
                if s.coords.len() != self.desc.ids.len() {
                    return Err(CouplingError::PointCount {
                        step: n,
                        what: "StepState",
                        got: s.coords.len(),
                        expected: self.desc.ids.len(),
                    });
                }
                self.state = Some(s);
            }
            Message::CheckpointRequest(c) => {
                if c.step != n {
                    return Err(CouplingError::StepMismatch {
                        step: n,
                        got: c.step,
                        what: "CheckpointRequest",
                    });
                }
                self.checkpoint = Some(c);
            }
            Message::Finish { step } => {
                if step != n {
                    return Err(CouplingError::StepMismatch {
                        step: n,
                        got: step,
                        what: "Finish",
                    });
                }
                self.t
                    .send(&Message::Finish { step: n })
                    .map_err(transport(n, "sending Finish"))?;
                self.finished = true;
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
        Ok(())
    }

    /// Answers the current step: maps the wall contacts to nodal forces per metre (lever
    /// rule at the walls' positions x_n, divided by the slice thickness) and sends them.
    pub fn send_contacts(&mut self, contacts: &[SegmentContact]) -> Result<(), CouplingError> {
        self.clock.enter();
        let r = self.send_inner(contacts);
        self.clock.leave();
        match r {
            Ok(()) => {
                self.clock.timings.steps += 1;
                Ok(())
            }
            Err(e) => Err(abort(&mut self.t, e)),
        }
    }

    fn send_inner(&mut self, contacts: &[SegmentContact]) -> Result<(), CouplingError> {
        let n = self.next;
        let Some(s) = self.state.take() else {
            return Err(CouplingError::Config(format!(
                "step {n}: send_contacts without a StepState to answer"
            )));
        };
        segment_forces_to_points(
            contacts,
            &s.coords,
            &self.desc.segments,
            self.slice_thickness,
            &mut self.forces,
        )
        .map_err(|e| CouplingError::Mapping {
            step: n,
            reason: e.to_string(),
        })?;
        check_finite(n, "the DEM interface forces", &self.forces)?;
        // reuse the received message's buffer for the answer (no allocation per step)
        let mut forces = s.coords;
        forces.copy_from_slice(&self.forces);
        self.t
            .send(&Message::StepForces(StepForces { step: n, forces }))
            .map_err(transport(n, "sending StepForces"))?;
        self.next += 1;
        Ok(())
    }

    /// Acknowledges the current checkpoint request, after the state is saved.
    pub fn ack_checkpoint(&mut self) -> Result<(), CouplingError> {
        self.clock.enter();
        let n = self.next;
        let r = match self.checkpoint.take() {
            None => Err(CouplingError::Config(format!(
                "step {n}: ack_checkpoint without a CheckpointRequest"
            ))),
            Some(c) => self
                .t
                .send(&Message::CheckpointAck(c.clone()))
                .map_err(transport(n, "sending CheckpointAck"))
                .map(|()| self.checkpoints.push(c)),
        };
        self.clock.leave();
        r.map_err(|e| abort(&mut self.t, e))
    }

    /// Reports a failure of our solver (tells the peer, names the step).
    pub fn fail(&mut self, during: &'static str, source: SideError) -> CouplingError {
        let e = CouplingError::Solver {
            step: self.next,
            side: Role::DemClient,
            during,
            source,
        };
        abort(&mut self.t, e)
    }

    /// The run's summary, after [`DemEvent::Finish`].
    pub fn into_summary(self) -> RunSummary {
        RunSummary {
            peer: self.peer,
            end_step: self.next,
            checkpoints: self.checkpoints,
            timings: self.clock.timings,
        }
    }
}

/// Drives a [`DemSide`] through a participant.
fn drive_dem<S: DemSide + ?Sized, T: Transport>(
    side: &mut S,
    mut p: DemParticipant<T>,
) -> Result<RunSummary, CouplingError> {
    if let Err(e) = side.set_up_interface(p.interface()) {
        return Err(p.fail("setting up the interface walls", e));
    }
    loop {
        match p.next_event()? {
            DemEvent::Step(s) => {
                side.set_interface(&s.coords, &s.velocities);
                if let Err(e) = side.advance() {
                    return Err(p.fail("advance", e));
                }
                let contacts = side.interface_contacts();
                p.send_contacts(&contacts)?;
            }
            DemEvent::Checkpoint(c) => {
                let tag = c.tag.clone();
                if let Err(e) = side.checkpoint(&tag) {
                    return Err(p.fail("checkpoint", e));
                }
                p.ack_checkpoint()?;
            }
            DemEvent::Finish => return Ok(p.into_summary()),
        }
    }
}

/// The whole DEM client run over a connected transport: runs until the server's Finish.
pub fn run_dem<S: DemSide + ?Sized, T: Transport>(
    side: &mut S,
    t: T,
    cfg: &SideConfig,
) -> Result<RunSummary, CouplingError> {
    let p = DemParticipant::initialize(t, cfg, side.step())?;
    drive_dem(side, p)
}

/// The DEM client over TCP (the `dem-server connect` mode in one call).
pub fn connect_and_run_dem<S: DemSide + ?Sized>(
    addr: SocketAddr,
    opts: &TcpOptions,
    side: &mut S,
    cfg: &SideConfig,
) -> Result<RunSummary, CouplingError> {
    let t = TcpTransport::connect(addr, opts)
        .map_err(transport(side.step(), "connecting to the FDM server"))?;
    run_dem(side, t, cfg)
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
        drop(td); // the FDM side sees "closed" if the DEM side stopped early
        let f = h
            .join()
            .unwrap_or_else(|_| Err(CouplingError::Config("the FDM side panicked".into())));
        (f, d)
    })
}

/// A fresh run token: 32 hex digits from the operating system's random source. The launcher
/// makes one per run and hands it to both sides (ARCHITECTURE.md), e.g. in an environment variable.
pub fn random_token() -> std::io::Result<String> {
    use std::io::Read;
    let mut b = [0u8; 16];
    std::fs::File::open("/dev/urandom")?.read_exact(&mut b)?;
    Ok(b.iter().map(|x| format!("{x:02x}")).collect())
}

#[cfg(test)]
mod tests {
    #[test]
    fn schedule_every() {
        let s = super::Schedule::every(0, 10, 4);
        assert_eq!(s.checkpoint_at, vec![4, 8]);
        assert_eq!(super::Schedule::every(4, 12, 4).checkpoint_at, vec![8, 12]);
        assert!(super::Schedule::every(0, 10, 0).checkpoint_at.is_empty());
    }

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
