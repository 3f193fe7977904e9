//! The demo: the Table 1 study on the synthetic world, from nothing but the crate.
//!
//! [`Demo::run`] does, in order:
//!
//! 1. **evaluation world**: generates [`DemoConfig::world`] (see [`crate::synth`]) and writes
//!    its database and query drives in the STheReO layout (`synth_<drive>`), or reuses them
//!    from the cache. By default ([`DemoConfig::standard`]) this is the STheReO cell
//!    ([`SthereoCell`]): the valley in late August, 23:15 queries (day 0) against 08:30
//!    (day 1) + 18:00 (day 2); [`DemoConfig::october`] is the original world, the town on one
//!    mid-October day at 09:00, 15:00 and 20:00;
//! 2. **training world**: likewise a separate town ([`DemoConfig::training_world`], another
//!    seed) on [`DemoConfig::training_drives`] (`train_<drive>`), so the vocabulary never
//!    sees the evaluation places, as the paper trains on KAIST and tests on Valley;
//! 3. **rows**: every classical preprocessor ([`DemoConfig::classical_rows`]: min-max, 1–99
//!    percentile, Shin's affine, CLAHE, histogram equalisation) and, when a translator model
//!    (`*.onnx`) is found in [`DemoConfig::models_dir`] and ONNX Runtime loads, its
//!    translator rows ([`translator_rows`]); otherwise the outcome says why there are none;
//! 4. **study**: [`Study`] with the query drives as queries and the database drives as the
//!    database, one frame per [`DemoConfig::sample_m`] metres, one vocabulary per row
//!    trained on the training world with the row's preprocessor (cached in `<cache>/vocab`).
//!
//! # Cache
//!
//! A world goes to `<cache>/<prefix>-<key>/`, where `<key>` is the 64-bit XXH3 of a text
//! holding the crate version, the world parameters (JSON), the times and the prefix; the text
//! is written beside the sequences as `key.txt` and a folder is reused only when that text is
//! identical. A world is generated into a `<folder>.partial-<pid>` sibling and renamed into
//! place when complete, so an interrupted run never leaves a folder that looks finished.
//! Vocabularies are cached by [`TrainingSet::with_cache_dir`] (keyed by the frames' paths,
//! sizes and modification times among others), so a reused world also reuses them, and
//! translated frames in `<cache>/translations` (keyed by the model, the style and the frame:
//! [`TranslationCache`](crate::preprocess::translator::TranslationCache)), so a rerun
//! translates nothing and the asymmetric row reuses the symmetric row's queries.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use twox_hash::XxHash3_64;

use super::condition_grid::SthereoCell;
use super::report::render_table;
use super::result::StudyResult;
use super::row::StudyRow;
use super::study::{ExtractorChoice, Study, TrainingSet, VocabularySource};
use crate::dataset::Dataset;
use crate::error::{Error, Result};
use crate::features::orb::OrbParams;
use crate::preprocess::TranslatorOptions;
use crate::progress::{Progress, Stage, StageCounter};
use crate::synth::{write_sthereo, Drive, TimeOfDay, World, WorldParams, MODEL_REVISION};
use crate::vocabulary::TrainParams;

/// The classical rows of the demo, in table order.
pub const DEMO_CLASSICAL_ROWS: [&str; 5] = ["minmax", "percentile:1,99", "shin", "clahe", "histeq"];

/// The sequence-name prefix of the evaluation world.
pub const EVAL_PREFIX: &str = "synth";

/// The sequence-name prefix of the training world.
pub const TRAIN_PREFIX: &str = "train";

