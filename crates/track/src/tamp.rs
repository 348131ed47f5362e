//! Tamping: the sleepers lifted and ballast squeezed under them by vibrating tines, as a
//! tamping machine does after a track is laid and when its maintenance restores the support
//! of sleepers that traffic left unevenly seated.
//!
//! The paper's bed is "adequately compacted" (2.1.2, Fig. 6) but it does not say how. Pressing
//! each sleeper into a bed packed by a plate (`track.bed.preload`) seats every sleeper on
//! whatever stones lie under it: on the paper's bed, four of the thirteen sleepers then carry
//! only 0.10-0.14 of a wheel on average under the train, and the rail's sagging
//! moment over them fails. A tamping cycle, in the 2D model (all sleepers at once):
//!
//! 1. every sleeper is held and lifted by `lift` (the machine's lifting unit);
//! 2. two tines per sleeper, one in each crib at `gap + squeeze` from the sleeper's bottom
//!    edge, are driven down edge-on from above the crib until their tips are `depth` below
//!    the sleeper's bottom, vibrating horizontally (`frequency`, `amplitude`); a tine is its
//!    paddle, a vertical plate `paddle` high across the model's thickness;
//! 3. the tines squeeze towards the sleeper by up to `squeeze`, slowing (and their vibration
//!    with them) as the ballast's resistance nears `max_force`, pushing the crib ballast under the sleeper's edges into
//!    the space the lift opened;
//! 4. the tines are withdrawn and the sleepers released onto the squeezed ballast; stones
//!    left above the crib's surface (thrown onto a sleeper's top, say) are swept off at the
//!    end, as the ballast regulator behind a tamping machine sweeps the sleepers.
//!
//! The sleepers' load cycles (`track.bed.preload`) follow, as the dynamic stabiliser and
//! first traffic follow a tamping machine. The model's tines are walls; the ballast is the
//! bed's stones, whose packing the squeeze changes.

use dem::{DemPipeline, DemWorld, Motion, StepParams, WallMotion};

/// One tamping cycle's settings (`[track.bed.tamping]`).
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct TampSpec {
    /// Lift of the sleepers before squeezing (m); 10-30 mm in maintenance.
    pub lift: f64,
    /// Depth of the tine tips below the sleeper's bottom (m).
    pub depth: f64,
    /// Height of the tine's paddle (m), the plate at its tip that squeezes. Only the paddle is
    /// a wall: in the track a tine is a narrow blade that the ballast flows around, and a
    /// full-height plate across the 2D model's thickness would instead squeeze the whole crib
    /// against the sleeper's side (16 MN on a tine, tried).
    pub paddle: f64,
    /// Horizontal squeezing stroke of each tine towards its sleeper (m).
    pub squeeze: f64,
    /// Distance left between a tine and its sleeper's bottom edge at the end of the squeeze (m).
    pub gap: f64,
    /// Tine vibration frequency (Hz); 35 Hz on tamping machines.
    pub frequency: f64,
    /// Tine vibration amplitude (m), horizontal.
    pub amplitude: f64,
    /// Speed of the tines going in and out (m/s).
    pub insert_speed: f64,
    /// Largest squeezing force of one tine (N, over the model's thickness): the squeeze slows
    /// as the ballast's resistance approaches it, as a tamping unit's hydraulic pressure
    /// limits its squeeze. Eight tines of about 12 kN squeeze each side of a sleeper.
    pub max_force: f64,
    /// Squeezing speed (m/s).
    pub squeeze_speed: f64,
    /// Tamping cycles (insertions) per sleeper.
    pub cycles: usize,
}

/// The tamping machine's usual settings: a key left out of `[track.bed.tamping]` takes its
/// value from here.
impl Default for TampSpec {
    fn default() -> Self {
        TampSpec {
            lift: 0.01,
            depth: 0.02,
            paddle: 0.08,
            squeeze: 0.04,
            gap: 0.01,
            frequency: 35.0,
            amplitude: 0.002,
            insert_speed: 2.0,
            max_force: 100e3,
            squeeze_speed: 0.4,
            cycles: 1,
        }
    }
}

impl TampSpec {
    /// The settings as one line of JSON: what `bed.json` records of the tamping it got, and
    /// what a cached bed is compared by.
    pub fn key(&self) -> String {
        serde_json::to_string(self).expect("tamping settings as JSON")
    }

