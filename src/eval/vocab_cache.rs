//! The cache of per-row vocabularies: a vocabulary trained for a row is saved under a key that
//! names everything it depends on, so a rerun of the same study reads it back instead of
//! training again.
//!
//! The key is the XXH3-64 of a text that lists, one per line: a format version; the row's
//! parsed preprocessor spec; the **contents** of every file the spec reads (translator model,
//! the styles files beside it, `<stem>.styles.json` and `styles.json`, a style file, a Shin
//! reference frame); for `shin` with database
//! statistics, the database frames (path, time); the extractor's description; the
//! clustering parameters; and every training frame (path, time, file size and modification
//! time). The vocabulary goes to `<dir>/<row>-<key>.tvv` (native format) with the key's text
//! beside it in `<dir>/<row>-<key>.txt`; a file is used only if the text beside it is
//! identical, so a hash collision cannot give a wrong vocabulary.

use std::hash::Hasher;
use std::path::{Path, PathBuf};

use twox_hash::XxHash3_64;

use crate::atomic::write_bytes_atomic;
use crate::dataset::FrameRef;
use crate::error::{Error, Result};
use crate::preprocess::translator::StyleBook;
use crate::preprocess::{PreprocessSpec, ShinReference, StyleChoice};
use crate::vocabulary::{TrainParams, Vocabulary};

const VERSION: &str = "thermal-vpr vocabulary cache 1";

/// A cache key: its text and hash.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct CacheKey {
    pub text: String,
    pub hash: u64,
}

fn hash_file(path: &Path) -> Result<u64> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    Ok(XxHash3_64::oneshot(&bytes))
}

/// The files a spec reads, with whether each must exist.
fn spec_files(spec: &PreprocessSpec) -> Vec<(PathBuf, bool)> {
    match spec {
        PreprocessSpec::Translator { model, style, .. } => {
            let mut files = vec![(model.clone(), true)];
            // Both places a styles file is looked for (`<stem>.styles.json` first, which
            // `tvpr select-style` may write), whichever exist.
            files.extend(StyleBook::paths_beside(model).map(|p| (p, false)));
            if let StyleChoice::File(f) = style {
                files.push((f.clone(), true));
            }
            files
        }
        PreprocessSpec::Shin(ShinReference::Frame { path, .. }) => vec![(path.clone(), true)],
        _ => Vec::new(),
    }
}

fn frame_line(f: &FrameRef, with_file_stat: bool) -> String {
    let mut line = format!("{} {}", f.path.display(), f.timestamp_ns);
    if with_file_stat {
        if let Ok(meta) = std::fs::metadata(&f.path) {
            let mtime = meta
                .modified()
                .ok()
                .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
                .map(|d| d.as_nanos())
                .unwrap_or(0);
            line.push_str(&format!(" {} {mtime}", meta.len()));
        }
    }
    line
}

/// The key of a row's vocabulary (see the [module docs](self)).
pub(crate) fn cache_key(
    spec: &PreprocessSpec,
    database: &[FrameRef],
    extractor: &str,
    params: &TrainParams,
    training: &[FrameRef],
) -> Result<CacheKey> {
    let mut text = format!("{VERSION}\nspec {spec:?}\n");
    for (file, required) in spec_files(spec) {
        if file.is_file() || required {
            text.push_str(&format!(
                "file {} {:016x}\n",
                file.display(),
                hash_file(&file)?
            ));
        }
    }
    if matches!(spec, PreprocessSpec::Shin(ShinReference::Database)) {
        for f in database {
            text.push_str(&format!("database {}\n", frame_line(f, false)));
        }
    }
    text.push_str(&format!("extractor {extractor}\n"));
    text.push_str(&format!(
        "params {}\n",
        serde_json::to_string(params).map_err(|e| Error::param("params", e.to_string()))?
    ));
    for f in training {
        text.push_str(&format!("train {}\n", frame_line(f, true)));
    }
    let mut h = XxHash3_64::with_seed(0);
    h.write(text.as_bytes());
    Ok(CacheKey {
        text,
        hash: h.finish(),
    })
}

/// The vocabulary file and key file of `key` for the row whose file stem is `stem`.
pub(crate) fn cache_paths(dir: &Path, stem: &str, key: &CacheKey) -> (PathBuf, PathBuf) {
    let base = format!("{stem}-{:016x}", key.hash);
    (
        dir.join(format!("{base}.tvv")),
        dir.join(format!("{base}.txt")),
    )
}

/// The cached vocabulary for `key`, if there is one whose key text matches. A cached file
/// that fails to load is ignored (it will be trained and written again).
pub(crate) fn lookup(dir: &Path, stem: &str, key: &CacheKey) -> Option<(Vocabulary, PathBuf)> {
    let (voc_path, key_path) = cache_paths(dir, stem, key);
    let stored = std::fs::read_to_string(&key_path).ok()?;
    if stored != key.text {
        return None;
    }
    Vocabulary::load(&voc_path).ok().map(|v| (v, voc_path))
}

