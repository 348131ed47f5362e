//! Toy solvers for testing and benchmarking the coupling without the real DEM and FDM:
//! a Winkler bed (FDM side: one spring and dashpot per coupling point) and a rigid block
//! on penalty contacts (DEM side), plus no-physics sides for the exchange benchmark.
//! `tests/standins/winkler_server.py` implements [`WinklerBed`] with the same operations in
//! the same order, so the two give bit-identical numbers.

use crate::mapping::{lever_weight, SegmentContact};
use crate::{DemSide, FdmSide, SideError};
use proto::InterfaceDescription;
use std::collections::BTreeMap;
use std::sync::atomic::AtomicU64;

/// A Winkler bed: `n` coupling points on a line at `x0 + i h`, `y = 0`, each a mass `m`
/// (kg per metre out of plane) held to its rest position by a spring `k` (N/m per metre)
/// and a dashpot `c` (N s/m per metre), in both directions. Symplectic Euler, as FLAC's
/// central-difference scheme: `a = (F - k (x - x_rest) - c v) / m; v += dt a; x += dt v`.
#[derive(Debug, Clone)]
pub struct WinklerBed {
    pub n: usize,
    pub spacing: f64,
    pub x0: f64,
    pub k: f64,
    pub mass: f64,
    pub damping: f64,
    pub dt: f64,
    pub state: WinklerState,
    /// Saved checkpoints by tag (a toy keeps them in memory).
    pub store: BTreeMap<String, WinklerState>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct WinklerState {
    pub step: u64,
    pub x: Vec<[f64; 2]>,
    pub v: Vec<[f64; 2]>,
    pub f: Vec<[f64; 2]>,
}

impl WinklerBed {
    pub fn new(n: usize, spacing: f64, k: f64, mass: f64, damping: f64, dt: f64) -> WinklerBed {
        let x0 = -0.5 * spacing * (n as f64 - 1.0);
        let x = (0..n).map(|i| [x0 + spacing * i as f64, 0.0]).collect();
        WinklerBed {
            n,
            spacing,
            x0,
            k,
            mass,
            damping,
            dt,
            state: WinklerState {
                step: 0,
                x,
                v: vec![[0.0; 2]; n],
                f: vec![[0.0; 2]; n],
            },
            store: BTreeMap::new(),
        }
    }

    pub fn rest(&self, i: usize) -> [f64; 2] {
        [self.x0 + self.spacing * i as f64, 0.0]
    }

