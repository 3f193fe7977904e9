//! The cross-time place-recognition measurement on the synthetic world, shared by
//! `tests/synth_phenomenon.rs` and `examples/synth_phenomenon.rs`.
//!
//! Protocol (the paper's DBoW column, on synthetic data): every sequence is read with the
//! project's STheReO loader and sampled to one frame per 2 m ([`SamplingRule::NearestKept`]);
//! each frame gets min–max AGC to 8 bits ([`Rescale::MinMax`]) and native ORB with ORB-SLAM's
//! grid selection (FAST 20, falling back to 7 in cells without corners: the documented choice
//! for low-contrast thermal images), 1000 features; a k = 10, L = 5 vocabulary (TF-IDF, L1) is
//! trained on the frames of *another* world (another seed) at all three times; the morning
//! frames are indexed and the afternoon frames queried, then morning + afternoon are indexed
//! and the evening frames queried. Top-1 recall at 25 m: the share of queries (with at least
//! one database frame within 25 m) whose best-scoring database frame lies within 25 m.
//!
//! Diagnostic beside the two figures: the same recalls with only the features *at the sky
//! line* (a pixel of the sky within the keypoint's patch), and with only the others. A pixel
//! counts as sky when its raw count is below the frame's minimum + 20 % of its range. In these
//! worlds the clear sky above the roofs and canopies lies 1 000–1 500 counts below the
//! surfaces at every hour. Near the horizon it warms towards the air temperature and is not
//! counted; cold mirrors of it, such as bare metal, are.
#![allow(dead_code)]

use std::path::Path;
use std::time::Instant;

use rayon::prelude::*;
use thermal_vpr::database::{Database, DirectIndex};
use thermal_vpr::dataset::{Dataset, GroundTruth, SamplingRule, Sequence};
use thermal_vpr::features::orb::{OrbExtractor, OrbParams};
use thermal_vpr::preprocess::{Preprocessor, Rescale};
use thermal_vpr::progress::NoProgress;
use thermal_vpr::synth::{write_sthereo, TimeOfDay, World, WorldParams};
use thermal_vpr::vocabulary::{TrainParams, Vocabulary};
use thermal_vpr::{Descriptor, Extractor, KeyPoint, ThermalFrame};

/// Seed of the world that is queried.
pub const TEST_SEED: u64 = 1;
/// Seed of the world the vocabulary is trained on.
pub const TRAIN_SEED: u64 = 2;
/// Frame spacing (m).
pub const SPACING_M: f64 = 2.0;
/// Place radius (m).
pub const RADIUS_M: f64 = 25.0;

/// Writes the demo-sized world of `seed` (1 km, a frame about every 2 m, 640×512) at morning,
/// afternoon and evening into `dir`.
pub fn generate(dir: &Path, seed: u64) {
    let world = World::generate(&WorldParams::demo(seed)).expect("world");
    write_sthereo(
        &world,
        dir,
        &TimeOfDay::standard(),
        "synth",
        &thermal_vpr::NoProgress,
    )
    .expect("write");
}

/// Generates `dir` unless it already holds a world (`world.json`).
pub fn ensure(dir: &Path, seed: u64) {
    if !dir.join("world.json").is_file() {
        eprintln!("generating world {seed} into {}", dir.display());
        let t = Instant::now();
        generate(dir, seed);
        eprintln!("  {:.0} s", t.elapsed().as_secs_f64());
    }
}

/// A sampled sequence with its ORB descriptors.
pub struct Described {
    /// The sampled sequence.
    pub seq: Sequence,
    /// Descriptors per frame.
    pub desc: Vec<Vec<Descriptor>>,
    /// Per frame and feature: whether the feature lies at the sky line (module docs).
    pub at_sky_line: Vec<Vec<bool>>,
}

