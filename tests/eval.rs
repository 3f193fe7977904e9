//! The Table 1 study over a generated STheReO-layout fixture: a textured world driven three
//! times (evening queries, morning + afternoon database) plus two training drives elsewhere.

use std::path::Path;

use thermal_vpr::dataset::fixture::{write_fixture, FixtureSpec, FixtureTexture};
use thermal_vpr::dataset::Dataset;
use thermal_vpr::eval::{
    write_outputs, Study, StudyResult, TrainingSet, VocabularyOrigin, VocabularySource,
};
use thermal_vpr::progress::{NoProgress, ProgressEvent};
use thermal_vpr::vocabulary::TrainParams;

/// Frames per drive; with 2 m between frames and `sample_m` 1 every frame is kept.
const FRAMES: usize = 24;

fn drive(name: &str, origin: [f64; 2], offset: i32) -> FixtureSpec {
    FixtureSpec {
        folder_name: name.into(),
        frames: FRAMES,
        width: 160,
        height: 128,
        frame_period_ns: 400_000_000,
        speed_mps: 5.0,
        origin,
        count_offset: offset,
        texture: FixtureTexture::Blocks {
            cell_m: 1.5,
            seed: 7,
        },
        ..FixtureSpec::default()
    }
}

/// The Valley-named split (so the paper's column shows) and two KAIST training drives 5 km
/// away.
fn write_world(dir: &Path) {
    let o = [352_821.0, 4_025_524.0];
    for spec in [
        drive("sthereo_07_valley_evening", [o[0] + 0.7, o[1] + 0.4], -600),
        drive("sthereo_08_valley_morning", o, 0),
        drive("sthereo_09_valley_afternoon", [o[0] + 0.3, o[1] - 0.5], 400),
        drive("kaist_morning", [o[0] + 5000.0, o[1]], 0),
        drive("kaist_evening", [o[0] + 5000.0, o[1] + 0.5], -500),
    ] {
        write_fixture(dir, &spec).unwrap();
    }
}

fn small_params() -> TrainParams {
    TrainParams {
        k: 6,
        depth: 3,
        ..TrainParams::default()
    }
}

fn training(data: &Dataset, cache: &Path) -> TrainingSet {
    TrainingSet::from_dataset(data, &["kaist_morning", "kaist_evening"])
        .unwrap()
        .with_params(small_params())
        .with_sample_m(1.0)
        .with_cache_dir(cache)
}

fn run(data: &Dataset, source: VocabularySource, rows: &[&str]) -> StudyResult {
    Study::builder()
        .dataset(data)
        .query("valley_evening")
        .database(["valley_morning", "valley_afternoon"])
        .preprocessors(rows.iter().copied())
        .vocabulary(source)
        .sample_m(1.0)
        .threads(2)
        .build()
        .unwrap()
        .run(&NoProgress)
        .unwrap()
}

/// Checks what holds for every row of every study.
fn check_consistent(result: &StudyResult) {
    let c = &result.counts;
    assert_eq!(c.queries, FRAMES);
    assert_eq!(c.database, 2 * FRAMES);
    assert_eq!(result.queries.len(), FRAMES);
    assert_eq!(result.database.len(), 2 * FRAMES);
    assert_eq!(result.settings.radii_m, vec![25.0, 10.0, 5.0]);
    for row in &result.rows {
        assert_eq!(row.retrievals.len(), FRAMES, "{}", row.label);
        for r in &row.retrievals {
            assert!(r.len() <= 10);
            assert!(r.iter().all(|m| m.database_index < 2 * FRAMES));
            assert!(r.windows(2).all(|w| w[0].score >= w[1].score));
        }
        let mut previous_top1 = f64::INFINITY;
        for rr in &row.radii {
            let v = &rr.recall.recall;
            assert_eq!(rr.recall.n, vec![1, 5, 10]);
            assert!(v.iter().all(|x| (0.0..=1.0).contains(x)), "{v:?}");
            assert!(v.windows(2).all(|w| w[0] <= w[1]), "not monotone: {v:?}");
            assert!((0.0..=1.0).contains(&rr.pr.auc));
            // A smaller radius never makes recall larger.
            assert!(v[0] <= previous_top1 + 1e-12);
            previous_top1 = v[0];
            // Top-1 recall agrees with the retrievals and the positions.
            let hits = row
                .retrievals
                .iter()
                .zip(&result.queries)
                .filter(|(r, q)| {
                    r.first().is_some_and(|m| {
                        let d = &result.database[m.database_index];
                        (d.x - q.x).hypot(d.y - q.y) <= rr.radius_m
                    })
                })
                .count();
            assert!((v[0] - hits as f64 / FRAMES as f64).abs() < 1e-12);
        }
        assert!(
            row.features.mean_query > 20.0,
            "{}: too few features",
            row.label
        );
        assert!(row.features.mean_database > 20.0);
    }
}

