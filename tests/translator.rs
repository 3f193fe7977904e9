//! The learned translator through ONNX Runtime (feature `onnx`).
//!
//! These tests need the ONNX Runtime library; they find it as the library does (explicit path,
//! `THERMAL_VPR_ORT` / `ORT_DYLIB_PATH`, `third_party/onnxruntime/` fetched by
//! `scripts/fetch-onnxruntime`, the `onnxruntime` Python package) and fail with the how-to
//! message when it is missing. The models and reference outputs under `tests/models/` are
//! made by `tests/models/make_models.py`.
//!
//! Parity with a model exported by the training side is one line: a test calling
//! [`check_reference_dir`] on the folder `train/export.py --reference-out` wrote.
#![cfg(feature = "onnx")]

use std::path::{Path, PathBuf};
use std::sync::Arc;

use thermal_vpr::preprocess::translator::{
    frame_to_input, seeded_style, ModelKind, OnnxRuntime, Translator,
};
use thermal_vpr::preprocess::{
    ExecutionDevice, PreprocessSpec, Preprocessor, Rescale, Role, StyleChoice, TranslatorOptions,
};
use thermal_vpr::{Error, ThermalFrame};

fn models() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/models")
}

/// One ONNX Runtime thread per run: the tests run in parallel on a 2-core machine.
fn options() -> TranslatorOptions {
    TranslatorOptions {
        threads: 1,
        ..TranslatorOptions::default()
    }
}

fn load(name: &str, style: StyleChoice) -> thermal_vpr::Result<Translator> {
    Translator::load(models().join(name), &style, &options())
}

/// A 16-bit test frame: a warm blob on a gradient, 14-bit counts.
fn frame(width: u32, height: u32) -> ThermalFrame {
    let data = (0..height)
        .flat_map(|y| {
            (0..width).map(move |x| {
                let (dx, dy) = (
                    x as f64 - width as f64 * 0.6,
                    y as f64 - height as f64 * 0.4,
                );
                let blob = 3000.0 * (-(dx * dx + dy * dy) / (0.05 * (width * height) as f64)).exp();
                (5000.0 + 6.0 * x as f64 + 3.0 * y as f64 + blob) as u16
            })
        })
        .collect();
    ThermalFrame::new(width, height, 16, data).unwrap()
}

fn assert_model_error(result: thermal_vpr::Result<Translator>, file: &str, needle: &str) {
    let e = result.expect_err("the model should be refused");
    let msg = e.to_string();
    assert!(matches!(e, Error::Model { .. }), "not Error::Model: {e:?}");
    assert!(msg.contains(file), "the error does not name {file}: {msg}");
    assert!(msg.contains(needle), "'{needle}' not in: {msg}");
}

// ---------------------------------------------------------------------------------------------
// The reference harness.

fn read_f32(path: &Path) -> Vec<f32> {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(bytes.len() % 4, 0, "{}: not f32 data", path.display());
    bytes
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect()
}

fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len(), "length differs");
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

/// A tensor entry of `reference.json`: `{"name", "file", "shape"}`.
fn tensor(dir: &Path, entries: &serde_json::Value, name: &str) -> Option<(Vec<usize>, Vec<f32>)> {
    let e = entries.as_array()?.iter().find(|e| e["name"] == name)?;
    let shape: Vec<usize> = e["shape"]
        .as_array()?
        .iter()
        .map(|d| d.as_u64().unwrap() as usize)
        .collect();
    let data = read_f32(&dir.join(e["file"].as_str()?));
    assert_eq!(
        data.len(),
        shape.iter().product::<usize>(),
        "{}: {name} does not match its shape {shape:?}",
        dir.display()
    );
    Some((shape, data))
}

