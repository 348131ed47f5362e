//! `dem-server run SCENARIO.toml`: builds the model, steps it with a progress bar, and writes
//! histories (HDF5: clump velocities and accelerations, wall forces, rail bond moments,
//! measurement circles) and snapshots (VTU/PVD: disks as points with radius, body and
//! clump/cluster ids; contact forces as lines, the force chains of the paper's Figs. 6, 25).

use anyhow::{Context, Result};
use dem::scenario::Model;
use dem::{DemPipeline, DemWorld, NONE};
use record::{CellKind, Field, HistoryWriter, Piece, PvdSeries};
use std::path::Path;

/// History channels of a model: (name, unit).
fn channels(m: &Model) -> Vec<(String, String)> {
    let mut c = vec![("kinetic_energy".to_string(), "J".to_string())];
    for (n, _) in &m.clumps {
        for (q, u) in [
            ("vx", "m/s"),
            ("vy", "m/s"),
            ("ax", "m/s2"),
            ("ay", "m/s2"),
            ("y", "m"),
        ] {
            c.push((format!("{n}_{q}"), u.to_string()));
        }
    }
    for (n, _) in &m.walls {
        c.push((format!("wall_{n}_fx"), "N".into()));
        c.push((format!("wall_{n}_fy"), "N".into()));
    }
    if !m.rail.is_empty() {
        c.push(("rail_moment_max".into(), "N m".into()));
        c.push(("rail_moment_min".into(), "N m".into()));
        c.push(("rail_accel_y_max_abs".into(), "m/s2".into()));
    }
    for (n, _) in &m.circles {
        for (q, u) in [
            ("porosity", "-"),
            ("sxx", "Pa"),
            ("syy", "Pa"),
            ("sxy", "Pa"),
        ] {
            c.push((format!("{n}_{q}"), u.to_string()));
        }
    }
    c
}

fn row(m: &Model, w: &DemWorld) -> Vec<f64> {
    let mut v = vec![w.kinetic_energy()];
    for (_, b) in &m.clumps {
        let b = *b;
        v.extend([
            w.bodies.vel[b][0],
            w.bodies.vel[b][1],
            w.bodies.accel[b][0],
            w.bodies.accel[b][1],
            w.bodies.pos[b][1],
        ]);
    }
    for (_, k) in &m.walls {
        v.extend(w.walls.force[*k]);
    }
    if !m.rail.is_empty() {
        let mom = w.bonds.state.iter().map(|s| s.moment);
        v.push(mom.clone().fold(f64::NEG_INFINITY, f64::max));
        v.push(mom.fold(f64::INFINITY, f64::min));
        v.push(
            m.rail
                .iter()
                .map(|&d| w.bodies.accel[w.disks.body[d as usize] as usize][1].abs())
                .fold(0.0, f64::max),
        );
    }
    for (_, c) in &m.circles {
        let s = c.stress(w);
        v.extend([c.porosity(w), s[0], s[1], s[2]]);
    }
    v
}

/// Disks as vertices with radius, body, clump/cluster id and velocity.
pub fn disk_piece(w: &DemWorld) -> Piece {
    let mut p = Piece::vertices(w.disks.pos.clone());
    let body: Vec<f64> = w.disks.body.iter().map(|&b| b as f64).collect();
    let group: Vec<f64> = w
        .disks
        .body
        .iter()
        .map(|&b| {
            let g = w.bodies.group[b as usize];
            if g == NONE {
                -1.0
            } else {
                g as f64
            }
        })
        .collect();
    let vel: Vec<[f64; 2]> = w
        .disks
        .body
        .iter()
        .map(|&b| w.bodies.vel[b as usize])
        .collect();
    p.point_data = vec![
        Field::scalar("radius", w.disks.radius.clone()),
        Field::scalar("body_id", body),
        Field::scalar("group_id", group),
        Field::vector2("velocity", &vel),
    ];
    p
}

/// Active disk-disk contacts as lines between the disk centres with the force magnitude
/// and vector (the force chains).
pub fn contact_piece(w: &DemWorld) -> Piece {
    let mut points = Vec::new();
    let mut cells = Vec::new();
    let mut mag = Vec::new();
    let mut vecs = Vec::new();
    for (c, f) in w
        .contacts
        .disk
        .iter()
        .zip(&w.contacts.force)
        .filter(|(_, f)| f[0] != 0.0 || f[1] != 0.0)
    {
        let k = points.len() as u32;
        points.push(w.disks.pos[c.i as usize]);
        points.push(w.disks.pos[c.j as usize]);
        cells.extend([k, k + 1]);
        mag.push((f[0] * f[0] + f[1] * f[1]).sqrt());
        vecs.push([f[0], f[1]]);
    }
    Piece {
        points,
        kind: CellKind::Line,
        cells,
        point_data: Vec::new(),
        cell_data: vec![
            Field::scalar("force", mag),
            Field::vector2("force_vector", &vecs),
        ],
    }
}

/// Runs a scenario file.
pub fn run(path: &Path) -> Result<()> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading scenario {}", path.display()))?;
    let sc = dem::scenario::parse(&text).with_context(|| format!("in {}", path.display()))?;
    let mut m = sc
        .build()
        .with_context(|| format!("in {}", path.display()))?;
    let out = Path::new(&sc.run.output_dir);
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let steps = (sc.run.duration / sc.run.dt).round() as u64;
    let ch = channels(&m);
    let chref: Vec<(&str, &str)> = ch.iter().map(|(a, b)| (a.as_str(), b.as_str())).collect();
    let mut hist = if sc.run.history_every > 0 {
        let mut h = HistoryWriter::create(&out.join("histories.h5"), &chref)?;
        h.set_attr("scenario", &path.display().to_string())?;
        h.set_attr("dt", &format!("{:e}", sc.run.dt))?;
        Some(h)
    } else {
        None
    };
    let (mut snap_d, mut snap_c) = if sc.run.snapshot_every > 0 {
        (
            Some(PvdSeries::new(out, "disks")?),
            Some(PvdSeries::new(out, "contacts")?),
        )
    } else {
        (None, None)
    };
    let mut pipe = DemPipeline::new();
    pipe.moving_loads = std::mem::take(&mut m.moving_loads);
    let bar = record::progress::bar(steps, "dem");
    let mut w = std::mem::take(&mut m.world);
    let t0 = std::time::Instant::now();
    for k in 0..=steps {
        if k > 0 {
            pipe.step(&m.params, &mut w)?;
            bar.inc(1);
        }
        if k % 1000 == 0 || k == steps {
            dem::check_finite(&w)?;
        }
        if let Some(h) = hist.as_mut() {
            if k % sc.run.history_every == 0 || k == steps {
                h.append(w.time, &row(&m, &w))?;
            }
            if k % (sc.run.history_every * 100) == 0 {
                h.flush()?;
            }
        }
        if let (Some(sd), Some(scn)) = (snap_d.as_mut(), snap_c.as_mut()) {
            if k % sc.run.snapshot_every == 0 || k == steps {
                sd.add(w.time, &disk_piece(&w))?;
                scn.add(w.time, &contact_piece(&w))?;
            }
        }
    }
    bar.finish_and_clear();
    if let Some(h) = hist {
        h.finish()?;
    }
    eprintln!(
        "dem: {} steps of {:e} s ({} disks, {} bodies, {} bonds intact) in {:.1} s; outputs in {}",
        steps,
        sc.run.dt,
        w.disks.len(),
        w.bodies.len(),
        w.bonds.intact(),
        t0.elapsed().as_secs_f64(),
        out.display()
    );
    eprint!("{}", pipe.timers.report());
    Ok(())
}
