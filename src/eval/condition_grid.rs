//! The condition study: place recognition across days, hours, skies and climates on the
//! synthetic town, over a grid of conditions fixed in advance (issue 14 §8), and the STheReO
//! cell.
//!
//! # The grid (fixed before it was first run)
//! - Scene: the town; the test world has seed 1 and the training world seed 2 (both at the
//!   demo's size: a 1 km route with a frame about every 2 m, and a 400 m training route).
//! - Database: 08:30 on day 1 and 15:00 on day 2 of the cell's climate, clear, surfaces as
//!   the energy balance leaves them (dew where it forms).
//! - Queries on day 3: 05:00, 12:00, 18:00, 20:00, 23:00 and 02:00, each under a clear and an
//!   overcast sky, in `october-dry` and in `sthereo-august` (24 cells); plus three cells at
//!   23:00 in `sthereo-august`: fog, wet after a shower that ended at 21:00, and dew as
//!   derived. The last is the clear 23:00 cell itself (dew is always derived), so it is the
//!   same drive and the same numbers; the report says so rather than counting it twice.
//! - Rows: `minmax`, `percentile:1,99`, `shin`, `clahe`, each with its own vocabulary trained
//!   on the training world of the same climate (its 08:30 drive on day 1 and its 23:00 drive
//!   on day 3, clear: a morning and a night, as the demo trains on a morning and an evening),
//!   k = 10, L = 4, at most 300 frames, 1000 ORB features, one frame per 2 m.
//! - Measures per cell: top-1/5/10 recall within 25 m and the PR AUC over top-1 scores.
//!
//! Per climate, one [`Study`] queries every query drive against the same database
//! ([`StudyBuilder::queries`](super::StudyBuilder::queries)), and
//! [`StudyResult::for_query_sequence`] splits the measures by cell.
//!
//! # The STheReO cell
//! The conditions of STheReO's Valley split (`sthereo-conditions.md` §1): the valley scene
//! in `sthereo-august`, database at 08:30 (day 1) and 18:00 (day 2), queries at 23:15 (day 0),
//! clear, surfaces as the energy balance leaves them; reported beside afternoon → morning on
//! the same world (the 18:00 drive as queries against the 08:30 one). The vocabularies are
//! trained as the paper trains on KAIST: on a town of seed 2 in the same climate, driven at
//! 08:30 (day 1) and 23:15 (day 0). [`SthereoCell`] holds it; the demo runs it.

use std::fmt::Write as _;
use std::path::PathBuf;

use super::demo::cached_world;
use super::result::StudyResult;
use super::row::StudyRow;
use super::study::{ExtractorChoice, Study, TrainingSet, VocabularySource};
use crate::dataset::Dataset;
use crate::error::{Error, Result};
use crate::features::orb::OrbParams;
use crate::progress::Progress;
use crate::synth::{
    Climate, ClimateName, Drive, SceneKind, SkyState, SurfaceState, TimeOfDay, WorldParams,
};
use crate::vocabulary::TrainParams;

/// The grid's rows.
pub const GRID_ROWS: [&str; 4] = ["minmax", "percentile:1,99", "shin", "clahe"];

/// The query hours, in report order.
pub const GRID_HOURS: [f64; 6] = [5.0, 12.0, 18.0, 20.0, 23.0, 2.0];

/// The query day.
pub const QUERY_DAY: i32 = 3;

/// The hour the shower of the wet cell ended.
pub const RAIN_END_HOUR: f64 = 21.0;

/// The sequence prefixes of the test and training worlds.
pub const PREFIXES: (&str, &str) = ("grid", "gridtrain");

/// The condition of a cell.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Condition {
    /// Clear sky, natural surfaces.
    Clear,
    /// Overcast (base 500 m), natural surfaces.
    Overcast,
    /// Night fog (visibility 200 m).
    Fog,
    /// Wet after a shower that ended at 21:00.
    WetAfterRain,
    /// Dew as derived: the clear cell itself.
    Dew,
}