#[test]
fn study_over_the_fixture_writes_consistent_files_and_caches_vocabularies() {
    let tmp = tempfile::tempdir().unwrap();
    write_world(tmp.path());
    let data = Dataset::open(tmp.path()).unwrap();
    let cache = tmp.path().join("cache");
    let rows = ["minmax", "percentile:1,99", "clahe", "shin", "histeq"];

    let events = std::sync::Mutex::new(Vec::new());
    let first = Study::builder()
        .dataset(&data)
        .query("valley_evening")
        .database(["valley_morning", "valley_afternoon"])
        .preprocessors(rows)
        .vocabulary(VocabularySource::Train(training(&data, &cache)))
        .sample_m(1.0)
        .threads(2)
        .build()
        .unwrap()
        .run(&|e: &ProgressEvent<'_>| {
            events
                .lock()
                .unwrap()
                .push((e.task.map(String::from), e.stage, e.done, e.total))
        })
        .unwrap();
    check_consistent(&first);
    assert_eq!(
        first
            .rows
            .iter()
            .map(|r| r.label.as_str())
            .collect::<Vec<_>>(),
        ["minmax", "percentile:1,99", "clahe", "shin", "histeq"]
    );
    assert!(first.settings.sthereo_valley);
    for row in &first.rows {
        assert_eq!(row.vocabulary.origin, VocabularyOrigin::Trained);
        assert_eq!(row.vocabulary.training_frames, Some(2 * FRAMES));
        assert!(row.apce.is_none());
    }
    // Different preprocessing gives a different vocabulary.
    assert_ne!(
        first.rows[0].vocabulary.fingerprint,
        first.rows[2].vocabulary.fingerprint
    );
    // The day/night change is a count offset, which min-max undoes: places are found.
    let minmax = first.row("minmax").unwrap();
    assert!(
        minmax.at_radius(5.0).unwrap().recall.recall[0] >= 0.6,
        "{:?}",
        minmax.radii
    );
    assert_eq!(minmax.paper.unwrap().dbow_top1, Some(0.26));
    assert!(first.row("clahe").unwrap().paper.is_none());
    // Every stage ended with done == total.
    let events = events.into_inner().unwrap();
    for (row, stage, _, total) in &events {
        assert!(
            events
                .iter()
                .any(|(r, s, d, t)| r == row && s == stage && d == total && t == total),
            "{row:?} {stage:?} never finished"
        );
    }

    // A rerun reads every vocabulary from the cache and gives the same numbers.
    let second = run(
        &data,
        VocabularySource::Train(training(&data, &cache)),
        &rows,
    );
    for (a, b) in first.rows.iter().zip(&second.rows) {
        assert_eq!(b.vocabulary.origin, VocabularyOrigin::Cached, "{}", b.label);
        assert_eq!(a.vocabulary.fingerprint, b.vocabulary.fingerprint);
        assert_eq!(a.radii, b.radii);
        assert_eq!(a.retrievals, b.retrievals);
    }

    // The files.
    let out = tmp.path().join("out");
    let files = write_outputs(&first, &out).unwrap();
    let report = std::fs::read_to_string(&files.report).unwrap();
    assert!(report.contains("## Table 1 (DBoW, 25 m)"), "{report}");
    assert!(report.contains("paper DBoW top-1"));
    let table_rows: Vec<&str> = report
        .lines()
        .skip_while(|l| !l.starts_with("| Preprocessing | top-1"))
        .skip(2)
        .take_while(|l| l.starts_with('|'))
        .collect();
    assert_eq!(table_rows.len(), rows.len(), "{report}");
    assert!(table_rows[0].starts_with("| minmax |") && table_rows[0].contains("| 0.26 |"));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&files.results).unwrap()).unwrap();
    assert_eq!(json["counts"]["queries"], FRAMES);
    assert_eq!(json["rows"].as_array().unwrap().len(), rows.len());
    assert_eq!(
        json["rows"][0]["radii"][0]["recall"]["recall"][0]
            .as_f64()
            .unwrap(),
        minmax.radii[0].recall.recall[0]
    );
    assert_eq!(files.retrievals.len(), rows.len());
    assert!(files.retrievals[1].ends_with("retrievals/percentile_1_99.csv"));
    // Pictures: a dozen evenly spread queries per row, judged as the recall is, each with its
    // top-1 and the nearest database frame; one retrieval sheet per row, linked from the
    // report; no translation sheet for classical rows.
    for row in &first.rows {
        let p = row
            .pictures
            .as_ref()
            .expect("the study keeps pictures by default");
        assert_eq!(p.radius_m, 25.0);
        assert_eq!(p.retrievals.len(), 12);
        assert_eq!(
            (p.retrievals[0].query, p.retrievals[11].query),
            (0, FRAMES - 1)
        );
        assert!(p.translations.is_empty());
        for e in &p.retrievals {
            let (d, dist, _) = e.top1.as_ref().expect("every query retrieves");
            assert_eq!(*d, row.retrievals[e.query][0].database_index);
            assert_eq!(e.correct, *dist <= p.radius_m, "{e:?}");
            assert!(e.nearest.1 <= *dist);
        }
    }
    #[cfg(feature = "plot")]
    {
        assert_eq!(files.sheets.len(), rows.len());
        assert!(files.sheets[1].ends_with("sheets/percentile_1_99-retrievals.png"));
        for sheet in &files.sheets {
            image::open(sheet).unwrap();
            let rel = sheet
                .strip_prefix(&out)
                .unwrap()
                .to_string_lossy()
                .into_owned();
            assert!(
                report.contains(&format!("]({rel})")),
                "{rel} not linked: {report}"
            );
        }
    }
    let csv = std::fs::read_to_string(&files.retrievals[0]).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), FRAMES + 1);
    assert_eq!(lines[0].split(',').count(), 4 + 5 * 10);
    assert!(lines[1..]
        .iter()
        .all(|l| l.split(',').count() == 4 + 5 * 10));
    #[cfg(feature = "plot")]
    {
        let png = image::open(files.plot.as_ref().unwrap()).unwrap();
        assert_eq!((png.width(), png.height()), (900, 640));
    }
}

