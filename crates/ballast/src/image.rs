//! PNG silhouettes: decoding any PNG colour type and bit depth to luminance in [0, 1]
//! (alpha composited over white, so a transparent background reads as background), Otsu's
//! threshold for photographs, and 8-bit greyscale encoding for the generated library.

use crate::error::BallastError;
use std::path::Path;

/// Luminance image, row 0 at the top as stored in the file, `v[row * width + col]` in [0, 1].
#[derive(Debug, Clone, PartialEq)]
pub struct Grey {
    pub width: usize,
    pub height: usize,
    pub v: Vec<f64>,
}

impl Grey {
    pub fn at(&self, col: usize, row: usize) -> f64 {
        self.v[row * self.width + col]
    }
}

fn png_err(path: &Path, e: impl std::fmt::Display) -> BallastError {
    BallastError::Png {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Reads a PNG of any colour type (greyscale, RGB, palette, with or without alpha; 1 to 16 bits)
/// as luminance, ITU-R BT.601 weights for colour.
pub fn read_png(path: &Path) -> Result<Grey, BallastError> {
    let file = std::fs::File::open(path).map_err(|e| BallastError::io(path, e))?;
    let mut dec = png::Decoder::new(std::io::BufReader::new(file));
    dec.set_transformations(png::Transformations::normalize_to_color8());
    let mut reader = dec.read_info().map_err(|e| png_err(path, e))?;
    let (w, h) = {
        let info = reader.info();
        (info.width as usize, info.height as usize)
    };
    // cap the size so that a corrupt header cannot ask for an absurd buffer
    if w == 0 || h == 0 || w.saturating_mul(h) > 100_000_000 {
        return Err(png_err(
            path,
            format!("image size {w} x {h} outside 1 .. 1e8 pixels"),
        ));
    }
    let mut buf = vec![0u8; reader.output_buffer_size()];
    let out = reader.next_frame(&mut buf).map_err(|e| png_err(path, e))?;
    let ch = match out.color_type {
        png::ColorType::Grayscale => 1,
        png::ColorType::GrayscaleAlpha => 2,
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        png::ColorType::Indexed => {
            return Err(png_err(path, "palette image was not expanded"));
        }
    };
    let line = out.line_size;
    let mut v = Vec::with_capacity(w * h);
    for row in 0..h {
        let l = &buf[row * line..row * line + w * ch];
        for px in l.chunks_exact(ch) {
            let f = |b: u8| b as f64 / 255.0;
            let (lum, alpha) = match ch {
                1 => (f(px[0]), 1.0),
                2 => (f(px[0]), f(px[1])),
                3 => (0.299 * f(px[0]) + 0.587 * f(px[1]) + 0.114 * f(px[2]), 1.0),
                _ => (
                    0.299 * f(px[0]) + 0.587 * f(px[1]) + 0.114 * f(px[2]),
                    f(px[3]),
                ),
            };
            v.push(alpha * lum + (1.0 - alpha));
        }
    }
    Ok(Grey {
        width: w,
        height: h,
        v,
    })
}

/// Writes an 8-bit greyscale PNG (0 black, 1 white).
pub fn write_png(path: &Path, img: &Grey) -> Result<(), BallastError> {
    if let Some(d) = path.parent() {
        if !d.as_os_str().is_empty() {
            std::fs::create_dir_all(d).map_err(|e| BallastError::io(d, e))?;
        }
    }
    let file = std::fs::File::create(path).map_err(|e| BallastError::io(path, e))?;
    let mut enc = png::Encoder::new(
        std::io::BufWriter::new(file),
        img.width as u32,
        img.height as u32,
    );
    enc.set_color(png::ColorType::Grayscale);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(png::Compression::Best);
    let mut wr = enc.write_header().map_err(|e| png_err(path, e))?;
    let data: Vec<u8> = img
        .v
        .iter()
        .map(|&x| (x.clamp(0.0, 1.0) * 255.0).round() as u8)
        .collect();
    wr.write_image_data(&data).map_err(|e| png_err(path, e))?;
    wr.finish().map_err(|e| png_err(path, e))?;
    Ok(())
}

/// Otsu's threshold (Otsu 1979): the grey level that maximises the between-class variance of
/// a 256-bin histogram, returned in [0, 1]. When the maximum is a plateau (a binary image has
/// the same variance for every level between its two greys) the middle of the plateau is
/// taken, so a binary image is cut at 0.5 and marching squares puts the outline on the pixel
/// edges rather than on the stone's pixel centres.
pub fn otsu(img: &Grey) -> f64 {
    let mut hist = [0u64; 256];
    for &x in &img.v {
        hist[(x.clamp(0.0, 1.0) * 255.0).round() as usize] += 1;
    }
    let total = img.v.len() as f64;
    let sum_all: f64 = hist
        .iter()
        .enumerate()
        .map(|(i, &c)| i as f64 * c as f64)
        .sum();
    let (mut w0, mut sum0) = (0.0, 0.0);
    let (mut best, mut best_lo, mut best_hi) = (-1.0, 127usize, 127usize);
    for (t, &c) in hist.iter().enumerate().take(255) {
        w0 += c as f64;
        sum0 += t as f64 * c as f64;
        let w1 = total - w0;
        if w0 == 0.0 || w1 == 0.0 {
            continue;
        }
        let m0 = sum0 / w0;
        let m1 = (sum_all - sum0) / w1;
        let var = w0 * w1 * (m0 - m1).powi(2);
        if var > best * (1.0 + 1e-12) {
            best = var;
            best_lo = t;
            best_hi = t;
        } else if var >= best * (1.0 - 1e-12) {
            best_hi = t;
        }
    }
    (0.5 * (best_lo + best_hi) as f64 + 0.5) / 255.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn png_round_trip_and_otsu() {
        let dir = std::env::temp_dir().join(format!("ballast-img-{}", std::process::id()));
        let p = dir.join("a.png");
        let mut v = vec![0.9; 20 * 10];
        for x in v.iter_mut().take(60) {
            *x = 0.1;
        }
        let g = Grey {
            width: 20,
            height: 10,
            v,
        };
        write_png(&p, &g).unwrap();
        let r = read_png(&p).unwrap();
        assert_eq!((r.width, r.height), (20, 10));
        for (a, b) in g.v.iter().zip(&r.v) {
            assert!((a - b).abs() < 1.0 / 255.0);
        }
        let t = otsu(&r);
        assert!(t > 0.1 && t < 0.9, "{t}");
        let bin = Grey {
            width: 2,
            height: 1,
            v: vec![0.0, 1.0],
        };
        assert!((otsu(&bin) - 0.5).abs() < 0.01, "{}", otsu(&bin));
        assert!(read_png(&dir.join("missing.png")).is_err());
        std::fs::write(dir.join("bad.png"), b"not a png").unwrap();
        let e = read_png(&dir.join("bad.png")).unwrap_err().to_string();
        assert!(e.contains("bad.png"), "{e}");
        std::fs::remove_dir_all(dir).ok();
    }

    fn encode(path: &Path, w: u32, h: u32, ct: png::ColorType, bd: png::BitDepth, data: &[u8]) {
        let f = std::fs::File::create(path).unwrap();
        let mut e = png::Encoder::new(f, w, h);
        e.set_color(ct);
        e.set_depth(bd);
        let mut wr = e.write_header().unwrap();
        wr.write_image_data(data).unwrap();
    }

    #[test]
    fn one_bit_and_rgba_silhouettes() {
        let dir = std::env::temp_dir().join(format!("ballast-img2-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        // 1-bit: 8 x 2, first row 0b1111_0000 -> white white white white black ...
        let p = dir.join("bits.png");
        encode(
            &p,
            8,
            2,
            png::ColorType::Grayscale,
            png::BitDepth::One,
            &[0b1111_0000, 0b0000_1111],
        );
        let g = read_png(&p).unwrap();
        assert_eq!(g.v[..8], [1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(g.v[8..], [0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0]);
        // RGBA: a transparent pixel reads as white background, an opaque red one by luminance
        let p = dir.join("rgba.png");
        encode(
            &p,
            2,
            1,
            png::ColorType::Rgba,
            png::BitDepth::Eight,
            &[0, 0, 0, 0, 255, 0, 0, 255],
        );
        let g = read_png(&p).unwrap();
        assert!((g.v[0] - 1.0).abs() < 1e-12);
        assert!((g.v[1] - 0.299).abs() < 1e-12);
        std::fs::remove_dir_all(dir).ok();
    }
}
