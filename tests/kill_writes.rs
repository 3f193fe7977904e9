//! Writes that survive a kill: `tvpr build-vocab`, `tvpr index` and a database save run in a
//! child process that is killed with SIGKILL at random moments (60 times in all). After every
//! kill: the file that was there is intact and loads (it holds the old bytes or the complete
//! new ones, never a mix), the database's manifest agrees with its entries, and no temporary
//! file is left behind; after the last, a new run succeeds.
//!
//! Ignored by default (about half a minute of child processes); CI runs it with
//! `--include-ignored`.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use thermal_vpr::bow::{BowVector, Normalisation};
use thermal_vpr::database::Database;
use thermal_vpr::scoring::ScoringType;
use thermal_vpr::{DirectIndex, Vocabulary};

#[path = "common/cli.rs"]
mod cli;

use cli::{s, textured_frame as frame};

/// Kills per command.
const TRIALS: usize = 20;

/// The environment variable that makes [`child_saves_a_database`] save forever into the path
/// it names (the parent kills it).
const CHILD_ENV: &str = "TVPR_KILL_TEST_SAVE_LOOP";

/// A fixed-seed xorshift: the kill moments are reproducible in intent (the process timing
/// is not).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The names in `dir`, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    v.sort();
    v
}

/// Runs `command` to completion, which must succeed; returns how long it took.
fn run_ok(command: &mut Command) -> Duration {
    let t = Instant::now();
    let out = command.output().unwrap();
    assert!(
        out.status.success(),
        "{command:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    t.elapsed()
}

/// Starts `command` and kills it with SIGKILL after `after` (or lets it finish first).
fn kill_after(command: &mut Command, after: Duration) {
    let mut child: Child = command
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(after);
    // SIGKILL on Unix; an error means it had already exited.
    let _ = child.kill();
    child.wait().unwrap();
}

/// `TRIALS` kills of `command` (writing `out`), each at a uniform moment within 1.3× a full
/// run, with `out` holding `old` before each; `check` is called after each kill with the
/// bytes found.
fn kill_trials(
    rng: &mut Rng,
    make: impl Fn() -> Command,
    out: &Path,
    old: &[u8],
    full_run: Duration,
    check: impl Fn(&[u8]),
) {
    let dir = out.parent().unwrap();
    std::fs::write(out, old).unwrap();
    let before = names(dir);
    for trial in 0..TRIALS {
        std::fs::write(out, old).unwrap();
        let after = full_run.mul_f64(1.3 * rng.unit());
        kill_after(&mut make(), after);
        let found = std::fs::read(out).unwrap();
        check(&found);
        assert_eq!(
            names(dir),
            before,
            "trial {trial} (killed after {after:?}): a temporary file was left behind"
        );
    }
}

#[test]
#[ignore = "about half a minute of child processes; CI runs it"]
fn build_vocab_and_index_survive_sigkill() {
    let dir = tempfile::tempdir().unwrap();
    let frames = dir.path().join("frames");
    std::fs::create_dir(&frames).unwrap();
    for i in 0..12 {
        frame(i)
            .save_png16(frames.join(format!("{i:02}.png")))
            .unwrap();
    }
    let work = dir.path().join("work");
    std::fs::create_dir(&work).unwrap();
    let tvpr = env!("CARGO_BIN_EXE_tvpr");
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);

    // build-vocab: the old vocabulary is seed 1's, a complete run writes seed 2's.
    let vocab = work.join("v.tvv");
    let build = |seed: &str, out: &Path| {
        let mut c = Command::new(tvpr);
        c.args(["build-vocab", "--images", s(&frames), "-k", "6", "-L", "3"])
            .args(["--seed", seed, "--out", s(out)]);
        c
    };
    let reference = dir.path().join("reference");
    std::fs::create_dir(&reference).unwrap();
    run_ok(&mut build("1", &reference.join("old.tvv")));
    let full = run_ok(&mut build("2", &reference.join("new.tvv")));
    let old = std::fs::read(reference.join("old.tvv")).unwrap();
    let new = std::fs::read(reference.join("new.tvv")).unwrap();
    assert_ne!(old, new);
    kill_trials(
        &mut rng,
        || build("2", &vocab),
        &vocab,
        &old,
        full,
        |found| {
            assert!(found == old || found == new, "a torn vocabulary");
            let copy = reference.join("check.tvv");
            std::fs::write(&copy, found).unwrap();
            Vocabulary::load_any(&copy).unwrap();
        },
    );
    run_ok(&mut build("2", &vocab));
    assert_eq!(std::fs::read(&vocab).unwrap(), new);

    // index: the old database holds frames 0..6, a complete run all 12 (with labels).
    let db = work.join("db.tvdb");
    let index = |images: &[PathBuf], out: &Path| {
        let mut c = Command::new(tvpr);
        c.args(["index", "--vocab", s(&vocab), "--out", s(out), "--images"])
            .args(images.iter().map(|p| s(p)));
        c
    };
    let all: Vec<PathBuf> = (0..12)
        .map(|i| frames.join(format!("{i:02}.png")))
        .collect();
    run_ok(&mut index(&all[..6], &reference.join("old.tvdb")));
    let full = run_ok(&mut index(&all, &reference.join("new.tvdb")));
    let old = std::fs::read(reference.join("old.tvdb")).unwrap();
    let new = std::fs::read(reference.join("new.tvdb")).unwrap();
    kill_trials(
        &mut rng,
        || index(&all, &db),
        &db,
        &old,
        full,
        |found| {
            assert!(found == old || found == new, "a torn database");
            let loaded = Database::from_bytes(found, None).unwrap();
            // The manifest is inside the file: every entry has its image's label.
            assert_eq!(loaded.manifest().labels().count(), loaded.len());
        },
    );
    run_ok(&mut index(&all, &db));
    assert_eq!(std::fs::read(&db).unwrap(), new);
}