    /// Mean vertical displacement of the points (m, upward positive).
    pub fn mean_uy(&self) -> f64 {
        self.state.x.iter().map(|p| p[1]).sum::<f64>() / self.n as f64
    }
}

impl FdmSide for WinklerBed {
    fn interface(&self) -> InterfaceDescription {
        InterfaceDescription {
            ids: (0..self.n as u32).map(|i| 1000 + i).collect(),
            coords: (0..self.n).map(|i| self.rest(i)).collect(),
            segments: (0..self.n as u32 - 1).map(|i| [i, i + 1]).collect(),
        }
    }
    fn step(&self) -> u64 {
        self.state.step
    }
    fn time(&self) -> f64 {
        self.state.step as f64 * self.dt
    }
    fn state(&self) -> (Vec<[f64; 2]>, Vec<[f64; 2]>) {
        (self.state.x.clone(), self.state.v.clone())
    }
    fn apply_forces(&mut self, forces: &[[f64; 2]]) {
        self.state.f.copy_from_slice(forces);
    }
    fn advance(&mut self) -> Result<(), SideError> {
        for i in 0..self.n {
            let r = self.rest(i);
            for (c, &rc) in r.iter().enumerate() {
                let s = &mut self.state;
                let a =
                    (s.f[i][c] - self.k * (s.x[i][c] - rc) - self.damping * s.v[i][c]) / self.mass;
                s.v[i][c] += self.dt * a;
                s.x[i][c] += self.dt * s.v[i][c];
            }
        }
        self.state.step += 1;
        Ok(())
    }
    fn checkpoint(&mut self, tag: &str) -> Result<(), SideError> {
        self.store.insert(tag.to_string(), self.state.clone());
        Ok(())
    }
    fn restore(&mut self, tag: &str) -> Result<(), SideError> {
        self.state = self
            .store
            .get(tag)
            .cloned()
            .ok_or_else(|| format!("no Winkler checkpoint {tag:?}"))?;
        Ok(())
    }
}

/// A rigid block (translation only) of mass `mass` (kg, the whole slice) with `n_feet`
/// contact points evenly spread over its flat bottom of width `width`, under gravity `g`.
/// Each foot contacts the first interface segment whose x range holds it, with a linear
/// normal spring `kn` (N/m) and dashpot `cn` (N s/m) and no tension (the linear
/// force-displacement law of the paper's interface walls, without friction).
#[derive(Debug, Clone)]
pub struct RigidBlock {
    pub mass: f64,
    pub width: f64,
    pub n_feet: usize,
    pub kn: f64,
    pub cn: f64,
    pub g: f64,
    pub dt: f64,
    pub state: BlockState,
    pub store: BTreeMap<String, BlockState>,
    segments: Vec<[u32; 2]>,
    wall_x: Vec<[f64; 2]>,
    wall_v: Vec<[f64; 2]>,
    contacts: Vec<SegmentContact>,
    /// Bottom-centre height after every step (for comparisons between runs).
    pub trace: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct BlockState {
    pub step: u64,
    /// Bottom centre (m).
    pub pos: [f64; 2],
    pub vel: [f64; 2],
}

impl RigidBlock {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        mass: f64,
        width: f64,
        n_feet: usize,
        kn: f64,
        cn: f64,
        g: f64,
        dt: f64,
        pos: [f64; 2],
    ) -> RigidBlock {
        RigidBlock {
            mass,
            width,
            n_feet,
            kn,
            cn,
            g,
            dt,
            state: BlockState {
                step: 0,
                pos,
                vel: [0.0; 2],
            },
            store: BTreeMap::new(),
            segments: Vec::new(),
            wall_x: Vec::new(),
            wall_v: Vec::new(),
            contacts: Vec::new(),
            trace: Vec::new(),
        }
    }