#[test]
fn a_shared_vocabulary_file_serves_every_row() {
    let tmp = tempfile::tempdir().unwrap();
    write_world(tmp.path());
    let data = Dataset::open(tmp.path()).unwrap();
    let trained = run(
        &data,
        VocabularySource::Train(training(&data, &tmp.path().join("cache"))),
        &["minmax"],
    );
    let voc_path = trained.rows[0].vocabulary.path.clone().unwrap();
    let shared = run(
        &data,
        VocabularySource::File(voc_path.clone()),
        &["minmax", "clahe"],
    );
    check_consistent(&shared);
    for row in &shared.rows {
        assert_eq!(row.vocabulary.origin, VocabularyOrigin::File);
        assert_eq!(row.vocabulary.path.as_ref(), Some(&voc_path));
        assert_eq!(
            row.vocabulary.fingerprint,
            trained.rows[0].vocabulary.fingerprint
        );
    }
    // The same vocabulary and preprocessing give the same retrievals.
    assert_eq!(shared.rows[0].retrievals, trained.rows[0].retrievals);
}

#[test]
fn bad_settings_are_typed_errors() {
    let tmp = tempfile::tempdir().unwrap();
    write_world(tmp.path());
    let data = Dataset::open(tmp.path()).unwrap();
    let base = || {
        Study::builder()
            .dataset(&data)
            .query("valley_evening")
            .database(["valley_morning"])
            .preprocessors(["minmax"])
            .vocabulary(VocabularySource::File("nope.tvv".into()))
    };
    assert!(base().build().is_ok());
    let msg = |r: thermal_vpr::Result<Study>| r.unwrap_err().to_string();
    assert!(
        msg(base().database(["valley_evening"]).build()).contains("is both a query and a database")
    );
    assert!(msg(base().query("valley_noon").build()).contains("valley_noon"));
    assert!(msg(base().preprocessors(["minmax"]).build()).contains("two rows"));
    assert!(msg(base().top_n([0]).build()).contains("top_n"));
    assert!(msg(base().radii([25.0, 25.0]).build()).contains("twice"));
    assert!(Study::builder().build().is_err());
    // A missing vocabulary file fails when the study runs, naming the file.
    let e = base().build().unwrap().run(&NoProgress).unwrap_err();
    assert!(e.to_string().contains("nope.tvv"), "{e}");
}

