//! `tvpr index --vocab V --images ... --out DB`: builds a keyframe database.
//!
//! Besides the database file it writes `<DB>.json`: the vocabulary fingerprint, the feature
//! options used (so that `tvpr query` extracts queries the same way) and each entry's image.

use std::path::{Path, PathBuf};

use thermal_vpr::database::{Database, DirectIndex};
use thermal_vpr::preprocess::Role;
use thermal_vpr::vocabulary::Vocabulary;
use thermal_vpr::{Error, Result};

use super::common::{expand_images, extract_all, FeatureArgs};

/// Arguments of `tvpr index`.
#[derive(clap::Args)]
pub struct Args {
    /// The vocabulary.
    #[arg(long)]
    vocab: PathBuf,
    /// Images to index: folders, glob patterns or files.
    #[arg(long, required = true, num_args = 1..)]
    images: Vec<PathBuf>,
    #[command(flatten)]
    features: FeatureArgs,
    /// Keep a direct index this many levels above the leaves (for geometric checks).
    #[arg(long)]
    direct_index_levels: Option<u32>,
    /// The database file to write.
    #[arg(long)]
    out: PathBuf,
}

/// The sidecar written beside a database.
#[derive(serde::Serialize, serde::Deserialize)]
pub struct Sidecar {
    /// Hex fingerprint of the vocabulary the database was built with.
    pub vocabulary_fingerprint: String,
    /// How images were turned into features.
    pub features: FeatureArgs,
    /// Entry id → image.
    pub entries: Vec<(u32, PathBuf)>,
}

/// `<db>.json`.
pub fn sidecar_path(db: &Path) -> PathBuf {
    let mut name = db.as_os_str().to_owned();
    name.push(".json");
    PathBuf::from(name)
}

pub fn run(args: &Args) -> Result<()> {
    let vocabulary = Vocabulary::load_any(&args.vocab)?;
    let files = expand_images(&args.images)?;
    let features = extract_all(&files, &args.features, &[], Role::Database)?;
    let direct = match args.direct_index_levels {
        Some(l) => DirectIndex::Levels(l),
        None => DirectIndex::None,
    };
    let words = u32::try_from(vocabulary.word_count())
        .map_err(|_| Error::param("vocab", "more than 2^32 words"))?;
    let mut db = Database::new(vocabulary.scoring(), words, direct)?;
    let mut entries = Vec::with_capacity(files.len());
    for (path, f) in files.iter().zip(&features) {
        let id = match args.direct_index_levels {
            Some(l) => {
                let (bow, fv) = vocabulary.transform_with_direct_index(&f.descriptors, l);
                db.add(bow, Some(fv))?
            }
            None => db.add(vocabulary.transform(&f.descriptors), None)?,
        };
        entries.push((id, path.clone()));
    }
    let fingerprint = vocabulary.fingerprint();
    db.save(&args.out, fingerprint)?;
    let sidecar = Sidecar {
        vocabulary_fingerprint: format!("{fingerprint:016x}"),
        features: args.features.clone(),
        entries,
    };
    let json = serde_json::to_vec_pretty(&sidecar)
        .map_err(|e| Error::format(sidecar_path(&args.out).display().to_string(), e.to_string()))?;
    thermal_vpr::atomic::write_bytes_atomic(&sidecar_path(&args.out), &json)?;
    println!(
        "{}: {} entries ({} words in the vocabulary)",
        args.out.display(),
        db.len(),
        vocabulary.word_count()
    );
    Ok(())
}