    fn foot(&self, j: usize) -> [f64; 2] {
        let dx = if self.n_feet > 1 {
            self.width / (self.n_feet - 1) as f64
        } else {
            0.0
        };
        let off = if self.n_feet > 1 {
            -0.5 * self.width
        } else {
            0.0
        };
        [self.state.pos[0] + off + dx * j as f64, self.state.pos[1]]
    }
}

impl DemSide for RigidBlock {
    fn step(&self) -> u64 {
        self.state.step
    }
    fn set_up_interface(&mut self, desc: &InterfaceDescription) -> Result<(), SideError> {
        self.segments = desc.segments.clone();
        self.wall_x = desc.coords.clone();
        self.wall_v = vec![[0.0; 2]; desc.coords.len()];
        Ok(())
    }
    fn set_interface(&mut self, coords: &[[f64; 2]], velocities: &[[f64; 2]]) {
        self.wall_x.copy_from_slice(coords);
        self.wall_v.copy_from_slice(velocities);
    }
    fn advance(&mut self) -> Result<(), SideError> {
        self.contacts.clear();
        let mut force = [0.0, -self.mass * self.g];
        for j in 0..self.n_feet {
            let pf = self.foot(j);
            let Some((si, seg)) = self.segments.iter().enumerate().find(|(_, s)| {
                let (a, b) = (self.wall_x[s[0] as usize], self.wall_x[s[1] as usize]);
                a[0].min(b[0]) <= pf[0] && pf[0] <= a[0].max(b[0])
            }) else {
                continue;
            };
            let (a, b) = (self.wall_x[seg[0] as usize], self.wall_x[seg[1] as usize]);
            let d = [b[0] - a[0], b[1] - a[1]];
            let l = d[0].hypot(d[1]);
            let nrm = [-d[1] / l, d[0] / l];
            let overlap = (a[0] - pf[0]) * nrm[0] + (a[1] - pf[1]) * nrm[1];
            if overlap <= 0.0 {
                continue;
            }
            let s = lever_weight(a, b, pf).ok_or("zero-length interface segment")?;
            let (va, vb) = (self.wall_v[seg[0] as usize], self.wall_v[seg[1] as usize]);
            let vw = [(1.0 - s) * va[0] + s * vb[0], (1.0 - s) * va[1] + s * vb[1]];
            let vn = (self.state.vel[0] - vw[0]) * nrm[0] + (self.state.vel[1] - vw[1]) * nrm[1];
            let fn_ = (self.kn * overlap - self.cn * vn).max(0.0);
            force[0] += fn_ * nrm[0];
            force[1] += fn_ * nrm[1];
            self.contacts.push(SegmentContact {
                segment: si as u32,
                point: [
                    pf[0] + 0.5 * overlap * nrm[0],
                    pf[1] + 0.5 * overlap * nrm[1],
                ],
                force: [-fn_ * nrm[0], -fn_ * nrm[1]],
            });
        }
        for (c, &fc) in force.iter().enumerate() {
            self.state.vel[c] += self.dt * fc / self.mass;
            self.state.pos[c] += self.dt * self.state.vel[c];
        }
        if !(self.state.pos[1].is_finite() && self.state.vel[1].is_finite()) {
            return Err(format!("block state not finite at step {}", self.state.step).into());
        }
        self.state.step += 1;
        self.trace.push(self.state.pos[1]);
        Ok(())
    }
    fn interface_contacts(&self) -> Vec<SegmentContact> {
        self.contacts.clone()
    }
    fn checkpoint(&mut self, tag: &str) -> Result<(), SideError> {
        self.store.insert(tag.to_string(), self.state.clone());
        Ok(())
    }
    fn restore(&mut self, tag: &str) -> Result<(), SideError> {
        self.state = self
            .store
            .get(tag)
            .cloned()
            .ok_or_else(|| format!("no block checkpoint {tag:?}"))?;
        Ok(())
    }
}

/// FDM side without physics: `n` fixed points, for timing the exchange alone.
#[derive(Debug, Clone)]
pub struct NullFdm {
    pub coords: Vec<[f64; 2]>,
    pub velocities: Vec<[f64; 2]>,
    pub step: u64,
}

impl NullFdm {
    pub fn new(n: usize) -> NullFdm {
        NullFdm {
            coords: (0..n).map(|i| [0.1 * i as f64, 0.0]).collect(),
            velocities: vec![[1e-3, -2e-3]; n],
            step: 0,
        }
    }
}

impl FdmSide for NullFdm {
    fn interface(&self) -> InterfaceDescription {
        let n = self.coords.len() as u32;
        InterfaceDescription {
            ids: (0..n).collect(),
            coords: self.coords.clone(),
            segments: (0..n - 1).map(|i| [i, i + 1]).collect(),
        }
    }
    fn step(&self) -> u64 {
        self.step
    }
    fn time(&self) -> f64 {
        self.step as f64 * 5e-7
    }
    fn state(&self) -> (Vec<[f64; 2]>, Vec<[f64; 2]>) {
        (self.coords.clone(), self.velocities.clone())
    }
    fn apply_forces(&mut self, _forces: &[[f64; 2]]) {}
    fn advance(&mut self) -> Result<(), SideError> {
        self.step += 1;
        Ok(())
    }
    fn checkpoint(&mut self, _tag: &str) -> Result<(), SideError> {
        Ok(())
    }
    fn restore(&mut self, _tag: &str) -> Result<(), SideError> {
        Ok(())
    }
}

/// DEM side without physics: one contact in the middle of every segment (so the mapping runs
/// over the whole interface), the same force each step.
#[derive(Debug, Clone, Default)]
pub struct NullDem {
    pub step: u64,
    contacts: Vec<SegmentContact>,
}

impl DemSide for NullDem {
    fn step(&self) -> u64 {
        self.step
    }
    fn set_up_interface(&mut self, desc: &InterfaceDescription) -> Result<(), SideError> {
        self.contacts = desc
            .segments
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let (a, b) = (desc.coords[s[0] as usize], desc.coords[s[1] as usize]);
                SegmentContact {
                    segment: i as u32,
                    point: [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])],
                    force: [0.0, -100.0],
                }
            })
            .collect();
        Ok(())
    }
    fn set_interface(&mut self, _coords: &[[f64; 2]], _velocities: &[[f64; 2]]) {}
    fn advance(&mut self) -> Result<(), SideError> {
        self.step += 1;
        Ok(())
    }
    fn interface_contacts(&self) -> Vec<SegmentContact> {
        self.contacts.clone()
    }
    fn checkpoint(&mut self, _tag: &str) -> Result<(), SideError> {
        Ok(())
    }
    fn restore(&mut self, _tag: &str) -> Result<(), SideError> {
        Ok(())
    }
}

