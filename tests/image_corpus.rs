//! The committed corpus of image files (`tests/corpus/image/`), also the seed corpus of the
//! fuzz target `image_decode`: every `valid-*` file must decode to the frame its recipe
//! describes; every other one must be refused by [`ThermalFrame::decode`] with a typed error
//! naming the file (`Error::ImageDecode` for a corrupt or oversized file,
//! `Error::UnsupportedImage` for one that is not a grey/colour integer PNG or TIFF), without
//! a panic. `regenerate_image_corpus` (ignored) rewrites the files from the recipes below:
//! `cargo test --release --test image_corpus -- --ignored regenerate`.

use std::io::Cursor;
use std::path::PathBuf;

use image::{DynamicImage, ImageBuffer, ImageFormat, Luma, LumaA, Rgb, Rgba};
use thermal_vpr::{Error, ThermalFrame};

fn corpus_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/corpus/image")
}

/// Deterministic 14-bit counts.
fn count(x: u32, y: u32) -> u16 {
    ((x * 977 + y * 3011 + x * y * 13) % 16384) as u16
}

fn encode(image: DynamicImage, format: ImageFormat) -> Vec<u8> {
    let mut bytes = Vec::new();
    image
        .write_to(&mut Cursor::new(&mut bytes), format)
        .unwrap();
    bytes
}

fn gray16(w: u32, h: u32) -> DynamicImage {
    DynamicImage::ImageLuma16(ImageBuffer::from_fn(w, h, |x, y| Luma([count(x, y)])))
}

fn gray8(w: u32, h: u32) -> DynamicImage {
    DynamicImage::ImageLuma8(ImageBuffer::from_fn(w, h, |x, y| {
        Luma([(count(x, y) >> 6) as u8])
    }))
}

/// A PNG chunk: length, type, data, CRC-32 of type and data.
fn chunk(kind: &[u8; 4], data: &[u8]) -> Vec<u8> {
    let mut c = (data.len() as u32).to_be_bytes().to_vec();
    c.extend_from_slice(kind);
    c.extend_from_slice(data);
    let mut crc = crc32fast::Hasher::new();
    crc.update(kind);
    crc.update(data);
    c.extend_from_slice(&crc.finalize().to_be_bytes());
    c
}

/// A 16-bit grey PNG whose header claims `w × h` pixels, with one short IDAT chunk.
fn png_claiming(w: u32, h: u32) -> Vec<u8> {
    let mut b = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut ihdr = w.to_be_bytes().to_vec();
    ihdr.extend_from_slice(&h.to_be_bytes());
    ihdr.extend_from_slice(&[16, 0, 0, 0, 0]);
    b.extend(chunk(b"IHDR", &ihdr));
    b.extend(chunk(
        b"IDAT",
        &[0x78, 0x9c, 0x03, 0x00, 0x00, 0x00, 0x00, 0x01],
    ));
    b.extend(chunk(b"IEND", &[]));
    b
}

/// What a file must give: (width, height, bit depth) for a valid file, else the error kind,
/// "decode" or "unsupported".
type Expected = Result<(u32, u32, u8), &'static str>;