/// Checks every image-to-image case of a reference folder (the format of
/// `train/thermal_translator/export.py --reference-out`: `reference.json` listing, per case,
/// the model file and its input and output tensors as raw little-endian f32 files):
///
/// * ONNX Runtime from Rust ([`Translator::run_tensor`]) reproduces each output within 1e-4
///   (max abs difference);
/// * if the folder holds the raw frame the inputs were made from (`frame.u16`), our
///   preprocessing of it ([`frame_to_input`]) reproduces each case's image input within 1e-5,
///   and the full translation of the frame gives a non-constant 8-bit image of its size.
///
/// The model is looked for beside `reference.json`, then in the folder above. Cases whose
/// outputs are not images (`[1, 1|3, H, W]`, e.g. a style encoder) are listed and skipped.
/// Returns the number of cases checked (at least one, or the harness fails).
fn check_reference_dir(dir: &Path) -> usize {
    let text = std::fs::read_to_string(dir.join("reference.json")).unwrap_or_else(|e| {
        panic!("{}/reference.json: {e}", dir.display());
    });
    let doc: serde_json::Value = serde_json::from_str(&text).expect("reference.json is JSON");
    let raw_frame = doc.get("frame").map(|f| {
        let shape: Vec<u32> = f["shape"]
            .as_array()
            .expect("frame shape")
            .iter()
            .map(|d| d.as_u64().unwrap() as u32)
            .collect();
        let bytes = std::fs::read(dir.join(f["file"].as_str().expect("frame file"))).unwrap();
        let counts: Vec<u16> = bytes
            .chunks_exact(2)
            .map(|b| u16::from_le_bytes([b[0], b[1]]))
            .collect();
        ThermalFrame::new(shape[1], shape[0], 16, counts).expect("frame.u16 matches its shape")
    });
    let mut checked = 0;
    for case in doc["cases"].as_array().expect("cases") {
        let model_name = case["model"].as_str().expect("model");
        let is_image = case["outputs"].as_array().is_some_and(|outs| {
            outs.iter().all(|o| {
                let s = &o["shape"];
                s.as_array().is_some_and(|s| s.len() == 4) && (s[1] == 1 || s[1] == 3) && s[0] == 1
            })
        });
        if !is_image {
            eprintln!(
                "{}: {model_name} skipped (its output is not an image)",
                dir.display()
            );
            continue;
        }
        let model = [dir.join(model_name), dir.join("..").join(model_name)]
            .into_iter()
            .find(|p| p.is_file())
            .unwrap_or_else(|| panic!("{model_name} is neither in {} nor above it", dir.display()));
        let t = Translator::load(&model, &StyleChoice::Default, &options())
            .unwrap_or_else(|e| panic!("{e}"));
        let info = t.info().clone();
        let (x_shape, x) = tensor(dir, &case["inputs"], &info.image_input)
            .unwrap_or_else(|| panic!("{model_name}: no input '{}'", info.image_input));
        let style = info.style_input.as_ref().map(|(name, _)| {
            tensor(dir, &case["inputs"], name)
                .unwrap_or_else(|| panic!("{model_name}: no style input '{name}'"))
                .1
        });
        let (y_shape, y) = tensor(dir, &case["outputs"], &info.output)
            .or_else(|| {
                let first = case["outputs"][0]["name"].as_str()?;
                tensor(dir, &case["outputs"], first)
            })
            .unwrap_or_else(|| panic!("{model_name}: no output"));
        let got = t
            .run_tensor(&x, style.as_deref())
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(got.shape.to_vec(), y_shape, "{model_name}: output shape");
        let diff = max_abs_diff(&got.data, &y);
        eprintln!("{model_name}: max |ORT(Rust) − reference| = {diff:.3e}");
        assert!(
            diff <= 1e-4,
            "{model_name}: output differs by {diff} > 1e-4"
        );
        if let Some(frame) = &raw_frame {
            assert_eq!(
                x_shape,
                vec![
                    1,
                    info.layout.channels,
                    info.layout.height,
                    info.layout.width
                ]
            );
            let ours = frame_to_input(frame, &info.layout);
            let d = max_abs_diff(&ours, &x);
            eprintln!("{model_name}: max |preprocess(Rust) − reference x| = {d:.3e}");
            assert!(
                d <= 1e-5,
                "{model_name}: preprocessing differs by {d} > 1e-5"
            );
            let img = t.translate(frame).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(
                img.dimensions(),
                (frame.width(), info.layout.kept_rows(frame.height()))
            );
            let (lo, hi) = img
                .as_raw()
                .iter()
                .fold((255u8, 0u8), |(l, h), &v| (l.min(v), h.max(v)));
            assert!(hi > lo, "{model_name}: translated frame is constant");
        }
        checked += 1;
    }
    assert!(checked > 0, "{}: no image case to check", dir.display());
    checked
}

