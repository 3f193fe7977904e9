//! Integration tests of the synthetic thermal world on tiny worlds: determinism, the STheReO
//! layout, 14-bit frames, and the physics the evaluation relies on.

use std::path::Path;

use thermal_vpr::synth::{sun_at, write_sthereo, Family, Surface, TimeOfDay, World, WorldParams};
use thermal_vpr::ThermalFrame;

fn tiny(seed: u64) -> WorldParams {
    let mut p = WorldParams::with_seed(seed);
    p.length_m = 300.0;
    p.frame_rate_hz = 1.0;
    p.camera = p.camera.scaled(160, 128);
    p
}

mod common;

fn pngs(dir: &Path) -> Vec<(String, Vec<u8>)> {
    common::synth_pngs(dir)
}

#[test]
fn same_seed_gives_byte_identical_frames_and_another_seed_does_not() {
    let times = [TimeOfDay::Afternoon];
    let dirs: Vec<_> = (0..3).map(|_| tempfile::tempdir().unwrap()).collect();
    for (d, seed) in dirs.iter().zip([5, 5, 6]) {
        let world = World::generate(&tiny(seed)).unwrap();
        write_sthereo(&world, d.path(), &times, "synth", &thermal_vpr::NoProgress).unwrap();
    }
    let (a, b, c) = (
        pngs(dirs[0].path()),
        pngs(dirs[1].path()),
        pngs(dirs[2].path()),
    );
    assert!(a.len() > 20, "{} frames", a.len());
    assert_eq!(a, b, "same seed, different bytes");
    let bytes = |v: &[(String, Vec<u8>)]| v.iter().map(|x| x.1.clone()).collect::<Vec<_>>();
    assert_ne!(bytes(&a), bytes(&c));
}

#[test]
fn writes_the_sthereo_layout() {
    let dir = tempfile::tempdir().unwrap();
    let world = World::generate(&tiny(2)).unwrap();
    let times = [TimeOfDay::Morning, TimeOfDay::Evening];
    let summary = write_sthereo(
        &world,
        dir.path(),
        &times,
        "synthx",
        &thermal_vpr::NoProgress,
    )
    .unwrap();
    assert_eq!(summary.sequences.len(), 2);
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("world.json")).unwrap()).unwrap();
    assert_eq!(json["seed"], 2);
    assert_eq!(json["sequences"].as_array().unwrap().len(), 2);
    for (s, name) in summary
        .sequences
        .iter()
        .zip(["synthx_morning", "synthx_evening"])
    {
        assert_eq!(s.name, name);
        let seq = dir.path().join(name);
        let poses = std::fs::read_to_string(seq.join("pose").join("global_pose.csv")).unwrap();
        let stamps =
            std::fs::read_to_string(seq.join("sensor_data").join("data_stamp.csv")).unwrap();
        let pose_rows: Vec<Vec<f64>> = poses
            .lines()
            .map(|l| {
                l.split(',')
                    .map(|v| v.parse::<f64>().expect("numeric pose field, no header"))
                    .collect()
            })
            .collect();
        let stamp_rows: Vec<&str> = stamps.lines().collect();
        assert_eq!(pose_rows.len(), s.frames);
        assert_eq!(stamp_rows.len(), s.frames);
        let mut last_t = f64::NEG_INFINITY;
        for (row, line) in pose_rows.iter().zip(&stamp_rows) {
            assert_eq!(row.len(), 7);
            let (ns, name) = line.split_once(',').unwrap();
            assert_eq!(name, "stereo_thermal_14_left");
            let ns: i64 = ns.parse().unwrap();
            assert!(
                (row[0] - ns as f64 * 1e-9).abs() < 1e-6,
                "t_sec {} vs {ns}",
                row[0]
            );
            assert!(row[0] > last_t);
            last_t = row[0];
            assert!((row[3] - 1.5).abs() < 1e-3, "camera height {}", row[3]);
            let png = seq
                .join("image")
                .join("stereo_thermal_14_left")
                .join(format!("{ns}.png"));
            assert!(png.is_file(), "{}", png.display());
        }
        // Frames load as 14-bit counts of the right size.
        let first = stamp_rows[0].split(',').next().unwrap();
        let f = ThermalFrame::load(
            seq.join("image")
                .join("stereo_thermal_14_left")
                .join(format!("{first}.png")),
        )
        .unwrap();
        assert_eq!((f.width(), f.height(), f.bit_depth()), (160, 128, 16));
        assert!(f.significant_bits() <= 14);
        let (lo, hi) = f.min_max();
        assert!(lo > 200 && hi > lo + 200, "{lo}..{hi}");
        let yaml = std::fs::read_to_string(seq.join("calibration").join("thermal_14bit_left.yaml"))
            .unwrap();
        assert!(yaml.contains("image_width: 160") && yaml.contains("image_height: 128"));
        assert!(yaml.contains("camera_matrix: !!opencv-matrix"));
        assert!(yaml.contains("distortion_model: plumb_bob"));
        let fx = 429.432_887_145_5 * 160.0 / 640.0;
        assert!(yaml.contains(&format!("{fx:.12e}")), "{yaml}");
        assert_eq!(
            std::fs::read_to_string(seq.join("pose").join("local_pose.csv")).unwrap(),
            poses
        );
    }
    // Bad inputs are errors, not panics.
    assert!(write_sthereo(
        &world,
        dir.path(),
        &[] as &[TimeOfDay],
        "synth",
        &thermal_vpr::NoProgress
    )
    .is_err());
    assert!(write_sthereo(&world, dir.path(), &times, "a/b", &thermal_vpr::NoProgress).is_err());
    let clash = [TimeOfDay::Morning, TimeOfDay::Morning];
    assert!(write_sthereo(&world, dir.path(), &clash, "s", &thermal_vpr::NoProgress).is_err());
}