impl Described {
    /// The same frames with only the features whose [`Described::at_sky_line`] is `want`.
    pub fn only_sky_line(&self, want: bool) -> Described {
        let (desc, at_sky_line) = self
            .desc
            .iter()
            .zip(&self.at_sky_line)
            .map(|(d, s)| {
                d.iter()
                    .zip(s)
                    .filter(|&(_, &s)| s == want)
                    .map(|(&d, &s)| (d, s))
                    .unzip()
            })
            .unzip();
        Described {
            seq: self.seq.clone(),
            desc,
            at_sky_line,
        }
    }

    /// Share of all features that lie at the sky line.
    pub fn sky_line_share(&self) -> f64 {
        let n: usize = self.at_sky_line.iter().map(Vec::len).sum();
        let s = self.at_sky_line.iter().flatten().filter(|&&s| s).count();
        s as f64 / n.max(1) as f64
    }
}

/// Whether each keypoint's patch (radius half its size, at least 4 px) holds a sky pixel.
fn at_sky_line(frame: &ThermalFrame, keypoints: &[KeyPoint]) -> Vec<bool> {
    let (w, h) = (frame.width() as usize, frame.height() as usize);
    let (lo, hi) = frame.min_max();
    let sky_below = lo as f32 + 0.2 * (hi as f32 - lo as f32);
    // Summed-area table of the sky mask.
    let mut sat = vec![0u32; (w + 1) * (h + 1)];
    for (y, row) in frame.counts().chunks_exact(w).enumerate() {
        let mut run = 0;
        for (x, &c) in row.iter().enumerate() {
            run += ((c as f32) < sky_below) as u32;
            sat[(y + 1) * (w + 1) + x + 1] = sat[y * (w + 1) + x + 1] + run;
        }
    }
    keypoints
        .iter()
        .map(|k| {
            let r = (k.size / 2.0).max(4.0);
            let span = |c: f32, n: usize| {
                let a = ((c - r).max(0.0) as usize).min(n);
                let b = ((c + r).max(0.0) as usize + 1).min(n);
                (a, b)
            };
            let (x0, x1) = span(k.x, w);
            let (y0, y1) = span(k.y, h);
            let at = |x: usize, y: usize| sat[y * (w + 1) + x];
            at(x1, y1) + at(x0, y0) > at(x1, y0) + at(x0, y1)
        })
        .collect()
}

/// Loads `synth_<time>` of `dir`, samples one frame per [`SPACING_M`], extracts ORB.
pub fn describe(dir: &Path, time: &str) -> Described {
    let data = Dataset::open(dir).expect("dataset");
    let seq = data
        .sequence(&format!("synth_{time}"))
        .expect("sequence")
        .sample_by_distance(SPACING_M, SamplingRule::NearestKept)
        .expect("sampling");
    let orb = OrbExtractor::new(OrbParams::orbslam_defaults().with_n_features(1000)).unwrap();
    let (desc, at_sky_line) = seq
        .frames
        .par_iter()
        .map(|f| {
            let frame = f.load().expect("frame");
            let features = orb
                .extract(&Rescale::MinMax.apply(&frame).unwrap())
                .unwrap();
            let sky = at_sky_line(&frame, &features.keypoints);
            (features.descriptors, sky)
        })
        .unzip();
    Described {
        seq,
        desc,
        at_sky_line,
    }
}

/// Top-1 recall at [`RADIUS_M`] of `query` against the concatenation of `db`, and the number
/// of queries counted.
pub fn top1_recall(voc: &Vocabulary, db: &[&Described], query: &Described) -> (f64, usize) {
    let mut database =
        Database::new(voc.scoring(), voc.word_count() as u32, DirectIndex::None).unwrap();
    for d in db {
        for f in &d.desc {
            database.add(voc.transform(f), None).unwrap();
        }
    }
    let seqs: Vec<&Sequence> = db.iter().map(|d| &d.seq).collect();
    let gt = GroundTruth::from_sequences(&seqs, &query.seq, &[RADIUS_M]).unwrap();
    let (mut hit, mut n) = (0usize, 0usize);
    for (q, f) in query.desc.iter().enumerate() {
        let pos = gt.positives(q, RADIUS_M).unwrap();
        if pos.is_empty() {
            continue;
        }
        n += 1;
        if let Some(top) = database.query(&voc.transform(f), 1, None).unwrap().first() {
            hit += pos.contains(&(top.entry as usize)) as usize;
        }
    }
    (hit as f64 / n.max(1) as f64, n)
}