/// Everything the demo depends on.
#[derive(Clone, Debug)]
pub struct DemoConfig {
    /// The evaluation world (queries and database).
    pub world: WorldParams,
    /// The query drives of the evaluation world.
    pub queries: Vec<Drive>,
    /// Its database drives.
    pub database: Vec<Drive>,
    /// The training world (vocabularies); a different seed from `world`.
    pub training_world: WorldParams,
    /// The training drives.
    pub training_drives: Vec<Drive>,
    /// Vocabulary clustering parameters.
    pub vocabulary: TrainParams,
    /// At most this many training frames per vocabulary (evenly spread).
    pub training_max_frames: Option<usize>,
    /// Spacing of query, database and training frames, metres.
    pub sample_m: f64,
    /// ORB features per frame.
    pub features: usize,
    /// The classical rows (preprocessor specs).
    pub classical_rows: Vec<String>,
    /// Where translator models are looked for (`*.onnx`, this folder and its subfolders);
    /// `None`: no translator rows.
    pub models_dir: Option<PathBuf>,
    /// ONNX Runtime options for translator rows; [`DemoConfig::standard`] caches translated
    /// frames in `<cache>/translations` (see [`TranslationCache`](crate::preprocess::translator::TranslationCache)).
    pub translator: TranslatorOptions,
    /// The cache folder (worlds and vocabularies).
    pub cache_dir: PathBuf,
    /// Worker threads (default: rayon's global pool).
    pub threads: Option<usize>,
}

impl DemoConfig {
    /// What `tvpr demo` runs: the STheReO cell ([`SthereoCell`]) at [`WorldParams::demo`]'s
    /// size (a 1 km route, a frame about every 2 m, 640×512): the valley of seed 1 in
    /// `sthereo-august`, 23:15 (day 0) queries against 08:30 (day 1) + 18:00 (day 2), and a
    /// 400 m town of seed 2 in the same climate at 08:30 (day 1) and 23:15 (day 0) for the
    /// vocabularies; k = 10, L = 4 vocabularies on at most 300 frames; 1000 features; models
    /// from `data/models`.
    pub fn standard(cache_dir: impl Into<PathBuf>) -> Self {
        let cache_dir: PathBuf = cache_dir.into();
        let mut training_world = WorldParams::demo(2);
        training_world.length_m = 400.0;
        Self {
            world: SthereoCell::world(&WorldParams::demo(1)),
            queries: vec![SthereoCell::query()],
            database: SthereoCell::database().to_vec(),
            training_world: SthereoCell::training_world(&training_world),
            training_drives: SthereoCell::training_drives().to_vec(),
            vocabulary: TrainParams {
                k: 10,
                depth: 4,
                ..TrainParams::default()
            },
            training_max_frames: Some(300),
            sample_m: 2.0,
            features: 1000,
            classical_rows: DEMO_CLASSICAL_ROWS.iter().map(|s| s.to_string()).collect(),
            models_dir: Some(PathBuf::from("data/models")),
            translator: TranslatorOptions {
                cache_dir: Some(cache_dir.join("translations")),
                ..TranslatorOptions::default()
            },
            cache_dir,
            threads: None,
        }
    }

    /// The original demo (`tvpr demo --world october`): the town of seed 1 on one mid-October
    /// day (`october-dry`, day 0), evening (20:00) queries against morning (09:00) +
    /// afternoon (15:00), and the 400 m town of seed 2 in the morning and the evening for the
    /// vocabularies; otherwise as [`DemoConfig::standard`].
    pub fn october(cache_dir: impl Into<PathBuf>) -> Self {
        let mut training_world = WorldParams::demo(2);
        training_world.length_m = 400.0;
        Self {
            world: WorldParams::demo(1),
            queries: vec![TimeOfDay::Evening.into()],
            database: vec![TimeOfDay::Morning.into(), TimeOfDay::Afternoon.into()],
            training_world,
            training_drives: vec![TimeOfDay::Morning.into(), TimeOfDay::Evening.into()],
            ..Self::standard(cache_dir)
        }
    }

    /// A reduced size for tests: 320×256 frames, a 300 m evaluation route and a 200 m
    /// training route, k = 8, L = 3 vocabularies, 500 features, no translator rows.
    pub fn reduced(cache_dir: impl Into<PathBuf>) -> Self {
        Self::standard(cache_dir).reduce()
    }