impl Condition {
    /// The name in reports.
    pub fn name(self) -> &'static str {
        match self {
            Condition::Clear => "clear",
            Condition::Overcast => "overcast",
            Condition::Fog => "fog",
            Condition::WetAfterRain => "wet after rain",
            Condition::Dew => "dew as derived",
        }
    }
}

/// One query cell.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Cell {
    /// The climate.
    pub climate: ClimateName,
    /// The query hour.
    pub hour: f64,
    /// The condition.
    pub condition: Condition,
}

impl Cell {
    /// The query drive of the cell.
    pub fn drive(&self) -> Drive {
        let d = Drive::new(QUERY_DAY, TimeOfDay::Custom(self.hour));
        match self.condition {
            Condition::Clear | Condition::Dew => d,
            Condition::Overcast => d.with_sky(SkyState::Overcast {
                base_m: crate::synth::conditions::DEFAULTS.0,
            }),
            Condition::Fog => d.with_sky(SkyState::Fog {
                visibility_m: crate::synth::conditions::DEFAULTS.1,
            }),
            Condition::WetAfterRain => d.with_surface(SurfaceState::WetAfterRain {
                end_hour: RAIN_END_HOUR,
            }),
        }
    }

    /// `HH:MM`.
    pub fn time(&self) -> String {
        let m = (self.hour * 60.0).round() as i64;
        format!("{:02}:{:02}", m / 60, m % 60)
    }
}

/// Every cell of the grid, in report order: per climate, per hour, clear then overcast; then
/// the three extra 23:00 cells of `sthereo-august`.
pub fn grid_cells() -> Vec<Cell> {
    let mut v = Vec::new();
    for climate in ClimateName::ALL {
        for hour in GRID_HOURS {
            for condition in [Condition::Clear, Condition::Overcast] {
                v.push(Cell {
                    climate,
                    hour,
                    condition,
                });
            }
        }
    }
    for condition in [Condition::Fog, Condition::WetAfterRain, Condition::Dew] {
        v.push(Cell {
            climate: ClimateName::SthereoAugust,
            hour: 23.0,
            condition,
        });
    }
    v
}

/// The grid's database drives.
pub fn database_drives() -> [Drive; 2] {
    [
        Drive::new(1, TimeOfDay::Custom(8.5)),
        Drive::new(2, TimeOfDay::Custom(15.0)),
    ]
}

/// The grid's training drives.
pub fn training_drives() -> [Drive; 2] {
    [
        Drive::new(1, TimeOfDay::Custom(8.5)),
        Drive::new(QUERY_DAY, TimeOfDay::Custom(23.0)),
    ]
}

/// What the grid and the STheReO cell share: worlds, vocabularies, features, the cache.
#[derive(Clone, Debug)]
pub struct GridConfig {
    /// The test world (its climate is set per climate).
    pub test_world: WorldParams,
    /// The training world (likewise).
    pub training_world: WorldParams,
    /// The rows.
    pub rows: Vec<String>,
    /// Vocabulary clustering parameters.
    pub vocabulary: TrainParams,
    /// At most this many training frames per vocabulary.
    pub training_max_frames: Option<usize>,
    /// Frame spacing, m.
    pub sample_m: f64,
    /// ORB features per frame.
    pub features: usize,
    /// The cache folder (worlds and vocabularies).
    pub cache_dir: PathBuf,
    /// Decoded frames are kept in memory up to this many bytes.
    pub memory_budget: u64,
}

