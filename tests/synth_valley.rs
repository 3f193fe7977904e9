//! Integration tests of the valley scene on small worlds: determinism, the route, the
//! parameters recorded in world.json, and how much of the frame is sky (the real STheReO Valley
//! frames show roughly 14–21 % sky).

use std::path::Path;

use thermal_vpr::synth::{sky_fraction, write_sthereo, SceneKind, TimeOfDay, World, WorldParams};

fn small_valley(seed: u64, length_m: f64) -> WorldParams {
    let mut p = WorldParams::with_seed(seed);
    p.scene = SceneKind::Valley;
    p.length_m = length_m;
    p.frame_rate_hz = 1.0;
    p.camera = p.camera.scaled(160, 128);
    p
}

mod common;

/// The frames' bytes, in name order.
fn pngs(dir: &Path) -> Vec<Vec<u8>> {
    common::synth_pngs(dir)
        .into_iter()
        .map(|(_, b)| b)
        .collect()
}

#[test]
fn valley_frames_are_byte_identical_per_seed_and_world_json_records_the_scene() {
    let times = [TimeOfDay::Custom(15.0)];
    let dirs: Vec<_> = (0..3).map(|_| tempfile::tempdir().unwrap()).collect();
    for (d, seed) in dirs.iter().zip([4, 4, 5]) {
        let world = World::generate(&small_valley(seed, 300.0)).unwrap();
        assert!(world.route_length() >= 300.0, "{}", world.route_length());
        assert!(world.town.valley.is_some());
        write_sthereo(&world, d.path(), &times, "synth", &thermal_vpr::NoProgress).unwrap();
    }
    let (a, b, c) = (
        pngs(dirs[0].path()),
        pngs(dirs[1].path()),
        pngs(dirs[2].path()),
    );
    assert!(a.len() > 20, "{} frames", a.len());
    assert_eq!(a, b, "same seed, different bytes");
    assert_ne!(a, c);
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dirs[0].path().join("world.json")).unwrap()).unwrap();
    assert_eq!(json["scene"], "valley");
    assert_eq!(json["params"]["scene"], "valley");
    let back: WorldParams = serde_json::from_value(json["params"].clone()).unwrap();
    assert_eq!(back.scene, SceneKind::Valley);
}

/// Mean sky fraction over `n` frames spread along the afternoon traversal.
fn mean_sky(world: &World, n: usize) -> f64 {
    let thermal = world.thermal(&[TimeOfDay::Afternoon]).unwrap();
    let trav = world.traversal(TimeOfDay::Afternoon, 0);
    let scene = world.scene(&thermal, TimeOfDay::Afternoon, &trav).unwrap();
    let m = trav.frames.len();
    (0..n)
        .map(|i| sky_fraction(world, &scene, &trav, i * (m - 1) / (n - 1)))
        .sum::<f64>()
        / n as f64
}

#[test]
fn the_valley_shows_a_real_valley_share_of_sky() {
    let valley = World::generate(&small_valley(2, 600.0)).unwrap();
    let sky = mean_sky(&valley, 24);
    // Real Valley frames: roughly 14–21 % sky; a forest that went missing would leave 35 % or
    // more (the rows above the horizon are 52 % of the frame), a closed-in one under 10 %.
    assert!((0.11..=0.25).contains(&sky), "valley sky {sky:.3}");
    // The same measure on the town is also a share of sky, not of the whole frame or of nothing.
    let mut p = small_valley(2, 300.0);
    p.scene = SceneKind::Town;
    let town = World::generate(&p).unwrap();
    let town_sky = mean_sky(&town, 12);
    eprintln!("mean sky: valley {sky:.3}, town {town_sky:.3}");
    assert!((0.05..0.45).contains(&town_sky), "town sky {town_sky:.3}");
}
