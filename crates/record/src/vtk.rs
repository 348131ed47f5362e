//! ParaView snapshots: VTK XML unstructured grids (`.vtu`) with raw appended binary data, and
//! a `.pvd` collection that lists them with their times. 2D points are written with z = 0,
//! 2-component vectors with a zero third component, so ParaView's glyph and warp filters work.
//!
//! The appended block follows the VTK XML format (header_type UInt64): after the `_` marker,
//! each array is an 8-byte little-endian byte count followed by its little-endian values; each
//! `DataArray`'s `offset` counts bytes from the first byte after the marker.

use crate::RecordError;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// What the cells of a piece are.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CellKind {
    /// One point id per cell (disks drawn as points; the radius goes in a point field).
    Vertex,
    /// Two point ids per cell (contact force chains, interface segments).
    Line,
    /// Four point ids per cell, counter-clockwise (FDM zones).
    Quad,
}

impl CellKind {
    pub fn nodes(self) -> usize {
        match self {
            CellKind::Vertex => 1,
            CellKind::Line => 2,
            CellKind::Quad => 4,
        }
    }
    fn vtk_type(self) -> u8 {
        match self {
            CellKind::Vertex => 1,
            CellKind::Line => 3,
            CellKind::Quad => 9,
        }
    }
}

/// A named array with `components` values per point or per cell.
#[derive(Debug, Clone, PartialEq)]
pub struct Field {
    pub name: String,
    pub components: usize,
    pub values: Vec<f64>,
}

impl Field {
    pub fn scalar(name: &str, v: Vec<f64>) -> Field {
        Field {
            name: name.to_string(),
            components: 1,
            values: v,
        }
    }
    /// A 2D vector field; written with a zero z component.
    pub fn vector2(name: &str, v: &[[f64; 2]]) -> Field {
        Field {
            name: name.to_string(),
            components: 2,
            values: v.iter().flat_map(|p| [p[0], p[1]]).collect(),
        }
    }
    /// Number of tuples (points or cells) this field holds.
    pub fn len(&self) -> usize {
        self.values.len() / self.components.max(1)
    }
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }
}

/// One unstructured grid of a single cell kind.
#[derive(Debug, Clone, PartialEq)]
pub struct Piece {
    pub points: Vec<[f64; 2]>,
    pub kind: CellKind,
    /// Flattened connectivity, `kind.nodes()` point ids per cell.
    pub cells: Vec<u32>,
    pub point_data: Vec<Field>,
    pub cell_data: Vec<Field>,
}

impl Piece {
    /// A piece of `points`, one vertex cell per point (particles).
    pub fn vertices(points: Vec<[f64; 2]>) -> Piece {
        let cells = (0..points.len() as u32).collect();
        Piece {
            points,
            kind: CellKind::Vertex,
            cells,
            point_data: Vec::new(),
            cell_data: Vec::new(),
        }
    }

    pub fn n_cells(&self) -> usize {
        self.cells.len() / self.kind.nodes()
    }

    fn validate(&self) -> Result<(), RecordError> {
        let k = self.kind.nodes();
        if !self.cells.len().is_multiple_of(k) {
            return Err(RecordError::Invalid(format!(
                "VTU piece: connectivity of {} ids is not a multiple of {k} ({:?} cells)",
                self.cells.len(),
                self.kind
            )));
        }
        if let Some(bad) = self
            .cells
            .iter()
            .find(|&&i| i as usize >= self.points.len())
        {
            return Err(RecordError::Invalid(format!(
                "VTU piece: cell refers to point {bad}, but there are {} points",
                self.points.len()
            )));
        }
        for (what, fields, n) in [
            ("point", &self.point_data, self.points.len()),
            ("cell", &self.cell_data, self.n_cells()),
        ] {
            for f in fields {
                if f.components == 0 || f.values.len() != n * f.components {
                    return Err(RecordError::Length {
                        what: format!("VTU {what} field {:?}", f.name),
                        expected: n * f.components.max(1),
                        got: f.values.len(),
                    });
                }
                if f.name.contains('"') || f.name.contains('<') || f.name.contains('&') {
                    return Err(RecordError::Invalid(format!(
                        "VTU field name {:?} holds a character XML does not allow here",
                        f.name
                    )));
                }
            }
        }
        Ok(())
    }
}

struct Appended {
    bytes: Vec<u8>,
}

impl Appended {
    /// Appends one block and returns its offset.
    fn block(&mut self, data: &[u8]) -> usize {
        let off = self.bytes.len();
        self.bytes
            .extend_from_slice(&(data.len() as u64).to_le_bytes());
        self.bytes.extend_from_slice(data);
        off
    }
}

fn f64_bytes(v: impl Iterator<Item = f64>) -> Vec<u8> {
    v.flat_map(f64::to_le_bytes).collect()
}