    /// This configuration at the reduced size of [`DemoConfig::reduced`].
    pub fn reduce(self) -> Self {
        let mut c = self;
        for (w, length) in [(&mut c.world, 300.0), (&mut c.training_world, 200.0)] {
            w.length_m = length;
            w.camera = w.camera.scaled(320, 256);
        }
        c.vocabulary = TrainParams {
            k: 8,
            depth: 3,
            ..TrainParams::default()
        };
        c.training_max_frames = Some(120);
        c.features = 500;
        c.models_dir = None;
        c
    }
}

/// Which worlds were generated and which came from the cache, and how long each step took.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct DemoTimings {
    /// Generating (or checking the cache of) the evaluation world, seconds.
    pub world_s: f64,
    /// Whether the evaluation world came from the cache.
    pub world_cached: bool,
    /// The same for the training world.
    pub training_world_s: f64,
    /// Whether the training world came from the cache.
    pub training_world_cached: bool,
    /// The study (loading, training or loading vocabularies, extraction, queries), seconds.
    pub study_s: f64,
    /// Everything, seconds.
    pub total_s: f64,
}

/// What the demo produced.
#[derive(Clone, Debug)]
pub struct DemoOutcome {
    /// The study's result.
    pub result: StudyResult,
    /// The evaluation world's folder.
    pub world_dir: PathBuf,
    /// The training world's folder.
    pub training_dir: PathBuf,
    /// The translator models that gave rows.
    pub translator_models: Vec<PathBuf>,
    /// Why there are no translator rows, when there are none.
    pub no_translator: Option<String>,
    /// Timings.
    pub timings: DemoTimings,
    /// The evaluation world's scene.
    pub scene: crate::synth::SceneKind,
    /// Its climate.
    pub climate: crate::synth::ClimateName,
}

impl DemoOutcome {
    /// The table ([`render_table`]) preceded by the split's size and followed by a line on
    /// translator rows.
    pub fn render(&self) -> String {
        let r = &self.result;
        let mut out = String::new();
        let _ = writeln!(
            out,
            "{} queries ({}) against {} database frames ({}); synthetic {} in {}, one frame per \
             {} m; recall within {} m:\n",
            r.counts.queries,
            r.settings.query,
            r.counts.database,
            r.settings.database.join(" + "),
            self.scene,
            self.climate,
            r.settings.sample_m,
            r.settings.radii_m.first().copied().unwrap_or(0.0)
        );
        out.push_str(&render_table(r));
        match &self.no_translator {
            Some(why) => {
                let _ = writeln!(out, "\nNo translator rows: {why}.");
            }
            None => {
                let models: Vec<String> = self
                    .translator_models
                    .iter()
                    .map(|m| m.display().to_string())
                    .collect();
                let _ = writeln!(out, "\nTranslator models: {}.", models.join(", "));
            }
        }
        out
    }
}

/// The demo (see the module docs).
#[derive(Clone, Debug)]
pub struct Demo {
    config: DemoConfig,
}

impl Demo {
    /// The demo with `config`; checks the world parameters.
    pub fn new(config: DemoConfig) -> Result<Self> {
        config.world.validate()?;
        config.training_world.validate()?;
        if config.world.seed == config.training_world.seed
            && config.world.length_m == config.training_world.length_m
        {
            return Err(Error::param(
                "training_world",
                "the training world must differ from the evaluation world (another seed)",
            ));
        }
        if config.training_drives.is_empty() {
            return Err(Error::param("training_drives", "no training drive given"));
        }
        if config.queries.is_empty() || config.database.is_empty() {
            return Err(Error::param(
                "queries",
                "the demo needs query and database drives",
            ));
        }
        for d in config
            .queries
            .iter()
            .chain(&config.database)
            .chain(&config.training_drives)
        {
            d.validate()?;
        }
        if config.classical_rows.is_empty() && config.models_dir.is_none() {
            return Err(Error::param("classical_rows", "no row to evaluate"));
        }
        Ok(Self { config })
    }

