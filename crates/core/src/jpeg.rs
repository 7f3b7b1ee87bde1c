//! A cheap JPEG sanity check (markers and frame size) for validating thousands of frames
//! without decoding them; a full decode is available on request.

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
    if bytes.is_empty() {
        return Err("not a JPEG file (it is empty: 0 bytes)".into());
    }
    if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
        return Err("not a JPEG file (it is a PNG image; A2A frames are JPEG)".into());
    }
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

/// The largest side `decode_check` decodes: 8K, six times an A2A frame's width. Without it a
/// header claiming 65535×65535 pixels would have the decoder allocate 12 GB.
pub(crate) const MAX_DECODE_SIDE: usize = 8192;

/// Decodes the whole image and makes sure every scanline is in the file. Decoders, strict
/// ones included, read a scan that stops early as if zero bits followed, so a frame whose
/// second half is missing decodes to a picture. Here the image is decoded twice: as it is,
/// and with bytes of one bits (`FF 00`, the JPEG spelling of eight ones) put just before the
/// end-of-image marker. A complete scan ends before them and both decodes agree; a short one
/// runs into them, and a run of ones is no valid Huffman code, so the second decode fails or
/// differs.
pub(crate) fn decode_check(bytes: &[u8]) -> Result<(u32, u32), String> {
    let (w, h, pixels) = strict_decode(bytes)?;
    let end = bytes
        .windows(2)
        .rposition(|w| w == [0xFF, 0xD9])
        .unwrap_or(bytes.len());
    let mut padded = Vec::with_capacity(bytes.len() + ONES.len());
    padded.extend_from_slice(&bytes[..end]);
    padded.extend_from_slice(&ONES);
    padded.extend_from_slice(&bytes[end..]);
    match strict_decode(&padded) {
        Ok((_, _, again)) if again == pixels => Ok((w, h)),
        _ => Err("truncated JPEG (the image data stops before the last scanline)".into()),
    }
}

/// What a step sends the model must be a picture: the header is read first and a size of
/// 0 or over [`MAX_DECODE_SIDE`] a side refused before the decoder allocates anything for it,
/// then the whole image is decoded ([`decode_check`]). Returns the size; an error says what
/// is wrong in a few words.
pub fn validate(bytes: &[u8]) -> Result<(u32, u32), String> {
    let header = probe(bytes)?;
    let (w, h) = (header.width as usize, header.height as usize);
    if w == 0 || h == 0 {
        return Err(format!("corrupt JPEG (its header says {w}×{h} pixels)"));
    }
    if w.max(h) > MAX_DECODE_SIDE {
        return Err(format!(
            "its header says {w}×{h} pixels, more than the {MAX_DECODE_SIDE} a side agrivln decodes (A2A frames are 1280×720)"
        ));
    }
    decode_check(bytes)
}

/// 64 bytes of one bits, byte-stuffed.
const ONES: [u8; 128] = {
    let mut b = [0u8; 128];
    let mut i = 0;
    while i < 128 {
        b[i] = 0xFF;
        i += 2;
    }
    b
};

