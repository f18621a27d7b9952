//! Decoder of VTK XML binary data blocks, used by the `.vtu` reader for inline `binary`
//! arrays and for `AppendedData` (raw or base64): the size header (UInt32 or UInt64, in
//! the file's byte order), and the compressed framing `[nb][nu][np][nc_1..nc_nb]` followed
//! by the blocks (zlib, LZ4, LZMA/xz). Every size read from the file is checked against
//! the bytes that are really there before anything is allocated for it.

use base64::engine::{DecodePaddingMode, GeneralPurpose, GeneralPurposeConfig};
use base64::Engine;
use std::borrow::Cow;
use std::io::Read;

/// `compressor="..."` of the `VTKFile` element.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Compressor {
    None,
    Zlib,
    Lz4,
    Lzma,
}

impl Compressor {
    /// The compressor named by VTK's class name; `None` for an unknown one.
    pub(crate) fn from_xml(name: &str) -> Option<Self> {
        Some(match name {
            "" => Compressor::None,
            "vtkZLibDataCompressor" => Compressor::Zlib,
            "vtkLZ4DataCompressor" => Compressor::Lz4,
            "vtkLZMADataCompressor" => Compressor::Lzma,
            _ => return None,
        })
    }

    pub(crate) fn label(self) -> &'static str {
        match self {
            Compressor::None => "uncompressed",
            Compressor::Zlib => "zlib",
            Compressor::Lz4 => "lz4",
            Compressor::Lzma => "lzma",
        }
    }
}

/// How the blocks of one file are framed.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Framing {
    /// `header_type="UInt64"` (else UInt32).
    pub header64: bool,
    pub big_endian: bool,
    pub compressor: Compressor,
}

/// A problem in a block: `at` is the byte (from the start of the block) where it was
/// found, when that is known.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct BlockError {
    pub at: Option<u64>,
    pub problem: String,
}

fn fail<T>(at: Option<u64>, problem: impl Into<String>) -> Result<T, BlockError> {
    Err(BlockError {
        at,
        problem: problem.into(),
    })
}

/// LZ4 cannot expand a block by more than about 255 times (each input byte of a match
/// length extension adds at most 255 output bytes); a header claiming more is corrupt.
const LZ4_MAX_RATIO: u64 = 256;

impl Framing {
    fn header_size(&self) -> usize {
        if self.header64 {
            8
        } else {
            4
        }
    }

    /// Header integer `index` (0-based) of the block in `data`.
    fn header(&self, data: &[u8], index: usize) -> Result<u64, BlockError> {
        let hs = self.header_size();
        let at = index * hs;
        let Some(b) = data.get(at..at + hs) else {
            return fail(
                Some(at as u64),
                format!(
                    "the data ends inside its size header ({} bytes remain)",
                    data.len()
                ),
            );
        };
        Ok(match (self.header64, self.big_endian) {
            (true, false) => u64::from_le_bytes(b.try_into().unwrap_or_default()),
            (true, true) => u64::from_be_bytes(b.try_into().unwrap_or_default()),
            (false, false) => u32::from_le_bytes(b.try_into().unwrap_or_default()).into(),
            (false, true) => u32::from_be_bytes(b.try_into().unwrap_or_default()).into(),
        })
    }

