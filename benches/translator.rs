//! Translation of one 640×512 16-bit frame on 2 ONNX Runtime threads (feature `onnx`).
//!
//! `cargo bench --bench translator` measures, on the same synthetic frame:
//!
//! * `preprocess/640x512->400x640` and `->64x80`: min-max + antialiased resize only
//!   ([`frame_to_input`]), the host-side cost in front of a 640×400 (paper-size) or tiny model;
//! * `translate/test-model-64x80` and `translate/test-model-512x640`: the whole
//!   [`Translator::translate`] with the tiny MUNIT-shaped test graph of `tests/models/` (a few
//!   hundred parameters: these numbers say nothing about a real generator's speed);
//! * `translate/<folder>/<file>`: the same with each model named by the environment variable
//!   `THERMAL_VPR_TRANSLATOR`, a `:`-separated list (for example
//!   `data/models/translator/translator.onnx:data/models/translator/translator.int8.onnx`,
//!   default style), skipped with a message when it is unset.
//!
//! ONNX Runtime is located as by the library; without it the bench prints the how-to and
//! measures only the preprocessing.

use std::path::{Path, PathBuf};

use criterion::{criterion_group, criterion_main, Criterion};
use thermal_vpr::preprocess::translator::{frame_to_input, InputLayout, Translator};
use thermal_vpr::preprocess::{StyleChoice, TranslatorOptions};
use thermal_vpr::ThermalFrame;

fn frame_640x512() -> ThermalFrame {
    let (w, h) = (640u32, 512u32);
    let data = (0..h)
        .flat_map(|y| {
            (0..w).map(move |x| {
                let (dx, dy) = (x as f64 - 380.0, y as f64 - 200.0);
                let blob = 2500.0 * (-(dx * dx + dy * dy) / 9000.0).exp();
                let texture = 300.0 * ((x as f64 / 7.0).sin() * (y as f64 / 11.0).cos());
                (6000.0 + 2.0 * x as f64 + blob + texture) as u16
            })
        })
        .collect();
    ThermalFrame::new(w, h, 16, data).expect("valid frame")
}

fn bench(c: &mut Criterion) {
    let frame = frame_640x512();
    let mut pre = c.benchmark_group("preprocess");
    for (h, w) in [(400, 640), (64, 80)] {
        let layout = InputLayout {
            channels: 1,
            height: h,
            width: w,
            range: (-1.0, 1.0),
            top_crop: None,
        };
        pre.bench_function(format!("640x512->{h}x{w}"), |b| {
            b.iter(|| frame_to_input(&frame, &layout))
        });
    }
    pre.finish();

    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/models");
    let mut cases: Vec<(String, PathBuf)> = vec![
        ("test-model-64x80".into(), models.join("munit_gray.onnx")),
        (
            "test-model-512x640".into(),
            models.join("munit_gray_512x640.onnx"),
        ),
    ];
    match std::env::var_os("THERMAL_VPR_TRANSLATOR") {
        Some(list) if !list.is_empty() => {
            for p in std::env::split_paths(&list) {
                // `translate/<folder>/<file>`, e.g. translate/translator/translator.int8.onnx.
                let parent = p
                    .parent()
                    .and_then(Path::file_name)
                    .map(|f| f.to_string_lossy().into_owned())
                    .unwrap_or_default();
                let file = p
                    .file_name()
                    .map(|f| f.to_string_lossy().into_owned())
                    .unwrap_or_default();
                cases.push((format!("{parent}/{file}"), p));
            }
        }
        _ => eprintln!(
            "THERMAL_VPR_TRANSLATOR is not set: skipping the real-model bench \
             (set it to an exported translator.onnx)"
        ),
    }
    let options = TranslatorOptions {
        threads: 2,
        ..TranslatorOptions::default()
    };
    let mut group = c.benchmark_group("translate");
    for (name, path) in cases {
        let translator = match Translator::load(&path, &StyleChoice::Default, &options) {
            Ok(t) => t,
            Err(e) => {
                eprintln!("skipping translate/{name}: {e}");
                continue;
            }
        };
        let l = translator.info().layout;
        eprintln!(
            "translate/{name}: {} [1, {}, {}, {}], 2 threads",
            path.display(),
            l.channels,
            l.height,
            l.width
        );
        group.bench_function(name, |b| {
            b.iter(|| translator.translate(&frame).expect("translation"))
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(4));
    targets = bench
}
criterion_main!(benches);