#[test]
fn parity_with_python_onnxruntime_on_the_test_models() {
    assert_eq!(check_reference_dir(&models().join("reference")), 3);
}

// ---------------------------------------------------------------------------------------------
// Loading and interfaces.

#[test]
fn munit_model_interface_and_full_translation() {
    let t = load("munit_gray.onnx", StyleChoice::Default).unwrap();
    let info = t.info();
    assert_eq!(info.kind, ModelKind::Munit { style_dim: 8 });
    assert_eq!(info.image_input, "x");
    assert_eq!(info.style_input, Some(("s".into(), vec![1, 8, 1, 1])));
    assert_eq!(
        (info.layout.channels, info.layout.height, info.layout.width),
        (1, 64, 80)
    );
    assert_eq!(
        info.metadata.get("thermal_vpr.kind").map(String::as_str),
        Some("munit")
    );
    assert_eq!(t.name(), "translator:munit_gray.onnx");

    let f = frame(160, 120);
    let img = t.apply(&f).unwrap();
    assert_eq!(img.dimensions(), (160, 120));
    // Stretched by default: the full 8-bit range is used.
    let (lo, hi) = img
        .as_raw()
        .iter()
        .fold((255u8, 0u8), |(l, h), &v| (l.min(v), h.max(v)));
    assert!(lo <= 5 && hi >= 250, "range {lo}..{hi}");
    assert_eq!(t.apply(&f).unwrap(), img, "deterministic");
    // The same frame at 8 bits gives a similar translation (the input is min-max normalised).
    let f8 = ThermalFrame::from_gray8(&Rescale::MinMax.apply(&f).unwrap()).unwrap();
    let img8 = t.apply(&f8).unwrap();
    let mean_diff = img
        .as_raw()
        .iter()
        .zip(img8.as_raw())
        .map(|(&a, &b)| (a as f64 - b as f64).abs())
        .sum::<f64>()
        / img.as_raw().len() as f64;
    assert!(mean_diff < 3.0, "mean |diff| {mean_diff}");
    // A flat frame is all -1 at the input and still gives an image.
    let flat = ThermalFrame::new(20, 10, 16, vec![4000; 200]).unwrap();
    assert_eq!(t.apply(&flat).unwrap().dimensions(), (20, 10));
}

#[test]
fn stretch_is_an_option() {
    let f = frame(80, 64);
    let stretched = load("munit_gray.onnx", StyleChoice::Named("calm".into())).unwrap();
    let plain = Translator::load(
        models().join("munit_gray.onnx"),
        &StyleChoice::Named("calm".into()),
        &TranslatorOptions {
            stretch: false,
            ..options()
        },
    )
    .unwrap();
    // Without the stretch the image is round(255·(y+1)/2) of the raw output.
    let x = frame_to_input(&f, &plain.info().layout);
    let y = plain.run_tensor(&x, None).unwrap();
    let img = plain.apply(&f).unwrap();
    for (&v, &yv) in img.as_raw().iter().zip(&y.data) {
        let want = (255.0 * (f64::from(yv) + 1.0) / 2.0 + 0.5).floor();
        assert_eq!(f64::from(v), want);
    }
    assert_ne!(stretched.apply(&f).unwrap(), img);
}

#[test]
fn three_channel_model_without_metadata() {
    let t = load("munit_rgb.onnx", StyleChoice::Default).unwrap();
    assert_eq!(t.info().layout.channels, 3);
    assert_eq!(t.info().kind, ModelKind::Munit { style_dim: 8 });
    assert!(!t.info().metadata.contains_key("thermal_vpr.kind"));
    // No styles file beside it: the zero code.
    assert_eq!(t.style(), Some(&[0.0f32; 8][..]));
    let img = t.apply(&frame(100, 90)).unwrap();
    assert_eq!(img.dimensions(), (100, 90));
}