    /// Checks every value; the error names the key (under `track.bed.tamping`).
    pub fn check(&self) -> Result<(), (String, f64, &'static str)> {
        let r = |k: &str, v: f64, lo: f64, hi: f64, why: &'static str| {
            if v.is_finite() && v >= lo && v <= hi {
                Ok(())
            } else {
                Err((format!("track.bed.tamping.{k}"), v, why))
            }
        };
        r("lift", self.lift, 0.0, 0.1, "must be in [0, 0.1] m")?;
        r("depth", self.depth, 0.0, 0.2, "must be in [0, 0.2] m")?;
        r("paddle", self.paddle, 0.01, 0.5, "must be in [0.01, 0.5] m")?;
        r(
            "squeeze",
            self.squeeze,
            0.001,
            0.1,
            "must be in [0.001, 0.1] m",
        )?;
        r("gap", self.gap, 0.002, 0.1, "must be in [0.002, 0.1] m")?;
        r(
            "frequency",
            self.frequency,
            0.0,
            200.0,
            "must be in [0, 200] Hz",
        )?;
        r(
            "amplitude",
            self.amplitude,
            0.0,
            0.01,
            "must be in [0, 0.01] m",
        )?;
        r(
            "insert_speed",
            self.insert_speed,
            0.05,
            10.0,
            "must be in [0.05, 10] m/s",
        )?;
        r(
            "max_force",
            self.max_force,
            1.0,
            1e7,
            "must be in [1, 1e7] N",
        )?;
        r(
            "squeeze_speed",
            self.squeeze_speed,
            0.01,
            5.0,
            "must be in [0.01, 5] m/s",
        )?;
        r(
            "cycles",
            self.cycles as f64,
            1.0,
            10.0,
            "must be in [1, 10]",
        )?;
        Ok(())
    }
}

/// What a tamping run did, for the build's note.
#[derive(Debug, Clone, Default)]
pub struct TampReport {
    /// DEM steps taken.
    pub steps: u64,
    /// Largest horizontal force on one tine during the squeezes (N).
    pub max_tine_force: f64,
    /// Stones swept off afterwards: those that the tines threw above the crib's surface
    /// (onto a sleeper's top, say), removed as a ballast regulator's broom sweeps them.
    pub swept: usize,
}

/// Where the tines work: the sleepers' bodies, their bottom half-width (m), the y above which
/// no ballast lies (the tines start there) and the tines' contact stiffness (kn, ks in N/m).
#[derive(Debug, Clone)]
pub struct TampSite<'a> {
    pub sleepers: &'a [dem::BodyId],
    pub half_width: f64,
    pub top: f64,
    pub wall_k: (f64, f64),
}