#[test]
fn energy_balance_orders_asphalt_air_sky_and_vegetation_by_day_and_night() {
    let p = tiny(3);
    let world = World::generate(&p).unwrap();
    let times = [TimeOfDay::Morning, TimeOfDay::Afternoon, TimeOfDay::Evening];
    let thermal = world.thermal(&times).unwrap();
    let air = |t: TimeOfDay| thermal.snapshot(&t.into()).unwrap().air;
    // The road centre of the route's first leg, halfway along.
    let pts = world.town.route_polyline();
    let (a, b) = (pts[0], pts[1]);
    let (x, y) = (0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]));
    let (t15, psi) = world
        .ground_temperature(&thermal, TimeOfDay::Afternoon, x, y, Family::Asphalt, 0.5)
        .unwrap();
    let air15 = air(TimeOfDay::Afternoon).air_k as f32;
    let sky15 =
        (air(TimeOfDay::Afternoon).downwelling_longwave() / 5.670_374_419e-8).powf(0.25) as f32;
    assert!(psi > 0.3, "road sky view {psi}");
    assert!(
        t15 > air15 && air15 > sky15,
        "asphalt {t15} air {air15} sky {sky15}"
    );
    // Evening: the road has cooled a lot.
    let (t20, _) = world
        .ground_temperature(&thermal, TimeOfDay::Evening, x, y, Family::Asphalt, 0.5)
        .unwrap();
    assert!(t20 < t15 - 5.0, "evening {t20} afternoon {t15}");
    // Leaves: near the air by day, below it at night.
    let canopies: Vec<usize> = world
        .town
        .primitives
        .iter()
        .enumerate()
        .filter(|(_, q)| matches!(q.surface, Surface::Canopy(_)))
        .map(|(i, _)| i)
        .collect();
    assert!(canopies.len() > 10);
    let mean = |t: TimeOfDay| -> f32 {
        canopies
            .iter()
            .map(|&i| {
                world
                    .primitive_mean_temperature(&thermal, t, i, Family::Canopy, 1)
                    .unwrap()
            })
            .sum::<f32>()
            / canopies.len() as f32
    };
    let (leaf15, leaf20) = (mean(TimeOfDay::Afternoon), mean(TimeOfDay::Evening));
    let air20 = air(TimeOfDay::Evening).air_k as f32;
    assert!((leaf15 - air15).abs() < 5.0, "leaves {leaf15} air {air15}");
    assert!(leaf20 < air20 - 0.5, "leaves {leaf20} air {air20}");
    // The asphalt–leaf difference shrinks from day to night where the sun has loaded the
    // road: over the route's road-centre points in direct sun at 15:00 (the first leg's
    // midpoint above may lie in a building's or a tree's shadow, where the road stays within a
    // few kelvin of the air all day and there is little difference to lose).
    let sun15 = sun_at(&world.params.site, world.params.climate.day0_of_year, 15.0);
    let (mut d15, mut d20, mut n) = (0.0f32, 0.0f32, 0usize);
    for w in pts.windows(2) {
        for k in 1..10 {
            let f = k as f64 / 10.0;
            let (x, y) = (
                w[0][0] + f * (w[1][0] - w[0][0]),
                w[0][1] + f * (w[1][1] - w[0][1]),
            );
            let lit = world.accel.transmission(
                &world.town.primitives,
                0,
                [x, y, 0.02],
                sun15.direction,
                f64::INFINITY,
            ) > 0.5;
            if !lit {
                continue;
            }
            let at = |t| {
                world
                    .ground_temperature(&thermal, t, x, y, Family::Asphalt, 0.5)
                    .unwrap()
                    .0
            };
            d15 += at(TimeOfDay::Afternoon) - leaf15;
            d20 += at(TimeOfDay::Evening) - leaf20;
            n += 1;
        }
    }
    assert!(n >= 5, "only {n} sunlit road points");
    let (d15, d20) = (d15 / n as f32, d20 / n as f32);
    assert!(
        d15 > d20 + 3.0,
        "sunlit asphalt − leaves: {d15} K at 15:00, {d20} K at 20:00 ({n} points)"
    );
}

