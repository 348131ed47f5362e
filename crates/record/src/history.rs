//! Time histories in HDF5: a `time` dataset and one dataset per channel under `/channels`,
//! all one-dimensional, chunked and extendible, so a run appends rows as it goes and the file
//! is valid after every [`HistoryWriter::flush`]. Units are attributes (`unit`) of each
//! channel; the channel order is kept in the root attribute `channels` (one name a line),
//! because HDF5 lists group members alphabetically.
//!
//! Layout (readable with h5py, ParaView's HDF5 reader, or `h5dump`):
//! ```text
//! /time                 f64[N]   attribute unit = "s"
//! /channels/<name>      f64[N]   attribute unit = "<unit>"
//! /                     attribute channels = "name1\nname2\n..." plus any set_attr pairs
//! ```

use crate::RecordError;
use hdf5::types::VarLenUnicode;
use std::path::{Path, PathBuf};

/// Rows buffered before they are written; a flush also writes them.
const BUFFER_ROWS: usize = 4096;
const CHUNK: usize = 4096;

/// Appends rows (time, one value per channel) to an HDF5 history file.
pub struct HistoryWriter {
    path: PathBuf,
    file: hdf5::File,
    time: hdf5::Dataset,
    channels: Vec<hdf5::Dataset>,
    names: Vec<String>,
    written: usize,
    buf_time: Vec<f64>,
    buf: Vec<Vec<f64>>,
}

fn check_name(name: &str) -> Result<(), RecordError> {
    if name.is_empty() || name.contains('/') || name.contains('\n') || name == "." {
        return Err(RecordError::Invalid(format!(
            "history channel name {name:?} is not allowed (empty, or holds '/' or a newline)"
        )));
    }
    Ok(())
}

fn string_attr(
    loc: &hdf5::Location,
    key: &str,
    value: &str,
    path: &Path,
) -> Result<(), RecordError> {
    let v: VarLenUnicode = value
        .parse()
        .map_err(|e| RecordError::Invalid(format!("attribute {key}: {e}")))?;
    if loc.attr(key).is_ok() {
        loc.delete_attr(key)
            .map_err(|e| RecordError::hdf5(path, e))?;
    }
    loc.new_attr::<VarLenUnicode>()
        .create(key)
        .and_then(|a| a.write_scalar(&v))
        .map_err(|e| RecordError::hdf5(path, e))
}

fn read_string_attr(loc: &hdf5::Location, key: &str, path: &Path) -> Result<String, RecordError> {
    let a = loc.attr(key).map_err(|e| RecordError::hdf5(path, e))?;
    let v: VarLenUnicode = a.read_scalar().map_err(|e| RecordError::hdf5(path, e))?;
    Ok(v.as_str().to_string())
}

impl HistoryWriter {
    /// Creates (or truncates) `path` with the given `(name, unit)` channels.
    pub fn create(path: &Path, channels: &[(&str, &str)]) -> Result<HistoryWriter, RecordError> {
        let mut seen = std::collections::HashSet::new();
        for (name, _) in channels {
            check_name(name)?;
            if !seen.insert(*name) {
                return Err(RecordError::Invalid(format!(
                    "history channel {name:?} appears twice"
                )));
            }
        }
        if let Some(dir) = path.parent() {
            if !dir.as_os_str().is_empty() {
                std::fs::create_dir_all(dir).map_err(|e| RecordError::io(dir, e))?;
            }
        }
        let h = |e: hdf5::Error| RecordError::hdf5(path, e);
        let file = hdf5::File::create(path).map_err(h)?;
        let make = |g: &hdf5::Group, name: &str| {
            g.new_dataset::<f64>()
                .chunk(CHUNK)
                .shape(0..)
                .create(name)
                .map_err(h)
        };
        let time = make(&file, "time")?;
        string_attr(&time, "unit", "s", path)?;
        let group = file.create_group("channels").map_err(h)?;
        let mut sets = Vec::with_capacity(channels.len());
        for (name, unit) in channels {
            let ds = make(&group, name)?;
            string_attr(&ds, "unit", unit, path)?;
            sets.push(ds);
        }
        let names: Vec<String> = channels.iter().map(|(n, _)| n.to_string()).collect();
        string_attr(&file, "channels", &names.join("\n"), path)?;
        Ok(HistoryWriter {
            path: path.to_path_buf(),
            file,
            time,
            buf: vec![Vec::new(); sets.len()],
            channels: sets,
            names,
            written: 0,
            buf_time: Vec::new(),
        })
    }

