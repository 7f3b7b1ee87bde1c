//! A cheap JPEG sanity check (markers and frame size) for validating thousands of frames
//! without decoding them; a full decode is available on request.

use std::path::Path;

/// What a quick look at a JPEG file found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct JpegHeader {
    /// Width in pixels.
    pub width: u16,
    /// Height in pixels.
    pub height: u16,
}

/// Reads the start-of-frame header; an error says what is wrong in a few words.
pub fn probe(bytes: &[u8]) -> Result<JpegHeader, String> {
    if bytes.len() < 4 || bytes[0] != 0xFF || bytes[1] != 0xD8 {
        return Err("not a JPEG file (no start-of-image marker)".into());
    }
    let mut i = 2;
    while i + 4 <= bytes.len() {
        if bytes[i] != 0xFF {
            return Err(format!("corrupt JPEG (bad marker at byte {i})"));
        }
        let marker = bytes[i + 1];
        if marker == 0xFF {
            i += 1;
            continue;
        }
        if marker == 0xD8 || (0xD0..=0xD7).contains(&marker) || marker == 0x01 {
            i += 2;
            continue;
        }
        let len = u16::from_be_bytes([bytes[i + 2], bytes[i + 3]]) as usize;
        if len < 2 || i + 2 + len > bytes.len() {
            return Err("truncated JPEG (a header segment runs past the end)".into());
        }
        // SOF0..SOF15 except DHT (C4), JPG (C8) and DAC (CC).
        if (0xC0..=0xCF).contains(&marker) && ![0xC4, 0xC8, 0xCC].contains(&marker) {
            if len < 7 {
                return Err("corrupt JPEG (short frame header)".into());
            }
            let height = u16::from_be_bytes([bytes[i + 5], bytes[i + 6]]);
            let width = u16::from_be_bytes([bytes[i + 7], bytes[i + 8]]);
            if !ends_with_eoi(bytes) {
                return Err("truncated JPEG (no end-of-image marker)".into());
            }
            return Ok(JpegHeader { width, height });
        }
        i += 2 + len;
    }
    Err("corrupt JPEG (no frame header)".into())
}

fn ends_with_eoi(bytes: &[u8]) -> bool {
    // Some encoders pad after EOI; look at the last few bytes.
    let tail = &bytes[bytes.len().saturating_sub(16)..];
    tail.windows(2).any(|w| w == [0xFF, 0xD9])
}

/// Decodes the whole image to be sure it is readable.
pub fn decode_check(path: &Path) -> Result<(u32, u32), String> {
    let img = image::ImageReader::open(path)
        .map_err(|e| e.to_string())?
        .with_guessed_format()
        .map_err(|e| e.to_string())?
        .decode()
        .map_err(|e| format!("cannot be decoded ({e})"))?;
    Ok((img.width(), img.height()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tiny_jpeg(w: u32, h: u32) -> Vec<u8> {
        let img = image::RgbImage::from_pixel(w, h, image::Rgb([10, 200, 30]));
        let mut out = std::io::Cursor::new(Vec::new());
        image::DynamicImage::ImageRgb8(img)
            .write_to(&mut out, image::ImageFormat::Jpeg)
            .unwrap();
        out.into_inner()
    }

    #[test]
    fn reads_the_size() {
        let b = tiny_jpeg(64, 36);
        assert_eq!(
            probe(&b),
            Ok(JpegHeader {
                width: 64,
                height: 36
            })
        );
    }

    #[test]
    fn spots_truncation_and_garbage() {
        let b = tiny_jpeg(64, 36);
        assert!(probe(&b[..b.len() - 40]).unwrap_err().contains("truncated"));
        assert!(probe(b"hello world").unwrap_err().contains("not a JPEG"));
        assert!(probe(&[]).is_err());
    }
}