/// A database of `entries` labelled entries of 120 words each, another set per `seed`.
fn database(entries: u32, seed: u64) -> Database {
    let mut rng = Rng(seed | 1);
    let mut db = Database::new(ScoringType::L1, 50_000, DirectIndex::None).unwrap();
    for id in 0..entries {
        let words: Vec<(u32, f64)> = (0..120)
            .map(|_| ((rng.next() % 50_000) as u32, 1.0 + rng.unit()))
            .collect();
        let mut bow = BowVector::from_unsorted(words);
        bow.normalise(Normalisation::L1);
        db.add(bow, None).unwrap();
        db.set_label(id, format!("frame_{id:06}.png")).unwrap();
    }
    db
}

#[test]
#[ignore = "about half a minute of child processes; CI runs it"]
fn a_database_save_survives_sigkill() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("db.tvdb");
    let old = database(2_000, 1).to_bytes(7);
    let new = database(5_000, 2).to_bytes(7);
    let exe = std::env::current_exe().unwrap();
    let child = || {
        let mut c = Command::new(&exe);
        c.args(["--exact", "child_saves_a_database", "--include-ignored"])
            .env(CHILD_ENV, &path);
        c
    };
    // The child's run: starting, building its database, then saving it again and again;
    // kills land over the first two saves or so.
    let t = Instant::now();
    database(5_000, 2)
        .save(dir.path().join("probe.tvdb"), 7)
        .unwrap();
    let build_and_save = t.elapsed();
    std::fs::remove_file(dir.path().join("probe.tvdb")).unwrap();
    std::fs::write(&path, &old).unwrap();
    let mut rng = Rng(0xD1B5_4A32_D192_ED03);
    kill_trials(
        &mut rng,
        child,
        &path,
        &old,
        build_and_save.mul_f64(2.0),
        |found| {
            assert!(found == old || found == new, "a torn database");
            let loaded = Database::from_bytes(found, Some(7)).unwrap();
            assert_eq!(loaded.manifest().labels().count(), loaded.len());
        },
    );
    database(5_000, 2).save(&path, 7).unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), new);
}

/// The child of [`a_database_save_survives_sigkill`]: with [`CHILD_ENV`] set, saves the
/// database into the path it names again and again until killed. Run on its own, it saves
/// once into a temporary folder and checks the file reads back.
#[test]
#[ignore = "the child process of a_database_save_survives_sigkill"]
fn child_saves_a_database() {
    let db = database(5_000, 2);
    match std::env::var_os(CHILD_ENV) {
        Some(path) => loop {
            db.save(&path, 7).unwrap();
        },
        None => {
            let dir = tempfile::tempdir().unwrap();
            let path = dir.path().join("db.tvdb");
            db.save(&path, 7).unwrap();
            assert_eq!(std::fs::read(&path).unwrap(), db.to_bytes(7));
            assert_eq!(names(dir.path()), ["db.tvdb"]);
        }
    }
}
