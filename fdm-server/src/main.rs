//! `fdm-server`: the FDM side of a run.
//!
//! - `fdm-server run SCENARIO.toml [--out DIR] [--threads N]`: geostatic and dynamic stages of a
//!   scenario with histories (HDF5) and snapshots (VTU/PVD).
//! - `fdm-server verify --out target/verify/fdm.json`: the verification suite (issue 2's table).
//! - `fdm-server bench [--steps N]`: zone-steps per second on the paper's block at 1 and 2 threads.
//! - `fdm-server refine`: the mesh-refinement study of docs/verification.md.
//!
//! Exit codes: 0 success, 1 a verification case failed, 2 bad input (scenario, arguments),
//! 3 I/O or output error, 4 non-finite state or no convergence, 5 internal error.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;
use clap::{Parser, Subcommand};
use fdm::{FdmError, Stage};

mod coupled;

#[derive(Parser)]
#[command(
    name = "fdm-server",
    version,
    about = "FLAC-style explicit finite-difference continuum (subgrade)"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run a scenario standalone.
    Run {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Output folder (default: output.dir of the scenario, or out/NAME).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Threads (default: solver.threads of the scenario, 0 = all cores).
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Run the verification suite and write its JSON report.
    Verify {
        /// Report path.
        #[arg(long, default_value = "target/verify/fdm.json")]
        out: PathBuf,
    },
    /// Zone-steps per second of the paper's block at 1 and 2 threads.
    Bench {
        /// Steps per measurement.
        #[arg(long, default_value_t = 400)]
        steps: u64,
        /// Scenario of the block (default scenarios/fdm/paper-block.toml).
        #[arg(long, default_value = "scenarios/fdm/paper-block.toml")]
        scenario: PathBuf,
        /// Thread counts to measure.
        #[arg(long, value_delimiter = ',', default_value = "1,2")]
        threads: Vec<usize>,
        /// Pipelines to measure: staged, fused (zone by zone), lanes (fused, four elastic
        /// zones at a time where the processor has AVX2: what runs use).
        #[arg(long, value_delimiter = ',', default_value = "staged,fused,lanes")]
        pipeline: Vec<String>,
    },
    /// Serve a coupled scenario: the FDM side, waiting for `dem-server connect`.
    Serve {
        /// Coupled scenario file (TOML with [coupling] and [fdm]; other tables are not read).
        scenario: PathBuf,
        /// Address to listen on (port 0: the OS picks; printed as `LISTENING host:port`).
        #[arg(long, default_value = "127.0.0.1:0")]
        listen: String,
        #[command(flatten)]
        run: coupling::cli::RunFlags,
    },
    /// PNG of a finished coupled run (sleeper displacement, subgrade surface stress).
    PlotCoupled {
        /// Output folder of the run.
        dir: PathBuf,
        /// FDM history channel of the surface stress.
        #[arg(long, default_value = "surface.syy")]
        stress: String,
    },
    /// Mesh-refinement study (error against zone size) for Flamant, the P-wave and the Rayleigh-wave speed.
    Refine {
        /// Only this study: flamant, pwave or rayleigh (default: all).
        #[arg(long)]
        only: Option<String>,
    },
}

fn exit_code(e: &anyhow::Error) -> u8 {
    match e.downcast_ref::<FdmError>() {
        Some(
            FdmError::Scenario { .. }
            | FdmError::Parse(_)
            | FdmError::TimeStep { .. }
            | FdmError::UnknownGroup(_)
            | FdmError::Input(_),
        ) => 2,
        Some(FdmError::Io { .. } | FdmError::Record(_)) => 3,
        Some(FdmError::NonFinite { .. } | FdmError::NotConverged { .. }) => 4,
        None => 5,
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let res = match cli.cmd {
        Cmd::Run {
            scenario,
            out,
            threads,
        } => run(&scenario, out, threads),
        Cmd::Verify { out } => verify(&out),
        Cmd::Bench {
            steps,
            scenario,
            threads,
            pipeline,
        } => bench(&scenario, steps, &threads, &pipeline),
        Cmd::Refine { only } => refine(only.as_deref()),
        Cmd::Serve {
            scenario,
            listen,
            run,
        } => coupled::serve(&scenario, &listen, run),
        Cmd::PlotCoupled { dir, stress } => coupled::plot(&dir, &stress),
    };
    match res {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            eprintln!(
                "fdm-server: error: {}",
                coupling::cli::error_text(e.chain())
            );
            ExitCode::from(coupling::cli::exit_code(e.chain()).unwrap_or_else(|| exit_code(&e)))
        }
    }
}

fn pool(threads: usize) -> anyhow::Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("cannot start the thread pool")
}

fn run(path: &Path, out: Option<PathBuf>, threads: Option<usize>) -> anyhow::Result<u8> {
    let checked = fdm::scenario::Scenario::read(path)
        .and_then(|s| s.check())
        .map_err(anyhow::Error::from)
        .with_context(|| format!("scenario {}", path.display()))?;
    let threads = threads.unwrap_or(checked.scenario.solver.threads);
    let pool = pool(threads)?;
    let name = checked.scenario.name.clone();
    let mut bar: Option<indicatif::ProgressBar> = None;
    let summary = pool.install(|| {
        fdm::run::run(
            &checked,
            out.as_deref(),
            &mut |msg| eprintln!("{msg}"),
            &mut |k, total| {
                let b = bar.get_or_insert_with(|| record::progress::bar(total, &name));
                b.set_position(k);
            },
        )
    });
    if let Some(b) = bar {
        b.finish();
    }
    let summary = summary
        .map_err(anyhow::Error::from)
        .with_context(|| format!("scenario {}", path.display()))?;
    for f in &summary.files {
        eprintln!("wrote {}", f.display());
    }
    Ok(0)
}