    /// Decodes the array block at the start of `data` (raw bytes: after base64 decoding
    /// where the file is encoded), which must hold exactly `expected` bytes of values.
    pub(crate) fn decode_block<'a>(
        &self,
        data: &'a [u8],
        expected: u64,
    ) -> Result<Cow<'a, [u8]>, BlockError> {
        let hs = self.header_size();
        if self.compressor == Compressor::None {
            let n = self.header(data, 0)?;
            if n != expected {
                return fail(
                    Some(0),
                    format!("its header says {n} bytes, expected {expected}"),
                );
            }
            let available = (data.len() - hs) as u64;
            if n > available {
                return fail(
                    Some(hs as u64),
                    format!("needs {n} bytes but only {available} remain: the file is truncated"),
                );
            }
            return Ok(Cow::Borrowed(&data[hs..hs + n as usize]));
        }
        let nb = self.header(data, 0)?;
        let max_blocks = (data.len() / hs).saturating_sub(3) as u64;
        if nb > max_blocks {
            return fail(
                Some(0),
                format!(
                    "declares {nb} compressed blocks, but the {} bytes that remain cannot \
                     even hold their sizes",
                    data.len()
                ),
            );
        }
        let nb = nb as usize;
        let nu = self.header(data, 1)?;
        let np = self.header(data, 2)?;
        if nb == 0 {
            return if expected == 0 {
                Ok(Cow::Borrowed(&[]))
            } else {
                fail(Some(0), format!("has no blocks, expected {expected} bytes"))
            };
        }
        if np > nu {
            return fail(
                Some(2 * hs as u64),
                format!("last block size {np} is larger than the block size {nu}"),
            );
        }
        let last = if np == 0 { nu } else { np };
        let total = nu
            .checked_mul(nb as u64 - 1)
            .and_then(|t| t.checked_add(last));
        if total != Some(expected) {
            return fail(
                Some(0),
                format!(
                    "its {nb} blocks of {nu} bytes (last {last}) do not hold the expected \
                     {expected} bytes"
                ),
            );
        }
        let mut sizes = Vec::with_capacity(nb);
        for i in 0..nb {
            sizes.push(self.header(data, 3 + i)?);
        }
        let mut pos = (3 + nb) * hs;
        let body = sizes.iter().try_fold(0u64, |a, &b| a.checked_add(b));
        let body = body.unwrap_or(u64::MAX);
        if body > (data.len() - pos) as u64 {
            return fail(
                Some(pos as u64),
                format!(
                    "its compressed blocks need {body} bytes but only {} remain: the file is \
                     truncated",
                    data.len() - pos
                ),
            );
        }
        // Grow with what really decompresses (a corrupt size must not allocate).
        let mut out = Vec::with_capacity(expected.min(body.saturating_mul(8)) as usize);
        for (i, &nc) in sizes.iter().enumerate() {
            let want = if i + 1 == nb { last } else { nu };
            let block = &data[pos..pos + nc as usize];
            let start = out.len();
            let result = match self.compressor {
                Compressor::Zlib => flate2::bufread::ZlibDecoder::new(block)
                    .take(want.saturating_add(1))
                    .read_to_end(&mut out)
                    .map_err(|e| format!("zlib: {e}")),
                Compressor::Lzma => xz2::bufread::XzDecoder::new(block)
                    .take(want.saturating_add(1))
                    .read_to_end(&mut out)
                    .map_err(|e| format!("lzma: {e}")),
                Compressor::Lz4 => {
                    if want > nc.saturating_mul(LZ4_MAX_RATIO) + 64 {
                        return fail(
                            Some(pos as u64),
                            format!(
                                "compressed block {i} of {nc} bytes claims {want} bytes: more \
                                 than LZ4 can expand"
                            ),
                        );
                    }
                    out.resize(start + want as usize, 0);
                    lz4_flex::block::decompress_into(block, &mut out[start..])
                        .map_err(|e| format!("lz4: {e}"))
                }
                Compressor::None => unreachable!("handled above"),
            };
            let got = result.map_err(|problem| BlockError {
                at: Some(pos as u64),
                problem: format!("compressed block {i}: {problem}"),
            })?;
            if got as u64 != want {
                return fail(
                    Some(pos as u64),
                    format!("compressed block {i} decompresses to {got} bytes, expected {want}"),
                );
            }
            pos += nc as usize;
        }
        Ok(Cow::Owned(out))
    }
}

/// Lenient base64: padding optional, trailing bits allowed (writers differ).
const BASE64: GeneralPurpose = GeneralPurpose::new(
    &base64::alphabet::STANDARD,
    GeneralPurposeConfig::new()
        .with_decode_allow_trailing_bits(true)
        .with_decode_padding_mode(DecodePaddingMode::Indifferent),
);

