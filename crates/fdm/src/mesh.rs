//! Structured layered grids of quadrilateral zones.
//!
//! Grid points are numbered row by row from the bottom-left corner, `i + j * (nx + 1)`,
//! zones likewise `i + j * nx`; zone corners run counter-clockwise from the bottom-left
//! (`sw, se, ne, nw`), which is the orientation every kernel in [`crate::kernel`] assumes.
//! The grid is static (FLAC's grid never changes topology), so plain `u32` indices are the
//! handles: `ZoneId` and grid-point ids are indices into the dense arrays of the model.

use std::collections::BTreeMap;

/// Index of a zone in the dense zone arrays.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize, serde::Deserialize,
)]
pub struct ZoneId(pub u32);

/// One horizontal band of zone rows with a single material, given top-down in scenarios.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LayerSpec {
    /// Layer name (used in logs and for output).
    pub name: String,
    /// Thickness in m.
    pub thickness: f64,
    /// Number of zone rows in the layer.
    pub rows: usize,
    /// Index of the material of this layer in the model's material list.
    pub material: usize,
}

/// A structured grid: reference coordinates, zone connectivity, the inverse
/// (grid point -> zone corners) table used by the deterministic force gather, and named groups.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Grid {
    /// Zones in x.
    pub nx: usize,
    /// Zones in y.
    pub ny: usize,
    /// Reference (initial) grid-point coordinates, m.
    pub x0: Vec<[f64; 2]>,
    /// Zone corners, counter-clockwise from the bottom-left.
    pub zones: Vec<[u32; 4]>,
    /// Material index of each zone.
    pub zone_material: Vec<u32>,
    /// Layer index of each zone (0 = top layer).
    pub zone_layer: Vec<u16>,
    /// The layers, top-down, with the y of their top and bottom.
    pub layers: Vec<(LayerSpec, f64, f64)>,
    /// CSR offsets into `gp_corners`: grid point n owns `gp_corners[off[n]..off[n+1]]`.
    pub gp_corner_offsets: Vec<u32>,
    /// `zone * 4 + corner` entries, in increasing zone order for each grid point, so the sum
    /// of corner forces at a grid point has a fixed order whatever the thread count.
    pub gp_corners: Vec<u32>,
    /// Named grid-point groups: `top`, `bottom`, `left`, `right`, `all`, in increasing
    /// x (top, bottom) or increasing y (left, right).
    pub groups: BTreeMap<String, Vec<u32>>,
}

