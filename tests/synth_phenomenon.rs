//! The synthetic world shows the paper's phenomenon, measured with the project's own ORB and
//! vocabulary (protocol in `synth_phenomenon/measure.rs`): afternoon queries find their place
//! in the morning database, evening queries against morning + afternoon do clearly worse.
//!
//! Heavy (two 1 km worlds at three times, ORB on ~3000 frames, a k10 L5 vocabulary; 3 m 22 s
//! on 2 cores on 12 December 2026, 15 minutes before the renderer got faster): `#[ignore]`d,
//! and it only measures when `TVPR_SYNTH_PHENOMENON=1`, because CI runs the ignored tests and
//! this check fails today (below), which would hide every other result of a CI run:
//! `TVPR_SYNTH_PHENOMENON=1 cargo test --release --test synth_phenomenon -- --ignored --nocapture`.
//!
//! **Its 25-point target was withdrawn by issue 14** (the world as built was one dry October
//! day, not STheReO's conditions; the study over conditions is `examples/condition_grid.rs`).
//! The check is kept, gated as before, as the record of that diagnosis.
//!
//! **It failed**: on 12 December 2026 it measured 0.722 (afternoon → morning) and
//! 0.709 (evening → morning + afternoon), a gap of 1.3 points against the 25 asked for; see
//! `data/README.md`, "The synthetic world". Its diagnostics say why: the features at the sky
//! line find the evening's place as well as the afternoon's (0.684 and 0.654 on their own),
//! the others show a 12-point gap (0.372 against 0.495).

#[path = "synth_phenomenon/measure.rs"]
mod measure;

#[test]
#[ignore = "heavy: generates two 1 km worlds (run in release)"]
fn evening_queries_are_clearly_worse_than_afternoon_queries() {
    if std::env::var_os("TVPR_SYNTH_PHENOMENON").is_none() {
        eprintln!("set TVPR_SYNTH_PHENOMENON=1 to run this 4-minute check");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (test, train) = (dir.path().join("test"), dir.path().join("train"));
    measure::generate(&test, measure::TEST_SEED);
    measure::generate(&train, measure::TRAIN_SEED);
    let f = measure::measure(&test, &train, 5);
    let gap = 100.0 * (f.afternoon_vs_morning - f.evening_vs_day);
    println!(
        "afternoon->morning {:.3}, evening->morning+afternoon {:.3}, gap {gap:.1} points",
        f.afternoon_vs_morning, f.evening_vs_day
    );
    // "High": two daytime passes 6 h apart over the same 1 km, with 0.5–3.5 m of lateral
    // offset and other parked cars, should find their place in at least 7 queries of 10;
    // with a gap of 25 points the evening then stays at or below 0.45 (the paper measures 26 %
    // top-1 for min–max AGC + DBoW on STheReO's night queries).
    assert!(
        f.afternoon_vs_morning >= 0.7,
        "afternoon->morning {:.3} < 0.7",
        f.afternoon_vs_morning
    );
    assert!(gap >= 25.0, "gap {gap:.1} points < 25");
}
