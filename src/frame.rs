//! Thermal frames: raw sensor counts with their bit depth, and their file I/O.
//!
//! A radiometric LWIR camera such as STheReO's delivers 14-bit counts in 16-bit containers
//! (PNG `MONO16`). [`ThermalFrame`] keeps those counts untouched; a
//! [`Preprocessor`](crate::preprocess::Preprocessor) turns them into the 8-bit [`GrayImage`]
//! that feature extraction needs.
//!
//! Accepted files: 8- and 16-bit grey PNG and TIFF (uncompressed, LZW, Deflate, PackBits), with
//! or without alpha (alpha is dropped). Colour images are converted to luma
//! (Rec. 601: 0.299 R + 0.587 G + 0.114 B, as `image` does) so that RGB datasets can be used to
//! build vocabularies; floating-point images are refused.

use std::io::Cursor;
use std::path::Path;

use image::{DynamicImage, ImageBuffer, ImageFormat, ImageReader, Luma};

use crate::error::{Error, Result};

/// An 8-bit grey image (the output of preprocessing, the input of feature extraction).
pub type GrayImage = image::GrayImage;

/// A raw thermal frame: `width × height` counts in row-major order and the bit depth of the
/// container they came in (8 or 16).
#[derive(Clone, PartialEq, Eq)]
pub struct ThermalFrame {
    width: u32,
    height: u32,
    bit_depth: u8,
    data: Vec<u16>,
}

impl std::fmt::Debug for ThermalFrame {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ThermalFrame")
            .field("width", &self.width)
            .field("height", &self.height)
            .field("bit_depth", &self.bit_depth)
            .finish_non_exhaustive()
    }
}

/// Largest image [`ThermalFrame::load`] and [`ThermalFrame::decode`] accept, in pixels
/// (width × height): 2²⁵ = 33,554,432, e.g. 8192 × 4096, a 64 MiB frame of 16-bit counts.
/// Thermal cameras are far smaller (640 × 512, 1280 × 1024); the limit stops a small file that
/// declares a huge image from taking gigabytes.
pub const DEFAULT_MAX_PIXELS: u64 = 1 << 25;

impl ThermalFrame {
    /// Wraps counts in a frame. Fails if either side is zero, `data.len() != width × height`,
    /// `bit_depth` is not in 1..=16, or a count does not fit in `bit_depth` bits.
    pub fn new(width: u32, height: u32, bit_depth: u8, data: Vec<u16>) -> Result<Self> {
        if width == 0 || height == 0 {
            return Err(Error::InvalidImage(format!(
                "frame size {width}x{height} has a zero side"
            )));
        }
        if !(1..=16).contains(&bit_depth) {
            return Err(Error::param(
                "bit_depth",
                format!("{bit_depth} is not in 1..=16"),
            ));
        }
        let expected = width as usize * height as usize;
        if data.len() != expected {
            return Err(Error::InvalidImage(format!(
                "{} counts for a {width}x{height} frame (expected {expected})",
                data.len()
            )));
        }
        if bit_depth < 16 {
            let limit = (1u32 << bit_depth) - 1;
            if let Some(&v) = data.iter().find(|&&v| u32::from(v) > limit) {
                return Err(Error::InvalidImage(format!(
                    "count {v} does not fit in {bit_depth} bits"
                )));
            }
        }
        Ok(Self {
            width,
            height,
            bit_depth,
            data,
        })
    }

    /// A frame from an 8-bit grey image (bit depth 8).
    pub fn from_gray8(image: &GrayImage) -> Result<Self> {
        let (w, h) = image.dimensions();
        Self::new(
            w,
            h,
            8,
            image.as_raw().iter().map(|&v| u16::from(v)).collect(),
        )
    }