/// (file name, recipe, what it must give).
fn recipes() -> Vec<(&'static str, Vec<u8>, Expected)> {
    let png16 = encode(gray16(16, 12), ImageFormat::Png);
    let tif16 = encode(gray16(16, 12), ImageFormat::Tiff);
    let mut bad_crc = png16.clone();
    // The last byte of the IDAT chunk's CRC (IEND is the last 12 bytes).
    let at = bad_crc.len() - 13;
    bad_crc[at] ^= 0x01;
    vec![
        ("valid-gray16.png", png16.clone(), Ok((16, 12, 16))),
        (
            "valid-gray8.png",
            encode(gray8(9, 7), ImageFormat::Png),
            Ok((9, 7, 8)),
        ),
        (
            "valid-1x1.png",
            encode(gray16(1, 1), ImageFormat::Png),
            Ok((1, 1, 16)),
        ),
        (
            "valid-graya8.png",
            encode(
                DynamicImage::ImageLumaA8(ImageBuffer::from_fn(5, 4, |x, y| {
                    LumaA([(x * 40 + y) as u8, 200])
                })),
                ImageFormat::Png,
            ),
            Ok((5, 4, 8)),
        ),
        (
            "valid-rgb8.png",
            encode(
                DynamicImage::ImageRgb8(ImageBuffer::from_fn(6, 5, |x, y| {
                    Rgb([(x * 40) as u8, (y * 50) as u8, 77])
                })),
                ImageFormat::Png,
            ),
            Ok((6, 5, 8)),
        ),
        (
            "valid-rgba16.png",
            encode(
                DynamicImage::ImageRgba16(ImageBuffer::from_fn(4, 3, |x, y| {
                    Rgba([count(x, y), count(y, x), 9000, 65535])
                })),
                ImageFormat::Png,
            ),
            Ok((4, 3, 16)),
        ),
        ("valid-gray16.tif", tif16.clone(), Ok((16, 12, 16))),
        (
            "valid-gray8.tif",
            encode(gray8(9, 7), ImageFormat::Tiff),
            Ok((9, 7, 8)),
        ),
        (
            "valid-rgb8.tif",
            encode(
                DynamicImage::ImageRgb8(ImageBuffer::from_fn(6, 5, |x, y| {
                    Rgb([(x * 40) as u8, (y * 50) as u8, 77])
                })),
                ImageFormat::Tiff,
            ),
            Ok((6, 5, 8)),
        ),
        ("empty.png", vec![], Err("unsupported")),
        (
            "not-an-image.png",
            b"P5\n2 2\n255\n\0\0\0\0".to_vec(),
            Err("unsupported"),
        ),
        (
            "truncated.png",
            png16[..png16.len() / 2].to_vec(),
            Err("decode"),
        ),
        (
            "truncated.tif",
            tif16[..tif16.len() / 2].to_vec(),
            Err("decode"),
        ),
        ("bad-crc.png", bad_crc, Err("decode")),
        // Refused by the pixel limit (`DEFAULT_MAX_PIXELS`) before anything is decoded.
        (
            "huge-claimed-size.png",
            png_claiming(1 << 20, 1 << 20),
            Err("unsupported"),
        ),
        ("zero-width.png", png_claiming(0, 12), Err("decode")),
        (
            "float.tif",
            encode(
                DynamicImage::ImageRgb32F(ImageBuffer::from_fn(3, 2, |x, _| {
                    Rgb([x as f32, 0.5, 0.25])
                })),
                ImageFormat::Tiff,
            ),
            Err("unsupported"),
        ),
    ]
}

#[test]
fn every_corpus_file_decodes_or_is_refused_with_a_typed_error() {
    let recipes = recipes();
    let mut on_disk: Vec<String> = std::fs::read_dir(corpus_dir())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| !n.starts_with('.'))
        .collect();
    on_disk.sort();
    let mut listed: Vec<String> = recipes.iter().map(|r| r.0.to_string()).collect();
    listed.sort();
    assert_eq!(
        on_disk, listed,
        "every corpus file has a recipe, and every recipe a file"
    );

    for (name, _, expected) in recipes {
        let path = corpus_dir().join(name);
        let result = ThermalFrame::load(&path);
        match (expected, result) {
            (Ok((w, h, depth)), Ok(frame)) => {
                assert_eq!(
                    (frame.width(), frame.height(), frame.bit_depth()),
                    (w, h, depth),
                    "{name}"
                );
            }
            (Err("decode"), Err(Error::ImageDecode { path: p, .. }))
            | (Err("unsupported"), Err(Error::UnsupportedImage { path: p, .. })) => {
                assert_eq!(p, path, "{name}: the error names the file");
            }
            (expected, got) => panic!("{name}: expected {expected:?}, got {got:?}"),
        }
    }
}

/// The 16-bit files hold the recipe's counts exactly; grey 8-bit ones their 8-bit values.
#[test]
fn valid_files_hold_the_recipe_counts() {
    let frame = ThermalFrame::load(corpus_dir().join("valid-gray16.png")).unwrap();
    let tif = ThermalFrame::load(corpus_dir().join("valid-gray16.tif")).unwrap();
    let expected: Vec<u16> = (0..12)
        .flat_map(|y| (0..16).map(move |x| count(x, y)))
        .collect();
    assert_eq!(frame.counts(), expected);
    assert_eq!(tif.counts(), expected);
    let g8 = ThermalFrame::load(corpus_dir().join("valid-gray8.tif")).unwrap();
    assert_eq!(g8.get(3, 2), Some(count(3, 2) >> 6));
}

/// Rewrites the corpus (deterministic, so a run under `--include-ignored` only rewrites the
/// same bytes; each file is replaced by a rename, so a concurrent reader never sees a partial
/// file).
#[test]
#[ignore = "rewrites tests/corpus/image"]
fn regenerate_image_corpus() {
    let dir = corpus_dir();
    std::fs::create_dir_all(&dir).unwrap();
    for (name, bytes, _) in recipes() {
        let staged = dir.join(format!(".{name}.tmp"));
        std::fs::write(&staged, &bytes).unwrap();
        std::fs::rename(&staged, dir.join(name)).unwrap();
    }
}