impl GridConfig {
    /// The grid as fixed (see the module docs).
    pub fn standard(cache_dir: impl Into<PathBuf>) -> Self {
        let mut training_world = WorldParams::demo(2);
        training_world.length_m = 400.0;
        Self {
            test_world: WorldParams::demo(1),
            training_world,
            rows: GRID_ROWS.iter().map(|s| s.to_string()).collect(),
            vocabulary: TrainParams {
                k: 10,
                depth: 4,
                ..TrainParams::default()
            },
            training_max_frames: Some(300),
            sample_m: 2.0,
            features: 1000,
            cache_dir: cache_dir.into(),
            memory_budget: 8 << 30,
        }
    }

    /// A reduced size for tests (160×128 frames, 300 m and 200 m routes, small vocabularies).
    pub fn reduced(cache_dir: impl Into<PathBuf>) -> Self {
        let mut c = Self::standard(cache_dir);
        for (w, length) in [(&mut c.test_world, 300.0), (&mut c.training_world, 200.0)] {
            w.length_m = length;
            w.camera = w.camera.scaled(160, 128);
        }
        c.vocabulary = TrainParams {
            k: 6,
            depth: 3,
            ..TrainParams::default()
        };
        c.training_max_frames = Some(60);
        c.features = 300;
        c.memory_budget = 1 << 30;
        c
    }

    fn rows(&self) -> Result<Vec<StudyRow>> {
        self.rows.iter().map(|s| s.parse::<StudyRow>()).collect()
    }

    /// Runs one study of `query` drives against `database` drives of `test` (prefix
    /// `prefix`), with vocabularies trained on `training` driven on `training_drives`.
    #[allow(clippy::too_many_arguments)]
    pub fn study(
        &self,
        test: &WorldParams,
        prefix: &str,
        all_drives: &[Drive],
        queries: &[Drive],
        database: &[Drive],
        training: &WorldParams,
        training_drives: &[Drive],
        progress: &dyn Progress,
    ) -> Result<StudyResult> {
        let (dir, _) = cached_world(&self.cache_dir, test, all_drives, prefix, progress)?;
        let train_prefix = format!("{prefix}train");
        let (tdir, _) = cached_world(
            &self.cache_dir,
            training,
            training_drives,
            &train_prefix,
            progress,
        )?;
        let data = Dataset::open(&dir)?;
        let tdata = Dataset::open(&tdir)?;
        let name = |p: &str, d: &Drive| format!("{p}_{}", d.name());
        let tnames: Vec<String> = training_drives
            .iter()
            .map(|d| name(&train_prefix, d))
            .collect();
        let training_set = TrainingSet::from_dataset(&tdata, &tnames)?
            .with_params(self.vocabulary.clone())
            .with_sample_m(self.sample_m)
            .with_max_frames(self.training_max_frames)
            .with_cache_dir(self.cache_dir.join("vocab"));
        Study::builder()
            .dataset(&data)
            .queries(queries.iter().map(|d| name(prefix, d)))
            .database(database.iter().map(|d| name(prefix, d)))
            .rows(self.rows()?)
            .vocabulary(VocabularySource::Train(training_set))
            .extractor(ExtractorChoice::native(
                OrbParams::orbslam_defaults().with_n_features(self.features),
            )?)
            .sample_m(self.sample_m)
            .memory_budget(self.memory_budget)
            .pictures(false)
            .build()?
            .run(progress)
    }
}

/// The STheReO cell (see the module docs).
#[derive(Clone, Copy, Debug)]
pub struct SthereoCell;

impl SthereoCell {
    /// The test world: `base` (its seed and size) as the valley in `sthereo-august`.
    pub fn world(base: &WorldParams) -> WorldParams {
        WorldParams {
            scene: SceneKind::Valley,
            climate: Climate::named(ClimateName::SthereoAugust),
            ..base.clone()
        }
    }

    /// The training world: `base` (a town of another seed) in `sthereo-august`.
    pub fn training_world(base: &WorldParams) -> WorldParams {
        WorldParams {
            scene: SceneKind::Town,
            climate: Climate::named(ClimateName::SthereoAugust),
            ..base.clone()
        }
    }