    /// Loads a PNG or TIFF file (format guessed from its contents, not its extension).
    /// Errors name the file: [`Error::Io`] if it cannot be read, [`Error::ImageDecode`] if it is
    /// truncated or corrupt, [`Error::UnsupportedImage`] if it is not a PNG or TIFF file or
    /// holds floating-point data.
    ///
    /// An image declaring more than [`DEFAULT_MAX_PIXELS`] pixels is refused before it is
    /// decoded ([`Error::UnsupportedImage`]); [`load_limited`](Self::load_limited) takes
    /// another limit.
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        Self::load_limited(path, DEFAULT_MAX_PIXELS)
    }

    /// [`load`](Self::load) with a limit of `max_pixels` (width × height) instead of
    /// [`DEFAULT_MAX_PIXELS`].
    pub fn load_limited(path: impl AsRef<Path>, max_pixels: u64) -> Result<Self> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        Self::decode_limited(&bytes, path, max_pixels)
    }

    /// Decodes an image held in memory; `name` is used in error messages. Refuses images
    /// above [`DEFAULT_MAX_PIXELS`] as [`load`](Self::load) does.
    pub fn decode(bytes: &[u8], name: impl AsRef<Path>) -> Result<Self> {
        Self::decode_limited(bytes, name, DEFAULT_MAX_PIXELS)
    }

    /// [`decode`](Self::decode) with a limit of `max_pixels` (width × height): the size the
    /// file declares is read from its header first, and a larger image is refused before
    /// anything is allocated for it (a 249 KB PNG can declare 16000 × 16000 pixels, 512 MB of
    /// 16-bit counts). The decoder's own allocations are capped at 16 bytes per allowed pixel.
    pub fn decode_limited(bytes: &[u8], name: impl AsRef<Path>, max_pixels: u64) -> Result<Self> {
        let name = name.as_ref();
        let decode_err = |e: image::ImageError| Error::ImageDecode {
            path: name.to_path_buf(),
            reason: e.to_string(),
        };
        let open = || {
            let reader = ImageReader::new(Cursor::new(bytes))
                .with_guessed_format()
                .map_err(|e| Error::io(name, e))?;
            // Only PNG and TIFF decoders are built in: a file recognised as another format
            // (its magic bytes: PNM, GIF, …) is as unsupported as an unrecognised one.
            match reader.format() {
                Some(ImageFormat::Png | ImageFormat::Tiff) => Ok(reader),
                other => Err(Error::UnsupportedImage {
                    path: name.to_path_buf(),
                    reason: match other {
                        Some(f) => format!("not a PNG or TIFF file (a {f:?} file)"),
                        None => "not a PNG or TIFF file".into(),
                    },
                }),
            }
        };
        let (w, h) = open()?.into_dimensions().map_err(decode_err)?;
        let pixels = u64::from(w) * u64::from(h);
        if pixels > max_pixels {
            return Err(Error::UnsupportedImage {
                path: name.to_path_buf(),
                reason: format!(
                    "{w}x{h} is {pixels} pixels, above the limit of {max_pixels} \
                     (raise it with --max-pixels, or ThermalFrame::load_limited)"
                ),
            });
        }
        let mut reader = open()?;
        let mut limits = image::Limits::default();
        limits.max_alloc = Some(max_pixels.saturating_mul(16).max(1 << 20));
        reader.limits(limits);
        let image = reader.decode().map_err(decode_err)?;
        Self::from_dynamic(image).map_err(|e| match e {
            Error::UnsupportedImage { reason, .. } => Error::UnsupportedImage {
                path: name.to_path_buf(),
                reason,
            },
            Error::InvalidImage(reason) => Error::ImageDecode {
                path: name.to_path_buf(),
                reason,
            },
            other => other,
        })
    }

    /// Converts a decoded image: grey stays as it is, alpha is dropped, colour becomes luma.
    pub fn from_dynamic(image: DynamicImage) -> Result<Self> {
        let (w, h) = (image.width(), image.height());
        let unsupported = |what: &str| Error::UnsupportedImage {
            path: "<memory>".into(),
            reason: format!("{what} images are not supported"),
        };
        match image {
            DynamicImage::ImageLuma8(img) => Self::from_gray8(&img),
            DynamicImage::ImageLuma16(img) => Self::new(w, h, 16, img.into_raw()),
            DynamicImage::ImageLumaA8(img) => {
                Self::new(w, h, 8, img.pixels().map(|p| u16::from(p.0[0])).collect())
            }
            DynamicImage::ImageLumaA16(img) => {
                Self::new(w, h, 16, img.pixels().map(|p| p.0[0]).collect())
            }
            DynamicImage::ImageRgb8(_) | DynamicImage::ImageRgba8(_) => {
                Self::from_gray8(&image.to_luma8())
            }
            DynamicImage::ImageRgb16(_) | DynamicImage::ImageRgba16(_) => {
                Self::new(w, h, 16, image.to_luma16().into_raw())
            }
            DynamicImage::ImageRgb32F(_) | DynamicImage::ImageRgba32F(_) => {
                Err(unsupported("floating-point"))
            }
            _ => Err(unsupported("this pixel type of")),
        }
    }

    /// Saves the counts as a 16-bit grey PNG, atomically (temporary file, then rename).
    pub fn save_png16(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let buffer: ImageBuffer<Luma<u16>, &[u16]> =
            ImageBuffer::from_raw(self.width, self.height, self.data.as_slice())
                .expect("frame invariants guarantee the buffer size");
        crate::atomic::write_atomic(path, |w| {
            buffer
                .write_to(w, image::ImageFormat::Png)
                .map_err(|e| Error::ImageDecode {
                    path: path.to_path_buf(),
                    reason: format!("cannot encode PNG: {e}"),
                })
        })
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Bit depth of the container the counts came in (8 or 16 for files).
    pub fn bit_depth(&self) -> u8 {
        self.bit_depth
    }

    /// The number of bits the largest count needs (14 for typical radiometric frames in
    /// 16-bit containers); 0 for an all-zero frame.
    pub fn significant_bits(&self) -> u8 {
        let (_, max) = self.min_max();
        (16 - max.leading_zeros()) as u8
    }

    /// The counts, row-major.
    pub fn counts(&self) -> &[u16] {
        &self.data
    }

    /// The count at (x, y); `None` outside the frame.
    pub fn get(&self, x: u32, y: u32) -> Option<u16> {
        (x < self.width && y < self.height)
            .then(|| self.data[y as usize * self.width as usize + x as usize])
    }

    /// Consumes the frame and returns its counts.
    pub fn into_counts(self) -> Vec<u16> {
        self.data
    }

    /// The frame's top `rows` rows (all of them when `rows` ≥ the height; at least one), as a
    /// new frame of the same bit depth: the top crop a translator model may ask for.
    pub fn top_rows(&self, rows: u32) -> ThermalFrame {
        let rows = rows.clamp(1, self.height);
        ThermalFrame {
            width: self.width,
            height: rows,
            bit_depth: self.bit_depth,
            data: self.data[..rows as usize * self.width as usize].to_vec(),
        }
    }

    /// The smallest and largest count.
    pub fn min_max(&self) -> (u16, u16) {
        crate::stats::min_max(&self.data)
    }
}

