//! NumPy `.npy` images: float32 [H, W, 4] premultiplied RGBA, C order, so scripts can
//! hand images to `tetcast compare` without an EXR library.
//!
//! The format: the magic "\x93NUMPY", a version byte pair, the header length (u16 LE in
//! version 1, u32 LE in 2 and 3), then a Python dict literal such as
//! `{'descr': '<f4', 'fortran_order': False, 'shape': (H, W, 4), }`, then the data.
//! Read: '<f4' and '>f4' (also '<f8' / '>f8', converted). Written: '<f4', version 1.0.

use super::{FilmError, Image};
use std::path::Path;

const MAGIC: &[u8] = b"\x93NUMPY";

/// Reads a [H, W, 4] float .npy as premultiplied RGBA; depth is +∞ (the format has none).
pub fn read_npy(path: impl AsRef<Path>) -> Result<Image, FilmError> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|e| FilmError::io(path, e))?;
    let bad = |message: String| FilmError::format(path, format!("not a usable .npy: {message}"));
    if bytes.len() < 10 || &bytes[..6] != MAGIC {
        return Err(bad("no \\x93NUMPY magic".into()));
    }
    let (header_len, start) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 if bytes.len() >= 12 => (
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        ),
        v => return Err(bad(format!("format version {v} is not supported"))),
    };
    let header = bytes
        .get(start..start + header_len)
        .ok_or_else(|| bad("truncated header".into()))?;
    let header = std::str::from_utf8(header).map_err(|_| bad("header is not text".into()))?;
    let descr = dict_value(header, "descr")
        .and_then(quoted)
        .ok_or_else(|| bad(format!("no 'descr' in header {header:?}")))?;
    let fortran = dict_value(header, "fortran_order")
        .ok_or_else(|| bad(format!("no 'fortran_order' in header {header:?}")))?;
    if fortran.starts_with("True") {
        return Err(bad("Fortran order is not supported (save C order)".into()));
    }
    let shape = dict_value(header, "shape")
        .and_then(tuple)
        .ok_or_else(|| bad(format!("no readable 'shape' in header {header:?}")))?;
    let [h, w, 4] = shape[..] else {
        return Err(bad(format!("shape {shape:?} is not (H, W, 4)")));
    };
    let (size, little, double) = match descr {
        "<f4" => (4, true, false),
        ">f4" => (4, false, false),
        "<f8" => (8, true, true),
        ">f8" => (8, false, true),
        other => return Err(bad(format!("dtype '{other}' is not float32 ('<f4')"))),
    };
    let (Ok(width), Ok(height)) = (u32::try_from(w), u32::try_from(h)) else {
        return Err(bad(format!("shape {shape:?} too large")));
    };
    let data = &bytes[start + header_len..];
    let want = w
        .checked_mul(h)
        .and_then(|n| n.checked_mul(4 * size))
        .ok_or_else(|| bad(format!("shape {shape:?} too large")))?;
    if data.len() != want {
        return Err(bad(format!(
            "{} data bytes for shape {shape:?} of '{descr}', want {want}",
            data.len()
        )));
    }
    let value = |chunk: &[u8]| -> f32 {
        match (double, little) {
            (false, true) => f32::from_le_bytes([chunk[0], chunk[1], chunk[2], chunk[3]]),
            (false, false) => f32::from_be_bytes([chunk[0], chunk[1], chunk[2], chunk[3]]),
            (true, _) => {
                let mut b = [0u8; 8];
                b.copy_from_slice(chunk);
                let x = if little {
                    f64::from_le_bytes(b)
                } else {
                    f64::from_be_bytes(b)
                };
                x as f32
            }
        }
    };
    let rgba = data
        .chunks_exact(4 * size)
        .map(|px| {
            let mut p = [0.0f32; 4];
            for (c, v) in p.iter_mut().enumerate() {
                *v = value(&px[c * size..(c + 1) * size]);
            }
            p
        })
        .collect();
    Ok(Image {
        width,
        height,
        rgba,
        depth: vec![f32::INFINITY; w * h],
    })
}

/// Writes the RGBA of `image` as a float32 [H, W, 4] .npy (version 1.0, '<f4', C order).
pub fn write_npy(path: impl AsRef<Path>, image: &Image) -> Result<(), FilmError> {
    let path = path.as_ref();
    image.check_consistent()?;
    let mut header = format!(
        "{{'descr': '<f4', 'fortran_order': False, 'shape': ({}, {}, 4), }}",
        image.height, image.width
    );
    // NumPy pads the header with spaces and a newline so the data starts 64-aligned.
    let unpadded = MAGIC.len() + 4 + header.len() + 1;
    header.push_str(&" ".repeat((64 - unpadded % 64) % 64));
    header.push('\n');
    let mut bytes = Vec::with_capacity(10 + header.len() + 16 * image.rgba.len());
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(&[1, 0]);
    // The header of a 2³²-pixel-a-side image still fits u16.
    bytes.extend_from_slice(&(header.len() as u16).to_le_bytes());
    bytes.extend_from_slice(header.as_bytes());
    for p in &image.rgba {
        for v in p {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
    }
    std::fs::write(path, bytes).map_err(|e| FilmError::io(path, e))
}

/// The text after `'key':` (or `"key":`) in a Python dict literal, leading spaces dropped.
fn dict_value<'a>(header: &'a str, key: &str) -> Option<&'a str> {
    [format!("'{key}'"), format!("\"{key}\"")]
        .iter()
        .find_map(|k| header.find(k.as_str()).map(|at| at + k.len()))
        .and_then(|at| header[at..].trim_start().strip_prefix(':'))
        .map(str::trim_start)
}

/// The contents of a leading '…' or "…" string.
fn quoted(text: &str) -> Option<&str> {
    let q = text.chars().next().filter(|c| *c == '\'' || *c == '"')?;
    let rest = &text[1..];
    rest.find(q).map(|end| &rest[..end])
}

/// The integers of a leading tuple "(a, b, c)" (or "(a,)").
fn tuple(text: &str) -> Option<Vec<usize>> {
    let inner = text.strip_prefix('(')?;
    let inner = &inner[..inner.find(')')?];
    inner
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.trim_end_matches('L').parse().ok())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_dict_parses_either_quote_style() {
        let h = "{'descr': '<f4', \"fortran_order\": False, 'shape': (480, 640, 4), }";
        assert_eq!(dict_value(h, "descr").and_then(quoted), Some("<f4"));
        assert!(dict_value(h, "fortran_order").unwrap().starts_with("False"));
        let shape = dict_value(h, "shape").and_then(tuple);
        assert_eq!(shape, Some(vec![480, 640, 4]));
        assert_eq!(tuple("(7,)"), Some(vec![7]));
        assert_eq!(tuple("(a, 2)"), None);
    }
}