#[test]
fn shadows_move_between_morning_and_afternoon() {
    let world = World::generate(&tiny(4)).unwrap();
    let site = &world.params.site;
    let doy = world.params.climate.day0_of_year;
    let (m, a) = (sun_at(site, doy, 9.0), sun_at(site, doy, 15.0));
    let (mut only_m, mut only_a, mut n) = (0, 0, 0);
    let pts = world.town.route_polyline();
    for w in pts.windows(2) {
        let dir = [w[1][0] - w[0][0], w[1][1] - w[0][1]];
        let l = (dir[0] * dir[0] + dir[1] * dir[1]).sqrt();
        for k in 0..40 {
            let f = k as f64 / 40.0;
            for lat in [-9.0, -6.0, -3.0, 3.0, 6.0, 9.0] {
                let x = w[0][0] + f * dir[0] - lat * dir[1] / l;
                let y = w[0][1] + f * dir[1] + lat * dir[0] / l;
                let o = [x, y, 0.02];
                let lit = |d: [f64; 3]| {
                    world
                        .accel
                        .transmission(&world.town.primitives, 0, o, d, f64::INFINITY)
                        > 0.5
                };
                let (lm, la) = (lit(m.direction), lit(a.direction));
                n += 1;
                only_m += (lm && !la) as usize;
                only_a += (la && !lm) as usize;
            }
        }
    }
    assert!(
        only_m * 20 > n && only_a * 20 > n,
        "{only_m} lit only in the morning, {only_a} only in the afternoon, of {n}"
    );
}

#[test]
fn evening_frames_are_lower_and_narrower_than_afternoon_at_the_same_place() {
    let world = World::generate(&tiny(7)).unwrap();
    let times = [TimeOfDay::Afternoon, TimeOfDay::Evening];
    let thermal = world.thermal(&times).unwrap();
    // The same traversal index: the same poses and cars at both times.
    let ta = world.traversal(TimeOfDay::Afternoon, 0);
    let te = world.traversal(TimeOfDay::Evening, 0);
    assert_eq!(ta.frames, te.frames);
    let (sa, se) = (
        world.scene(&thermal, TimeOfDay::Afternoon, &ta).unwrap(),
        world.scene(&thermal, TimeOfDay::Evening, &te).unwrap(),
    );
    let (na, ne) = (world.sensor(&sa, &ta), world.sensor(&se, &te));
    let c = &world.params.camera.intrinsics;
    let (w, h) = (c.width as usize, c.height as usize);
    let v0 = c.cy.ceil() as usize + 2;
    let v1 = (h as f64 * 0.85) as usize;
    let mut narrower = 0;
    let frames: Vec<usize> = (0..ta.frames.len())
        .step_by((ta.frames.len() / 8).max(1))
        .collect();
    for &i in &frames {
        let fa = world.render_frame(&thermal, &sa, &na, &ta, i).unwrap();
        let fe = world.render_frame(&thermal, &se, &ne, &te, i).unwrap();
        let stats = |f: &ThermalFrame| {
            let mut v: Vec<u16> = (v0..v1)
                .flat_map(|r| f.counts()[r * w..(r + 1) * w].to_vec())
                .collect();
            v.sort_unstable();
            let q = |p: f64| v[((v.len() - 1) as f64 * p) as usize] as f64;
            (q(0.5), q(0.95) - q(0.05))
        };
        let ((med_a, spread_a), (med_e, spread_e)) = (stats(&fa), stats(&fe));
        assert!(med_e < med_a, "frame {i}: median {med_e} vs {med_a}");
        narrower += (spread_e < spread_a) as usize;
    }
    assert!(
        narrower * 10 >= frames.len() * 8,
        "{narrower} of {} evening frames narrower",
        frames.len()
    );
}

