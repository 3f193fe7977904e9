//! The committed corpus of hostile database files (`tests/corpus/database/`): each must be
//! refused with a typed error naming the file and what is wrong (`Error::Format`, or
//! `Error::Checksum` for a corrupt file), without panicking; `ok-*` files must load. `regenerate_database_corpus` (ignored) rewrites the files from the recipes
//! below: `cargo test --test database_corpus -- --ignored regenerate`.

use std::path::PathBuf;

use thermal_vpr::bow::{BowVector, FeatureVector};
use thermal_vpr::scoring::ScoringType;
use thermal_vpr::{Database, DirectIndex, Error};

fn corpus_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/corpus/database")
}

/// A small valid database: L1, 100 words, direct index at 2 levels up, 3 entries.
/// Entry 0's record starts at byte 48: id @48, n = 2 @52, m = 2 @56, word ids @60 @64,
/// values @68 @76, nodes @84 @88, counts @92 @96, features @100 @104; entry 1 starts at 108.
fn valid() -> Vec<u8> {
    let mut db = Database::new(ScoringType::L1, 100, DirectIndex::Levels(2)).unwrap();
    let bow = |p: &[(u32, f64)]| BowVector::from_sorted(p.to_vec()).unwrap();
    db.add(
        bow(&[(3, 0.25), (7, 0.75)]),
        Some(FeatureVector::from_pairs(vec![(2, 0), (5, 1)])),
    )
    .unwrap();
    db.add(bow(&[(3, 0.5), (9, 0.5)]), None).unwrap();
    db.add(
        bow(&[(1, 0.1), (7, 0.2), (50, 0.7)]),
        Some(FeatureVector::from_pairs(vec![(5, 0), (5, 1), (8, 2)])),
    )
    .unwrap();
    db.to_bytes(0x5eed)
}

/// The manifest `valid()` stores (no pipeline, no label).
const EMPTY_MANIFEST: &[u8] = br#"{"version":1,"pipeline":null,"labels":[]}"#;

/// `valid()` with its manifest replaced by `json` (payload length and checksum made
/// consistent).
fn with_manifest(json: &[u8]) -> Vec<u8> {
    let v = valid();
    let entries_end = v.len() - 8 - EMPTY_MANIFEST.len() - 8;
    assert_eq!(&v[entries_end + 8..v.len() - 8], EMPTY_MANIFEST);
    let mut b = v[..entries_end].to_vec();
    b.extend_from_slice(&(json.len() as u64).to_le_bytes());
    b.extend_from_slice(json);
    let payload = (b.len() - 48) as u64;
    b[40..48].copy_from_slice(&payload.to_le_bytes());
    b.extend_from_slice(&[0; 8]);
    fix_checksum(&mut b);
    b
}

fn fix_checksum(b: &mut [u8]) {
    let n = b.len() - 8;
    let sum = twox_hash::XxHash3_64::oneshot(&b[..n]);
    b[n..].copy_from_slice(&sum.to_le_bytes());
}

/// `valid()` with `patches` (offset, bytes) applied and the checksum made consistent.
fn patched(patches: &[(usize, &[u8])]) -> Vec<u8> {
    let mut b = valid();
    for &(at, bytes) in patches {
        b[at..at + bytes.len()].copy_from_slice(bytes);
    }
    fix_checksum(&mut b);
    b
}

