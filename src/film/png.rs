//! 8-bit PNG files: composited over a background (ParaView-style screenshots) or with
//! straight alpha, metadata in text chunks; and a reader (round-trip tests, `compare`).
//!
//! Metadata: one chunk per (key, value), keyword = key; tEXt when the value is ASCII,
//! iTXt (UTF-8) otherwise. The reader returns tEXt, zTXt and iTXt chunks alike.

use super::{check_metadata, FilmError, Image};
use std::fs::File;
use std::io::{BufReader, BufWriter};
use std::path::Path;

/// How [`write_png`] turns premultiplied RGBA into 8-bit pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PngOptions {
    /// The colour the image is composited over (linear 0–1, as the image's values) when
    /// not `transparent`; alpha is then 255 everywhere.
    pub background: [f64; 3],
    /// Write straight (non-premultiplied) alpha, as the PNG format defines it, instead of
    /// compositing over the background.
    pub transparent: bool,
}

impl Default for PngOptions {
    fn default() -> Self {
        Self {
            background: [0.0; 3],
            transparent: false,
        }
    }
}

/// A 0–1 value as 8 bits, rounded to nearest; NaN gives 0.
fn to_u8(x: f64) -> u8 {
    (x.clamp(0.0, 1.0) * 255.0).round() as u8
}

/// One premultiplied pixel as 8-bit RGBA under `options`.
fn encode_pixel(p: [f32; 4], options: &PngOptions) -> [u8; 4] {
    let [r, g, b, a] = p.map(f64::from);
    if options.transparent {
        let a = if a.is_nan() { 0.0 } else { a.clamp(0.0, 1.0) };
        if a <= 0.0 {
            return [0; 4];
        }
        [to_u8(r / a), to_u8(g / a), to_u8(b / a), to_u8(a)]
    } else {
        // Over operator with premultiplied colour: out = rgb + (1 − a) · bg.
        let t = 1.0 - a.clamp(0.0, 1.0);
        let bg = options.background;
        [
            to_u8(r + t * bg[0]),
            to_u8(g + t * bg[1]),
            to_u8(b + t * bg[2]),
            255,
        ]
    }
}

/// Writes `image` as an 8-bit RGBA PNG (see [`PngOptions`]) with `metadata` as text chunks.
pub fn write_png(
    path: impl AsRef<Path>,
    image: &Image,
    options: &PngOptions,
    metadata: &[(String, String)],
) -> Result<(), FilmError> {
    let path = path.as_ref();
    image.check_consistent()?;
    check_metadata(path, metadata)?;
    let bytes: Vec<u8> = image
        .rgba
        .iter()
        .flat_map(|&p| encode_pixel(p, options))
        .collect();
    let file = File::create(path).map_err(|e| FilmError::io(path, e))?;
    let png_error = |e: ::png::EncodingError| FilmError::format(path, format!("writing PNG: {e}"));
    let mut encoder = ::png::Encoder::new(BufWriter::new(file), image.width, image.height);
    encoder.set_color(::png::ColorType::Rgba);
    encoder.set_depth(::png::BitDepth::Eight);
    for (key, value) in metadata {
        if value.is_ascii() {
            encoder.add_text_chunk(key.clone(), value.clone())
        } else {
            encoder.add_itxt_chunk(key.clone(), value.clone())
        }
        .map_err(png_error)?;
    }
    let mut writer = encoder.write_header().map_err(png_error)?;
    writer.write_image_data(&bytes).map_err(png_error)?;
    writer.finish().map_err(png_error)
}

/// Reads a PNG of any colour type and bit depth as premultiplied RGBA (its alpha taken as
/// straight, as the format defines it; no alpha = opaque), depth +∞, and its text chunks.
pub fn read_png(path: impl AsRef<Path>) -> Result<(Image, Vec<(String, String)>), FilmError> {
    let path = path.as_ref();
    let file = File::open(path).map_err(|e| FilmError::io(path, e))?;
    let bad = |e: ::png::DecodingError| FilmError::format(path, format!("reading PNG: {e}"));
    // The default 64 MiB limit would refuse a 4K 16-bit image.
    let limits = ::png::Limits { bytes: 1 << 34 };
    let mut decoder = ::png::Decoder::new_with_limits(BufReader::new(file), limits);
    // Palettes, low bit depths and tRNS become plain 8-bit (or 16-bit) samples.
    decoder.set_transformations(::png::Transformations::EXPAND);
    let mut reader = decoder.read_info().map_err(bad)?;
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| FilmError::format(path, "PNG too large for memory"))?;
    let mut buf = vec![0u8; size];
    let out = reader.next_frame(&mut buf).map_err(bad)?;
    // Text chunks may follow the image data.
    reader.finish().map_err(bad)?;

    let channels = match out.color_type {
        ::png::ColorType::Grayscale => 1,
        ::png::ColorType::GrayscaleAlpha => 2,
        ::png::ColorType::Rgb => 3,
        ::png::ColorType::Rgba => 4,
        ::png::ColorType::Indexed => {
            return Err(FilmError::format(path, "indexed PNG was not expanded"))
        }
    };
    let sixteen = out.bit_depth == ::png::BitDepth::Sixteen;
    let sample = |row: &[u8], k: usize| -> f32 {
        if sixteen {
            u16::from_be_bytes([row[2 * k], row[2 * k + 1]]) as f32 / 65535.0
        } else {
            row[k] as f32 / 255.0
        }
    };
    let mut image = Image::new(out.width, out.height);
    for j in 0..out.height as usize {
        let row = &buf[j * out.line_size..(j + 1) * out.line_size];
        for i in 0..out.width as usize {
            let s = |c: usize| sample(row, i * channels + c);
            let (rgb, a) = match channels {
                1 => ([s(0); 3], 1.0),
                2 => ([s(0); 3], s(1)),
                3 => ([s(0), s(1), s(2)], 1.0),
                _ => ([s(0), s(1), s(2)], s(3)),
            };
            image.rgba[j * out.width as usize + i] = [rgb[0] * a, rgb[1] * a, rgb[2] * a, a];
        }
    }

    let info = reader.info();
    let mut metadata = Vec::new();
    for chunk in &info.uncompressed_latin1_text {
        metadata.push((chunk.keyword.clone(), chunk.text.clone()));
    }
    for chunk in &info.compressed_latin1_text {
        metadata.push((chunk.keyword.clone(), chunk.get_text().map_err(bad)?));
    }
    for chunk in &info.utf8_text {
        metadata.push((chunk.keyword.clone(), chunk.get_text().map_err(bad)?));
    }
    Ok((image, metadata))
}