    /// The configuration.
    pub fn config(&self) -> &DemoConfig {
        &self.config
    }

    /// Runs the demo (see the module docs).
    pub fn run(&self, progress: &dyn Progress) -> Result<DemoOutcome> {
        let c = &self.config;
        let start = Instant::now();
        std::fs::create_dir_all(&c.cache_dir).map_err(|e| Error::io(&c.cache_dir, e))?;
        let drives: Vec<Drive> = c.database.iter().chain(&c.queries).copied().collect();
        let (world_dir, world_cached) =
            cached_world(&c.cache_dir, &c.world, &drives, EVAL_PREFIX, progress)?;
        let world_s = start.elapsed().as_secs_f64();
        let t = Instant::now();
        let (training_dir, training_world_cached) = cached_world(
            &c.cache_dir,
            &c.training_world,
            &c.training_drives,
            TRAIN_PREFIX,
            progress,
        )?;
        let training_world_s = t.elapsed().as_secs_f64();

        let mut rows = c
            .classical_rows
            .iter()
            .map(|s| s.parse::<StudyRow>())
            .collect::<Result<Vec<_>>>()?;
        let (models, no_translator) = match &c.models_dir {
            None => (Vec::new(), Some("no models folder configured".to_string())),
            Some(dir) => available_models(dir, &c.translator),
        };
        for m in &models {
            rows.extend(translator_rows(m)?);
        }

        let t = Instant::now();
        let data = Dataset::open(&world_dir)?;
        let training_data = Dataset::open(&training_dir)?;
        let training_names: Vec<String> = c
            .training_drives
            .iter()
            .map(|d| format!("{TRAIN_PREFIX}_{}", d.name()))
            .collect();
        let training = TrainingSet::from_dataset(&training_data, &training_names)?
            .with_params(c.vocabulary.clone())
            .with_sample_m(c.sample_m)
            .with_max_frames(c.training_max_frames)
            .with_cache_dir(c.cache_dir.join("vocab"));
        let mut builder = Study::builder()
            .dataset(&data)
            .queries(
                c.queries
                    .iter()
                    .map(|d| format!("{EVAL_PREFIX}_{}", d.name())),
            )
            .database(
                c.database
                    .iter()
                    .map(|d| format!("{EVAL_PREFIX}_{}", d.name())),
            )
            .rows(rows)
            .vocabulary(VocabularySource::Train(training))
            .extractor(ExtractorChoice::native(
                OrbParams::orbslam_defaults().with_n_features(c.features),
            )?)
            .sample_m(c.sample_m)
            .translator_options(c.translator.clone());
        if let Some(n) = c.threads {
            builder = builder.threads(n);
        }
        let result = builder.build()?.run(progress)?;
        let study_s = t.elapsed().as_secs_f64();
        Ok(DemoOutcome {
            scene: c.world.scene,
            climate: c.world.climate.name,
            result,
            world_dir,
            training_dir,
            translator_models: models,
            no_translator,
            timings: DemoTimings {
                world_s,
                world_cached,
                training_world_s,
                training_world_cached,
                study_s,
                total_s: start.elapsed().as_secs_f64(),
            },
        })
    }
}

/// The text a world's cache folder is keyed by (see the module docs): the crate version, the
/// world model's revision ([`MODEL_REVISION`]), the prefix, the drives and the parameters.
pub fn world_key_text<D: Into<Drive> + Copy>(
    params: &WorldParams,
    drives: &[D],
    prefix: &str,
) -> String {
    let params = serde_json::to_string(params).unwrap_or_default();
    let drives: Vec<String> = drives
        .iter()
        .map(|&d| serde_json::to_string(&d.into()).unwrap_or_default())
        .collect();
    format!(
        "thermal-vpr {} (world model {MODEL_REVISION})\nprefix {prefix}\ndrives {}\nparams {params}\n",
        env!("CARGO_PKG_VERSION"),
        drives.join(",")
    )
}

