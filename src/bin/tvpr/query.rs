//! `tvpr query --vocab V --db DB <image> [--top 5] [--json]`: the best-matching entries of a
//! database for one image, extracted with the options recorded when the database was built.

use std::path::PathBuf;

use thermal_vpr::database::Database;
use thermal_vpr::preprocess::Role;
use thermal_vpr::vocabulary::Vocabulary;
use thermal_vpr::{Error, Result};

use super::common::extract_all;
use super::index::{sidecar_path, Sidecar};

/// Arguments of `tvpr query`.
#[derive(clap::Args)]
pub struct Args {
    /// The vocabulary the database was built with.
    #[arg(long)]
    vocab: PathBuf,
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
    image: Option<&'a std::path::Path>,
}

pub fn run(args: &Args) -> Result<()> {
    let vocabulary = Vocabulary::load_any(&args.vocab)?;
    let db = Database::load(&args.db, Some(vocabulary.fingerprint()))?;
    let side_path = sidecar_path(&args.db);
    let bytes = std::fs::read(&side_path).map_err(|e| Error::io(&side_path, e))?;
    let sidecar: Sidecar = serde_json::from_slice(&bytes)
        .map_err(|e| Error::format(side_path.display().to_string(), e.to_string()))?;
    let features = extract_all(
        std::slice::from_ref(&args.image),
        &sidecar.features,
        &[],
        Role::Query,
    )?;
    let bow = vocabulary.transform(&features[0].descriptors);
    let results = db.query(&bow, args.top, None)?;
    let image_of = |id: u32| {
        sidecar
            .entries
            .iter()
            .find(|(e, _)| *e == id)
            .map(|(_, p)| p.as_path())
    };
    let hits: Vec<Hit> = results
        .iter()
        .enumerate()
        .map(|(i, r)| Hit {
            rank: i + 1,
            entry: r.entry,
            score: r.score,
            image: image_of(r.entry),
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
            features[0].len(),
            bow.len()
        );
        for h in &hits {
            println!(
                "{:>3}  {:.4}  #{}  {}",
                h.rank,
                h.score,
                h.entry,
                h.image.map(|p| p.display().to_string()).unwrap_or_default()
            );
        }
    }
    Ok(())
}
