//! Training k10L5 on the 227,489 ORB descriptors of the 100 drive frames, on 2 threads (and
//! 1 for the scaling), default parameters (TF-IDF, L1, seed 0, at most 25 Lloyd updates per
//! node); kornia-bow 0.2.0's training on the same descriptors (its `train(data, depth 5)`,
//! which seeds with k-means++ and runs no Lloyd iteration, and computes no document
//! frequencies) for reference.

mod common;

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use std::time::Duration;
use thermal_vpr::progress::NoProgress;
use thermal_vpr::vocabulary::{TrainParams, Vocabulary};

fn bench(c: &mut Criterion) {
    if !common::have_data() {
        return;
    }
    let images = common::training_descriptors();
    let total: usize = images.iter().map(Vec::len).sum();
    let params = TrainParams {
        k: 10,
        depth: 5,
        ..TrainParams::default()
    };
    let flat: Vec<_> = images.iter().flat_map(|im| common::to_kornia(im)).collect();
    let mut g = c.benchmark_group("train_k10L5");
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    for threads in [2, 1] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let voc = pool.install(|| Vocabulary::train(&images, &params, &NoProgress).unwrap());
        println!(
            "{total} descriptors, {threads} thread(s): {} nodes, {} words",
            voc.node_count(),
            voc.word_count()
        );
        g.bench_function(format!("thermal-vpr_{threads}_threads"), |b| {
            b.iter(|| {
                pool.install(|| {
                    black_box(Vocabulary::train(&images, &params, &NoProgress).unwrap())
                })
            })
        });
        if threads == 2 {
            g.bench_function("kornia-bow_2_threads", |b| {
                b.iter(|| {
                    pool.install(|| {
                        black_box(
                            kornia_bow::Vocabulary::<10, kornia_bow::metric::Hamming<4>>::train(
                                &flat, 5,
                            )
                            .unwrap(),
                        )
                    })
                })
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
