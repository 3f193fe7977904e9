//! The check on the synthetic world: `examples/slam_loop_closure.rs`'s route with
//! revisits (a 466 m town of seed 3 driven twice on one afternoon, 1 keyframe/s, native ORB,
//! the shipped vocabulary) — both strategies at their default parameters report no false loop,
//! and the islands strategy finds most revisits. `#[ignore]`d (it renders 315 frames, about
//! 30 s in release); CI runs it with `--include-ignored`.

#[path = "../examples/slam_loop_closure.rs"]
#[allow(dead_code)]
mod example;

use std::sync::Arc;

use thermal_vpr::features::{OrbExtractor, OrbParams};
use thermal_vpr::vocabulary::Vocabulary;

#[test]
#[ignore = "renders a 466 m synthetic route (about 30 s in release)"]
fn synthetic_route_loops_have_full_precision_at_the_default_parameters() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let vocabulary = Arc::new(Vocabulary::load_any(root.join("vocab/thermal-k10L5.tvv")).unwrap());
    let orb = OrbExtractor::new(OrbParams::orbslam_defaults()).unwrap();
    let scores = example::synthetic_route(&vocabulary, &orb, 400.0).unwrap();
    assert_eq!(scores.len(), 2);
    for s in &scores {
        assert!(s.reported > 0, "{}: no loop reported", s.strategy);
        assert_eq!(
            s.correct, s.reported,
            "{}: false loops {:?}",
            s.strategy, s.false_loops
        );
    }
    let islands = &scores[0];
    let recall = islands.found as f64 / islands.revisits as f64;
    assert!(recall >= 0.9, "islands recall {recall:.3}");
}