fn field_bytes(f: &Field) -> (usize, Vec<u8>) {
    if f.components == 2 {
        let b = f64_bytes(f.values.chunks_exact(2).flat_map(|c| [c[0], c[1], 0.0]));
        (3, b)
    } else {
        (f.components, f64_bytes(f.values.iter().copied()))
    }
}

/// Writes `piece` to `path` as a VTK XML unstructured grid with raw appended data.
/// The file is written to a temporary name and renamed, so a reader never sees half a file.
pub fn write_vtu(path: &Path, piece: &Piece) -> Result<(), RecordError> {
    piece.validate()?;
    let mut app = Appended { bytes: Vec::new() };
    let mut xml = String::new();
    let n_cells = piece.n_cells();
    let _ = writeln!(xml, "<?xml version=\"1.0\"?>");
    let _ = writeln!(
        xml,
        "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">"
    );
    let _ = writeln!(xml, "  <UnstructuredGrid>");
    let _ = writeln!(
        xml,
        "    <Piece NumberOfPoints=\"{}\" NumberOfCells=\"{n_cells}\">",
        piece.points.len()
    );
    for (tag, fields) in [
        ("PointData", &piece.point_data),
        ("CellData", &piece.cell_data),
    ] {
        let _ = writeln!(xml, "      <{tag}>");
        for f in fields {
            let (nc, b) = field_bytes(f);
            let off = app.block(&b);
            let _ = writeln!(
                xml,
                "        <DataArray type=\"Float64\" Name=\"{}\" NumberOfComponents=\"{nc}\" format=\"appended\" offset=\"{off}\"/>",
                f.name
            );
        }
        let _ = writeln!(xml, "      </{tag}>");
    }
    let pts = f64_bytes(piece.points.iter().flat_map(|p| [p[0], p[1], 0.0]));
    let off = app.block(&pts);
    let _ = writeln!(xml, "      <Points>");
    let _ = writeln!(
        xml,
        "        <DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"appended\" offset=\"{off}\"/>"
    );
    let _ = writeln!(xml, "      </Points>");
    let k = piece.kind.nodes();
    let conn: Vec<u8> = piece
        .cells
        .iter()
        .flat_map(|&i| (i as i64).to_le_bytes())
        .collect();
    let offsets: Vec<u8> = (1..=n_cells)
        .flat_map(|c| ((c * k) as i64).to_le_bytes())
        .collect();
    let types = vec![piece.kind.vtk_type(); n_cells];
    let _ = writeln!(xml, "      <Cells>");
    for (name, ty, b) in [
        ("connectivity", "Int64", &conn),
        ("offsets", "Int64", &offsets),
        ("types", "UInt8", &types),
    ] {
        let off = app.block(b);
        let _ = writeln!(
            xml,
            "        <DataArray type=\"{ty}\" Name=\"{name}\" format=\"appended\" offset=\"{off}\"/>"
        );
    }
    let _ = writeln!(xml, "      </Cells>");
    let _ = writeln!(xml, "    </Piece>");
    let _ = writeln!(xml, "  </UnstructuredGrid>");
    let _ = write!(xml, "  <AppendedData encoding=\"raw\">\n   _");
    let mut out = xml.into_bytes();
    out.extend_from_slice(&app.bytes);
    out.extend_from_slice(b"\n  </AppendedData>\n</VTKFile>\n");
    write_atomic(path, &out)
}

fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), RecordError> {
    if let Some(dir) = path.parent() {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir).map_err(|e| RecordError::io(dir, e))?;
        }
    }
    let tmp = path.with_extension("tmp");
    let mut f = std::fs::File::create(&tmp).map_err(|e| RecordError::io(&tmp, e))?;
    f.write_all(bytes).map_err(|e| RecordError::io(&tmp, e))?;
    drop(f);
    std::fs::rename(&tmp, path).map_err(|e| RecordError::io(path, e))
}

/// A time series of pieces: `dir/base_NNNNN.vtu` files and the `dir/base.pvd` that lists
/// them. The collection is rewritten after every snapshot, so an interrupted run leaves a
/// series that ParaView opens up to its last snapshot.
#[derive(Debug)]
pub struct PvdSeries {
    dir: PathBuf,
    base: String,
    entries: Vec<(f64, String)>,
}

impl PvdSeries {
    pub fn new(dir: &Path, base: &str) -> Result<PvdSeries, RecordError> {
        if base.is_empty() || base.contains('/') || base.contains('"') {
            return Err(RecordError::Invalid(format!(
                "snapshot series name {base:?} is not a plain file name"
            )));
        }
        std::fs::create_dir_all(dir).map_err(|e| RecordError::io(dir, e))?;
        Ok(PvdSeries {
            dir: dir.to_path_buf(),
            base: base.to_string(),
            entries: Vec::new(),
        })
    }