/// The folder `<cache>/<prefix>-<key>` of a world (see the module docs).
pub fn world_dir<D: Into<Drive> + Copy>(
    cache: &Path,
    params: &WorldParams,
    drives: &[D],
    prefix: &str,
) -> PathBuf {
    let key = XxHash3_64::oneshot(world_key_text(params, drives, prefix).as_bytes());
    cache.join(format!("{prefix}-{key:016x}"))
}

/// The folder of the world `params` on `drives` (sequences `<prefix>_<drive name>`) in
/// `cache`, generated unless a complete one with the same key text is there (see the module
/// docs); the flag says whether it was reused.
pub fn cached_world<D: Into<Drive> + Copy>(
    cache: &Path,
    params: &WorldParams,
    drives: &[D],
    prefix: &str,
    progress: &dyn Progress,
) -> Result<(PathBuf, bool)> {
    let times = drives;
    let dir = world_dir(cache, params, times, prefix);
    let text = world_key_text(params, times, prefix);
    let key_file = dir.join("key.txt");
    if dir.is_dir() {
        match std::fs::read_to_string(&key_file) {
            Ok(existing) if existing == text => return Ok((dir, true)),
            _ => {
                // Same hash, different text (or no key): not ours to reuse; regenerate.
                std::fs::remove_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
            }
        }
    }
    let partial = dir.with_extension(format!("partial-{}", std::process::id()));
    if partial.exists() {
        std::fs::remove_dir_all(&partial).map_err(|e| Error::io(&partial, e))?;
    }
    std::fs::create_dir_all(&partial).map_err(|e| Error::io(&partial, e))?;
    let generated = (|| {
        let scene = StageCounter::start(progress, Some(prefix), Stage::WorldScene, 1);
        let world = World::generate(params)?;
        scene.add(1);
        write_sthereo(&world, &partial, times, prefix, progress)?;
        crate::atomic::write_bytes_atomic(&partial.join("key.txt"), text.as_bytes())
    })();
    if let Err(e) = generated {
        let _ = std::fs::remove_dir_all(&partial);
        return Err(e);
    }
    match std::fs::rename(&partial, &dir) {
        Ok(()) => Ok((dir, false)),
        // Another process finished the same world first: use theirs.
        Err(_) if key_file.is_file() => {
            let _ = std::fs::remove_dir_all(&partial);
            Ok((dir, false))
        }
        Err(e) => Err(Error::io(&dir, e)),
    }
}

/// The translator rows of one model: the model as given (`translator:PATH`, its default role
/// assignment) for a CycleGAN or ToDayGAN baseline (file name containing `cyclegan` or
/// `todaygan`), otherwise both `translator:PATH:symmetric` and `translator:PATH:asymmetric`
/// (the paper's two "Ours" rows).
pub fn translator_rows(model: &Path) -> Result<Vec<StudyRow>> {
    let name = model
        .file_name()
        .map(|n| n.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    let path = model.display().to_string();
    if name.contains("cyclegan") || name.contains("todaygan") {
        Ok(vec![StudyRow::new(&format!("translator:{path}"))?])
    } else {
        ["symmetric", "asymmetric"]
            .iter()
            .map(|mode| StudyRow::new(&format!("translator:{path}:{mode}")))
            .collect()
    }
}

/// The image-to-image `*.onnx` files in `dir` and its subfolders (one level), sorted; empty
/// when the folder is missing. Style encoders that the training side exports beside a
/// translator (`style_encoder*.onnx`: a frame in, a style code out) are not translators and
/// are left out.
pub fn find_models(dir: &Path) -> Vec<PathBuf> {
    let mut found = Vec::new();
    let list = |d: &Path| -> Vec<PathBuf> {
        std::fs::read_dir(d)
            .map(|it| it.filter_map(|e| e.ok().map(|e| e.path())).collect())
            .unwrap_or_default()
    };
    let is_model = |p: &Path| {
        p.is_file()
            && p.extension().is_some_and(|e| e == "onnx")
            && !p
                .file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with("style_encoder"))
    };
    for entry in list(dir) {
        if is_model(&entry) {
            found.push(entry);
        } else if entry.is_dir() {
            found.extend(list(&entry).into_iter().filter(|p| is_model(p)));
        }
    }
    found.sort();
    found
}