fn strict_decode(bytes: &[u8]) -> Result<(u32, u32, Vec<u8>), String> {
    use zune_core::bytestream::ZCursor;
    use zune_core::options::DecoderOptions;
    let options = DecoderOptions::default()
        .set_strict_mode(true)
        .set_max_width(MAX_DECODE_SIDE)
        .set_max_height(MAX_DECODE_SIDE);
    let mut decoder = zune_jpeg::JpegDecoder::new_with_options(ZCursor::new(bytes), options);
    let pixels = decoder
        .decode()
        // The decoder's messages may span lines; the sentence they end up in must not.
        .map_err(|e| {
            let e = e.to_string();
            format!(
                "cannot be decoded ({})",
                e.split_whitespace().collect::<Vec<_>>().join(" ")
            )
        })?;
    let (w, h) = decoder
        .dimensions()
        .ok_or_else(|| "cannot be decoded (no frame header)".to_string())?;
    Ok((w as u32, h as u32, pixels))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tiny_jpeg(w: u32, h: u32) -> Vec<u8> {
        let img = image::RgbImage::from_fn(w, h, |x, y| {
            image::Rgb([
                (x * 7 % 256) as u8,
                (y * 3 % 256) as u8,
                ((x ^ y) % 256) as u8,
            ])
        });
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

    #[test]
    fn a_strict_decode_refuses_a_frame_cut_in_half() {
        let b = tiny_jpeg(256, 256);
        assert_eq!(decode_check(&b), Ok((256, 256)));
        // The first half, closed with an end-of-image marker so the quick probe passes: a
        // lenient decode paints the rest grey and succeeds.
        let mut half = b[..b.len() / 2].to_vec();
        half.extend_from_slice(&[0xFF, 0xD9]);
        assert!(probe(&half).is_ok());
        assert!(image::load_from_memory(&half).is_ok(), "lenient decode");
        assert!(decode_check(&half).unwrap_err().contains("truncated"));
        assert!(decode_check(&b[..b.len() / 2]).is_err());
        // Cut just short of the end too, where only the last MCU row is missing.
        let mut most = b[..b.len() - 40].to_vec();
        most.extend_from_slice(&[0xFF, 0xD9]);
        assert!(decode_check(&most).is_err());
        // Padding after the end-of-image marker, as some encoders write, is fine.
        let mut tail = b.clone();
        tail.extend_from_slice(&[0; 7]);
        assert_eq!(decode_check(&tail), Ok((256, 256)));
    }

    #[test]
    fn complete_frames_of_any_size_and_content_pass() {
        for (w, h) in [(1, 1), (8, 8), (17, 9), (64, 36), (1280, 720)] {
            let plain = image::RgbImage::from_pixel(w, h, image::Rgb([10, 200, 30]));
            let mut out = std::io::Cursor::new(Vec::new());
            image::DynamicImage::ImageRgb8(plain)
                .write_to(&mut out, image::ImageFormat::Jpeg)
                .unwrap();
            assert_eq!(decode_check(&out.into_inner()), Ok((w, h)), "{w}×{h} plain");
            assert_eq!(decode_check(&tiny_jpeg(w, h)), Ok((w, h)), "{w}×{h}");
        }
    }

    #[test]
    fn validate_names_what_each_kind_of_bad_frame_is() {
        let good = tiny_jpeg(64, 36);
        assert_eq!(validate(&good), Ok((64, 36)));
        let png = {
            let mut out = std::io::Cursor::new(Vec::new());
            image::DynamicImage::ImageRgb8(image::RgbImage::new(4, 4))
                .write_to(&mut out, image::ImageFormat::Png)
                .unwrap();
            out.into_inner()
        };
        let mut giant = good.clone();
        let sof = giant.windows(2).position(|w| w == [0xFF, 0xC0]).unwrap();
        // 20000×20000: within a u16, past what is decoded.
        giant[sof + 5..sof + 9].copy_from_slice(&[0x4E, 0x20, 0x4E, 0x20]);
        let mut zero = good.clone();
        zero[sof + 5..sof + 7].copy_from_slice(&[0, 0]);
        let mut cut = good[..good.len() / 2].to_vec();
        cut.extend_from_slice(&[0xFF, 0xD9]);
        for (bytes, want) in [
            (&b""[..], "it is empty"),
            (b"hello, not a frame\n", "no start-of-image marker"),
            (&png, "it is a PNG image"),
            (&good[..good.len() - 40], "truncated JPEG"),
            (&cut, "cannot be decoded"),
            (&giant, "20000×20000 pixels, more than the 8192"),
            (&zero, "64×0 pixels"),
        ] {
            let e = validate(bytes).unwrap_err();
            assert!(e.contains(want), "{want}: {e}");
        }
    }

    #[test]
    fn a_strict_decode_refuses_giant_headers_before_allocating() {
        let mut b = tiny_jpeg(64, 36);
        // Rewrite the SOF0 size to 60000×60000.
        let sof = b.windows(2).position(|w| w == [0xFF, 0xC0]).unwrap();
        b[sof + 5..sof + 9].copy_from_slice(&[0xEA, 0x60, 0xEA, 0x60]);
        assert!(decode_check(&b).is_err());
    }
}
