//! Occupancy images of ROS maps, decoded to 8-bit samples as map_server's image loader sees
//! them: Netpbm read by hand (PGM `P5` binary and `P2` ASCII, and their colour PPM twins `P6`
//! and `P3`, maxval up to 65535, scaled to 0..=255), and PNG through the `png` crate (grey, grey
//! with alpha, RGB, RGBA and palette images, 1 to 16 bits, expanded and stripped to 8 bits).

pub use super::error::ImageError;

/// Pixels the loader accepts at most (16 384 x 16 384), so a corrupt header cannot ask for
/// gigabytes.
pub const MAX_PIXELS: usize = 1 << 28;

/// A decoded image: `channels` 8-bit samples per pixel, row-major, row 0 at the top.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Raster {
    /// Pixels per row.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Samples per pixel: 1 grey, 2 grey and alpha, 3 RGB, 4 RGBA.
    pub channels: usize,
    /// `width * height * channels` samples.
    pub data: Vec<u8>,
}

impl Raster {
    /// Whether the last sample of each pixel is alpha.
    pub fn has_alpha(&self) -> bool {
        self.channels == 2 || self.channels == 4
    }

    /// The samples of pixel `(column, row)`, row 0 at the top.
    pub fn pixel(&self, column: usize, row: usize) -> &[u8] {
        let at = (row * self.width + column) * self.channels;
        &self.data[at..at + self.channels]
    }
}

/// Decodes a PGM/PPM or PNG image from its bytes (told apart by their magic numbers). The error
/// says what is wrong, without the file name.
pub fn decode(bytes: &[u8]) -> Result<Raster, ImageError> {
    if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
        decode_png(bytes)
    } else if bytes.len() >= 2 && bytes[0] == b'P' && b"2356".contains(&bytes[1]) {
        decode_pnm(bytes)
    } else {
        let head: String = bytes
            .iter()
            .take(4)
            .map(|b| format!("{b:02x}"))
            .collect::<Vec<_>>()
            .join(" ");
        Err(ImageError(format!(
            "not a PGM (P2/P5), PPM (P3/P6) or PNG image: it starts with bytes [{head}]"
        )))
    }
}

fn check_size(width: usize, height: usize) -> Result<(), ImageError> {
    if width == 0 || height == 0 {
        return Err(ImageError(format!(
            "the image is empty ({width} x {height} pixels)"
        )));
    }
    if width.saturating_mul(height) > MAX_PIXELS {
        return Err(ImageError(format!(
            "the image is {width} x {height} pixels, more than the {MAX_PIXELS} pixels allowed"
        )));
    }
    Ok(())
}

fn decode_png(bytes: &[u8]) -> Result<Raster, ImageError> {
    let mut decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    decoder.set_transformations(png::Transformations::normalize_to_color8());
    let mut reader = decoder
        .read_info()
        .map_err(|e| ImageError(format!("bad PNG header: {e}")))?;
    let (w, h) = reader.info().size();
    check_size(w as usize, h as usize)?;
    let size = reader
        .output_buffer_size()
        .ok_or("the PNG is too large to decode")?;
    let mut buf = vec![0; size];
    let info = reader
        .next_frame(&mut buf)
        .map_err(|e| ImageError(format!("bad PNG image data: {e}")))?;
    let channels = match info.color_type {
        png::ColorType::Grayscale => 1,
        png::ColorType::GrayscaleAlpha => 2,
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        png::ColorType::Indexed => return Err("the PNG palette could not be expanded".into()),
    };
    let (width, height) = (info.width as usize, info.height as usize);
    let row = width * channels;
    let mut data = Vec::with_capacity(row * height);
    for r in 0..height {
        let at = r * info.line_size;
        data.extend_from_slice(&buf[at..at + row]);
    }
    Ok(Raster {
        width,
        height,
        channels,
        data,
    })
}

/// Reads the Netpbm header's whitespace- and comment-separated numbers.
struct Header<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Header<'_> {
    fn skip_space(&mut self) {
        while let Some(&b) = self.bytes.get(self.at) {
            if b == b'#' {
                while self.bytes.get(self.at).is_some_and(|&c| c != b'\n') {
                    self.at += 1;
                }
            } else if b.is_ascii_whitespace() {
                self.at += 1;
            } else {
                break;
            }
        }
    }

    fn number(&mut self, what: &str) -> Result<usize, ImageError> {
        self.skip_space();
        let start = self.at;
        while self.bytes.get(self.at).is_some_and(u8::is_ascii_digit) {
            self.at += 1;
        }
        if start == self.at {
            let found = match self.bytes.get(self.at) {
                Some(b) => format!("`{}`", *b as char),
                None => "the end of the file".into(),
            };
            return Err(ImageError(format!(
                "bad Netpbm header: expected the {what}, found {found}"
            )));
        }
        std::str::from_utf8(&self.bytes[start..self.at])
            .ok()
            .and_then(|s| s.parse().ok())
            .ok_or_else(|| ImageError(format!("bad Netpbm header: the {what} is too large")))
    }
}