/// A side that counts its completed steps in an atomic, so that a test can act mid-run (kill
/// the peer, read a file) while the run goes on in another thread.
pub struct Counting<'a, S> {
    /// The side being run.
    pub inner: S,
    /// Steps completed so far.
    pub steps: &'a AtomicU64,
}

impl<S: FdmSide> FdmSide for Counting<'_, S> {
    fn interface(&self) -> proto::InterfaceDescription {
        self.inner.interface()
    }
    fn step(&self) -> u64 {
        self.inner.step()
    }
    fn time(&self) -> f64 {
        self.inner.time()
    }
    fn state(&self) -> (Vec<[f64; 2]>, Vec<[f64; 2]>) {
        self.inner.state()
    }
    fn apply_forces(&mut self, f: &[[f64; 2]]) {
        self.inner.apply_forces(f)
    }
    fn advance(&mut self) -> Result<(), SideError> {
        self.steps.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
        self.inner.advance()
    }
    fn checkpoint(&mut self, tag: &str) -> Result<(), SideError> {
        FdmSide::checkpoint(&mut self.inner, tag)
    }
    fn restore(&mut self, tag: &str) -> Result<(), SideError> {
        FdmSide::restore(&mut self.inner, tag)
    }
}

impl<S: DemSide> DemSide for Counting<'_, S> {
    fn step(&self) -> u64 {
        self.inner.step()
    }
    fn set_up_interface(&mut self, d: &proto::InterfaceDescription) -> Result<(), SideError> {
        self.inner.set_up_interface(d)
    }
    fn set_interface(&mut self, c: &[[f64; 2]], v: &[[f64; 2]]) {
        self.inner.set_interface(c, v)
    }
    fn advance(&mut self) -> Result<(), SideError> {
        self.steps.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
        self.inner.advance()
    }
    fn interface_contacts(&self) -> Vec<SegmentContact> {
        self.inner.interface_contacts()
    }
    fn checkpoint(&mut self, tag: &str) -> Result<(), SideError> {
        DemSide::checkpoint(&mut self.inner, tag)
    }
    fn restore(&mut self, tag: &str) -> Result<(), SideError> {
        DemSide::restore(&mut self.inner, tag)
    }
}

/// A child process (a server or a stand-in peer of a test or a verification case) that is
/// killed and reaped when the guard drops, so that a case failing half-way never leaves a
/// process listening behind it.
pub struct ChildGuard(pub Option<std::process::Child>);

impl Drop for ChildGuard {
    fn drop(&mut self) {
        if let Some(c) = self.0.as_mut() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

impl ChildGuard {
    /// Waits for the child to end and takes its output (piped streams read whole).
    pub fn wait_output(&mut self) -> std::io::Result<std::process::Output> {
        match self.0.take() {
            Some(c) => c.wait_with_output(),
            None => Err(std::io::Error::other("the child was already waited for")),
        }
    }

    /// Waits for the child to end; an error with its standard error when it failed.
    pub fn wait_ok(&mut self, what: &str) -> Result<(), String> {
        let out = self
            .wait_output()
            .map_err(|e| format!("waiting for {what}: {e}"))?;
        if out.status.success() {
            Ok(())
        } else {
            Err(format!(
                "{what} failed: {}",
                String::from_utf8_lossy(&out.stderr)
            ))
        }
    }
}

/// Mean period of a trace sampled every `dt` from its downward crossings of the mid level
/// (linearly interpolated); None with fewer than two crossings. The toy block's oscillation
/// period is what the coupling cases compare with the closed form.
pub fn period_of(trace: &[f64], dt: f64) -> Option<f64> {
    let hi = trace.iter().cloned().fold(f64::MIN, f64::max);
    let lo = trace.iter().cloned().fold(f64::MAX, f64::min);
    let mid = 0.5 * (hi + lo);
    let mut t = Vec::new();
    for i in 1..trace.len() {
        if trace[i - 1] > mid && trace[i] <= mid {
            let f = (trace[i - 1] - mid) / (trace[i - 1] - trace[i]);
            t.push((i as f64 - 1.0 + f) * dt);
        }
    }
    if t.len() < 2 {
        return None;
    }
    Some((t[t.len() - 1] - t[0]) / (t.len() - 1) as f64)
}
