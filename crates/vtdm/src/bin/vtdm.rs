//! `vtdm run SCENARIO.toml --out FILE.h5` (also writes FILE.csv and FILE.png),
//! `vtdm verify --out target/verify/vtdm.json`, `vtdm bench`,
//! `vtdm rose --mode-half-wavelength 0.15` (the two ROSE comparison cases at one resolution).
//! Exit codes: 0 ok, 1 verification failure, 2 input error, 3 I/O error, 4 non-finite state.

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};
use std::time::Instant;
use vtdm::error::VtdmError;
use vtdm::output::Probes;
use vtdm::scenario::Scenario;

#[derive(Parser)]
#[command(
    name = "vtdm",
    about = "Vehicle-track coupled dynamics (Zhai): wheel-rail forces and track response"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run a scenario; writes HDF5 (--out), CSV and PNG beside it.
    Run {
        scenario: PathBuf,
        #[arg(long)]
        out: PathBuf,
        /// Override run.duration (s), e.g. for a short smoke run.
        #[arg(long)]
        duration: Option<f64>,
        /// Skip the PNG plot.
        #[arg(long)]
        no_plot: bool,
    },
    /// Run the verification suite and write the JSON report.
    Verify {
        #[arg(long, default_value = "target/verify/vtdm.json")]
        out: PathBuf,
    },
    /// The two ROSE comparison cases (dip peak, sleeper-passing ripple) at one rail resolution,
    /// for the convergence table of docs/verification.md.
    Rose {
        /// Shortest modal half wavelength, m (default: vtdm's default resolution).
        #[arg(long)]
        mode_half_wavelength: Option<f64>,
    },
    /// Time a 1 s passage of the paper's vehicle over the paper's track.
    Bench {
        /// Repetitions (the fastest is reported).
        #[arg(long, default_value_t = 3)]
        repeat: usize,
    },
}

fn exit_code(e: &anyhow::Error) -> i32 {
    match e.downcast_ref::<VtdmError>() {
        Some(VtdmError::Invalid { .. }) | Some(VtdmError::File { .. }) => 2,
        Some(VtdmError::Record(_)) => 3,
        Some(VtdmError::NonFinite { .. }) => 4,
        _ => 1,
    }
}

fn main() {
    let cli = Cli::parse();
    let res = match cli.cmd {
        Cmd::Run {
            scenario,
            out,
            duration,
            no_plot,
        } => cmd_run(&scenario, &out, duration, no_plot),
        Cmd::Verify { out } => cmd_verify(&out),
        Cmd::Bench { repeat } => cmd_bench(repeat),
        Cmd::Rose {
            mode_half_wavelength,
        } => cmd_rose(mode_half_wavelength),
    };
    if let Err(e) = res {
        eprintln!("vtdm: error: {}", record::chain_message(e.as_ref()));
        std::process::exit(exit_code(&e));
    }
}