fn decode_pnm(bytes: &[u8]) -> Result<Raster, ImageError> {
    let kind = bytes[1];
    let channels = if kind == b'2' || kind == b'5' { 1 } else { 3 };
    let mut h = Header { bytes, at: 2 };
    let width = h.number("width")?;
    let height = h.number("height")?;
    let maxval = h.number("maxval")?;
    if !(1..=65535).contains(&maxval) {
        return Err(ImageError(format!(
            "bad Netpbm header: maxval {maxval} is out of range: allowed [1, 65535]"
        )));
    }
    check_size(width, height)?;
    let n = width * height * channels;
    let scale = |v: usize| -> Result<u8, ImageError> {
        if v > maxval {
            return Err(ImageError(format!(
                "a sample is {v}, above the maxval {maxval}"
            )));
        }
        Ok(((v as f64) * 255.0 / maxval as f64).round() as u8)
    };
    let mut data = Vec::with_capacity(n);
    if kind == b'5' || kind == b'6' {
        // Exactly one whitespace byte separates the header from the raster.
        if !bytes.get(h.at).is_some_and(u8::is_ascii_whitespace) {
            return Err("bad Netpbm header: no whitespace after the maxval".into());
        }
        let raster = &bytes[h.at + 1..];
        let wide = maxval > 255;
        let need = if wide { 2 * n } else { n };
        if raster.len() < need {
            return Err(ImageError(format!(
                "truncated pixel data: {width} x {height} pixels need {need} bytes, the file has {}",
                raster.len()
            )));
        }
        for k in 0..n {
            let v = if wide {
                u16::from_be_bytes([raster[2 * k], raster[2 * k + 1]]) as usize
            } else {
                raster[k] as usize
            };
            data.push(scale(v)?);
        }
    } else {
        for k in 0..n {
            let v = h.number(&format!("sample {k} of {n}")).map_err(|e| {
                ImageError(e.0.replace("bad Netpbm header", "bad ASCII pixel data"))
            })?;
            data.push(scale(v)?);
        }
    }
    Ok(Raster {
        width,
        height,
        channels,
        data,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ascii_and_binary_pgm_agree() {
        let ascii = b"P2\n# a comment\n3 2\n255\n0 128 255\n255 0 7\n";
        let mut binary = b"P5 3 2 255\n".to_vec();
        binary.extend_from_slice(&[0, 128, 255, 255, 0, 7]);
        let a = decode(ascii).unwrap();
        assert_eq!(a, decode(&binary).unwrap());
        assert_eq!((a.width, a.height, a.channels), (3, 2, 1));
        assert_eq!(a.pixel(1, 0), &[128]);
        assert_eq!(a.pixel(2, 1), &[7]);
    }

    #[test]
    fn sixteen_bit_pgm_scales_to_eight_bits() {
        let mut b = b"P5 2 1 65535\n".to_vec();
        b.extend_from_slice(&[0xff, 0xff, 0x80, 0x00]);
        assert_eq!(decode(&b).unwrap().data, vec![255, 128]);
    }

    #[test]
    fn bad_images_say_what_is_wrong() {
        assert!(decode(b"GIF89a").unwrap_err().0.contains("not a PGM"));
        assert!(
            decode(b"P5 4 4 255\n\x00\x00")
                .unwrap_err()
                .0
                .contains("truncated")
        );
        assert!(
            decode(b"P2 2 1 100\n5 101")
                .unwrap_err()
                .0
                .contains("above the maxval")
        );
        assert!(decode(b"P5 0 4 255\n").unwrap_err().0.contains("empty"));
        assert!(
            decode(b"P5 x")
                .unwrap_err()
                .0
                .contains("expected the width")
        );
        assert!(
            decode(b"\x89PNG\r\n\x1a\nxx")
                .unwrap_err()
                .0
                .contains("PNG")
        );
    }
}
