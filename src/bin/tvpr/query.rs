//! `tvpr query --vocab V --db DB <image> [--top 5] [--json]`: the best-matching entries of a
//! database for one image, described with the pipeline options the database's manifest
//! records.

use std::path::PathBuf;
use std::sync::Arc;

use thermal_vpr::database::Database;
use thermal_vpr::preprocess::Role;
use thermal_vpr::vocabulary::Vocabulary;
use thermal_vpr::{Error, Result, ThermalFrame};

use super::common::build_pipeline;

/// Arguments of `tvpr query`.
#[derive(clap::Args)]
pub struct Args {
    /// The vocabulary the database was built with.
    #[arg(long)]
    vocab: PathBuf,
    /// The vocabulary's format, when its content does not show it (see `vocab convert`).
    #[arg(long, value_parser = super::common::parse_vocab_format)]
    vocab_format: Option<thermal_vpr::VocabularyFormat>,
    /// The database.
    #[arg(long)]
    db: PathBuf,
    /// The query image.
    image: PathBuf,
    /// Number of results.
    #[arg(long, default_value_t = 5)]
    top: usize,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

#[derive(serde::Serialize)]
struct Hit<'a> {
    rank: usize,
    entry: u32,
    score: f64,
    image: Option<&'a str>,
}

pub fn run(args: &Args) -> Result<()> {
    let vocabulary = Arc::new(Vocabulary::load_as(&args.vocab, args.vocab_format)?);
    let db = Database::load(&args.db, Some(vocabulary.fingerprint()))?;
    let spec = db.pipeline().cloned().ok_or_else(|| {
        Error::format(
            args.db.display().to_string(),
            "the database's manifest records no pipeline (it was not built by `tvpr index`), \
             so queries cannot be described the way its entries were",
        )
    })?;
    let pipeline =
        build_pipeline(&spec, std::slice::from_ref(&args.image))?.with_vocabulary(vocabulary);
    let frame = ThermalFrame::load(&args.image)?;
    let d = pipeline.describe(&frame, Role::Query, false)?;
    let bow = d.bow.expect("the pipeline has a vocabulary");
    let results = db.query(&bow, args.top, None)?;
    let hits: Vec<Hit> = results
        .iter()
        .enumerate()
        .map(|(i, r)| Hit {
            rank: i + 1,
            entry: r.entry,
            score: r.score,
            image: db.label(r.entry),
        })
        .collect();
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&hits).expect("serialisable")
        );
    } else {
        println!(
            "{}: {} features, {} words",
            args.image.display(),
            d.features.len(),
            bow.len()
        );
        for h in &hits {
            println!(
                "{:>3}  {:.4}  #{}  {}",
                h.rank,
                h.score,
                h.entry,
                h.image.unwrap_or_default()
            );
        }
    }
    Ok(())
}