#[test]
fn cyclegan_model_takes_no_style() {
    let t = load("cyclegan_gray.onnx", StyleChoice::Default).unwrap();
    assert_eq!(t.info().kind, ModelKind::CycleGan);
    assert_eq!(t.style(), None);
    assert_eq!(t.apply(&frame(64, 48)).unwrap().dimensions(), (64, 48));
    assert_model_error(
        load("cyclegan_gray.onnx", StyleChoice::Seed(1)),
        "cyclegan_gray.onnx",
        "no style input",
    );
    let x = vec![0.0; 64 * 80];
    let e = t.run_tensor(&x, Some(&[0.0; 8])).unwrap_err();
    assert!(matches!(e, Error::InvalidParameter { .. }), "{e:?}");
}

#[test]
fn dynamic_sizes_come_from_metadata() {
    let t = load("dynamic_meta.onnx", StyleChoice::Default).unwrap();
    assert_eq!((t.info().layout.height, t.info().layout.width), (24, 32));
    assert_eq!(t.apply(&frame(50, 40)).unwrap().dimensions(), (50, 40));
    assert_model_error(
        load("dynamic_nometa.onnx", StyleChoice::Default),
        "dynamic_nometa.onnx",
        "dynamic",
    );
}

#[test]
fn nan_output_is_a_typed_error_naming_the_model() {
    let t = load("nan.onnx", StyleChoice::Default).unwrap();
    let e = t.apply(&frame(16, 16)).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, Error::Model { .. }), "{e:?}");
    assert!(
        msg.contains("nan.onnx") && msg.contains("NaN in output"),
        "{msg}"
    );
    let e = t.translate_batch(&[frame(16, 16)]).unwrap_err();
    assert!(matches!(e, Error::Model { .. }));
}

#[test]
fn mismatched_models_are_typed_errors_naming_the_model() {
    assert_model_error(
        load("rank3.onnx", StyleChoice::Default),
        "rank3.onnx",
        "rank 3",
    );
    assert_model_error(
        load("uint8_input.onnx", StyleChoice::Default),
        "uint8_input.onnx",
        "element type u8",
    );
    assert_model_error(
        load("corrupt.onnx", StyleChoice::Default),
        "corrupt.onnx",
        "ONNX Runtime cannot load it",
    );
    // Garbage that is not even protobuf.
    let t = tempfile::tempdir().unwrap();
    let junk = t.path().join("junk.onnx");
    std::fs::write(&junk, b"\xff\xfe definitely not an onnx model").unwrap();
    assert_model_error(
        Translator::load(&junk, &StyleChoice::Default, &options()),
        "junk.onnx",
        "cannot load",
    );
    let e = Translator::load(
        t.path().join("missing.onnx"),
        &StyleChoice::Default,
        &options(),
    )
    .unwrap_err();
    assert!(matches!(e, Error::Io { .. }) && e.to_string().contains("missing.onnx"));
    let e = Translator::load(
        models().join("munit_gray.onnx"),
        &StyleChoice::Default,
        &TranslatorOptions {
            threads: 0,
            ..options()
        },
    )
    .unwrap_err();
    assert!(matches!(
        e,
        Error::InvalidParameter {
            name: "threads",
            ..
        }
    ));
}

#[test]
fn run_tensor_checks_lengths() {
    let t = load("munit_gray.onnx", StyleChoice::Default).unwrap();
    let e = t.run_tensor(&[0.0; 10], None).unwrap_err();
    assert!(
        matches!(e, Error::InvalidParameter { name: "input", .. }),
        "{e:?}"
    );
    let e = t.run_tensor(&[0.0; 64 * 80], Some(&[0.0; 3])).unwrap_err();
    assert!(
        matches!(e, Error::InvalidParameter { name: "style", .. }),
        "{e:?}"
    );
    let y = t.run_tensor(&[0.0; 64 * 80], None).unwrap();
    assert_eq!(y.shape, [1, 1, 64, 80]);
}

// ---------------------------------------------------------------------------------------------
// ONNX Runtime location.

