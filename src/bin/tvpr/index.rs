//! `tvpr index --vocab V --images ... --out DB`: builds a keyframe database.
//!
//! The database file's manifest records the pipeline options used (so that `tvpr query`
//! describes queries the same way) and labels each entry with its image; both are written in
//! the database's one atomic write.

use std::path::PathBuf;
use std::sync::Arc;

use thermal_vpr::database::DirectIndex;
use thermal_vpr::pipeline::ImageFiles;
use thermal_vpr::vocabulary::Vocabulary;
use thermal_vpr::{Error, Result};

use super::common::{build_pipeline, check_output, expand_images, Bar, FeatureArgs};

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
    let files = expand_images(&args.images)?;
    let inputs = std::iter::once(args.vocab.as_path()).chain(files.iter().map(PathBuf::as_path));
    check_output(&args.out, inputs)?;
    let vocabulary = Arc::new(Vocabulary::load_as(&args.vocab, args.vocab_format)?);
    let direct = match args.direct_index_levels {
        // DBoW2 takes the root for any level at or above the depth; more is a mistake here.
        Some(l) if l > vocabulary.depth() => {
            return Err(Error::param(
                "direct-index-levels",
                format!(
                    "{l} levels above the leaves, but the vocabulary is {} levels deep",
                    vocabulary.depth()
                ),
            ))
        }
        Some(l) => DirectIndex::Levels(l),
        None => DirectIndex::None,
    };
    let max_pixels = args.features.max_pixels;
    let pipeline = build_pipeline(&spec, &files, max_pixels)?
        .with_vocabulary(vocabulary.clone())
        .with_direct_index(direct);
    let bar = Bar::new();
    let source = ImageFiles {
        paths: &files,
        max_pixels,
    };
    let indexed = pipeline.index(&source, &bar);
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
