//! `dem-server connect`: the DEM side of a coupled run (the paper's PFC, section 2.3, Fig. 8).

use anyhow::{Context, Result};
use coupling::cli::RunFlags;
use coupling::run::SideOutputs;
use coupling::SideConfig;
use dem_server::adapter::{DemCoupled, DemScenario};
use std::path::Path;
use std::time::Duration;

/// The thread count of `flags` is the caller's (it sizes the global pool before this runs).
pub fn connect(path: &Path, server: &str, flags: RunFlags) -> Result<i32> {
    let RunFlags {
        out,
        token: token_flag,
        timeout,
        restart,
        resume,
        ..
    } = flags;
    let sc = DemScenario::read(path).with_context(|| format!("scenario {}", path.display()))?;
    let start =
        coupling::run::RunStart::new(&sc.coupling, out, token_flag, timeout, restart, resume)?;
    let addr = server
        .parse()
        .with_context(|| format!("--server {server:?} is not host:port"))?;
    // a restart writes its histories beside the first run's, a resume goes on in OUT
    let carried = start.carried_history("dem", sc.coupling.history_every)?;
    let coupling::run::RunStart {
        token,
        out,
        restart,
        opts,
        hist_dir,
        ..
    } = start;
    let mut side = DemCoupled::new(&sc.coupling, &sc.dem, sc.wheel.as_ref(), Some(&hist_dir))
        .with_context(|| format!("scenario {}", path.display()))?;
    side.checkpoint_dir = Some(out.join("checkpoints"));
    if let Some(n) = restart {
        let flag = if resume { "--resume" } else { "--restart" };
        coupling::DemSide::restore(&mut side, &coupling::checkpoint_tag(n))
            .map_err(|e| anyhow::anyhow!("{flag} {n}: {e}"))?;
        if resume {
            let (t, rows) = carried.unwrap_or_default();
            side.replay(&out, n, &t, &rows)?;
            eprintln!(
                "dem: resumed from checkpoint {n} ({} history rows kept)",
                rows.len()
            );
        } else {
            eprintln!("dem: restored checkpoint {n}");
        }
    }
    side.begin()?;
    let cfg = SideConfig::new(
        concat!("dem-server ", env!("CARGO_PKG_VERSION")),
        side.dt,
        sc.coupling.slice_thickness,
        &token,
    );
    let rate = if side.substeps > 1 {
        format!(
            ", {} DEM steps of {:e} s per exchange",
            side.substeps, side.dem_dt
        )
    } else {
        String::new()
    };
    eprintln!(
        "dem: {} disks, {} bodies, dt {:e} s{rate}; connecting to {addr}",
        side.world.disks.len(),
        side.world.bodies.len(),
        side.dt
    );
    let t0 = std::time::Instant::now();
    let res = coupling::connect_and_run_dem(addr, &opts, &mut side, &cfg);
    let fin = side.finish();
    let summary = res?;
    fin?;
    let t = summary.timings;
    let per = |d: Duration| 1e6 * d.as_secs_f64() / t.steps.max(1) as f64;
    eprintln!(
        "dem: {} in {:.2} s with {}; per step: solver {:.1} us, wire (incl. waiting for the FDM) {:.1} us",
        summary.steps_done(),
        t0.elapsed().as_secs_f64(),
        summary.peer.solver_name,
        per(t.solver),
        per(t.wire)
    );
    let frozen = &side.pipe.frozen;
    if !frozen.is_empty() {
        eprintln!(
            "dem: warning: {} bodies left the model below y = {} m and were held there \
             (bodies {:?}{})",
            frozen.len(),
            side.params.freeze_below.unwrap_or(f64::NAN),
            &frozen[..frozen.len().min(20)],
            if frozen.len() > 20 { ", ..." } else { "" }
        );
    }
    std::fs::write(
        out.join("dem_timings.txt"),
        format!(
            "steps {}\nsolver_s {:.6}\nwire_s {:.6}\nrebuilds {}\nfrozen_bodies {}\n{}",
            t.steps,
            t.solver.as_secs_f64(),
            t.wire.as_secs_f64(),
            side.pipe.timers.rebuilds,
            frozen.len(),
            side.pipe.timers.report()
        ),
    )
    .ok();
    eprintln!("dem: outputs in {}", out.display());
    Ok(0)
}