/// Runs `spec.cycles` tamping cycles on all sleepers of `site` in a world whose ballast has
/// settled. The sleepers are free again at the end, resting on the squeezed ballast. `tick` is
/// called after every step (progress).
pub fn tamp(
    w: &mut DemWorld,
    pipe: &mut DemPipeline,
    params: &StepParams,
    site: &TampSite,
    spec: &TampSpec,
    mut tick: impl FnMut(&DemWorld),
) -> Result<TampReport, dem::DemError> {
    let (sleepers, half_w, top, kn_ks) = (site.sleepers, site.half_width, site.top, site.wall_k);
    let dt = params.dt;
    let step0 = w.step;
    let mut max_tine_force: f64 = 0.0;
    let omega = 2.0 * std::f64::consts::PI * spec.frequency;
    let mut run = |w: &mut DemWorld,
                   pipe: &mut DemPipeline,
                   secs: f64,
                   set: &mut dyn FnMut(&mut DemWorld, f64) -> bool|
     -> Result<(), dem::DemError> {
        let n = (secs / dt).ceil().max(1.0) as u64;
        let t0 = w.time;
        for _ in 0..n {
            // the phase ends early when `set` says it is done
            if !set(w, w.time - t0) {
                break;
            }
            pipe.step(params, w)?;
            tick(w);
        }
        Ok(())
    };
    for _ in 0..spec.cycles {
        // 1. hold and lift the sleepers
        let lift_t = 0.02;
        for b in sleepers {
            w.bodies.motion[b.0 as usize] = Motion {
                fix: [true; 3],
                velocity: [0.0, spec.lift / lift_t],
                omega: 0.0,
            };
        }
        if spec.lift > 0.0 {
            run(w, pipe, lift_t, &mut |_, _| true)?;
        }
        for b in sleepers {
            w.bodies.motion[b.0 as usize] = Motion::fixed();
        }
        // 2. the tines, one each side of every sleeper, above the ballast
        // (wall, direction of the squeeze: +1 towards +x, depth to go down)
        let mut tines = Vec::new();
        let (kn, ks) = kn_ks;
        w.sync_disks();
        for b in sleepers {
            let i = b.0 as usize;
            let f0 = w.bodies.first_disk[i] as usize;
            let nd = w.bodies.n_disks[i] as usize;
            let mut xs = 0.0;
            let mut bottom = f64::INFINITY;
            for k in f0..f0 + nd {
                xs += w.disks.pos[k][0];
                bottom = bottom.min(w.disks.pos[k][1] - w.disks.radius[k]);
            }
            let xc = xs / nd as f64;
            let tip = bottom - spec.depth;
            let len = top - tip;
            for side in [-1.0, 1.0] {
                let x = xc + side * (half_w + spec.gap + spec.squeeze);
                let id = w.add_wall(
                    [x, top + spec.paddle],
                    [x, top],
                    kn,
                    ks,
                    0.5,
                    [0.05, 0.05],
                    WallMotion::Velocity([0.0, 0.0]),
                )?;
                tines.push((id, -side, len));
            }
        }
        let len = tines.iter().map(|t| t.2).fold(0.0, f64::max);
        let vib = |t: f64| spec.amplitude * omega * (omega * t).cos();
        // each tine goes down its own length, slowing (and its vibration with it) as the
        // ballast's resistance nears max_force, as the squeeze does: driven at a set speed, a
        // tine's end pinned stones against the bed below and shot them out of the crib (five
        // stones thrown up to 1.2 m above the paper bed); a tine that cannot get deeper in
        // twice the free time squeezes from where it is
        let t_in = len / spec.insert_speed;
        let mut went = vec![0.0; tines.len()];
        run(w, pipe, 2.0 * t_in, &mut |w, t| {
            for (k, &(id, _, l)) in tines.iter().enumerate() {
                let i = id.0 as usize;
                let f = w.walls.force[i][0].hypot(w.walls.force[i][1]);
                let yield_ = (1.0 - f / spec.max_force).clamp(0.0, 1.0);
                let down = if went[k] < l {
                    spec.insert_speed * yield_
                } else {
                    0.0
                };
                went[k] += down * dt;
                w.walls.motion[i] = WallMotion::Velocity([yield_ * vib(t), -down]);
            }
            went.iter().zip(&tines).any(|(g, t)| *g < t.2)
        })?;
        // 3. squeeze (the vibration goes on)
        let t_sq = spec.squeeze / spec.squeeze_speed;
        run(w, pipe, t_sq, &mut |w, t| {
            for &(id, dir, _) in &tines {
                let i = id.0 as usize;
                let f = w.walls.force[i][0].abs();
                max_tine_force = max_tine_force.max(f);
                let yield_ = (1.0 - f / spec.max_force).clamp(0.0, 1.0);
                w.walls.motion[i] =
                    WallMotion::Velocity([yield_ * (dir * spec.squeeze_speed + vib(t)), 0.0]);
            }
            true
        })?;
        // 4. out, then away; the sleepers are let go
        let t_out = went.iter().fold(0.0_f64, |m, &x| m.max(x)) / spec.insert_speed;
        run(w, pipe, t_out, &mut |w, t| {
            for (k, &(id, _, _)) in tines.iter().enumerate() {
                let up = if t < went[k] / spec.insert_speed {
                    spec.insert_speed
                } else {
                    0.0
                };
                w.walls.motion[id.0 as usize] = WallMotion::Velocity([0.0, up]);
            }
            true
        })?;
        for &(id, _, _) in &tines {
            let i = id.0 as usize;
            w.walls.motion[i] = WallMotion::Fixed;
            // parked far above the model: no disk reaches them
            let x = w.walls.ends[i][0][0];
            w.walls.ends[i] = [[x, 1e3], [x, 1e3 + 0.1]];
            w.walls.end_vel[i] = [[0.0; 2]; 2];
        }
        for b in sleepers {
            w.bodies.motion[b.0 as usize] = Motion::free();
        }
        run(w, pipe, 0.04, &mut |_, _| true)?;
    }
    Ok(TampReport {
        steps: w.step - step0,
        max_tine_force,
        swept: 0,
    })
}
