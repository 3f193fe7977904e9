//! A disk cache of translated frames, keyed by the model, the style and the frame.
//!
//! A translation costs one generator run (tens of milliseconds on a CPU); reading it back
//! costs one 8-bit PNG decode (about a millisecond). The evaluation translates the same frames
//! again and again: a symmetric and an asymmetric row of one model share their queries, a
//! rerun of `tvpr demo` or `tvpr eval` repeats every frame. So a translator given a cache
//! folder ([`TranslatorOptions::cache_dir`](super::TranslatorOptions::cache_dir)) keeps each
//! translation there.
//!
//! # Layout and keys
//!
//! `<cache>/<translator key>/<frame key>.png`, both keys 64-bit XXH3 in hex:
//!
//! - the **translator key** ([`translator_key`]) hashes [`TRANSLATION_REVISION`], the model
//!   file's bytes, the style code's bits and the output mapping (range, stretch): anything
//!   that changes a translation changes the folder. `key.txt` in the folder says, in words,
//!   what it was made from;
//! - the **frame key** ([`frame_key`]) hashes the frame's width, height and counts, so a
//!   frame is found again whatever its file is called, and an edited file is not.
//!
//! An entry is written atomically (temporary file, then rename), so concurrent writers of the
//! same frame leave one whole file. An entry that cannot be read or decoded, or whose size is
//! not the translation's, is a miss: the frame is translated again and the entry replaced.

use std::hash::Hasher as _;
use std::path::{Path, PathBuf};

use twox_hash::XxHash3_64;

use crate::error::{Error, Result};
use crate::frame::{GrayImage, ThermalFrame};

/// The revision of the frame → translation recipe (the mapping in
/// [`mapping`](super::mapping)); bumped whenever it changes what a model's output becomes, so
/// that old entries are never reused.
pub const TRANSLATION_REVISION: u32 = 2;

/// The key of a frame: XXH3 of its width, height and counts (little-endian).
pub fn frame_key(frame: &ThermalFrame) -> u64 {
    let mut h = XxHash3_64::with_seed(0);
    h.write(&frame.width().to_le_bytes());
    h.write(&frame.height().to_le_bytes());
    h.write(bytemuck::cast_slice(frame.counts()));
    h.finish()
}

/// The key of a translator: XXH3 of [`TRANSLATION_REVISION`], the model's bytes, the style
/// code (f32 bits, or nothing for a model without one) and `mapping` (a text naming the output
/// mapping and anything else the translation depends on).
pub fn translator_key(model_bytes: &[u8], style: Option<&[f32]>, mapping: &str) -> u64 {
    let mut h = XxHash3_64::with_seed(0);
    h.write(&TRANSLATION_REVISION.to_le_bytes());
    h.write(&(model_bytes.len() as u64).to_le_bytes());
    h.write(model_bytes);
    match style {
        Some(code) => {
            h.write(&[1]);
            h.write(&(code.len() as u64).to_le_bytes());
            for v in code {
                h.write(&v.to_bits().to_le_bytes());
            }
        }
        None => h.write(&[0]),
    }
    h.write(mapping.as_bytes());
    h.finish()
}

/// The translations of one translator (one model, style and mapping).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TranslationCache {
    dir: PathBuf,
}

impl TranslationCache {
    /// The cache of the translator with key `key` under `root`, creating its folder and
    /// writing `key.txt` (`description`) there if missing. Errors: [`Error::Io`] if the
    /// folder cannot be created or written.
    pub fn open(root: &Path, key: u64, description: &str) -> Result<Self> {
        let dir = root.join(format!("{key:016x}"));
        std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
        let key_file = dir.join("key.txt");
        if !key_file.is_file() {
            crate::atomic::write_bytes_atomic(&key_file, description.as_bytes())?;
        }
        Ok(Self { dir })
    }