#[test]
fn invalid_parameters_are_errors() {
    let mut p = tiny(1);
    p.length_m = 5.0;
    assert!(World::generate(&p).is_err());
    let mut p = tiny(1);
    p.camera.intrinsics.fx = -1.0;
    assert!(World::generate(&p).is_err());
    let world = World::generate(&tiny(1)).unwrap();
    assert!(world.thermal(&[] as &[TimeOfDay]).is_err());
    let thermal = world.thermal(&[TimeOfDay::Morning]).unwrap();
    let t = world.traversal(TimeOfDay::Evening, 0);
    assert!(
        world.scene(&thermal, TimeOfDay::Evening, &t).is_err(),
        "no snapshot for the evening"
    );
    let tm = world.traversal(TimeOfDay::Morning, 0);
    let s = world.scene(&thermal, TimeOfDay::Morning, &tm).unwrap();
    let sensor = world.sensor(&s, &tm);
    assert!(world
        .render_frame(&thermal, &s, &sensor, &tm, tm.frames.len())
        .is_err());
}

#[test]
fn the_day_s_conditions_change_the_sky_the_air_and_the_water_as_the_physics_says() {
    use thermal_vpr::synth::{Climate, ClimateName, Drive, SkyState, SurfaceState};
    let mut p = tiny(9);
    p.climate = Climate::named(ClimateName::SthereoAugust);
    let world = World::generate(&p).unwrap();
    let night = |sky, surface| {
        Drive::new(3, TimeOfDay::Custom(23.0))
            .with_sky(sky)
            .with_surface(surface)
    };
    let clear = night(SkyState::Clear, SurfaceState::Natural);
    let overcast = night(SkyState::Overcast { base_m: 500.0 }, SurfaceState::Natural);
    let fog = night(
        SkyState::Fog {
            visibility_m: 200.0,
        },
        SurfaceState::Natural,
    );
    let wet = night(
        SkyState::Clear,
        SurfaceState::WetAfterRain { end_hour: 21.0 },
    );
    let dry = night(SkyState::Clear, SurfaceState::Dry);
    let dawn = Drive::new(3, TimeOfDay::Custom(5.0));
    let drives = [clear, overcast, fog, wet, dry, dawn];
    let thermal = world.thermal(&drives).unwrap();
    // Frames of one traversal under each sky: the same poses.
    let trav = world.traversal(clear, 0);
    let frame = |d: Drive| {
        let scene = world.scene(&thermal, d, &trav).unwrap();
        world
            .render_frame(&thermal, &scene, &world.sensor(&scene, &trav), &trav, 3)
            .unwrap()
    };
    let c = &world.params.camera.intrinsics;
    let w = c.width as usize;
    let top_row_mean =
        |f: &ThermalFrame| f.counts()[w..2 * w].iter().map(|&v| v as f64).sum::<f64>() / w as f64;
    let (fc, fo, ff) = (frame(clear), frame(overcast), frame(fog));
    // The overcast and the fog hide the cold sky at the top of the frame.
    assert!(
        top_row_mean(&fo) > top_row_mean(&fc) + 100.0,
        "overcast {} clear {}",
        top_row_mean(&fo),
        top_row_mean(&fc)
    );
    assert!(top_row_mean(&ff) > top_row_mean(&fc) + 100.0);
    // Water: after the shower most surfaces are wet; before dawn dew has formed somewhere;
    // the dry counterfactual has none.
    let share = |d: Drive| {
        thermal
            .snapshot(&d)
            .unwrap()
            .water
            .as_ref()
            .map_or(0.0, |v| {
                v.iter().filter(|&&x| x > 0.01).count() as f64 / v.len() as f64
            })
    };
    assert!(share(wet) > 0.3, "wet {}", share(wet));
    assert!(share(dawn) > 0.0, "no dew before dawn");
    assert!(thermal.snapshot(&dry).unwrap().water.is_none());
    // Fog and rain saturate the air.
    let air = |d: Drive| thermal.snapshot(&d).unwrap().air;
    let rh = |d: Drive| {
        let a = air(d);
        a.vapour_hpa / thermal_vpr::synth::saturation_vapour_pressure(a.air_c())
    };
    assert!((rh(fog) - 1.0).abs() < 1e-9);
    assert!(rh(clear) < 0.95);
}