/// The models of `dir` that can give rows, or why none can.
fn available_models(dir: &Path, options: &TranslatorOptions) -> (Vec<PathBuf>, Option<String>) {
    let models = find_models(dir);
    if models.is_empty() {
        return (
            models,
            Some(format!("no translator model (*.onnx) in {}", dir.display())),
        );
    }
    #[cfg(feature = "onnx")]
    {
        match crate::preprocess::translator::OnnxRuntime::get(options.onnxruntime.as_deref()) {
            Ok(_) => (models, None),
            Err(e) => (
                Vec::new(),
                Some(format!(
                    "{} model(s) in {} but ONNX Runtime did not load ({e})",
                    models.len(),
                    dir.display()
                )),
            ),
        }
    }
    #[cfg(not(feature = "onnx"))]
    {
        let _ = options;
        (
            Vec::new(),
            Some(format!(
                "{} model(s) in {} but this build has no `onnx` feature",
                models.len(),
                dir.display()
            )),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn world_folders_are_keyed_by_parameters_times_and_prefix() {
        let cache = Path::new("/c");
        let p = WorldParams::demo(1);
        let times = TimeOfDay::standard();
        let a = world_dir(cache, &p, &times, "synth");
        assert_eq!(a, world_dir(cache, &p, &times, "synth"));
        assert_ne!(a, world_dir(cache, &WorldParams::demo(2), &times, "synth"));
        assert_ne!(a, world_dir(cache, &p, &times[..2], "synth"));
        assert_ne!(a, world_dir(cache, &p, &times, "train"));
        assert!(world_key_text(&p, &times, "synth").contains(env!("CARGO_PKG_VERSION")));
    }

    #[test]
    fn translator_rows_by_model_name() {
        let rows = translator_rows(Path::new("m/translator.onnx")).unwrap();
        let labels: Vec<&str> = rows.iter().map(|r| r.label.as_str()).collect();
        assert_eq!(labels, ["translator-symmetric", "translator-asymmetric"]);
        let rows = translator_rows(Path::new("m/cyclegan.onnx")).unwrap();
        assert_eq!(rows.len(), 1);
        assert_eq!(rows[0].label, "cyclegan");
    }

    #[test]
    fn models_are_found_one_level_down() {
        let dir = tempfile::tempdir().unwrap();
        assert!(find_models(&dir.path().join("missing")).is_empty());
        std::fs::create_dir_all(dir.path().join("translator")).unwrap();
        std::fs::write(dir.path().join("translator/translator.onnx"), b"x").unwrap();
        std::fs::write(dir.path().join("cyclegan.onnx"), b"x").unwrap();
        std::fs::write(dir.path().join("translator/style_encoder_day.onnx"), b"x").unwrap();
        std::fs::write(dir.path().join("notes.txt"), b"x").unwrap();
        let found = find_models(dir.path());
        assert_eq!(
            found,
            vec![
                dir.path().join("cyclegan.onnx"),
                dir.path().join("translator/translator.onnx")
            ]
        );
        let (models, why) = available_models(&dir.path().join("missing"), &Default::default());
        assert!(models.is_empty());
        assert!(why.unwrap().contains("no translator model"));
    }
}