    /// The database: 08:30 on day 1 and 18:00 on day 2.
    pub fn database() -> [Drive; 2] {
        [
            Drive::new(1, TimeOfDay::Custom(8.5)),
            Drive::new(2, TimeOfDay::Custom(18.0)),
        ]
    }

    /// The queries: 23:15 on day 0.
    pub fn query() -> Drive {
        Drive::new(0, TimeOfDay::Custom(23.25))
    }

    /// The training drives of the vocabularies: 08:30 on day 1 and 23:15 on day 0 (as the
    /// paper trains on KAIST's morning and night).
    pub fn training_drives() -> [Drive; 2] {
        [
            Drive::new(1, TimeOfDay::Custom(8.5)),
            Drive::new(0, TimeOfDay::Custom(23.25)),
        ]
    }

    /// Every drive of the test world, database first.
    pub fn drives() -> [Drive; 3] {
        let [a, b] = Self::database();
        [a, b, Self::query()]
    }
}

/// The STheReO cell's result: the night queries against the morning and late afternoon, and
/// the late afternoon against the morning on the same world.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SthereoCellResult {
    /// 23:15 (day 0) against 08:30 (day 1) + 18:00 (day 2).
    pub night: Vec<CellMeasure>,
    /// Its query and database frames.
    pub night_counts: (usize, usize),
    /// 18:00 (day 2) against 08:30 (day 1).
    pub afternoon_to_morning: Vec<CellMeasure>,
    /// Its query and database frames.
    pub afternoon_counts: (usize, usize),
    /// The crate version and world model revision it ran with.
    pub version: String,
}

/// The sequence prefix of the STheReO cell's valley.
pub const STHEREO_PREFIX: &str = "sthereo";

/// Runs the STheReO cell with `config`'s sizes, rows and vocabularies.
pub fn run_sthereo_cell(config: &GridConfig, progress: &dyn Progress) -> Result<SthereoCellResult> {
    let test = SthereoCell::world(&config.test_world);
    let training = SthereoCell::training_world(&config.training_world);
    let all = SthereoCell::drives();
    let run = |queries: &[Drive], database: &[Drive]| {
        config.study(
            &test,
            STHEREO_PREFIX,
            &all,
            queries,
            database,
            &training,
            &SthereoCell::training_drives(),
            progress,
        )
    };
    let night = run(&[SthereoCell::query()], &SthereoCell::database())?;
    let day = run(&[SthereoCell::database()[1]], &[SthereoCell::database()[0]])?;
    Ok(SthereoCellResult {
        night: measures(&night),
        night_counts: (night.counts.queries, night.counts.database),
        afternoon_to_morning: measures(&day),
        afternoon_counts: (day.counts.queries, day.counts.database),
        version: format!(
            "thermal-vpr {} (world model {})",
            env!("CARGO_PKG_VERSION"),
            crate::synth::MODEL_REVISION
        ),
    })
}

/// The STheReO cell as a Markdown table.
pub fn render_sthereo_markdown(r: &SthereoCellResult) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "The STheReO cell: the valley (seed 1) in sthereo-august; vocabularies on a town (seed 2) \
         at 08:30 d1 and 23:15 d0. Recall within 25 m; {}.\n",
        r.version
    );
    let _ = writeln!(
        s,
        "| row | night 23:15 d0 → 08:30 d1 + 18:00 d2: top-1 / 5 / 10 | AUC | afternoon 18:00 d2 → morning 08:30 d1: top-1 / 5 / 10 | AUC |"
    );
    let _ = writeln!(s, "|---|---:|---:|---:|---:|");
    for (n, d) in r.night.iter().zip(&r.afternoon_to_morning) {
        let _ = writeln!(
            s,
            "| {} | {:.3} / {:.3} / {:.3} | {:.3} | {:.3} / {:.3} / {:.3} | {:.3} |",
            n.row, n.top1, n.top5, n.top10, n.pr_auc, d.top1, d.top5, d.top10, d.pr_auc
        );
    }
    let _ = writeln!(
        s,
        "\n{} night queries against {} database frames; {} afternoon queries against {} morning frames.",
        r.night_counts.0, r.night_counts.1, r.afternoon_counts.0, r.afternoon_counts.1
    );
    s
}