impl Grid {
    /// A layered block: `width` m wide with `nx` zone columns, starting at `origin`
    /// (bottom-left corner), layers listed top-down. Zone rows are uniform within each layer.
    pub fn layered(origin: [f64; 2], width: f64, nx: usize, layers: &[LayerSpec]) -> Grid {
        let ny: usize = layers.iter().map(|l| l.rows).sum();
        let height: f64 = layers.iter().map(|l| l.thickness).sum();
        // y coordinate of every grid-point row, bottom-up.
        let mut ys = Vec::with_capacity(ny + 1);
        let mut row_layer = Vec::with_capacity(ny);
        let mut layer_bounds = Vec::with_capacity(layers.len());
        let mut y_top = origin[1] + height;
        let mut rows_top_down = Vec::new();
        for (li, l) in layers.iter().enumerate() {
            let y_bot = y_top - l.thickness;
            layer_bounds.push((l.clone(), y_top, y_bot));
            for r in 0..l.rows {
                rows_top_down.push((li, y_top - l.thickness * r as f64 / l.rows as f64));
            }
            y_top = y_bot;
        }
        ys.push(origin[1]);
        for (li, y) in rows_top_down.iter().rev() {
            row_layer.push(*li);
            ys.push(*y);
        }
        // the last pushed value is the block top; make it exact.
        *ys.last_mut().expect("at least one row") = origin[1] + height;
        let nxp = nx + 1;
        let mut x0 = Vec::with_capacity(nxp * (ny + 1));
        for &y in &ys {
            for i in 0..nxp {
                x0.push([origin[0] + width * i as f64 / nx as f64, y]);
            }
        }
        let mut zones = Vec::with_capacity(nx * ny);
        let mut zone_material = Vec::with_capacity(nx * ny);
        let mut zone_layer = Vec::with_capacity(nx * ny);
        for (j, &li) in row_layer.iter().enumerate() {
            for i in 0..nx {
                let sw = (i + j * nxp) as u32;
                let se = sw + 1;
                let nw = sw + nxp as u32;
                let ne = nw + 1;
                zones.push([sw, se, ne, nw]);
                zone_material.push(layers[li].material as u32);
                zone_layer.push(li as u16);
            }
        }
        let mut groups = BTreeMap::new();
        groups.insert("bottom".to_string(), (0..nxp as u32).collect::<Vec<_>>());
        groups.insert(
            "top".to_string(),
            ((ny * nxp) as u32..((ny + 1) * nxp) as u32).collect(),
        );
        groups.insert(
            "left".to_string(),
            (0..=ny).map(|j| (j * nxp) as u32).collect(),
        );
        groups.insert(
            "right".to_string(),
            (0..=ny).map(|j| (j * nxp + nx) as u32).collect(),
        );
        groups.insert("all".to_string(), (0..x0.len() as u32).collect());
        let (gp_corner_offsets, gp_corners) = corner_table(x0.len(), &zones);
        Grid {
            nx,
            ny,
            x0,
            zones,
            zone_material,
            zone_layer,
            layers: layer_bounds,
            gp_corner_offsets,
            gp_corners,
            groups,
        }
    }

    /// Number of grid points.
    pub fn n_gp(&self) -> usize {
        self.x0.len()
    }

    /// Number of zones.
    pub fn n_zones(&self) -> usize {
        self.zones.len()
    }

    /// Bounding box of the reference grid: `[xmin, ymin, xmax, ymax]`.
    pub fn bounds(&self) -> [f64; 4] {
        let mut b = [f64::MAX, f64::MAX, f64::MIN, f64::MIN];
        for p in &self.x0 {
            b[0] = b[0].min(p[0]);
            b[1] = b[1].min(p[1]);
            b[2] = b[2].max(p[0]);
            b[3] = b[3].max(p[1]);
        }
        b
    }

    /// The grid point nearest to `p` in the reference configuration.
    pub fn nearest_gp(&self, p: [f64; 2]) -> u32 {
        let mut best = (f64::MAX, 0u32);
        for (n, q) in self.x0.iter().enumerate() {
            let d = (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2);
            if d < best.0 {
                best = (d, n as u32);
            }
        }
        best.1
    }

    /// The zone whose reference quadrilateral contains `p` (the structured grid makes this a
    /// search over one column and one row), or `None` outside the block.
    pub fn zone_containing(&self, p: [f64; 2]) -> Option<ZoneId> {
        let b = self.bounds();
        let eps = 1e-12 * (b[2] - b[0]).max(b[3] - b[1]);
        if p[0] < b[0] - eps || p[0] > b[2] + eps || p[1] < b[1] - eps || p[1] > b[3] + eps {
            return None;
        }
        let nxp = self.nx + 1;
        let i = (0..self.nx)
            .find(|&i| p[0] <= self.x0[i + 1][0] + eps)
            .unwrap_or(self.nx - 1);
        let j = (0..self.ny)
            .find(|&j| p[1] <= self.x0[(j + 1) * nxp][1] + eps)
            .unwrap_or(self.ny - 1);
        Some(ZoneId((i + j * self.nx) as u32))
    }

    /// Reference centroid of zone `z` (mean of its corners).
    pub fn zone_centroid(&self, z: usize) -> [f64; 2] {
        let c = self.zones[z];
        let mut s = [0.0; 2];
        for &n in &c {
            s[0] += 0.25 * self.x0[n as usize][0];
            s[1] += 0.25 * self.x0[n as usize][1];
        }
        s
    }