#[cfg(feature = "onnx")]
#[test]
fn translator_rows_get_apce_and_the_paper_column() {
    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/models");
    let tmp = tempfile::tempdir().unwrap();
    write_world(tmp.path());
    let data = Dataset::open(tmp.path()).unwrap();
    let munit = models.join("munit_gray.onnx");
    let cyclegan = models.join("cyclegan_gray.onnx");
    let rows = [
        "minmax".to_string(),
        format!("ours=translator:{}", munit.display()),
        format!("ours-asym=translator:{}:asymmetric", munit.display()),
        format!("translator:{}", cyclegan.display()),
    ];
    let result = Study::builder()
        .dataset(&data)
        .query("valley_evening")
        .database(["valley_morning", "valley_afternoon"])
        .preprocessors(rows.iter().cloned())
        .vocabulary(VocabularySource::Train(training(
            &data,
            &tmp.path().join("cache"),
        )))
        .sample_m(1.0)
        .translator_options(thermal_vpr::preprocess::TranslatorOptions {
            threads: 1,
            ..Default::default()
        })
        .build()
        .unwrap()
        .run(&NoProgress)
        .unwrap();
    check_consistent(&result);
    let labels: Vec<&str> = result.rows.iter().map(|r| r.label.as_str()).collect();
    assert_eq!(labels, ["minmax", "ours", "ours-asym", "cyclegan_gray"]);
    assert!(result.rows[0].apce.is_none());
    for row in &result.rows[1..] {
        let a = row.apce.as_ref().expect("translator rows have APCE");
        assert_eq!(a.pairs, FRAMES);
        assert!((0.0..=1.0).contains(&a.value));
    }
    // The asymmetric row keeps min-max on the database side, so its vocabulary is min-max's.
    assert_eq!(result.rows[2].database_preprocessor, "minmax");
    assert_eq!(
        result.rows[2].vocabulary.fingerprint,
        result.rows[0].vocabulary.fingerprint
    );
    assert_eq!(result.rows[1].paper.unwrap().dbow_top1, Some(0.46));
    assert_eq!(result.rows[3].paper.unwrap().apce, Some(0.1363));
    let report = thermal_vpr::eval::render_report(&result);
    assert!(report.contains("| APCE |"));
    // Translator rows keep Fig. 5 triples: night, translation, day frame of the same place.
    for row in &result.rows[1..] {
        let p = row.pictures.as_ref().unwrap();
        assert_eq!(p.translations.len(), 6, "{}", row.label);
        for t in &p.translations {
            assert_eq!(t.night.dimensions(), t.translated.dimensions());
            assert_eq!(t.day.dimensions(), t.translated.dimensions());
        }
    }
    assert!(result.rows[0]
        .pictures
        .as_ref()
        .unwrap()
        .translations
        .is_empty());
}