/// Saves an 8-bit grey image as PNG, atomically (temporary file, then rename).
pub fn save_gray_png(image: &GrayImage, path: impl AsRef<Path>) -> Result<()> {
    let path = path.as_ref();
    crate::atomic::write_atomic(path, |w| {
        image
            .write_to(w, image::ImageFormat::Png)
            .map_err(|e| Error::ImageDecode {
                path: path.to_path_buf(),
                reason: format!("cannot encode PNG: {e}"),
            })
    })
}

/// True for the file names [`ThermalFrame::load`] reads as images: the extensions `png`,
/// `tif` and `tiff`, in any case (the content is checked when the file is decoded).
pub fn is_image_file(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| matches!(e.to_ascii_lowercase().as_str(), "png" | "tif" | "tiff"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn png16_round_trip_keeps_counts() {
        let data: Vec<u16> = (0..64 * 48).map(|i| (i * 7 % 16384) as u16).collect();
        let frame = ThermalFrame::new(64, 48, 16, data).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f.png");
        frame.save_png16(&path).unwrap();
        let back = ThermalFrame::load(&path).unwrap();
        assert_eq!(back, frame);
        assert_eq!(back.significant_bits(), 14);
    }

    #[test]
    fn rejects_bad_shapes() {
        assert!(ThermalFrame::new(0, 4, 16, vec![]).is_err());
        assert!(ThermalFrame::new(2, 2, 16, vec![0; 3]).is_err());
        assert!(ThermalFrame::new(2, 2, 8, vec![0, 0, 0, 256]).is_err());
        assert!(ThermalFrame::new(2, 2, 17, vec![0; 4]).is_err());
    }

    #[test]
    fn truncated_file_is_a_decode_error_naming_the_file() {
        let data: Vec<u16> = (0..32 * 32).map(|i| i as u16).collect();
        let frame = ThermalFrame::new(32, 32, 16, data).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.png");
        frame.save_png16(&path).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let err = ThermalFrame::decode(&bytes[..bytes.len() / 2], "cut.png").unwrap_err();
        assert!(matches!(err, Error::ImageDecode { .. }), "{err}");
        assert!(err.to_string().contains("cut.png"));
        let err = ThermalFrame::decode(b"not an image at all", "junk.bin").unwrap_err();
        assert!(err.to_string().contains("junk.bin"), "{err}");
    }
}