#[test]
fn a_missing_library_is_a_typed_error_with_the_how_to() {
    let t = tempfile::tempdir().unwrap();
    let bogus = t.path().join("no/libonnxruntime.so");
    let e = Translator::load(
        models().join("munit_gray.onnx"),
        &StyleChoice::Default,
        &TranslatorOptions {
            onnxruntime: Some(bogus.clone()),
            ..options()
        },
    )
    .unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, Error::OnnxRuntime(_)), "{e:?}");
    assert!(msg.contains(&bogus.display().to_string()), "{msg}");
    assert!(msg.contains("scripts/fetch-onnxruntime"), "{msg}");
    assert!(msg.contains("pip install onnxruntime==1.31.1"), "{msg}");
}

#[test]
fn a_file_that_is_not_a_library_is_a_typed_error() {
    // Either dlopen fails (nothing loaded yet in this process) or the process already holds
    // another library; both are Error::OnnxRuntime, never a panic.
    let t = tempfile::tempdir().unwrap();
    let fake = t.path().join("libonnxruntime.so");
    std::fs::write(&fake, b"not a shared library").unwrap();
    let e = OnnxRuntime::get(Some(&fake)).unwrap_err();
    assert!(matches!(e, Error::OnnxRuntime(_)), "{e:?}");
    assert!(e.to_string().contains("libonnxruntime.so"), "{e}");
    // The real library still loads afterwards.
    let rt = OnnxRuntime::get(None).unwrap_or_else(|e| panic!("{e}"));
    assert!(rt.library().path.is_file());
}

// ---------------------------------------------------------------------------------------------
// Modes: which frames are translated.

#[test]
fn symmetric_translates_both_roles_asymmetric_only_queries() {
    let f = frame(32, 24);
    let minmax = Rescale::MinMax.apply(&f).unwrap();
    let model = models().join("invert.onnx");
    let spec = |mode: &str| -> PreprocessSpec {
        format!("translator:{}:{mode}", model.display())
            .parse()
            .unwrap()
    };
    // invert.onnx computes y = −x, so a translated frame is the inverse of its min-max image.
    let is_inverse = |img: &image::GrayImage| {
        img.as_raw()
            .iter()
            .zip(minmax.as_raw())
            .all(|(&t, &m)| (i32::from(t) - (255 - i32::from(m))).abs() <= 1)
    };

    let sym = spec("symmetric").build(&[], &options()).unwrap();
    assert!(sym.is_same());
    let q = sym.for_role(Role::Query).apply(&f).unwrap();
    let d = sym.for_role(Role::Database).apply(&f).unwrap();
    assert!(is_inverse(&q), "symmetric: query not translated");
    assert!(is_inverse(&d), "symmetric: database not translated");
    assert_eq!(q, d);

    let asym = spec("asymmetric").build(&[], &options()).unwrap();
    assert!(!asym.is_same());
    let q = asym.for_role(Role::Query).apply(&f).unwrap();
    let d = asym.for_role(Role::Database).apply(&f).unwrap();
    assert!(is_inverse(&q), "asymmetric: query not translated");
    assert_eq!(d, minmax, "asymmetric: database must get min-max AGC");
    assert_eq!(asym.for_role(Role::Database).name(), "minmax");
    assert!(asym
        .for_role(Role::Query)
        .name()
        .starts_with("translator:invert.onnx"));
}

#[test]
fn a_top_crop_model_sees_and_gives_only_the_top_rows() {
    // 32 × 32 frame whose bottom 12 rows (a "hood") are far hotter than the scene above.
    let mut f = frame(32, 32).into_counts();
    for v in &mut f[20 * 32..] {
        *v = 16_000;
    }
    let f = ThermalFrame::new(32, 32, 16, f).unwrap();
    let t = load("invert_topcrop.onnx", StyleChoice::Default).unwrap();
    assert_eq!(t.info().layout.top_crop, Some(0.625));
    assert_eq!(t.info().layout.kept_rows(32), 20);
    let img = t.apply(&f).unwrap();
    assert_eq!(img.dimensions(), (32, 20));
    // y = −x of the top 20 rows, min-max normalised on their own: the hood sets nothing.
    let top = Rescale::MinMax.apply(&f.top_rows(20)).unwrap();
    for (&t, &m) in img.as_raw().iter().zip(top.as_raw()) {
        assert!((i32::from(t) - (255 - i32::from(m))).abs() <= 1);
    }
    // A frame shorter than the crop's rows keeps the fraction of its own height.
    assert_eq!(t.apply(&frame(32, 16)).unwrap().dimensions(), (32, 10));
}