    /// Sets a string attribute on the file root (scenario name, solver version, ...).
    pub fn set_attr(&mut self, key: &str, value: &str) -> Result<(), RecordError> {
        if key == "channels" {
            return Err(RecordError::Invalid(
                "attribute name 'channels' is reserved for the channel list".into(),
            ));
        }
        string_attr(&self.file, key, value, &self.path)
    }

    /// Appends one row. `values` holds one value per channel, in the order given to `create`.
    pub fn append(&mut self, time: f64, values: &[f64]) -> Result<(), RecordError> {
        if values.len() != self.channels.len() {
            return Err(RecordError::Length {
                what: format!("history row for {}", self.path.display()),
                expected: self.channels.len(),
                got: values.len(),
            });
        }
        self.buf_time.push(time);
        for (b, v) in self.buf.iter_mut().zip(values) {
            b.push(*v);
        }
        if self.buf_time.len() >= BUFFER_ROWS {
            self.flush()?;
        }
        Ok(())
    }

    /// Writes the buffered rows and flushes the file: after this call the file on disk is a
    /// complete, readable history of every row appended so far.
    pub fn flush(&mut self) -> Result<(), RecordError> {
        let n = self.buf_time.len();
        if n > 0 {
            let h = |e: hdf5::Error| RecordError::hdf5(&self.path, e);
            let end = self.written + n;
            self.time.resize(end).map_err(h)?;
            self.time
                .write_slice(&self.buf_time, self.written..end)
                .map_err(h)?;
            for (ds, b) in self.channels.iter().zip(&self.buf) {
                ds.resize(end).map_err(h)?;
                ds.write_slice(b, self.written..end).map_err(h)?;
            }
            self.written = end;
            self.buf_time.clear();
            self.buf.iter_mut().for_each(Vec::clear);
        }
        self.file
            .flush()
            .map_err(|e| RecordError::hdf5(&self.path, e))
    }

    /// Rows appended so far (written or buffered).
    pub fn rows(&self) -> usize {
        self.written + self.buf_time.len()
    }

    /// Channel names in order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Flushes and closes the file.
    pub fn finish(mut self) -> Result<(), RecordError> {
        self.flush()
    }
}

/// One channel of a history.
#[derive(Debug, Clone, PartialEq)]
pub struct Channel {
    pub name: String,
    pub unit: String,
    pub values: Vec<f64>,
}

/// A whole history in memory.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct History {
    pub time: Vec<f64>,
    pub channels: Vec<Channel>,
}

impl History {
    pub fn channel(&self, name: &str) -> Option<&Channel> {
        self.channels.iter().find(|c| c.name == name)
    }

