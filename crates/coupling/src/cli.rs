//! What both server binaries need around a coupled run, kept in one place so the two sides
//! cannot drift apart: the run token, the timeout flag, and exit codes by cause (ARCHITECTURE.md:
//! 2 bad input or a refused handshake, 4 non-finite state, 5 internal, 6 wire fault).

use crate::{CouplingError, TcpOptions};
use std::path::PathBuf;
use std::time::Duration;

/// The flags of a coupled run that both servers take (`fdm-server serve`, `dem-server
/// connect`), declared once so that the two sides' command lines cannot drift apart.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct RunFlags {
    /// Output folder (default: coupling.output_dir).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Run token (default: the DFCP_TOKEN environment variable).
    #[arg(long)]
    pub token: Option<String>,
    /// Receive and connect timeout, s (default: coupling.timeout).
    #[arg(long)]
    pub timeout: Option<f64>,
    /// Threads (default: fdm.solver.threads on the FDM side, all cores on the DEM side).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Restart from the coordinated checkpoint of this step (OUT/checkpoints); outputs in
    /// OUT/restart-<step>.
    #[arg(long)]
    pub restart: Option<u64>,
    /// Continue from the newest checkpoint both sides completed in OUT/checkpoints: the
    /// histories in OUT go on as if the run had not stopped (the earlier ones are kept as
    /// *_history.before-resume-<step>.h5), snapshots as the series <side>_resume<step>.pvd.
    #[arg(long, conflicts_with = "restart")]
    pub resume: bool,
}

/// The run token: the flag, else `DFCP_TOKEN` (set by scripts/run-coupled.sh, which makes a
/// fresh one per run and hands it to both sides, off the command line).
pub fn run_token(flag: Option<String>) -> Result<String, CouplingError> {
    match flag.or_else(|| std::env::var("DFCP_TOKEN").ok()) {
        Some(t) if !t.is_empty() => Ok(t),
        _ => Err(CouplingError::Config(
            "no run token: pass --token or set DFCP_TOKEN (the launcher hands the same one to both sides)"
                .into(),
        )),
    }
}

/// Applies a `--timeout SECONDS` flag to both the frame and the connect timeouts.
pub fn apply_timeout(opts: &mut TcpOptions, secs: Option<f64>) -> Result<(), CouplingError> {
    if let Some(t) = secs {
        if !(t.is_finite() && t > 0.0) {
            return Err(CouplingError::Config(format!(
                "--timeout must be a positive number of seconds, got {t}"
            )));
        }
        opts.timeout = Duration::from_secs_f64(t);
        opts.connect_timeout = Duration::from_secs_f64(t);
    }
    Ok(())
}

impl CouplingError {
    /// The process exit code for this error.
    pub fn exit_code(&self) -> u8 {
        use CouplingError::*;
        match self {
            Handshake { .. } | Config(_) => 2,
            PeerAborted { reason, .. } if reason.contains("handshake refused") => 2,
            NonFinite { .. } | Solver { .. } => 4,
            Mapping { .. } => 5,
            _ => 6,
        }
    }
}

/// The exit code of the first coupling error (or coupled-scenario error: 2) among an error's
/// causes, e.g. `exit_code(err.chain())` for an `anyhow::Error`; `None` when there is none.
pub fn exit_code<'a>(
    causes: impl IntoIterator<Item = &'a (dyn std::error::Error + 'static)>,
) -> Option<u8> {
    for c in causes {
        if c.downcast_ref::<crate::run::ScenarioError>().is_some() {
            return Some(2);
        }
        if let Some(e) = c.downcast_ref::<CouplingError>() {
            return Some(e.exit_code());
        }
    }
    None
}

/// An error and its causes, each once, joined by ": " (a coupling error already quotes its
/// source, so printing the whole chain naively repeats it), e.g. `error_text(err.chain())`.
pub fn error_text<'a>(
    causes: impl IntoIterator<Item = &'a (dyn std::error::Error + 'static)>,
) -> String {
    let mut out = String::new();
    for c in causes {
        let s = c.to_string();
        if !out.contains(&s) {
            if !out.is_empty() {
                out.push_str(": ");
            }
            out.push_str(&s);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_by_cause() {
        let e = CouplingError::Config("x".into());
        assert_eq!(
            exit_code([&e as &(dyn std::error::Error + 'static)]),
            Some(2)
        );
        let e = CouplingError::PeerAborted {
            step: 3,
            reason: "solver blew up".into(),
        };
        assert_eq!(e.exit_code(), 6);
        let io = std::io::Error::other("not coupling");
        assert_eq!(exit_code([&io as &(dyn std::error::Error + 'static)]), None);
        let mut o = TcpOptions::default();
        assert!(apply_timeout(&mut o, Some(-1.0)).is_err());
        apply_timeout(&mut o, Some(2.5)).unwrap();
        assert_eq!(o.timeout, Duration::from_millis(2500));
        assert!(run_token(Some("abc".into())).is_ok_and(|t| t == "abc"));
        let inner = std::io::Error::other("peer gone");
        let outer = CouplingError::Config("step 3: peer gone".into());
        let chain: [&(dyn std::error::Error + 'static); 2] = [&outer, &inner];
        assert_eq!(error_text(chain), "step 3: peer gone");
    }
}
