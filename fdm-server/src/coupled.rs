//! `fdm-server serve`: the FDM side of a coupled run (the paper's FLAC, section 2.3, Fig. 8),
//! and `plot-coupled`, the PNG of a finished run.

use anyhow::Context;
use coupling::cli::RunFlags;
use coupling::run::SideOutputs;
use coupling::{CouplingError, SideConfig, TcpServer};
use fdm_server::adapter::{FdmCoupled, FdmScenario};
use std::io::Write;
use std::path::Path;
use std::time::Duration;

pub fn serve(path: &Path, listen: &str, flags: RunFlags) -> anyhow::Result<u8> {
    let RunFlags {
        out,
        token: token_flag,
        timeout,
        threads,
        restart,
        resume,
    } = flags;
    let sc = FdmScenario::read(path).with_context(|| format!("scenario {}", path.display()))?;
    let start =
        coupling::run::RunStart::new(&sc.coupling, out, token_flag, timeout, restart, resume)?;
    let addr = listen
        .parse()
        .with_context(|| format!("--listen {listen:?} is not host:port"))?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(sc.fdm.solver.threads))
        .build()?;
    pool.install(|| {
        // a restart writes its histories beside the first run's, a resume goes on in OUT
        let carried = start.carried_history("fdm", sc.coupling.history_every)?;
        let coupling::run::RunStart {
            token,
            out,
            restart,
            opts,
            hist_dir,
            ..
        } = start;
        let mut side = FdmCoupled::new(&sc.coupling, &sc.fdm, Some(&hist_dir), &mut |m| {
            eprintln!("fdm: {m}")
        })
        .with_context(|| format!("scenario {}", path.display()))?;
        side.checkpoint_dir = Some(out.join("checkpoints"));
        if let Some(n) = restart {
            let flag = if resume { "--resume" } else { "--restart" };
            coupling::FdmSide::restore(&mut side, &coupling::checkpoint_tag(n))
                .map_err(|e| anyhow::anyhow!("{flag} {n}: {e}"))?;
            if resume {
                let (t, rows) = carried.unwrap_or_default();
                side.replay(&out, n, &t, &rows)?;
                eprintln!("fdm: resumed from checkpoint {n} ({} history rows kept)", rows.len());
            } else {
                eprintln!("fdm: restored checkpoint {n}");
            }
        }
        side.begin()?;
        let server = TcpServer::bind(addr, opts).map_err(|source| CouplingError::Transport {
            step: 0,
            what: "listening",
            source,
        })?;
        let local = server.local_addr().map_err(|source| CouplingError::Transport {
            step: 0,
            what: "listening",
            source,
        })?;
        // the address, then the output folder for a launcher that reads no TOML
        // (scripts/run-coupled.sh's closing plot); one write, so a reader that takes the
        // first line and closes the pipe cannot make the second fail
        {
            let mut so = std::io::stdout().lock();
            so.write_all(format!("LISTENING {local}\nOUTPUT {}\n", out.display()).as_bytes())?;
            so.flush()?;
        }
        let cfg = SideConfig::new(
            concat!("fdm-server ", env!("CARGO_PKG_VERSION")),
            side.dt,
            sc.coupling.slice_thickness,
            &token,
        );
        let sched = coupling::Schedule::every(
            restart.unwrap_or(0),
            sc.coupling.steps(),
            sc.coupling.checkpoint_every,
        );
        eprintln!(
            "fdm: {} zones, {} interface points, dt {:e} s, {} steps; waiting for the DEM client on {local}",
            side.model.grid.n_zones(),
            side.gps.len(),
            side.dt,
            sched.end_step
        );
        let bar = record::progress::bar(sched.end_step, &sc.name);
        bar.set_position(restart.unwrap_or(0));
        let b2 = bar.clone();
        // without a terminal (a log, CI) the bar is hidden: a line every 5 % with the ETA
        let (first, end) = (restart.unwrap_or(0), sched.end_step.max(1));
        let every = (end / 20).max(1);
        let started = std::time::Instant::now();
        let log_lines = !std::io::IsTerminal::is_terminal(&std::io::stderr());
        side.on_step = Some(Box::new(move |k| {
            b2.set_position(k);
            if log_lines && k % every == 0 && k > first {
                let el = started.elapsed().as_secs_f64();
                let eta = el * (end - k.min(end)) as f64 / (k - first) as f64;
                eprintln!(
                    "fdm: step {k}/{end} ({:.0} %), {el:.0} s elapsed, ETA {eta:.0} s",
                    100.0 * k as f64 / end as f64
                );
            }
        }));
        let t0 = std::time::Instant::now();
        let res = coupling::serve_fdm_tcp(&server, &mut side, &cfg, &sched);
        bar.finish_and_clear();
        // outputs are valid up to the last completed output step, whatever happened
        let fin = side.finish();
        let summary = res?;
        fin?;
        let t = summary.timings;
        let per = |d: Duration| 1e6 * d.as_secs_f64() / t.steps.max(1) as f64;
        let msg = format!(
            "fdm: {} in {:.2} s with {}; per step: solver {:.1} us, wire (incl. waiting for the DEM) {:.1} us",
            summary.steps_done(),
            t0.elapsed().as_secs_f64(),
            summary.peer.solver_name,
            per(t.solver),
            per(t.wire)
        );
        eprintln!("{msg}");
        std::fs::write(
            out.join("fdm_timings.txt"),
            format!("steps {}\nsolver_s {:.6}\nwire_s {:.6}\n", t.steps, t.solver.as_secs_f64(), t.wire.as_secs_f64()),
        )
        .ok();
        eprintln!("fdm: outputs in {}", out.display());
        Ok(0)
    })
}

