//! `coupling`: the participant both servers run, solver-agnostic.
//!
//! The paper couples PFC and FLAC through sockets, exchanging coordinates and velocities one
//! way and contact forces the other, every step, with the same dt (section 2.3, Fig. 8). Here:
//!
//! * [`FdmParticipant`] and [`DemParticipant`]: the participants step by step, in preCICE's
//!   shape (initialize, is-coupling-ongoing, exchange, checkpoint, finalize), for a solver
//!   that keeps its own loop; every protocol rule lives here;
//! * [`FdmSide`] and [`DemSide`]: the same as traits, for a solver that lets the participant
//!   drive: [`run_fdm`], [`run_dem`] over any [`Transport`]; [`listen_and_serve_fdm`] /
//!   [`connect_and_run_dem`] over TCP; [`run_in_process`] over the in-memory channel (the
//!   same code, so the two runs are bit-identical);
//! * [`mapping`]: the one place where segment contact forces become nodal forces per metre
//!   (lever rule, slice thickness);
//! * coordinated checkpoints ([`Schedule::checkpoint_at`]) and faults (peer death, timeouts,
//!   NaN, mismatched steps): [`CouplingError`]s naming the step, never a panic or a hang;
//! * [`run`]: the solver-free parts of a coupled run: the `[coupling]` section (the values
//!   both sides share, stated once), the split of a coupled scenario file into it and the
//!   solver halves, checkpoint files, restarts and the outputs both adapters write; the
//!   adapters themselves live beside their solvers (`fdm-server`, `dem-server`);
//! * [`toy`]: a Winkler bed and a rigid block, and what the tests and the coupling cases
//!   share around them (a step-counting side, a guard that kills a child process, the period
//!   of a trace), for tests and benchmarks.
//!
//! Wiring a server binary is a few lines:
//!
//! ```no_run
//! # use coupling::*;
//! # fn demo(my_fdm: &mut toy::WinklerBed, my_dem: &mut toy::RigidBlock) -> Result<(), CouplingError> {
//! let cfg = SideConfig::new("fdm 0.1", 5e-7, 1.3, "token-from-launcher");
//! let sched = Schedule { end_step: 1000, checkpoint_at: vec![500] };
//! listen_and_serve_fdm("127.0.0.1:7000".parse().unwrap(), TcpOptions::default(), my_fdm, &cfg, &sched)?;
//! // and on the other side:
//! let cfg = SideConfig::new("dem 0.1", 5e-7, 1.3, "token-from-launcher");
//! connect_and_run_dem("127.0.0.1:7000".parse().unwrap(), &TcpOptions::default(), my_dem, &cfg)?;
//! # Ok(()) }
//! ```

pub mod cli;
mod error;
pub mod mapping;
mod participant;
pub mod run;
pub mod toy;
pub mod transport;

pub use error::{CouplingError, SideError, TransportError};
pub use mapping::{segment_forces_to_points, SegmentContact};
pub use participant::{
    accept_fdm, checkpoint_tag, connect_and_run_dem, fdm_handshake, listen_and_serve_fdm,
    random_token, run_dem, run_fdm, run_in_process, serve_fdm_tcp, DemEvent, DemParticipant,
    DemSide, FdmParticipant, FdmSide, RunSummary, Schedule, SideConfig, Timings,
};
pub use transport::{mem_pair, MemTransport, TcpOptions, TcpServer, TcpTransport, Transport};