    /// Tributary length of each grid point of a boundary group (half of each adjacent
    /// boundary segment), in the group's order.
    pub fn tributary_lengths(&self, group: &[u32]) -> Vec<f64> {
        let mut l = vec![0.0; group.len()];
        for k in 0..group.len().saturating_sub(1) {
            let a = self.x0[group[k] as usize];
            let b = self.x0[group[k + 1] as usize];
            let d = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
            l[k] += 0.5 * d;
            l[k + 1] += 0.5 * d;
        }
        l
    }
}

/// Builds the grid point -> (zone, corner) table in CSR form, each list in increasing zone order.
fn corner_table(n_gp: usize, zones: &[[u32; 4]]) -> (Vec<u32>, Vec<u32>) {
    let mut count = vec![0u32; n_gp + 1];
    for z in zones {
        for &n in z {
            count[n as usize + 1] += 1;
        }
    }
    for n in 0..n_gp {
        count[n + 1] += count[n];
    }
    let mut fill = count.clone();
    let mut entries = vec![0u32; *count.last().unwrap_or(&0) as usize];
    for (zi, z) in zones.iter().enumerate() {
        for (c, &n) in z.iter().enumerate() {
            entries[fill[n as usize] as usize] = (zi * 4 + c) as u32;
            fill[n as usize] += 1;
        }
    }
    (count, entries)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper_layers() -> Vec<LayerSpec> {
        [(0.6, 12), (1.9, 38), (3.1, 62), (4.4, 88)]
            .iter()
            .enumerate()
            .map(|(i, &(t, r))| LayerSpec {
                name: format!("l{i}"),
                thickness: t,
                rows: r,
                material: i,
            })
            .collect()
    }

    #[test]
    fn paper_block_counts() {
        let g = Grid::layered([0.0, 0.0], 26.0, 260, &paper_layers());
        assert_eq!(g.n_zones(), 52_000);
        assert_eq!(g.n_gp(), 52_461);
        assert_eq!(g.groups["top"].len(), 261);
        assert_eq!(g.groups["left"].len(), 201);
        let b = g.bounds();
        assert!((b[3] - 10.0).abs() < 1e-12);
        // layer interface depths
        assert!((g.layers[1].1 - 9.4).abs() < 1e-12);
        assert!((g.layers[3].1 - 4.4).abs() < 1e-12);
        assert_eq!(g.zone_layer[0], 3);
        assert_eq!(*g.zone_layer.last().unwrap(), 0);
    }

    #[test]
    fn corner_table_is_complete_and_ordered() {
        let g = Grid::layered([0.0, 0.0], 2.0, 4, &paper_layers()[..1]);
        for n in 0..g.n_gp() {
            let r =
                &g.gp_corners[g.gp_corner_offsets[n] as usize..g.gp_corner_offsets[n + 1] as usize];
            assert!(!r.is_empty() && r.len() <= 4);
            assert!(r.windows(2).all(|w| w[0] < w[1]));
            for &e in r {
                assert_eq!(g.zones[(e / 4) as usize][(e % 4) as usize], n as u32);
            }
        }
    }

    #[test]
    fn zone_search() {
        let g = Grid::layered([0.0, 0.0], 26.0, 260, &paper_layers());
        let z = g.zone_containing([0.05, 0.025]).unwrap();
        assert_eq!(z.0, 0);
        let z = g.zone_containing([25.99, 9.99]).unwrap();
        assert_eq!(z.0 as usize, g.n_zones() - 1);
        assert!(g.zone_containing([30.0, 1.0]).is_none());
        let c = g.zone_centroid(z.0 as usize);
        assert!((c[0] - 25.95).abs() < 1e-9 && (c[1] - 9.975).abs() < 1e-9);
    }
}
