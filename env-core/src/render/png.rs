//! A minimal PNG encoder for debugging and tests: 8-bit RGB, no filtering, zlib "stored" blocks.
//!
//! The files are uncompressed (about 3 bytes per pixel), which any PNG reader accepts; they are
//! meant for looking at frames, not for storing videos.

use super::error::{check_size, RenderError};
use std::path::Path;

/// Largest payload of one stored deflate block (RFC 1951 §3.2.4: LEN is 16 bits).
const STORED_BLOCK_MAX: usize = 65_535;

/// CRC-32 (ISO 3309, polynomial 0xEDB88320 reflected) as PNG chunks use it.
fn crc32_update(mut crc: u32, bytes: &[u8]) -> u32 {
    const TABLE: [u32; 256] = crc_table();
    for &b in bytes {
        crc = TABLE[((crc ^ b as u32) & 0xff) as usize] ^ (crc >> 8);
    }
    crc
}

const fn crc_table() -> [u32; 256] {
    let mut table = [0u32; 256];
    let mut n = 0;
    while n < 256 {
        let mut c = n as u32;
        let mut k = 0;
        while k < 8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
            k += 1;
        }
        table[n] = c;
        n += 1;
    }
    table
}

pub(crate) fn crc32(bytes: &[u8]) -> u32 {
    crc32_update(0xFFFF_FFFF, bytes) ^ 0xFFFF_FFFF
}

/// Adler-32 checksum of the zlib stream (RFC 1950 §8).
#[derive(Clone, Copy)]
struct Adler32 {
    a: u32,
    b: u32,
}

impl Adler32 {
    const MOD: u32 = 65_521;

    fn new() -> Self {
        Adler32 { a: 1, b: 0 }
    }

    fn update(&mut self, bytes: &[u8]) {
        // 5552 is the largest run for which `b` cannot overflow u32 before the reduction.
        for chunk in bytes.chunks(5552) {
            for &x in chunk {
                self.a += x as u32;
                self.b += self.a;
            }
            self.a %= Self::MOD;
            self.b %= Self::MOD;
        }
    }

    fn value(self) -> u32 {
        (self.b << 16) | self.a
    }
}

pub(crate) fn adler32(bytes: &[u8]) -> u32 {
    let mut a = Adler32::new();
    a.update(bytes);
    a.value()
}

fn push_chunk(out: &mut Vec<u8>, kind: &[u8; 4], data: &[u8]) {
    out.extend_from_slice(&(data.len() as u32).to_be_bytes());
    let start = out.len();
    out.extend_from_slice(kind);
    out.extend_from_slice(data);
    let crc = crc32(&out[start..]);
    out.extend_from_slice(&crc.to_be_bytes());
}

/// Encodes a row-major `height × width × 3` RGB buffer as a PNG file image in memory.
pub fn encode_png(width: usize, height: usize, rgb: &[u8]) -> Result<Vec<u8>, RenderError> {
    check_size(width, height)?;
    let expected = width * height * 3;
    if rgb.len() != expected {
        return Err(RenderError::BufferLength {
            expected,
            got: rgb.len(),
        });
    }
    // The raw scanlines: each row is prefixed with filter type 0 (None).
    let row = width * 3;
    let mut raw = Vec::with_capacity(height * (row + 1));
    for y in 0..height {
        raw.push(0);
        raw.extend_from_slice(&rgb[y * row..(y + 1) * row]);
    }

    // zlib stream: CMF/FLG (deflate, 32 K window, no dictionary, FCHECK making it a multiple of 31),
    // stored blocks, then the Adler-32 of the uncompressed data.
    let blocks = raw.len().div_ceil(STORED_BLOCK_MAX).max(1);
    let mut z = Vec::with_capacity(raw.len() + 5 * blocks + 6);
    z.extend_from_slice(&[0x78, 0x01]);
    let mut chunks = raw.chunks(STORED_BLOCK_MAX).peekable();
    while let Some(block) = chunks.next() {
        let last = chunks.peek().is_none();
        let len = block.len() as u16;
        z.push(last as u8); // BFINAL bit, BTYPE = 00 (stored)
        z.extend_from_slice(&len.to_le_bytes());
        z.extend_from_slice(&(!len).to_le_bytes());
        z.extend_from_slice(block);
    }
    z.extend_from_slice(&adler32(&raw).to_be_bytes());

    let mut out = Vec::with_capacity(z.len() + 64);
    out.extend_from_slice(&[0x89, b'P', b'N', b'G', b'\r', b'\n', 0x1a, b'\n']);
    let mut ihdr = [0u8; 13];
    ihdr[0..4].copy_from_slice(&(width as u32).to_be_bytes());
    ihdr[4..8].copy_from_slice(&(height as u32).to_be_bytes());
    ihdr[8] = 8; // bit depth
    ihdr[9] = 2; // colour type: truecolour RGB
                 // compression 0, filter 0, interlace 0
    push_chunk(&mut out, b"IHDR", &ihdr);
    push_chunk(&mut out, b"IDAT", &z);
    push_chunk(&mut out, b"IEND", &[]);
    Ok(out)
}