#[test]
fn translations_are_cached_by_model_style_and_frame() {
    let dir = tempfile::tempdir().unwrap();
    let cached = |style: StyleChoice| {
        Translator::load(
            models().join("munit_gray.onnx"),
            &style,
            &TranslatorOptions {
                cache_dir: Some(dir.path().to_path_buf()),
                ..options()
            },
        )
        .unwrap()
    };
    let uncached = load("munit_gray.onnx", StyleChoice::Default).unwrap();
    let t = cached(StyleChoice::Default);
    let folder = t.cache().unwrap().dir().to_path_buf();
    assert!(folder.join("key.txt").is_file());
    let f = frame(160, 120);
    let first = t.apply(&f).unwrap();
    assert_eq!(first, uncached.apply(&f).unwrap());
    let entries = |d: &Path| {
        std::fs::read_dir(d)
            .unwrap()
            .filter(|e| e.as_ref().unwrap().path().extension() == Some("png".as_ref()))
            .count()
    };
    assert_eq!(entries(&folder), 1);
    // The entry is what a second translator of the same model and style returns: overwrite it
    // with a marker image and the marker comes back, untranslated.
    let entry = std::fs::read_dir(&folder)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension() == Some("png".as_ref()))
        .unwrap();
    let marker = image::GrayImage::from_pixel(160, 120, image::Luma([7]));
    marker.save(&entry).unwrap();
    assert_eq!(cached(StyleChoice::Default).apply(&f).unwrap(), marker);
    // Another style is another folder; another frame another entry.
    let other = cached(StyleChoice::Seed(3));
    assert_ne!(other.cache().unwrap().dir(), folder);
    assert_ne!(other.apply(&f).unwrap(), marker);
    t.apply(&frame(160, 121)).unwrap();
    assert_eq!(entries(&folder), 2);
}

#[test]
fn cuda_on_a_cpu_build_of_onnx_runtime_is_a_clear_error() {
    // The fetched library is the CPU build: asking for CUDA must fail, never fall back.
    let result = Translator::load(
        models().join("munit_gray.onnx"),
        &StyleChoice::Default,
        &TranslatorOptions {
            device: ExecutionDevice::Cuda { device_id: 0 },
            ..options()
        },
    );
    if std::env::var_os("THERMAL_VPR_EXPECT_CUDA").is_some() {
        // On a machine with the GPU build and a GPU (the device check), CUDA must work.
        let t = result.unwrap();
        assert_eq!(t.apply(&frame(160, 120)).unwrap().dimensions(), (160, 120));
        return;
    }
    assert_model_error(result, "munit_gray.onnx", "cannot run on cuda");
}

// ---------------------------------------------------------------------------------------------
// Styles.