/// A row's measures in one cell, within 25 m (the study's main radius).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct CellMeasure {
    /// The row's label.
    pub row: String,
    /// Recall@1, @5, @10.
    pub top1: f64,
    /// Recall@5.
    pub top5: f64,
    /// Recall@10.
    pub top10: f64,
    /// Area under the precision–recall curve over top-1 scores.
    pub pr_auc: f64,
    /// Mean ORB features per query frame (of every query of the climate's study).
    pub mean_query_features: f64,
}

/// One cell's result.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct CellResult {
    /// The cell.
    pub cell: Cell,
    /// `HH:MM`.
    pub time: String,
    /// The query sequence.
    pub sequence: String,
    /// Query frames.
    pub queries: usize,
    /// Database frames.
    pub database: usize,
    /// The cell whose drive this one is (the dew cell is the clear 23:00 cell).
    pub same_drive_as: Option<String>,
    /// Per row.
    pub measures: Vec<CellMeasure>,
}

/// The grid's result.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct GridResult {
    /// Every cell, in [`grid_cells`] order.
    pub cells: Vec<CellResult>,
    /// The rows, in order.
    pub rows: Vec<String>,
    /// The database drives and the training drives.
    pub database: Vec<Drive>,
    /// The training drives.
    pub training: Vec<Drive>,
    /// The test and training worlds' seeds.
    pub seeds: (u64, u64),
    /// The crate version and world model revision it ran with.
    pub version: String,
}

fn measures(result: &StudyResult) -> Vec<CellMeasure> {
    result
        .rows
        .iter()
        .map(|r| {
            let main = &r.radii[0];
            let at = |n: usize| main.recall.at(n).unwrap_or(f64::NAN);
            CellMeasure {
                row: r.label.clone(),
                top1: at(1),
                top5: at(5),
                top10: at(10),
                pr_auc: main.pr.auc,
                mean_query_features: r.features.mean_query,
            }
        })
        .collect()
}

/// Runs the grid (see the module docs): one world pair and one study per climate.
pub fn run_grid(config: &GridConfig, progress: &dyn Progress) -> Result<GridResult> {
    let cells = grid_cells();
    let mut out: Vec<Option<CellResult>> = vec![None; cells.len()];
    for climate in ClimateName::ALL {
        let mut test = config.test_world.clone();
        test.climate = Climate::named(climate);
        let mut training = config.training_world.clone();
        training.climate = Climate::named(climate);
        let mut queries: Vec<Drive> = Vec::new();
        for c in cells.iter().filter(|c| c.climate == climate) {
            let d = c.drive();
            if !queries.contains(&d) {
                queries.push(d);
            }
        }
        let database = database_drives();
        let mut all: Vec<Drive> = database.to_vec();
        all.extend(&queries);
        let result = config.study(
            &test,
            &format!("{}{}", PREFIXES.0, climate_tag(climate)),
            &all,
            &queries,
            &database,
            &training,
            &training_drives(),
            progress,
        )?;
        let folders = result.query_sequences();
        for (i, c) in cells.iter().enumerate() {
            if c.climate != climate {
                continue;
            }
            let k = queries
                .iter()
                .position(|d| *d == c.drive())
                .ok_or_else(|| Error::param("grid", "a cell without its drive"))?;
            let folder = folders
                .get(k)
                .ok_or_else(|| Error::param("grid", "a query drive without frames"))?;
            let part = result
                .for_query_sequence(folder)
                .ok_or_else(|| Error::param("grid", format!("no queries of {folder}")))?;
            let same_drive_as =
                (c.condition == Condition::Dew).then(|| format!("{} {} clear", climate, c.time()));
            out[i] = Some(CellResult {
                cell: *c,
                time: c.time(),
                sequence: folder.clone(),
                queries: part.counts.queries,
                database: part.counts.database,
                same_drive_as,
                measures: measures(&part),
            });
        }
    }
    Ok(GridResult {
        cells: out.into_iter().flatten().collect(),
        rows: config.rows.clone(),
        database: database_drives().to_vec(),
        training: training_drives().to_vec(),
        seeds: (config.test_world.seed, config.training_world.seed),
        version: format!(
            "thermal-vpr {} (world model {})",
            env!("CARGO_PKG_VERSION"),
            crate::synth::MODEL_REVISION
        ),
    })
}