/// (file name, recipe, substring the error must contain; empty for files that must load).
fn recipes() -> Vec<(&'static str, Vec<u8>, &'static str)> {
    let max = u32::MAX.to_le_bytes();
    let v = valid();
    vec![
        ("ok-small.tvdb", v.clone(), ""),
        ("empty.tvdb", vec![], "shorter than"),
        ("truncated-header.tvdb", v[..20].to_vec(), "shorter than"),
        (
            "truncated-payload.tvdb",
            v[..v.len() - 10].to_vec(),
            "payload length",
        ),
        (
            "bad-magic.tvdb",
            {
                let mut b = v.clone();
                b[1] = b'X';
                b
            },
            "bad magic",
        ),
        (
            "bad-version.tvdb",
            patched(&[(8, &99u32.to_le_bytes())]),
            "version 99",
        ),
        (
            "bad-checksum.tvdb",
            {
                let mut b = v.clone();
                b[70] ^= 0x10;
                b
            },
            "checksum mismatch",
        ),
        (
            "payload-length-too-large.tvdb",
            patched(&[(40, &u64::MAX.to_le_bytes())]),
            "payload length",
        ),
        (
            "unknown-scoring.tvdb",
            patched(&[(12, &[6])]),
            "unknown scoring",
        ),
        (
            "unknown-direct-index.tvdb",
            patched(&[(13, &[2])]),
            "unknown direct index",
        ),
        ("reserved-nonzero.tvdb", patched(&[(15, &[1])]), "reserved"),
        (
            "zero-word-count.tvdb",
            patched(&[(20, &0u32.to_le_bytes())]),
            "word count 0",
        ),
        // A full database (every id below 2³² − 1 used) loads.
        ("ok-next-id-max.tvdb", patched(&[(24, &max)]), ""),
        (
            "huge-entry-count.tvdb",
            patched(&[
                (24, &(u32::MAX - 1).to_le_bytes()),
                (28, &(u32::MAX - 1).to_le_bytes()),
            ]),
            "needs more than",
        ),
        (
            "more-entries-than-ids.tvdb",
            patched(&[(28, &7u32.to_le_bytes())]),
            "ids only reach",
        ),
        (
            "trailing-bytes.tvdb",
            patched(&[(28, &2u32.to_le_bytes())]),
            "manifest length",
        ),
        (
            "ok-manifest.tvdb",
            with_manifest(
                br#"{"version":1,"pipeline":{"preprocess":"clahe","extractor":"native","features":500,"selection":"orbslam"},"labels":[[0,"a.png"],[2,"c.png"]]}"#,
            ),
            "",
        ),
        (
            "manifest-not-json.tvdb",
            with_manifest(b"{\"version\":1,"),
            "manifest is not valid",
        ),
        (
            "manifest-unknown-field.tvdb",
            with_manifest(br#"{"version":1,"pipeline":null,"labels":[],"extra":0}"#),
            "unknown field",
        ),
        (
            "manifest-version-2.tvdb",
            with_manifest(br#"{"version":2,"pipeline":null,"labels":[]}"#),
            "manifest version 2",
        ),
        (
            "manifest-label-of-missing-entry.tvdb",
            with_manifest(br#"{"version":1,"pipeline":null,"labels":[[1,"b.png"],[7,"x.png"]]}"#),
            "entry 7",
        ),
        (
            "manifest-labels-not-increasing.tvdb",
            with_manifest(br#"{"version":1,"pipeline":null,"labels":[[2,"c.png"],[0,"a.png"]]}"#),
            "not strictly increasing",
        ),
        (
            "manifest-bad-pipeline.tvdb",
            with_manifest(
                br#"{"version":1,"pipeline":{"preprocess":"nope","extractor":"native","features":500,"selection":"orbslam"},"labels":[]}"#,
            ),
            "pipeline is not valid",
        ),
        (
            "manifest-length-too-large.tvdb",
            {
                let mut b = valid();
                let at = b.len() - 8 - EMPTY_MANIFEST.len() - 8;
                b[at..at + 8].copy_from_slice(&u64::MAX.to_le_bytes());
                fix_checksum(&mut b);
                b
            },
            "needs more than",
        ),
        (
            "entry-id-not-below-next-id.tvdb",
            patched(&[(48, &3u32.to_le_bytes())]),
            "not below the next id",
        ),
        (
            "entry-ids-not-increasing.tvdb",
            patched(&[(108, &0u32.to_le_bytes())]),
            "not above the previous",
        ),
        (
            "huge-word-count-in-entry.tvdb",
            patched(&[(52, &max)]),
            "needs more than",
        ),
        (
            "word-id-out-of-range.tvdb",
            patched(&[(64, &100u32.to_le_bytes())]),
            "not below the word count",
        ),
        (
            "word-ids-not-increasing.tvdb",
            patched(&[(64, &3u32.to_le_bytes())]),
            "not strictly increasing",
        ),
        (
            "nan-weight.tvdb",
            patched(&[(68, &f64::NAN.to_le_bytes())]),
            "value NaN",
        ),
        (
            "infinite-weight.tvdb",
            patched(&[(76, &f64::INFINITY.to_le_bytes())]),
            "value inf",
        ),
        (
            "negative-weight.tvdb",
            patched(&[(68, &(-0.25f64).to_le_bytes())]),
            "value -0.25",
        ),
        (
            "zero-weight.tvdb",
            patched(&[(68, &0f64.to_le_bytes())]),
            "value 0",
        ),
        (
            "huge-node-count.tvdb",
            patched(&[(56, &0x7fff_fff0u32.to_le_bytes())]),
            "needs more than",
        ),
        (
            "nodes-not-increasing.tvdb",
            patched(&[(88, &2u32.to_le_bytes())]),
            "nodes not strictly increasing",
        ),
        (
            "empty-node.tvdb",
            patched(&[(92, &0u32.to_le_bytes())]),
            "node with no feature",
        ),
        (
            "huge-feature-count.tvdb",
            patched(&[(92, &max), (96, &max)]),
            "needs more than",
        ),
        (
            "features-without-direct-index.tvdb",
            patched(&[(13, &[0]), (16, &0u32.to_le_bytes())]),
            "no direct index",
        ),
        (
            "levels-without-direct-index.tvdb",
            patched(&[(13, &[0])]),
            "without direct index",
        ),
    ]
}

#[test]
fn corpus_files_give_typed_errors() {
    let recipes = recipes();
    for (name, recipe, expected) in &recipes {
        let path = corpus_dir().join(name);
        let bytes = std::fs::read(&path).unwrap_or_else(|e| {
            panic!("{}: {e} (run the ignored regenerate test)", path.display())
        });
        assert_eq!(&bytes, recipe, "{name} differs from its recipe");
        let loaded = Database::load(&path, None);
        if expected.is_empty() {
            let db = loaded.unwrap_or_else(|e| panic!("{name} must load: {e}"));
            assert_eq!(db.len(), 3);
        } else {
            match loaded {
                Err(Error::Checksum { source_name, .. }) if *name == "bad-checksum.tvdb" => {
                    assert!(
                        source_name.ends_with(name),
                        "{name}: error names {source_name}"
                    );
                }
                Err(Error::Format {
                    source_name,
                    reason,
                    ..
                }) => {
                    assert!(
                        reason.contains(expected),
                        "{name}: {reason:?} lacks {expected:?}"
                    );
                    assert!(
                        source_name.ends_with(name),
                        "{name}: error names {source_name}"
                    );
                }
                other => panic!("{name}: expected Error::Format, got {other:?}"),
            }
        }
    }
    // No stray files: every file in the folder (but a regeneration's hidden staging files)
    // has a recipe.
    let count = std::fs::read_dir(corpus_dir())
        .unwrap()
        .filter(|e| {
            !e.as_ref()
                .unwrap()
                .file_name()
                .to_string_lossy()
                .starts_with('.')
        })
        .count();
    assert_eq!(count, recipes.len());
}

#[test]
fn fingerprint_mismatch_is_a_typed_error() {
    let path = corpus_dir().join("ok-small.tvdb");
    assert!(Database::load(&path, Some(0x5eed)).is_ok());
    match Database::load(&path, Some(1)) {
        Err(Error::VocabularyMismatch {
            found, expected, ..
        }) => assert_eq!((found, expected), (0x5eed, 1)),
        other => panic!("expected a fingerprint error, got {other:?}"),
    }
    // The manifest loads back as written.
    let db = Database::load(corpus_dir().join("ok-manifest.tvdb"), None).unwrap();
    assert_eq!(db.label(0), Some("a.png"));
    assert_eq!(db.label(1), None);
    assert_eq!(db.pipeline().map(|p| p.features), Some(500));
    assert_eq!(
        db.to_bytes(0x5eed),
        std::fs::read(corpus_dir().join("ok-manifest.tvdb")).unwrap()
    );
    assert!(matches!(
        Database::load(corpus_dir().join("missing.tvdb"), None),
        Err(Error::Io { .. })
    ));
}

/// Rewrites the corpus (deterministic, so a run under `--include-ignored` only rewrites the
/// same bytes; each file is replaced by a rename, so a concurrent reader never sees a partial
/// file).
#[test]
#[ignore = "rewrites tests/corpus/database"]
fn regenerate_database_corpus() {
    let dir = corpus_dir();
    std::fs::create_dir_all(&dir).unwrap();
    for (name, bytes, _) in recipes() {
        let staged = dir.join(format!(".{name}.tmp"));
        std::fs::write(&staged, &bytes).unwrap();
        std::fs::rename(&staged, dir.join(name)).unwrap();
    }
}