    /// The folder of this translator's entries.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    fn entry(&self, frame: &ThermalFrame) -> PathBuf {
        self.dir.join(format!("{:016x}.png", frame_key(frame)))
    }

    /// The cached translation of `frame`, if there is a readable one of `width × height`.
    pub fn get(&self, frame: &ThermalFrame, width: u32, height: u32) -> Option<GrayImage> {
        let bytes = std::fs::read(self.entry(frame)).ok()?;
        let image = image::load_from_memory_with_format(&bytes, image::ImageFormat::Png).ok()?;
        let gray = match image {
            image::DynamicImage::ImageLuma8(g) => g,
            _ => return None,
        };
        (gray.width() == width && gray.height() == height).then_some(gray)
    }

    /// Stores `translation` as the translation of `frame` (atomically; PNG with fast
    /// compression: a cache entry is written once per frame and read on every later run).
    pub fn put(&self, frame: &ThermalFrame, translation: &GrayImage) -> Result<()> {
        use image::codecs::png::{CompressionType, FilterType, PngEncoder};
        use image::ImageEncoder as _;
        let path = self.entry(frame);
        crate::atomic::write_atomic(&path, |w| {
            PngEncoder::new_with_quality(w, CompressionType::Fast, FilterType::Sub)
                .write_image(
                    translation.as_raw(),
                    translation.width(),
                    translation.height(),
                    image::ExtendedColorType::L8,
                )
                .map_err(|e| Error::ImageDecode {
                    path: path.clone(),
                    reason: format!("cannot encode PNG: {e}"),
                })
        })
    }

    /// The cached translation of `frame` (`width × height`), or `translate`'s, which is then
    /// stored. A failed store is an error too: a cache that silently stops caching would make
    /// every later run slow without saying why.
    pub fn get_or_translate(
        &self,
        frame: &ThermalFrame,
        width: u32,
        height: u32,
        translate: impl FnOnce() -> Result<GrayImage>,
    ) -> Result<GrayImage> {
        if let Some(hit) = self.get(frame, width, height) {
            return Ok(hit);
        }
        let image = translate()?;
        self.put(frame, &image)?;
        Ok(image)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(seed: u16) -> ThermalFrame {
        ThermalFrame::new(4, 3, 16, (0..12).map(|i| 1000 + i * seed).collect()).unwrap()
    }

    #[test]
    fn keys_change_with_everything_they_hash() {
        assert_eq!(frame_key(&frame(3)), frame_key(&frame(3)));
        assert_ne!(frame_key(&frame(3)), frame_key(&frame(4)));
        // Same counts, another shape.
        let a = ThermalFrame::new(4, 3, 16, vec![5; 12]).unwrap();
        let b = ThermalFrame::new(3, 4, 16, vec![5; 12]).unwrap();
        assert_ne!(frame_key(&a), frame_key(&b));
        let k = translator_key(b"model", Some(&[0.5, -1.0]), "stretch");
        assert_eq!(k, translator_key(b"model", Some(&[0.5, -1.0]), "stretch"));
        assert_ne!(k, translator_key(b"model2", Some(&[0.5, -1.0]), "stretch"));
        assert_ne!(k, translator_key(b"model", Some(&[0.5, -1.5]), "stretch"));
        assert_ne!(k, translator_key(b"model", None, "stretch"));
        assert_ne!(
            k,
            translator_key(b"model", Some(&[0.5, -1.0]), "no stretch")
        );
    }

    #[test]
    fn a_miss_translates_and_stores_a_hit_does_not_translate() {
        let dir = tempfile::tempdir().unwrap();
        let cache = TranslationCache::open(dir.path(), 42, "test").unwrap();
        assert!(cache.dir().join("key.txt").is_file());
        let f = frame(7);
        let img = GrayImage::from_fn(4, 2, |x, y| image::Luma([(x * 10 + y) as u8]));
        let mut calls = 0;
        let got = cache
            .get_or_translate(&f, 4, 2, || {
                calls += 1;
                Ok(img.clone())
            })
            .unwrap();
        assert_eq!((got, calls), (img.clone(), 1));
        let again = cache
            .get_or_translate(&f, 4, 2, || panic!("a hit must not translate"))
            .unwrap();
        assert_eq!(again, img);
        // Another frame misses.
        assert!(cache.get(&frame(8), 4, 2).is_none());
        // An entry of the wrong size is a miss.
        assert!(cache.get(&f, 4, 3).is_none());
    }

    #[test]
    fn a_corrupt_entry_is_a_miss_and_is_replaced() {
        let dir = tempfile::tempdir().unwrap();
        let cache = TranslationCache::open(dir.path(), 1, "test").unwrap();
        let f = frame(2);
        std::fs::write(cache.entry(&f), b"not a png").unwrap();
        assert!(cache.get(&f, 4, 2).is_none());
        let img = GrayImage::new(4, 2);
        let got = cache
            .get_or_translate(&f, 4, 2, || Ok(img.clone()))
            .unwrap();
        assert_eq!(got, img);
        assert_eq!(cache.get(&f, 4, 2), Some(img));
    }

    #[test]
    fn a_failed_translation_stores_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let cache = TranslationCache::open(dir.path(), 1, "test").unwrap();
        let f = frame(2);
        let err = cache.get_or_translate(&f, 4, 2, || Err(Error::param("x", "nan")));
        assert!(err.is_err());
        assert!(!cache.entry(&f).exists());
    }
}
