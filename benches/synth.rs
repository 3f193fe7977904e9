//! Speed of the synthetic world: one 640×512 frame (visibility, shading, sensor) of the town
//! and of the valley, the sensor alone, the 16-bit PNG encoding, and a small world's
//! precomputation.
//!
//! `cargo bench --bench synth` (uses every core rayon sees; the target is ≤ 50 ms per frame
//! on 2 cores).

use criterion::{criterion_group, criterion_main, Criterion};
use thermal_vpr::synth::{render_radiance, SceneKind, TimeOfDay, World, WorldParams};

fn frames(c: &mut Criterion) {
    let world = World::generate(&WorldParams::demo(1)).expect("world");
    let thermal = world.thermal(&[TimeOfDay::Afternoon]).expect("thermal");
    let trav = world.traversal(TimeOfDay::Afternoon, 0);
    let scene = world
        .scene(&thermal, TimeOfDay::Afternoon, &trav)
        .expect("scene");
    let sensor = world.sensor(&scene, &trav);
    let n = trav.frames.len();
    let mut i = 0usize;
    c.bench_function("synth/frame_640x512", |b| {
        b.iter(|| {
            i = (i + 37) % n;
            world
                .render_frame(&thermal, &scene, &sensor, &trav, i)
                .expect("frame")
        })
    });
    {
        let valley = World::generate(&WorldParams {
            scene: SceneKind::Valley,
            ..WorldParams::demo(1)
        })
        .expect("valley");
        let thermal = valley.thermal(&[TimeOfDay::Afternoon]).expect("thermal");
        let trav = valley.traversal(TimeOfDay::Afternoon, 0);
        let scene = valley
            .scene(&thermal, TimeOfDay::Afternoon, &trav)
            .expect("scene");
        let sensor = valley.sensor(&scene, &trav);
        let n = trav.frames.len();
        let mut i = 0usize;
        c.bench_function("synth/frame_640x512_valley", |b| {
            b.iter(|| {
                i = (i + 37) % n;
                valley
                    .render_frame(&thermal, &scene, &sensor, &trav, i)
                    .expect("frame")
            })
        });
    }
    let radiance = render_radiance(&world, &thermal, &scene, &trav, n / 2);
    c.bench_function("synth/sensor_640x512", |b| {
        b.iter(|| sensor.expose(&radiance, 1.0, 3))
    });
    let frame = world
        .render_frame(&thermal, &scene, &sensor, &trav, n / 2)
        .expect("frame");
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("f.png");
    c.bench_function("synth/png16_encode_640x512", |b| {
        b.iter(|| frame.save_png16(&path).expect("png"))
    });
}

fn precompute(c: &mut Criterion) {
    let mut g = c.benchmark_group("synth/world");
    g.sample_size(10);
    let mut p = WorldParams::demo(2);
    p.length_m = 300.0;
    g.bench_function("generate_300m", |b| {
        b.iter(|| World::generate(&p).expect("world"))
    });
    let world = World::generate(&p).expect("world");
    g.bench_function("thermal_300m_3_times", |b| {
        b.iter(|| world.thermal(&TimeOfDay::standard()).expect("thermal"))
    });
    g.finish();
}

criterion_group!(benches, frames, precompute);
criterion_main!(benches);