fn cmd_run(path: &Path, out: &Path, duration: Option<f64>, no_plot: bool) -> Result<()> {
    let mut sc = Scenario::from_file(path)?;
    if let Some(d) = duration {
        sc.run.duration = d;
    }
    let (model, plan) = sc.build()?;
    let mut probes = Probes::new(&model, &plan.sensors);
    let names: Vec<(String, String)> = probes
        .channels()
        .iter()
        .map(|(a, b)| (a.to_string(), b.to_string()))
        .collect();
    let chans: Vec<(&str, &str)> = names
        .iter()
        .map(|(a, b)| (a.as_str(), b.as_str()))
        .collect();
    let mut w = record::HistoryWriter::create(out, &chans)
        .with_context(|| format!("creating {}", out.display()))?;
    w.set_attr("scenario", &path.display().to_string())?;
    w.set_attr(
        "conventions",
        "P1..P4 wheel-rail forces (compression positive), x1..x4 wheel positions along the rail model; \
         *_uy displacements upward positive; rail_moment sagging positive; forces compression positive",
    )?;
    w.set_attr("model_length_m", &format!("{}", model.length))?;
    w.set_attr("modes", &format!("{}", model.n_modes))?;
    w.set_attr("sleepers", &format!("{}", model.n_sleepers()))?;
    w.set_attr("dt_s", &format!("{:e}", plan.dt))?;
    w.set_attr("speed_m_s", &format!("{}", model.speed))?;
    let bar = record::progress::bar(plan.steps as u64, "vtdm");
    let mut hist = record::History {
        time: Vec::new(),
        channels: names
            .iter()
            .map(|(n, u)| record::Channel {
                name: n.clone(),
                unit: u.clone(),
                values: Vec::new(),
            })
            .collect(),
    };
    let mut last_flush = Instant::now();
    let t0 = Instant::now();
    let mut io_err: Option<record::RecordError> = None;
    vtdm::run(
        &model,
        plan.integrator,
        plan.dt,
        plan.steps,
        plan.every,
        &mut |s| {
            let row = probes.row(&model, s);
            hist.time.push(s.time);
            for (c, v) in hist.channels.iter_mut().zip(row) {
                c.values.push(*v);
            }
            if let Err(e) = w.append(s.time, row) {
                io_err.get_or_insert(e);
            }
            if last_flush.elapsed().as_secs_f64() > 2.0 {
                let _ = w.flush();
                last_flush = Instant::now();
            }
            bar.set_position(s.step as u64);
            Ok(())
        },
    )?;
    bar.finish_and_clear();
    if let Some(e) = io_err {
        return Err(e.into());
    }
    w.finish()?;
    let csv = out.with_extension("csv");
    hist.write_csv(&csv)?;
    let p = hist
        .channel("P1")
        .map(|c| c.values.clone())
        .unwrap_or_default();
    let peak = (1..=4)
        .filter_map(|j| hist.channel(&format!("P{j}")))
        .flat_map(|c| c.values.iter().copied())
        .fold(0.0f64, f64::max);
    eprintln!(
        "vtdm: {} steps of {:.2e} s in {:.2} s wall; {} samples; peak wheel force {:.1} kN; wrote {}, {}",
        plan.steps,
        plan.dt,
        t0.elapsed().as_secs_f64(),
        p.len(),
        peak / 1e3,
        out.display(),
        csv.display()
    );
    if !no_plot {
        let png = out.with_extension("png");
        // The raw forces carry the 0.04 m short wave (556 Hz at 80 km/h) and the Hertz contact's
        // ringing, which fill the plot; the upper panel shows them low-passed (zero phase) so the
        // four wheelsets' slow fluctuation about the static load reads like the paper's Fig. 9,
        // the lower panel P1 unfiltered.
        let n = hist.time.len();
        let rate = if n > 1 {
            (n - 1) as f64 / (hist.time[n - 1] - hist.time[0])
        } else {
            0.0
        };
        let cutoff = 100.0;
        let lp = if rate > 4.0 * cutoff {
            Some(record::signal::LowPass::butterworth(2, cutoff, rate)?)
        } else {
            None
        };
        let mut smooth = record::plot::Panel::new(
            &format!("Wheel-rail forces, low-passed at {cutoff} Hz (cf. paper Fig. 9)"),
            "time (s)",
            "wheel-rail force (kN)",
        );
        let mut raw =
            record::plot::Panel::new("P1 unfiltered", "time (s)", "wheel-rail force (kN)");
        for j in 1..=4 {
            if let Some(c) = hist.channel(&format!("P{j}")) {
                let kn: Vec<f64> = c.values.iter().map(|v| v / 1e3).collect();
                let shown = match &lp {
                    Some(f) => f.apply_zero_phase(&kn),
                    None => kn.clone(),
                };
                smooth = smooth.with(record::plot::Series::new(
                    &format!("P{j}"),
                    hist.time.clone(),
                    shown,
                ));
                if j == 1 {
                    raw = raw.with(record::plot::Series::new("P1", hist.time.clone(), kn));
                }
            }
        }
        let panel = [smooth, raw];
        record::plot::write_png(&png, &panel, 1200, 800)?;
        eprintln!("vtdm: wrote {}", png.display());
    }
    Ok(())
}

fn cmd_verify(out: &Path) -> Result<()> {
    let report = vtdm::verify::run_all()?;
    println!("{}", report.table());
    report.write_json(out)?;
    eprintln!("vtdm: wrote {}", out.display());
    if !report.all_pass() {
        anyhow::bail!("{} verification case(s) failed", report.failures().len());
    }
    Ok(())
}

fn cmd_bench(repeat: usize) -> Result<()> {
    let r = vtdm::verify::bench(repeat.max(1))?;
    println!("{r}");
    Ok(())
}

fn cmd_rose(mode_half_wavelength: Option<f64>) -> Result<()> {
    let h = mode_half_wavelength
        .unwrap_or_else(|| vtdm::params::TrackParams::default().mode_half_wavelength);
    let t0 = Instant::now();
    let (peak, m) = vtdm::verify::rose_dip_peak(h)?;
    let (ripple, m2) = vtdm::verify::rose_sleeper_ripple(h)?;
    println!(
        "mode_half_wavelength {h} m: rose_dip_peak_p1 {peak:.0} N ({} modes, l = {} m; ROSE \
         237260 N), rose_sleeper_ripple {ripple:.0} N ({} modes, l = {} m; ROSE 942 N), \
         {:.1} s wall",
        m.n_modes,
        m.length,
        m2.n_modes,
        m2.length,
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}
