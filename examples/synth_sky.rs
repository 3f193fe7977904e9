//! Development tool: the fraction of the frame that sees the sky along a synthetic route
//! (the renderer's own visibility pass, [`render::sky_fraction`]), for comparing a scene with
//! the real STheReO frames (Valley: roughly 14–21 % sky).
//!
//! `cargo run --release --example synth_sky -- [town|valley] [seed] [length_m] [frames]`
//! prints the mean, the 10th and 90th percentiles and the extremes over `frames` frames spread
//! evenly along the afternoon traversal.

use thermal_vpr::synth::{sky_fraction, SceneKind, TimeOfDay, World, WorldParams};

fn main() -> thermal_vpr::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let scene: SceneKind = match args.get(1) {
        Some(s) => s.parse()?,
        None => SceneKind::Valley,
    };
    let seed: u64 = args.get(2).and_then(|v| v.parse().ok()).unwrap_or(1);
    let length: f64 = args.get(3).and_then(|v| v.parse().ok()).unwrap_or(1000.0);
    let frames: usize = args.get(4).and_then(|v| v.parse().ok()).unwrap_or(40);
    let mut p = WorldParams::demo(seed);
    p.length_m = length;
    p.scene = scene;
    let world = World::generate(&p)?;
    let thermal = world.thermal(&[TimeOfDay::Afternoon])?;
    let trav = world.traversal(TimeOfDay::Afternoon, 0);
    let ts = world.scene(&thermal, TimeOfDay::Afternoon, &trav)?;
    let n = frames.clamp(2, trav.frames.len().max(2));
    let index = |i: usize| i * (trav.frames.len() - 1) / (n - 1);
    let mut v: Vec<f64> = (0..n)
        .map(|i| sky_fraction(&world, &ts, &trav, index(i)))
        .collect();
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    for (i, f) in v.iter().enumerate() {
        eprintln!("frame {:5}  sky {:5.1} %", index(i), 100.0 * f);
    }
    v.sort_by(f64::total_cmp);
    let q = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
    println!(
        "{scene} seed {seed}, {:.0} m, {n} frames: sky {:.1} % mean, p10 {:.1} %, p90 {:.1} %, min {:.1} %, max {:.1} %",
        world.route_length(),
        100.0 * mean,
        100.0 * q(0.1),
        100.0 * q(0.9),
        100.0 * v[0],
        100.0 * v[v.len() - 1]
    );
    Ok(())
}
