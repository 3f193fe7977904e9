//! `tvpr demo`'s library path at the reduced size: a synthetic world generated into a
//! temporary cache, every classical row evaluated, the table checked for sane values (not
//! exact numbers), and a second run reusing the cached worlds and vocabularies.

use thermal_vpr::eval::{Demo, DemoConfig, VocabularyOrigin};

#[test]
fn reduced_demo_gives_a_sane_table_and_reuses_its_cache() {
    let cache = tempfile::tempdir().unwrap();
    let mut config = DemoConfig::reduced(cache.path());
    config.threads = Some(2);
    // A models folder without models: the table must say so.
    config.models_dir = Some(cache.path().join("models"));
    let demo = Demo::new(config).unwrap();
    let first = demo.run(&thermal_vpr::NoProgress).unwrap();
    assert!(!first.timings.world_cached && !first.timings.training_world_cached);

    let r = &first.result;
    assert!(r.counts.queries > 20, "{} queries", r.counts.queries);
    assert!(
        r.counts.database > 2 * 20,
        "{} database frames",
        r.counts.database
    );
    let labels: Vec<&str> = r.rows.iter().map(|row| row.label.as_str()).collect();
    assert_eq!(
        labels,
        ["minmax", "percentile:1,99", "shin", "clahe", "histeq"]
    );
    for row in &r.rows {
        assert_eq!(
            row.vocabulary.origin,
            VocabularyOrigin::Trained,
            "{}",
            row.label
        );
        // Every database frame (08:30 and 18:00) has features, and a query without features
        // is a query without results.
        let f = &row.features;
        assert_eq!(f.database_without_features, 0, "{}: {f:?}", row.label);
        assert!(f.mean_database > 50.0, "{}: {f:?}", row.label);
        assert!(
            f.queries_without_results >= f.queries_without_features,
            "{}: {f:?}",
            row.label
        );
        // The queries are humid 23:15 frames, low in contrast: at the reduced size (320×256)
        // min-max leaves 2 of 132 featureless and Shin 11, while percentile, CLAHE and histeq
        // leave none (the STheReO cell, see the issue-14 note). Asserted: most queries have
        // features.
        assert!(
            f.queries_without_features * 2 < r.counts.queries,
            "{}: {f:?} of {} queries",
            row.label,
            r.counts.queries
        );
        for rr in &row.radii {
            let v = &rr.recall.recall;
            assert_eq!(v.len(), 3);
            assert!(
                v.iter().all(|x| (0.0..=1.0).contains(x)),
                "{}: {v:?}",
                row.label
            );
            assert!(v[0] <= v[1] && v[1] <= v[2], "{}: {v:?}", row.label);
            assert!((0.0..=1.0).contains(&rr.pr.auc), "{}", row.label);
        }
    }
    // Place recognition works at all: the best row finds the place for some queries at 25 m.
    let best = r
        .rows
        .iter()
        .map(|row| row.radii[0].recall.recall[2])
        .fold(0.0, f64::max);
    assert!(best > 0.0, "no row retrieves any place within 25 m");

    let table = first.render();
    assert!(table.contains("| minmax |"), "{table}");
    assert!(
        table.contains("No translator rows: no translator model"),
        "{table}"
    );
    assert!(!table.contains("paper DBoW"), "{table}");

    // Second run: both worlds and every vocabulary come from the cache, same table.
    let second = demo.run(&thermal_vpr::NoProgress).unwrap();
    assert!(second.timings.world_cached && second.timings.training_world_cached);
    assert!(second
        .result
        .rows
        .iter()
        .all(|row| row.vocabulary.origin == VocabularyOrigin::Cached));
    assert_eq!(second.render(), table);
}