#[test]
fn styles_from_default_name_seed_and_file() {
    let book: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(models().join("munit_gray.styles.json")).unwrap(),
    )
    .unwrap();
    let code = |name: &str| -> Vec<f32> {
        book["codes"][name]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap() as f32)
            .collect()
    };
    // Default = the styles file's "default" ("bold").
    let default = load("munit_gray.onnx", StyleChoice::Default).unwrap();
    assert_eq!(default.style().unwrap(), &code("bold")[..]);
    let calm = load("munit_gray.onnx", StyleChoice::Named("calm".into())).unwrap();
    assert_eq!(calm.style().unwrap(), &code("calm")[..]);
    let seeded = load("munit_gray.onnx", StyleChoice::Seed(3)).unwrap();
    assert_eq!(seeded.style().unwrap(), &seeded_style(3, 8)[..]);
    assert_eq!(seeded.name(), "translator:munit_gray.onnx:style=3");
    // Different styles translate differently; the same seed is the same translation.
    let f = frame(80, 64);
    assert_ne!(calm.apply(&f).unwrap(), default.apply(&f).unwrap());
    let again = load("munit_gray.onnx", StyleChoice::Seed(3)).unwrap();
    assert_eq!(again.apply(&f).unwrap(), seeded.apply(&f).unwrap());
    // A file given directly, and one of the wrong length.
    let t = tempfile::tempdir().unwrap();
    let good = t.path().join("mine.json");
    std::fs::write(
        &good,
        r#"{"code": [0.5, 0.5, 0.5, 0.5, -0.5, -0.5, -0.5, -0.5]}"#,
    )
    .unwrap();
    let from_file = load("munit_gray.onnx", StyleChoice::File(good)).unwrap();
    assert_eq!(
        from_file.style().unwrap(),
        &[0.5, 0.5, 0.5, 0.5, -0.5, -0.5, -0.5, -0.5]
    );
    let short = t.path().join("short.json");
    std::fs::write(&short, r#"{"code": [1, 2, 3]}"#).unwrap();
    assert_model_error(
        load("munit_gray.onnx", StyleChoice::File(short)),
        "munit_gray.onnx",
        "3 values",
    );
    assert_model_error(
        load("munit_gray.onnx", StyleChoice::Named("nope".into())),
        "munit_gray.onnx",
        "bold, calm",
    );
}

#[test]
fn seeded_styles_match_the_independent_python_transcription() {
    let doc: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(models().join("seeded_styles.json")).unwrap(),
    )
    .unwrap();
    let codes = doc["codes"].as_object().unwrap();
    assert!(codes.len() >= 5);
    for (seed, want) in codes {
        let seed: u64 = seed.parse().unwrap();
        let got = seeded_style(seed, 8);
        for (g, w) in got.iter().zip(want.as_array().unwrap()) {
            let w = w.as_f64().unwrap() as f32;
            assert!((g - w).abs() <= 1e-6, "seed {seed}: {got:?} vs {want}");
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Batches and threads.

#[test]
fn batches_threads_and_concurrent_use_agree() {
    let frames: Vec<ThermalFrame> = (0..4).map(|i| frame(90 + 10 * i, 70 + 5 * i)).collect();
    let one = load("munit_gray.onnx", StyleChoice::Seed(7)).unwrap();
    let two = Translator::load(
        models().join("munit_gray.onnx"),
        &StyleChoice::Seed(7),
        &TranslatorOptions {
            threads: 2,
            ..options()
        },
    )
    .unwrap();
    let batch = one.translate_batch(&frames).unwrap();
    assert_eq!(batch.len(), frames.len());
    for (f, img) in frames.iter().zip(&batch) {
        assert_eq!(&one.translate(f).unwrap(), img);
        assert_eq!(img.dimensions(), (f.width(), f.height()));
    }
    let x = frame_to_input(&frames[0], &one.info().layout);
    let d = max_abs_diff(
        &one.run_tensor(&x, None).unwrap().data,
        &two.run_tensor(&x, None).unwrap().data,
    );
    assert!(d <= 1e-6, "1 vs 2 threads differ by {d}");
    // Shared between threads (Send + Sync; the session is behind a mutex).
    let shared: Arc<dyn Preprocessor> = Arc::new(one);
    let handles: Vec<_> = frames
        .iter()
        .cloned()
        .map(|f| {
            let p = shared.clone();
            std::thread::spawn(move || p.apply(&f).unwrap())
        })
        .collect();
    for (h, want) in handles.into_iter().zip(&batch) {
        assert_eq!(&h.join().unwrap(), want);
    }
}

/// The shipped translator (`data/models/translator/`, trained by `train/` on the synthetic
/// world; see `data/models/README.md`) reproduces, through ONNX Runtime from Rust, the outputs
/// PyTorch and Python's ONNX Runtime gave when it was exported.
#[test]
fn parity_with_python_onnxruntime_on_the_shipped_translator() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/models/translator/reference");
    assert_eq!(check_reference_dir(&dir), 1);
}

#[test]
fn parity_with_python_onnxruntime_on_the_shipped_cyclegan() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/models/cyclegan/reference");
    assert_eq!(check_reference_dir(&dir), 1);
}