/// Both figures of the check.
pub struct Figures {
    /// Afternoon queries against the morning database.
    pub afternoon_vs_morning: f64,
    /// Evening queries against the morning + afternoon database.
    pub evening_vs_day: f64,
}

/// Runs the whole protocol on a test world in `test` and a training world in `train`, with a
/// vocabulary of depth `levels`, printing what it measures.
pub fn measure(test: &Path, train: &Path, levels: u32) -> Figures {
    let t = Instant::now();
    let times = ["morning", "afternoon", "evening"];
    let train_desc: Vec<Vec<Descriptor>> = times
        .iter()
        .flat_map(|time| describe(train, time).desc)
        .collect();
    let [m, a, e] = times.map(|time| describe(test, time));
    for (name, d) in times.iter().zip([&m, &a, &e]) {
        let n: usize = d.desc.iter().map(Vec::len).sum();
        eprintln!(
            "{name:9} {:4} frames, {:5.1} ORB features per frame",
            d.desc.len(),
            n as f64 / d.desc.len().max(1) as f64
        );
    }
    eprintln!("features: {:.0} s", t.elapsed().as_secs_f64());
    let params = TrainParams {
        depth: levels,
        ..TrainParams::default()
    };
    let t = Instant::now();
    let voc = Vocabulary::train(&train_desc, &params, &NoProgress).unwrap();
    eprintln!(
        "vocabulary k={} L={}: {} words from {} training frames, {:.0} s",
        params.k,
        params.depth,
        voc.word_count(),
        train_desc.len(),
        t.elapsed().as_secs_f64()
    );
    let (ra, na) = top1_recall(&voc, &[&m], &a);
    let (re, ne) = top1_recall(&voc, &[&m, &a], &e);
    eprintln!("top-1 recall @25 m: afternoon -> morning {ra:.3} ({na} queries)");
    eprintln!("top-1 recall @25 m: evening -> morning+afternoon {re:.3} ({ne} queries)");
    eprintln!("gap: {:.1} points", 100.0 * (ra - re));
    // Diagnostics: single-time databases.
    for (q, d, qn, dn) in [
        (&a, &m, "afternoon", "morning"),
        (&m, &a, "morning", "afternoon"),
        (&e, &m, "evening", "morning"),
        (&e, &a, "evening", "afternoon"),
    ] {
        let (r, n) = top1_recall(&voc, &[d], q);
        eprintln!("  (diagnostic) {qn} -> {dn}: {r:.3} ({n} queries)");
    }
    // Diagnostics: which features carry the matches.
    eprintln!(
        "  (diagnostic) share of features at the sky line: morning {:.2}, afternoon {:.2}, evening {:.2}",
        m.sky_line_share(),
        a.sky_line_share(),
        e.sky_line_share()
    );
    for (want, what) in [(true, "at the sky line"), (false, "away from the sky line")] {
        let [m, a, e] = [&m, &a, &e].map(|d| d.only_sky_line(want));
        let (ra, _) = top1_recall(&voc, &[&m], &a);
        let (re, _) = top1_recall(&voc, &[&m, &a], &e);
        eprintln!(
            "  (diagnostic) only the features {what}: afternoon -> morning {ra:.3}, evening -> morning+afternoon {re:.3}"
        );
    }
    Figures {
        afternoon_vs_morning: ra,
        evening_vs_day: re,
    }
}
