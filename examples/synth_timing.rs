//! Development tool: times the stages of the synthetic world (wall clock and process CPU
//! time, which stays meaningful on a shared machine).
//!
//! `cargo run --release --example synth_timing -- [length_m] [frames] [town|valley]`

use std::time::Instant;

use thermal_vpr::synth::{TimeOfDay, World, WorldParams};

fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let fields: Vec<&str> = stat
        .rsplit(')')
        .next()
        .unwrap_or("")
        .split_whitespace()
        .collect();
    let ticks = |i: usize| {
        fields
            .get(i)
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(0.0)
    };
    (ticks(11) + ticks(12)) / 100.0
}

fn stage<T>(name: &str, f: impl FnOnce() -> T) -> T {
    let (w, c) = (Instant::now(), cpu_seconds());
    let r = f();
    eprintln!(
        "{name:24} wall {:7.2} s  cpu {:7.2} s",
        w.elapsed().as_secs_f64(),
        cpu_seconds() - c
    );
    r
}

fn main() -> thermal_vpr::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let length: f64 = args.get(1).and_then(|v| v.parse().ok()).unwrap_or(1000.0);
    let frames: usize = args.get(2).and_then(|v| v.parse().ok()).unwrap_or(20);
    let mut p = WorldParams::demo(1);
    p.length_m = length;
    if let Some(k) = args.get(3) {
        p.scene = k.parse()?;
    }
    let world = stage("generate", || World::generate(&p))?;
    eprintln!(
        "  {} primitives, {} texels, {} grids",
        world.town.primitives.len(),
        world.atlas.n_texels,
        world.atlas.grids.len()
    );
    let times = TimeOfDay::standard();
    let thermal = stage("thermal (3 times)", || world.thermal(&times))?;
    for (k, &t) in times.iter().enumerate() {
        let trav = world.traversal(t, k as u32);
        let scene = world.scene(&thermal, t, &trav)?;
        let sensor = world.sensor(&scene, &trav);
        let n = frames.min(trav.frames.len());
        let step = trav.frames.len() / n.max(1);
        stage(&format!("{n} frames {t}"), || -> thermal_vpr::Result<()> {
            for i in 0..n {
                let f = world.render_frame(&thermal, &scene, &sensor, &trav, i * step)?;
                std::hint::black_box(f);
            }
            Ok(())
        })?;
        let f = world.render_frame(&thermal, &scene, &sensor, &trav, trav.frames.len() / 2)?;
        let dir = std::env::temp_dir();
        stage("encode png (1 frame)", || {
            f.save_png16(dir.join("synth_timing.png"))
        })?;
    }
    Ok(())
}