fn climate_tag(c: ClimateName) -> &'static str {
    match c {
        ClimateName::OctoberDry => "oct",
        ClimateName::SthereoAugust => "aug",
    }
}

/// The grid as a Markdown table: one line per cell, the rows' top-1/5/10 and PR AUC.
pub fn render_grid_markdown(g: &GridResult) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Database: town seed {}, 08:30 (day 1) + 15:00 (day 2), clear; queries on day {QUERY_DAY}. \
         Recall within 25 m and PR AUC over top-1 scores; {}.\n",
        g.seeds.0, g.version
    );
    let mut header = "| climate | time | condition | queries |".to_string();
    let mut rule = "|---|---|---|---:|".to_string();
    for r in &g.rows {
        let _ = write!(header, " {r} top-1 / 5 / 10 | {r} AUC |");
        rule.push_str("---:|---:|");
    }
    let _ = writeln!(s, "{header}\n{rule}");
    for c in &g.cells {
        let cond = match &c.same_drive_as {
            Some(other) => format!("{} (= {other})", c.cell.condition.name()),
            None => c.cell.condition.name().to_string(),
        };
        let _ = write!(
            s,
            "| {} | {} | {cond} | {} |",
            c.cell.climate, c.time, c.queries
        );
        for m in &c.measures {
            let _ = write!(
                s,
                " {:.3} / {:.3} / {:.3} | {:.3} |",
                m.top1, m.top5, m.top10, m.pr_auc
            );
        }
        s.push('\n');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_is_the_one_fixed_in_advance() {
        let cells = grid_cells();
        assert_eq!(cells.len(), 27);
        let base: Vec<&Cell> = cells
            .iter()
            .filter(|c| matches!(c.condition, Condition::Clear | Condition::Overcast))
            .collect();
        assert_eq!(base.len(), 24);
        for climate in ClimateName::ALL {
            for h in GRID_HOURS {
                for cond in [Condition::Clear, Condition::Overcast] {
                    assert_eq!(
                        base.iter()
                            .filter(|c| c.climate == climate && c.hour == h && c.condition == cond)
                            .count(),
                        1
                    );
                }
            }
        }
        let extra: Vec<&Cell> = cells[24..].iter().collect();
        assert!(extra
            .iter()
            .all(|c| c.climate == ClimateName::SthereoAugust && c.hour == 23.0));
        // The dew cell is the clear 23:00 cell's drive.
        let clear23 = Cell {
            climate: ClimateName::SthereoAugust,
            hour: 23.0,
            condition: Condition::Clear,
        };
        assert_eq!(extra[2].drive(), clear23.drive());
        assert_eq!(extra[1].drive().name(), "t2300_d3_wet2100");
        assert_eq!(extra[0].drive().name(), "t2300_d3_fog");
        assert_eq!(database_drives()[0].name(), "t0830_d1");
        assert_eq!(cells[1].drive().name(), "t0500_d3_overcast");
        for c in &cells {
            c.drive().validate().unwrap();
        }
        assert_eq!(GridConfig::standard("/c").rows().unwrap().len(), 4);
    }
}