fn verify(out: &Path) -> anyhow::Result<u8> {
    let t = Instant::now();
    let mut report = record::Report::new("fdm");
    let cases = fdm::verify::all_cases()?;
    for c in cases {
        report.push(c);
    }
    print!("{}", report.table());
    report
        .write_json(out)
        .with_context(|| format!("writing {}", out.display()))?;
    eprintln!(
        "wrote {} ({:.1} s)",
        out.display(),
        t.elapsed().as_secs_f64()
    );
    Ok(if report.all_pass() { 0 } else { 1 })
}

fn bench(
    path: &Path,
    steps: u64,
    threads_list: &[usize],
    pipelines: &[String],
) -> anyhow::Result<u8> {
    let mut pipes = Vec::new();
    for p in pipelines {
        pipes.push(match p.as_str() {
            "staged" => (fdm::Pipeline::Staged, true, "staged"),
            "fused" => (fdm::Pipeline::Fused, true, "fused"),
            "lanes" => (fdm::Pipeline::Fused, false, "lanes"),
            o => anyhow::bail!(FdmError::Input(format!(
                "unknown pipeline {o:?} (known: staged, fused, lanes)"
            ))),
        });
    }
    let checked = fdm::scenario::Scenario::read(path)
        .and_then(|s| s.check())
        .map_err(anyhow::Error::from)
        .with_context(|| format!("scenario {}", path.display()))?;
    // the dynamic stage's configuration without the geostatic solve: speed does not depend on
    // the stress values of elastic zones
    let mut sc = checked.clone();
    sc.scenario.geostatic.enabled = Some(false);
    for m in sc.materials.iter_mut() {
        m.modulus_law = None;
    }
    let prepared = fdm::run::prepare(&sc, &mut |_| {})?;
    let zones = prepared.model.grid.n_zones();
    println!(
        "paper block: {zones} zones, {} grid points, dt {:.3e} s, {steps} steps per run, mode {:?}, damping {:?}",
        prepared.model.grid.n_gp(),
        prepared.dt,
        prepared.model.mode,
        prepared.model.damping
    );
    if pipes.iter().any(|p| p.2 == "lanes") && !fdm::lanes::avx2() {
        println!("lanes: this processor has no AVX2, so lanes run zone by zone");
    }
    for &(pipeline, scalar, name) in &pipes {
        for &threads in threads_list {
            let mut m = prepared.model.clone();
            m.pipeline = pipeline;
            m.scalar_zones = scalar;
            let dt = prepared.dt;
            let wall = pool(threads)?.install(|| {
                for _ in 0..20 {
                    m.step(dt);
                }
                m.timers = Default::default();
                let t = Instant::now();
                for _ in 0..steps {
                    m.step(dt);
                }
                t.elapsed().as_secs_f64()
            });
            let zs = zones as f64 * steps as f64;
            let rate = zs / wall;
            let mut parts: Vec<String> = Vec::new();
            if pipeline == fdm::Pipeline::Fused {
                parts.push(format!(
                    "zone_pass {:.1} ns",
                    1e9 * m.timers.zone_pass.as_secs_f64() / zs
                ));
            }
            for s in Stage::ALL {
                let t = m.timers.stage[s as usize].as_secs_f64();
                if t > 0.0 {
                    parts.push(format!("{} {:.1} ns", s.name(), 1e9 * t / zs));
                }
            }
            println!(
                "{name} threads {threads}: {:.2} M zone-steps/s ({:.1} ns per zone-step; {})",
                rate / 1e6,
                1e9 / rate,
                parts.join(", ")
            );
        }
    }
    Ok(0)
}

fn refine(only: Option<&str>) -> anyhow::Result<u8> {
    if let Some(o) = only {
        if !["flamant", "pwave", "rayleigh"].contains(&o) {
            anyhow::bail!(FdmError::Input(format!(
                "unknown study {o:?} (known: flamant, pwave, rayleigh)"
            )));
        }
    }
    let want = |s: &str| only.is_none_or(|o| o == s);
    println!("| case | zone size (m) | value | reference | rel. error |");
    println!("|---|---|---|---|---|");
    for dx in [0.2, 0.1, 0.05].into_iter().filter(|_| want("flamant")) {
        for c in fdm::verify::flamant_cases(dx)? {
            println!(
                "| {} | {dx} | {:.1} | {:.1} | {:.4} |",
                c.name, c.value, c.reference, c.rel_error
            );
        }
    }
    for dy in [0.4, 0.2, 0.1, 0.05].into_iter().filter(|_| want("pwave")) {
        let c = fdm::verify::pwave_speed(dy)?;
        println!(
            "| {} | {dy} | {:.3} | {:.3} | {:.5} |",
            c.name, c.value, c.reference, c.rel_error
        );
    }
    for dx in [0.4, 0.2, 0.1].into_iter().filter(|_| want("rayleigh")) {
        let c = fdm::verify::rayleigh_wave_speed(dx)?;
        println!(
            "| {} | {dx} | {:.3} | {:.3} | {:.5} |",
            c.name, c.value, c.reference, c.rel_error
        );
    }
    Ok(0)
}