    /// Writes `time,<name> [unit],...` rows; numbers in Rust's shortest round-trip form.
    pub fn write_csv(&self, path: &Path) -> Result<(), RecordError> {
        use std::io::Write;
        for c in &self.channels {
            if c.values.len() != self.time.len() {
                return Err(RecordError::Length {
                    what: format!("channel {} of the history", c.name),
                    expected: self.time.len(),
                    got: c.values.len(),
                });
            }
        }
        if let Some(dir) = path.parent() {
            if !dir.as_os_str().is_empty() {
                std::fs::create_dir_all(dir).map_err(|e| RecordError::io(dir, e))?;
            }
        }
        let f = std::fs::File::create(path).map_err(|e| RecordError::io(path, e))?;
        let mut w = std::io::BufWriter::new(f);
        let io = |e| RecordError::io(path, e);
        write!(w, "time [s]").map_err(io)?;
        for c in &self.channels {
            write!(w, ",{} [{}]", c.name, c.unit).map_err(io)?;
        }
        writeln!(w).map_err(io)?;
        for (i, t) in self.time.iter().enumerate() {
            write!(w, "{t}").map_err(io)?;
            for c in &self.channels {
                write!(w, ",{}", c.values[i]).map_err(io)?;
            }
            writeln!(w).map_err(io)?;
        }
        w.flush().map_err(io)
    }
}

/// Reads a history written by [`HistoryWriter`].
pub fn read_history(path: &Path) -> Result<History, RecordError> {
    let h = |e: hdf5::Error| RecordError::hdf5(path, e);
    let file = hdf5::File::open(path).map_err(h)?;
    let time = file
        .dataset("time")
        .and_then(|d| d.read_raw::<f64>())
        .map_err(h)?;
    let order = read_string_attr(&file, "channels", path)?;
    let group = file.group("channels").map_err(h)?;
    let mut channels = Vec::new();
    for name in order.split('\n').filter(|s| !s.is_empty()) {
        let ds = group.dataset(name).map_err(h)?;
        let unit = read_string_attr(&ds, "unit", path)?;
        let values = ds.read_raw::<f64>().map_err(h)?;
        channels.push(Channel {
            name: name.to_string(),
            unit,
            values,
        });
    }
    Ok(History { time, channels })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> PathBuf {
        std::env::temp_dir().join(format!("record-hist-{}-{name}", std::process::id()))
    }

    #[test]
    fn write_flush_read_back() {
        let p = tmp("a.h5");
        let mut w = HistoryWriter::create(&p, &[("uy", "m"), ("syy", "Pa")]).unwrap();
        w.set_attr("scenario", "demo").unwrap();
        for i in 0..10_000 {
            let t = i as f64 * 1e-3;
            w.append(t, &[t.sin(), -(i as f64)]).unwrap();
        }
        w.flush().unwrap();
        // valid after a flush, before finish
        let h = read_history(&p).unwrap();
        assert_eq!(h.time.len(), 10_000);
        assert_eq!(h.channels[0].name, "uy");
        assert_eq!(h.channel("syy").unwrap().unit, "Pa");
        assert_eq!(h.channel("syy").unwrap().values[9_999], -9_999.0);
        w.append(10.0, &[1.0, 2.0]).unwrap();
        w.finish().unwrap();
        let h = read_history(&p).unwrap();
        assert_eq!(h.time.len(), 10_001);
        assert_eq!(h.channel("uy").unwrap().values[10_000], 1.0);
        let c = tmp("a.csv");
        h.write_csv(&c).unwrap();
        let text = std::fs::read_to_string(&c).unwrap();
        assert!(text.starts_with("time [s],uy [m],syy [Pa]\n0,0,-0\n"));
        assert_eq!(text.lines().count(), 10_002);
        std::fs::remove_file(p).ok();
        std::fs::remove_file(c).ok();
    }

    #[test]
    fn bad_rows_and_names_are_errors() {
        let p = tmp("b.h5");
        assert!(HistoryWriter::create(&p, &[("a/b", "m")]).is_err());
        assert!(HistoryWriter::create(&p, &[("a", "m"), ("a", "m")]).is_err());
        let mut w = HistoryWriter::create(&p, &[("a", "m")]).unwrap();
        let e = w.append(0.0, &[1.0, 2.0]).unwrap_err().to_string();
        assert!(e.contains("expected 1 values, got 2"), "{e}");
        assert!(w.set_attr("channels", "x").is_err());
        std::fs::remove_file(p).ok();
        assert!(read_history(Path::new("/nonexistent/x.h5")).is_err());
    }
}