/// `tvpr eval` without `--vocab` or `--train-seq` trains on the dataset's KAIST sequences and
/// writes every report file.
#[cfg(feature = "cli")]
#[test]
fn tvpr_eval_trains_on_kaist_by_default_and_writes_the_report() {
    let dir = tempfile::tempdir().unwrap();
    write_world(dir.path());
    let out = dir.path().join("out");
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_tvpr"))
        .args(["eval", "--dataset"])
        .arg(dir.path())
        .args([
            "--query",
            "valley_evening",
            "--db",
            "valley_morning,valley_afternoon",
            "--preprocess",
            "minmax,clahe",
            "--k",
            "6",
            "--depth",
            "3",
            "--sample-m",
            "1",
            "--train-sample-m",
            "1",
            "--threads",
            "2",
            "--quiet",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(
        stdout.contains("| minmax |") && stdout.contains("| clahe |"),
        "{stdout}"
    );
    let results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    let training = &results["settings"]["training"]["sequences"];
    assert_eq!(training.as_array().unwrap().len(), 2, "{training}");
    assert!(out.join("report.md").is_file());
    assert!(out.join("retrievals").is_dir());
}

/// `select_style` tries every candidate code on the validation split, keeps the best by top-1
/// recall and stores it beside the model, where the translator's default then finds it; a
/// model without a style input is refused by name.
#[cfg(feature = "onnx")]
#[test]
fn select_style_scores_every_candidate_and_stores_the_best_as_the_default() {
    use thermal_vpr::eval::{select_style, StyleSearch, SELECTED_STYLE};
    use thermal_vpr::preprocess::translator::{seeded_style, StyleBook, Translator};
    use thermal_vpr::preprocess::{StyleChoice, TranslatorOptions};

    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let tmp = tempfile::tempdir().unwrap();
    write_world(tmp.path());
    let data = Dataset::open(tmp.path()).unwrap();
    let model = tmp.path().join("gen.onnx");
    std::fs::copy(root.join("tests/models/munit_gray.onnx"), &model).unwrap();
    let options = TranslatorOptions {
        threads: 1,
        ..Default::default()
    };
    let split = || {
        Study::builder()
            .dataset(&data)
            .query("valley_evening")
            .database(["valley_morning", "valley_afternoon"])
            .vocabulary(VocabularySource::File(root.join("vocab/thermal-k10L5.tvv")))
            .sample_m(1.0)
            .threads(2)
    };
    let search = StyleSearch {
        candidates: 3,
        seed: 5,
        ..StyleSearch::default()
    };
    let s = select_style(&model, split(), &search, &options, &NoProgress).unwrap();
    assert_eq!(s.queries, FRAMES);
    let seeds: Vec<u64> = s.candidates.iter().map(|c| c.seed).collect();
    assert_eq!(seeds, [5, 6, 7]);
    for c in &s.candidates {
        assert_eq!(c.code, seeded_style(c.seed, 8));
        assert!((0.0..=1.0).contains(&c.top1), "{c:?}");
        assert!(c.apce.is_some_and(|a| (0.0..=1.0).contains(&a)), "{c:?}");
    }
    let top = s.candidates.iter().map(|c| c.top1).fold(0.0, f64::max);
    assert_eq!(s.best().top1, top);
    assert!((0.0..=1.0).contains(&s.minmax_top1));

    let path = s.default_styles_path();
    assert_eq!(path, tmp.path().join("gen.styles.json"));
    s.write_styles_file(&path).unwrap();
    let book = StyleBook::load(&path).unwrap();
    assert_eq!(book.default.as_deref(), Some(SELECTED_STYLE));
    let t = Translator::load(&model, &StyleChoice::Default, &options).unwrap();
    assert_eq!(t.style().unwrap(), s.best().code.as_slice());

    let cyclegan = root.join("tests/models/cyclegan_gray.onnx");
    let e = select_style(&cyclegan, split(), &search, &options, &NoProgress).unwrap_err();
    assert!(
        matches!(e, thermal_vpr::Error::Model { .. })
            && e.to_string().contains("cyclegan_gray.onnx")
            && e.to_string().contains("no style input"),
        "{e}"
    );
}

#[test]
fn several_query_sequences_split_into_the_single_query_studies() {
    let dir = tempfile::tempdir().unwrap();
    write_world(dir.path());
    let o = [352_821.0, 4_025_524.0];
    write_fixture(
        dir.path(),
        &drive("valley_night", [o[0] - 0.6, o[1] + 0.2], -900),
    )
    .unwrap();
    let data = Dataset::open(dir.path()).unwrap();
    let cache = dir.path().join("cache");
    let source = || VocabularySource::Train(training(&data, &cache));
    let study = |queries: &[&str]| {
        Study::builder()
            .dataset(&data)
            .queries(queries.iter().copied())
            .database(["valley_morning", "valley_afternoon"])
            .preprocessors(["minmax", "clahe"])
            .vocabulary(source())
            .sample_m(1.0)
            .threads(2)
            .build()
            .unwrap()
            .run(&NoProgress)
            .unwrap()
    };
    let both = study(&["valley_evening", "valley_night"]);
    assert_eq!(both.queries.len(), 2 * FRAMES);
    assert_eq!(both.query_sequences().len(), 2);
    for name in ["valley_evening", "valley_night"] {
        let alone = study(&[name]);
        let folder = alone.queries[0].sequence.clone();
        let split = both.for_query_sequence(&folder).unwrap();
        assert_eq!(split.queries, alone.queries);
        assert_eq!(split.counts.queries, alone.counts.queries);
        for (a, b) in split.rows.iter().zip(&alone.rows) {
            assert_eq!(a.label, b.label);
            assert_eq!(a.retrievals, b.retrievals, "{name} {}", a.label);
            assert_eq!(a.radii, b.radii, "{name} {}", a.label);
        }
    }
    assert!(both.for_query_sequence("no_such_sequence").is_none());
    // The same sequence twice, or a query that is also in the database, is refused.
    let twice = Study::builder()
        .dataset(&data)
        .queries(["valley_evening", "valley_evening"])
        .database(["valley_morning"])
        .preprocessors(["minmax"])
        .vocabulary(source())
        .build();
    assert!(twice.is_err());
}