/// Stores `vocabulary` under `key`; returns the vocabulary file's path.
pub(crate) fn store(
    dir: &Path,
    stem: &str,
    key: &CacheKey,
    vocabulary: &Vocabulary,
) -> Result<PathBuf> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let (voc_path, key_path) = cache_paths(dir, stem, key);
    vocabulary.save(&voc_path)?;
    write_bytes_atomic(&key_path, key.text.as_bytes())?;
    Ok(voc_path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::Pose;
    use crate::progress::NoProgress;
    use crate::Descriptor;

    fn frame(dir: &Path, i: u64) -> FrameRef {
        let path = dir.join(format!("{i}.png"));
        std::fs::write(&path, [i as u8; 4]).unwrap();
        FrameRef {
            timestamp_ns: i,
            path,
            pose: Pose::default(),
        }
    }

    #[test]
    fn key_changes_with_inputs_and_round_trips() {
        let dir = tempfile::tempdir().unwrap();
        let frames: Vec<FrameRef> = (0..3).map(|i| frame(dir.path(), i)).collect();
        let params = TrainParams {
            k: 2,
            depth: 2,
            ..TrainParams::default()
        };
        let spec: PreprocessSpec = "minmax".parse().unwrap();
        let k1 = cache_key(&spec, &[], "orb", &params, &frames).unwrap();
        assert_eq!(
            k1,
            cache_key(&spec, &frames, "orb", &params, &frames).unwrap()
        );
        let clahe: PreprocessSpec = "clahe".parse().unwrap();
        assert_ne!(
            k1.hash,
            cache_key(&clahe, &[], "orb", &params, &frames)
                .unwrap()
                .hash
        );
        assert_ne!(
            k1.hash,
            cache_key(&spec, &[], "orb2", &params, &frames)
                .unwrap()
                .hash
        );
        assert_ne!(
            k1.hash,
            cache_key(&spec, &[], "orb", &params, &frames[..2])
                .unwrap()
                .hash
        );
        let p2 = TrainParams { seed: 1, ..params };
        assert_ne!(
            k1.hash,
            cache_key(&spec, &[], "orb", &p2, &frames).unwrap().hash
        );
        // shin with database statistics depends on the database frames.
        let shin: PreprocessSpec = "shin".parse().unwrap();
        assert_ne!(
            cache_key(&shin, &frames, "orb", &params, &frames)
                .unwrap()
                .hash,
            cache_key(&shin, &frames[..1], "orb", &params, &frames)
                .unwrap()
                .hash
        );
        // A missing model is an error, not a silent key.
        let t: PreprocessSpec = "translator:/nonexistent/m.onnx".parse().unwrap();
        assert!(cache_key(&t, &[], "orb", &params, &frames).is_err());
        // Either styles file beside the model is part of the key (`tvpr select-style`
        // writes `<stem>.styles.json` when there is no `styles.json`).
        let model = dir.path().join("m.onnx");
        std::fs::write(&model, b"model").unwrap();
        let t: PreprocessSpec = format!("translator:{}", model.display()).parse().unwrap();
        let bare = cache_key(&t, &[], "orb", &params, &frames).unwrap().hash;
        let stem_styles = dir.path().join("m.styles.json");
        std::fs::write(&stem_styles, b"{\"a\": 1}").unwrap();
        let with_stem = cache_key(&t, &[], "orb", &params, &frames).unwrap().hash;
        assert_ne!(bare, with_stem);
        std::fs::write(&stem_styles, b"{\"a\": 2}").unwrap();
        assert_ne!(
            with_stem,
            cache_key(&t, &[], "orb", &params, &frames).unwrap().hash
        );

        let cache = dir.path().join("cache");
        assert!(lookup(&cache, "minmax", &k1).is_none());
        let images: Vec<Vec<Descriptor>> = (0..4u8)
            .map(|i| (0..20u8).map(|j| Descriptor([i ^ j; 32])).collect())
            .collect();
        let voc = Vocabulary::train(&images, &params, &NoProgress).unwrap();
        let path = store(&cache, "minmax", &k1, &voc).unwrap();
        let (back, p) = lookup(&cache, "minmax", &k1).unwrap();
        assert_eq!(p, path);
        assert_eq!(back.fingerprint(), voc.fingerprint());
        // A key file whose text differs (a collision) is not used.
        let (_, key_path) = cache_paths(&cache, "minmax", &k1);
        std::fs::write(&key_path, "something else").unwrap();
        assert!(lookup(&cache, "minmax", &k1).is_none());
    }
}