/// PNG of sleeper displacement and subgrade surface stress against time, from the two
/// histories of a finished run.
pub fn plot(dir: &Path, stress_channel: &str) -> anyhow::Result<u8> {
    let fh = record::read_history(&dir.join("fdm_history.h5"))
        .with_context(|| format!("reading {}", dir.join("fdm_history.h5").display()))?;
    let dh = record::read_history(&dir.join("dem_history.h5"))
        .with_context(|| format!("reading {}", dir.join("dem_history.h5").display()))?;
    let ch = |h: &record::History, n: &str, f: &Path| -> anyhow::Result<Vec<f64>> {
        Ok(h.channel(n)
            .with_context(|| format!("{} has no channel {n:?}", f.display()))?
            .values
            .clone())
    };
    let uy: Vec<f64> = ch(&dh, "sleeper_uy", &dir.join("dem_history.h5"))?
        .iter()
        .map(|v| 1e3 * v)
        .collect();
    let wheel: Vec<f64> = ch(&dh, "wheel_force", &dir.join("dem_history.h5"))?
        .iter()
        .map(|v| 1e-3 * v)
        .collect();
    // a scenario without a probe named "surface" (the track's probe is "subgrade_mid"): the
    // first probe's syy (probe channels are `<probe>.syy`, line channels `<line>.<k>.syy`)
    let stress_channel = if fh.channel(stress_channel).is_some() {
        stress_channel.to_string()
    } else {
        fh.channels
            .iter()
            .map(|c| c.name.as_str())
            .find(|n| n.ends_with(".syy") && n.matches('.').count() == 1)
            .unwrap_or(stress_channel)
            .to_string()
    };
    let stress_channel = stress_channel.as_str();
    let syy: Vec<f64> = ch(&fh, stress_channel, &dir.join("fdm_history.h5"))?
        .iter()
        .map(|v| 1e-3 * v)
        .collect();
    use record::plot::{Panel, Series};
    let png = dir.join("coupled.png");
    record::plot::write_png(
        &png,
        &[
            Panel::new("Wheel-load pulse on the sleeper", "time (s)", "force (kN)")
                .with(Series::new("wheel force", dh.time.clone(), wheel)),
            Panel::new("Sleeper vertical displacement", "time (s)", "u_y (mm)").with(Series::new(
                "sleeper",
                dh.time.clone(),
                uy,
            )),
            Panel::new(
                "Subgrade surface stress under the sleeper",
                "time (s)",
                "s_yy (kPa, tension +)",
            )
            .with(Series::new(stress_channel, fh.time.clone(), syy)),
        ],
        1000,
        1000,
    )?;
    eprintln!("wrote {}", png.display());
    Ok(0)
}
