//! `tvpr index --vocab V --images ... --out DB`: builds a keyframe database.
//!
//! The database file's manifest records the pipeline options used (so that `tvpr query`
//! describes queries the same way) and labels each entry with its image; both are written in
//! the database's one atomic write.

use std::path::PathBuf;
use std::sync::Arc;

use thermal_vpr::database::DirectIndex;
use thermal_vpr::vocabulary::Vocabulary;
use thermal_vpr::Result;

use super::common::{build_pipeline, expand_images, Bar, FeatureArgs};

/// Arguments of `tvpr index`.
#[derive(clap::Args)]
pub struct Args {
    /// The vocabulary.
    #[arg(long)]
    vocab: PathBuf,
    /// The vocabulary's format, when its content does not show it (see `vocab convert`).
    #[arg(long, value_parser = super::common::parse_vocab_format)]
    vocab_format: Option<thermal_vpr::VocabularyFormat>,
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

pub fn run(args: &Args) -> Result<()> {
    let spec = args.features.spec();
    spec.validate()?;
    let vocabulary = Arc::new(Vocabulary::load_as(&args.vocab, args.vocab_format)?);
    let files = expand_images(&args.images)?;
    let direct = match args.direct_index_levels {
        Some(l) => DirectIndex::Levels(l),
        None => DirectIndex::None,
    };
    let pipeline = build_pipeline(&spec, &files)?
        .with_vocabulary(vocabulary.clone())
        .with_direct_index(direct);
    let bar = Bar::new();
    let indexed = pipeline.index(&files[..], &bar);
    bar.finish();
    let mut db = indexed?;
    for (id, path) in (0u32..).zip(&files) {
        db.set_label(id, path.to_string_lossy())?;
    }
    db.save(&args.out, vocabulary.fingerprint())?;
    println!(
        "{}: {} entries ({} words in the vocabulary)",
        args.out.display(),
        db.len(),
        vocabulary.word_count()
    );
    Ok(())
}
