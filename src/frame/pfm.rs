//! Portable float maps: the depth output every tool outside convpipe can read.
//!
//! One channel (`Pf`), little-endian (scale `-1.0`), rows bottom to top as the format
//! requires; the value is the hit distance `t` along the pixel's ray, `+inf` on a miss.

use super::Frame;
use crate::Error;
use std::path::Path;

/// A decoded one-channel float map, rows top to bottom like [`Frame`].
#[derive(Clone, Debug, PartialEq)]
pub struct FloatMap {
    /// Columns, pixels.
    pub width: u32,
    /// Rows, pixels.
    pub height: u32,
    /// Row-major, top row first.
    pub data: Vec<f32>,
}

/// Encode a one-channel map given top row first (the file stores bottom row first).
pub fn encode(width: u32, height: u32, data: &[f32]) -> Vec<u8> {
    let mut out = format!("Pf\n{width} {height}\n-1.0\n").into_bytes();
    out.reserve(data.len() * 4);
    for row in data.chunks(width.max(1) as usize).rev() {
        for v in row {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    out
}

/// The frame's depth map, top row first: `t` as `f32`, `+inf` on a miss.
pub fn depth(frame: &Frame) -> Vec<f32> {
    frame
        .pixels
        .iter()
        .map(|p| if p.hit() { p.t as f32 } else { f32::INFINITY })
        .collect()
}

/// Write the frame's depth map as a PFM.
pub fn write_depth(path: &Path, frame: &Frame) -> Result<(), Error> {
    let bytes = encode(frame.width, frame.height, &depth(frame));
    crate::io::write_bytes(path, &bytes)
}

/// Decode a one-channel PFM of either byte order.
pub fn decode(bytes: &[u8]) -> Result<FloatMap, String> {
    // Header: three whitespace-separated tokens after the magic, one whitespace byte
    // before the raster.
    let mut pos = 0;
    let mut token = || -> Result<String, String> {
        while pos < bytes.len() && bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        let start = pos;
        while pos < bytes.len() && !bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        if start == pos {
            return Err("truncated PFM header".into());
        }
        let t = String::from_utf8_lossy(&bytes[start..pos]).into_owned();
        pos += 1;
        Ok(t)
    };
    let magic = token()?;
    if magic != "Pf" {
        return Err(format!(
            "expected a one-channel PFM (`Pf`), found `{magic}`"
        ));
    }
    let width: u32 = token()?
        .parse()
        .map_err(|e| format!("bad PFM width: {e}"))?;
    let height: u32 = token()?
        .parse()
        .map_err(|e| format!("bad PFM height: {e}"))?;
    let scale: f64 = token()?
        .parse()
        .map_err(|e| format!("bad PFM scale: {e}"))?;
    if scale == 0.0 || !scale.is_finite() {
        return Err(format!("bad PFM scale {scale}"));
    }
    let n = width as usize * height as usize;
    let raster = &bytes[pos.min(bytes.len())..];
    if raster.len() != n * 4 {
        return Err(format!(
            "PFM raster has {} bytes, {width}×{height} needs {}",
            raster.len(),
            n * 4
        ));
    }
    let mut data = vec![0.0f32; n];
    for (k, c) in raster.chunks_exact(4).enumerate() {
        let b = [c[0], c[1], c[2], c[3]];
        let v = if scale < 0.0 {
            f32::from_le_bytes(b)
        } else {
            f32::from_be_bytes(b)
        };
        // File row r (from the bottom) is frame row height - 1 - r.
        let (r, i) = (k / width as usize, k % width as usize);
        data[(height as usize - 1 - r) * width as usize + i] = v;
    }
    Ok(FloatMap {
        width,
        height,
        data,
    })
}

/// Read a one-channel PFM file.
pub fn read(path: &Path) -> Result<FloatMap, Error> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    decode(&bytes).map_err(|m| Error::input(path, "", m))
}