/// Writes a row-major `height × width × 3` RGB buffer (as [`Renderer::render`](super::Renderer::render)
/// returns it) to `path` as a PNG file.
pub fn write_png(
    path: impl AsRef<Path>,
    width: usize,
    height: usize,
    rgb: &[u8],
) -> Result<(), RenderError> {
    let bytes = encode_png(width, height, rgb)?;
    std::fs::write(path, bytes)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checksums_match_published_check_values() {
        // CRC-32 check value of the "123456789" test string (the CRC catalogue's CRC-32/ISO-HDLC).
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        // Adler-32 of "Wikipedia" is the worked example of the algorithm's description: 0x11E60398.
        assert_eq!(adler32(b"Wikipedia"), 0x11E6_0398);
        // A long run exercises the deferred modulo: 1 + 255·n and the triangular sum, mod 65521.
        let n = 100_000u64;
        let a = (1 + 255 * n) % 65_521;
        let b = (n + 255 * n * (n + 1) / 2) % 65_521;
        assert_eq!(adler32(&vec![255u8; n as usize]), ((b << 16) | a) as u32);
    }

    /// Parses the chunk layout back and inflates the stored blocks by hand.
    fn decode_stored(png: &[u8]) -> (u32, u32, Vec<u8>) {
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        let mut pos = 8;
        let (mut w, mut h, mut idat) = (0, 0, Vec::new());
        loop {
            let len = u32::from_be_bytes(png[pos..pos + 4].try_into().unwrap()) as usize;
            let kind = &png[pos + 4..pos + 8];
            let data = &png[pos + 8..pos + 8 + len];
            let crc = u32::from_be_bytes(png[pos + 8 + len..pos + 12 + len].try_into().unwrap());
            assert_eq!(crc, crc32(&png[pos + 4..pos + 8 + len]), "chunk CRC");
            match kind {
                b"IHDR" => {
                    w = u32::from_be_bytes(data[0..4].try_into().unwrap());
                    h = u32::from_be_bytes(data[4..8].try_into().unwrap());
                    assert_eq!(&data[8..], &[8, 2, 0, 0, 0]);
                }
                b"IDAT" => idat.extend_from_slice(data),
                b"IEND" => break,
                other => panic!("unexpected chunk {other:?}"),
            }
            pos += 12 + len;
        }
        assert_eq!((u16::from_be_bytes([idat[0], idat[1]])) % 31, 0, "FCHECK");
        let mut raw = Vec::new();
        let mut p = 2;
        loop {
            let last = idat[p] & 1 == 1;
            assert_eq!(idat[p] >> 1, 0, "stored block type");
            let len = u16::from_le_bytes([idat[p + 1], idat[p + 2]]);
            let nlen = u16::from_le_bytes([idat[p + 3], idat[p + 4]]);
            assert_eq!(len, !nlen);
            raw.extend_from_slice(&idat[p + 5..p + 5 + len as usize]);
            p += 5 + len as usize;
            if last {
                break;
            }
        }
        let adler = u32::from_be_bytes(idat[p..p + 4].try_into().unwrap());
        assert_eq!(adler, adler32(&raw));
        assert_eq!(p + 4, idat.len());
        (w, h, raw)
    }

    #[test]
    fn round_trips_through_a_hand_decoder() {
        // 200×150 needs two stored blocks (150 rows of 601 bytes > 65535).
        let (w, h) = (200usize, 150usize);
        let rgb: Vec<u8> = (0..w * h * 3).map(|i| (i * 7 % 251) as u8).collect();
        let png = encode_png(w, h, &rgb).unwrap();
        let (pw, ph, raw) = decode_stored(&png);
        assert_eq!((pw as usize, ph as usize), (w, h));
        for y in 0..h {
            let r = &raw[y * (3 * w + 1)..(y + 1) * (3 * w + 1)];
            assert_eq!(r[0], 0, "filter byte");
            assert_eq!(&r[1..], &rgb[y * 3 * w..(y + 1) * 3 * w]);
        }
    }

    #[test]
    fn rejects_bad_sizes_and_lengths() {
        assert!(matches!(
            encode_png(0, 4, &[]),
            Err(RenderError::InvalidSize { param: "width", .. })
        ));
        assert!(matches!(
            encode_png(2, 2, &[0; 11]),
            Err(RenderError::BufferLength {
                expected: 12,
                got: 11
            })
        ));
    }
}