    /// Writes one snapshot at simulated time `time` and rewrites the collection.
    pub fn add(&mut self, time: f64, piece: &Piece) -> Result<PathBuf, RecordError> {
        if !time.is_finite() {
            return Err(RecordError::NonFinite {
                what: "snapshot time".into(),
                value: time,
                context: self.base.clone(),
            });
        }
        let name = format!("{}_{:05}.vtu", self.base, self.entries.len());
        let path = self.dir.join(&name);
        write_vtu(&path, piece)?;
        self.entries.push((time, name));
        let mut xml = String::from(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
        );
        for (t, f) in &self.entries {
            let _ = writeln!(
                xml,
                "    <DataSet timestep=\"{t:e}\" group=\"\" part=\"0\" file=\"{f}\"/>"
            );
        }
        xml.push_str("  </Collection>\n</VTKFile>\n");
        write_atomic(&self.pvd_path(), xml.as_bytes())?;
        Ok(path)
    }

    pub fn pvd_path(&self) -> PathBuf {
        self.dir.join(format!("{}.pvd", self.base))
    }

    pub fn len(&self) -> usize {
        self.entries.len()
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reads back one appended array of a file written by `write_vtu`, by its Name, from the
    /// XML header and the raw block: an independent check of the offsets and byte counts.
    fn read_array(bytes: &[u8], name: &str) -> Vec<u8> {
        let text = String::from_utf8_lossy(bytes);
        let start = text.find("<AppendedData").unwrap();
        let marker = text[start..].find('_').unwrap() + start + 1;
        let key = format!("Name=\"{name}\"");
        let at = text.find(&key).unwrap_or_else(|| panic!("{name} missing"));
        let off_at = text[at..].find("offset=\"").unwrap() + at + 8;
        let off_end = text[off_at..].find('"').unwrap() + off_at;
        let off: usize = text[off_at..off_end].parse().unwrap();
        let b = &bytes[marker + off..];
        let n = u64::from_le_bytes(b[..8].try_into().unwrap()) as usize;
        b[8..8 + n].to_vec()
    }

    #[test]
    fn quad_piece_round_trip() {
        let piece = Piece {
            points: vec![
                [0.0, 0.0],
                [1.0, 0.0],
                [1.0, 1.0],
                [0.0, 1.0],
                [2.0, 0.0],
                [2.0, 1.0],
            ],
            kind: CellKind::Quad,
            cells: vec![0, 1, 2, 3, 1, 4, 5, 2],
            point_data: vec![Field::vector2("disp", &[[1.0, -1.0]; 6])],
            cell_data: vec![Field::scalar("syy", vec![-5.0, -7.5])],
        };
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.vtu");
        write_vtu(&p, &piece).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        let syy = read_array(&bytes, "syy");
        assert_eq!(syy.len(), 16);
        assert_eq!(f64::from_le_bytes(syy[8..16].try_into().unwrap()), -7.5);
        let disp = read_array(&bytes, "disp");
        assert_eq!(
            disp.len(),
            6 * 3 * 8,
            "2-vectors are padded to 3 components"
        );
        let conn = read_array(&bytes, "connectivity");
        assert_eq!(i64::from_le_bytes(conn[56..64].try_into().unwrap()), 2);
        let types = read_array(&bytes, "types");
        assert_eq!(types, vec![9, 9]);
        let offsets = read_array(&bytes, "offsets");
        assert_eq!(i64::from_le_bytes(offsets[8..16].try_into().unwrap()), 8);
    }

    #[test]
    fn bad_pieces_are_errors() {
        // A writable path, so that only the piece's own fault can make the write fail.
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("never.vtu");
        let mut piece = Piece::vertices(vec![[0.0, 0.0]; 3]);
        piece.point_data.push(Field::scalar("radius", vec![1.0; 2]));
        let e = write_vtu(&out, &piece).unwrap_err();
        assert!(e.to_string().contains("radius"), "{e}");
        let piece = Piece {
            points: vec![[0.0, 0.0]; 2],
            kind: CellKind::Line,
            cells: vec![0, 2],
            point_data: vec![],
            cell_data: vec![],
        };
        assert!(write_vtu(&out, &piece).is_err());
        assert!(!out.exists(), "a refused piece leaves no file behind");
    }

    #[test]
    fn series_lists_every_snapshot() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("series");
        let mut s = PvdSeries::new(&dir, "disks").unwrap();
        let piece = Piece::vertices(vec![[0.0, 1.0], [2.0, 3.0]]);
        s.add(0.0, &piece).unwrap();
        s.add(1e-3, &piece).unwrap();
        let pvd = std::fs::read_to_string(s.pvd_path()).unwrap();
        assert!(pvd.contains("disks_00000.vtu") && pvd.contains("disks_00001.vtu"));
        assert!(dir.join("disks_00001.vtu").exists());
        assert!(s.add(f64::NAN, &piece).is_err());
    }
}