/// Decodes base64 text that may be several padded base64 streams one after another (VTK
/// encodes a compressed array's header and its blocks separately), ignoring whitespace.
pub(crate) fn decode_base64(text: &[u8]) -> Result<Vec<u8>, BlockError> {
    let compact: Cow<[u8]> = if text.iter().any(u8::is_ascii_whitespace) {
        Cow::Owned(
            text.iter()
                .copied()
                .filter(|c| !c.is_ascii_whitespace())
                .collect(),
        )
    } else {
        Cow::Borrowed(text)
    };
    let mut out = Vec::with_capacity(compact.len() / 4 * 3 + 3);
    let mut rest: &[u8] = &compact;
    let mut done = 0usize;
    while !rest.is_empty() {
        // A stream ends with the 4-character group that holds its first '='.
        let end = match rest.iter().position(|&c| c == b'=') {
            Some(p) => ((p / 4 + 1) * 4).min(rest.len()),
            None => rest.len(),
        };
        let chunk = &rest[..end];
        BASE64.decode_vec(chunk, &mut out).map_err(|e| BlockError {
            at: None,
            problem: format!(
                "invalid base64 (in the characters from {done} on, whitespace not counted): {e}"
            ),
        })?;
        done += end;
        rest = &rest[end..];
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn zlib(data: &[u8]) -> Vec<u8> {
        use std::io::Write;
        let mut e = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
        e.write_all(data).unwrap();
        e.finish().unwrap()
    }

    #[test]
    fn multi_block_zlib_with_partial_last_block() {
        let data: Vec<u8> = (0..250u32).map(|i| (i * 7) as u8).collect();
        let blocks: Vec<Vec<u8>> = data.chunks(100).map(zlib).collect();
        let mut framed = Vec::new();
        for h in [3u32, 100, 50] {
            framed.extend(h.to_be_bytes());
        }
        for b in &blocks {
            framed.extend((b.len() as u32).to_be_bytes());
        }
        for b in &blocks {
            framed.extend(b);
        }
        let f = Framing {
            header64: false,
            big_endian: true,
            compressor: Compressor::Zlib,
        };
        assert_eq!(&*f.decode_block(&framed, 250).unwrap(), &data[..]);
        let e = f.decode_block(&framed, 251).unwrap_err();
        assert!(e.problem.contains("do not hold the expected 251"), "{e:?}");
        let e = f
            .decode_block(&framed[..framed.len() - 5], 250)
            .unwrap_err();
        assert!(e.problem.contains("truncated"), "{e:?}");
        let mut bad = framed.clone();
        let n = bad.len();
        bad[n - 10..].fill(0xAB);
        let e = f.decode_block(&bad, 250).unwrap_err();
        assert!(e.problem.contains("compressed block 2"), "{e:?}");
    }

    #[test]
    fn huge_block_counts_are_refused_before_allocating() {
        let f = Framing {
            header64: true,
            big_endian: false,
            compressor: Compressor::Lz4,
        };
        let mut framed = Vec::new();
        for h in [u64::MAX / 16, 1 << 40, 0] {
            framed.extend(h.to_le_bytes());
        }
        let e = f.decode_block(&framed, 8).unwrap_err();
        assert!(e.problem.contains("cannot even hold"), "{e:?}");
        // One block claiming the whole u64 range: refused by LZ4's ratio, no overflow.
        let mut framed = Vec::new();
        for h in [1, u64::MAX, 0, 4] {
            framed.extend(h.to_le_bytes());
        }
        framed.extend([0u8; 4]);
        let e = f.decode_block(&framed, u64::MAX).unwrap_err();
        assert!(e.problem.contains("more than LZ4 can expand"), "{e:?}");
        let z = Framing {
            compressor: Compressor::Zlib,
            ..f
        };
        assert!(z.decode_block(&framed, u64::MAX).is_err());
        let mut sizes = Vec::new();
        for h in [2, 8, 0, u64::MAX, u64::MAX] {
            sizes.extend(h.to_le_bytes());
        }
        let e = z.decode_block(&sizes, 16).unwrap_err();
        assert!(e.problem.contains("truncated"), "{e:?}");
    }

    #[test]
    fn base64_streams_may_be_concatenated() {
        let a = BASE64.encode([1u8, 2, 3, 4]);
        let b = BASE64.encode([5u8, 6]);
        let text = format!("{a}\n  {b}");
        assert_eq!(decode_base64(text.as_bytes()).unwrap(), [1, 2, 3, 4, 5, 6]);
        assert!(decode_base64(b"AAAA$$$$").is_err());
    }
}
