//! `tvpr query --vocab V --db DB <image|folder|glob>... [--top 5] [--json | --csv]`: the
//! best-matching entries of a database for each query image, described with the pipeline
//! options the database's manifest records.
//!
//! The vocabulary and the database are loaded once (while the other threads decode the first
//! images); the images are described and queried in parallel (one image per thread at a time,
//! as [`Database::query_batch`] does), in chunks so that memory stays bounded whatever the
//! number of images, and one line per image is printed in the order given:
//! - text: `IMAGE  #ENTRY SCORE LABEL | #ENTRY SCORE LABEL | ...`;
//! - `--json`: one JSON object per line (JSON Lines): `query`, `features`, `words` and
//!   `results`, each result `rank`, `entry`, `score`, `common_words`, `image`;
//! - `--csv`: a header, then `query,features,words,entry_1,image_1,score_1,...` up to
//!   `--top` (RFC 4180 quoting).
//!
//! An image that cannot be read or described is reported on standard error and the others
//! go on; the exit status is then 1.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use rayon::prelude::*;
use thermal_vpr::database::{Database, QueryResult};
use thermal_vpr::frame::DEFAULT_MAX_PIXELS;
use thermal_vpr::pipeline::Pipeline;
use thermal_vpr::preprocess::Role;
use thermal_vpr::vocabulary::Vocabulary;
use thermal_vpr::{Error, Result, ThermalFrame};

use super::common::{build_pipeline, expand_images, parse_max_pixels};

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
    /// Query images: files, folders (their PNG and TIFF files) or glob patterns.
    #[arg(required = true)]
    images: Vec<PathBuf>,
    /// Number of results per query (1 to 100000).
    #[arg(long, default_value_t = 5, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=100_000))]
    top: usize,
    /// One JSON object per query and line (JSON Lines).
    #[arg(long, conflicts_with = "csv")]
    json: bool,
    /// CSV: a header, then one row per query.
    #[arg(long)]
    csv: bool,
    /// Largest image decoded, in pixels (width x height).
    #[arg(long, default_value_t = DEFAULT_MAX_PIXELS, value_parser = parse_max_pixels)]
    max_pixels: u64,
}

/// One query's answer.
struct Answer {
    features: usize,
    words: usize,
    results: Vec<QueryResult>,
}

#[derive(serde::Serialize)]
struct JsonHit<'a> {
    rank: usize,
    entry: u32,
    score: f64,
    common_words: u32,
    image: Option<&'a str>,
}

#[derive(serde::Serialize)]
struct JsonLine<'a> {
    query: &'a Path,
    features: usize,
    words: usize,
    results: Vec<JsonHit<'a>>,
}

/// Images decoded per thread while the vocabulary and the database load.
const PREFETCH: usize = 8;

/// Images described and queried per chunk: enough to keep every thread busy, few enough that
/// the answers of a chunk are printed soon and memory stays bounded.
const CHUNK: usize = 256;

/// Runs the queries; `Ok(false)` when some image failed (each reported on standard error).
pub fn run(args: &Args) -> Result<bool> {
    let files = expand_images(&args.images)?;
    // The first images are decoded while the vocabulary and the database load (one thread,
    // about 20 ms for a 100-entry database), on the threads that would otherwise wait.
    let ahead = files.len().min(PREFETCH * rayon::current_num_threads());
    let (loaded, decoded) = rayon::join(
        || -> Result<(Arc<Vocabulary>, Database)> {
            let vocabulary = Arc::new(Vocabulary::load_as(&args.vocab, args.vocab_format)?);
            let db = Database::load(&args.db, Some(vocabulary.fingerprint()))?;
            Ok((vocabulary, db))
        },
        || {
            files[..ahead]
                .par_iter()
                .map(|p| ThermalFrame::load_limited(p, args.max_pixels))
                .collect::<Vec<_>>()
        },
    );
    let (vocabulary, db) = loaded?;
    let spec = db.pipeline().cloned().ok_or_else(|| {
        Error::format(
            args.db.display().to_string(),
            "the database's manifest records no pipeline (it was not built by `tvpr index`), \
             so queries cannot be described the way its entries were",
        )
    })?;
    let pipeline = build_pipeline(&spec, &files, args.max_pixels)?.with_vocabulary(vocabulary);
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    let write_err = |e: std::io::Error| Error::io("<standard output>", e);
    if args.csv {
        writeln!(out, "{}", csv_header(args.top)).map_err(write_err)?;
    }
    let mut failed = 0usize;
    let mut decoded = decoded.into_iter();
    for chunk in files.chunks(CHUNK) {
        // The frames decoded ahead, for the first images of the first chunk.
        let ahead: Vec<Option<Result<ThermalFrame>>> =
            chunk.iter().map(|_| decoded.next()).collect();
        let answers: Vec<Result<Answer>> = chunk
            .par_iter()
            .zip(ahead)
            .map(|(path, frame)| {
                let frame =
                    frame.unwrap_or_else(|| ThermalFrame::load_limited(path, args.max_pixels))?;
                answer(&pipeline, &db, &frame, args.top)
            })
            .collect();
        for (path, answer) in chunk.iter().zip(answers) {
            match answer {
                Ok(a) => {
                    let line = if args.json {
                        json_line(path, &a, &db)
                    } else if args.csv {
                        csv_line(path, &a, &db)
                    } else {
                        text_line(path, &a, &db)
                    };
                    writeln!(out, "{line}").map_err(write_err)?;
                }
                Err(e) => {
                    out.flush().map_err(write_err)?;
                    eprintln!("error: {e}");
                    failed += 1;
                }
            }
        }
        out.flush().map_err(write_err)?;
    }
    if failed > 0 {
        eprintln!(
            "error: {failed} of the {} query images could not be queried",
            files.len()
        );
    }
    // The process ends after this: freeing the database's posting lists one by one (a heap
    // block per word) and the vocabulary's nodes would only delay the exit.
    std::mem::forget(pipeline);
    std::mem::forget(db);
    Ok(failed == 0)
}

/// Describes and queries one image.
fn answer(pipeline: &Pipeline, db: &Database, frame: &ThermalFrame, top: usize) -> Result<Answer> {
    let d = pipeline.describe(frame, Role::Query, false)?;
    let bow = d.bow.expect("the pipeline has a vocabulary");
    let results = db.query(&bow, top, None)?;
    Ok(Answer {
        features: d.features.len(),
        words: bow.len(),
        results,
    })
}

fn text_line(path: &Path, a: &Answer, db: &Database) -> String {
    let hits: Vec<String> = a
        .results
        .iter()
        .map(|r| {
            format!(
                "#{} {:.4} {}",
                r.entry,
                r.score,
                db.label(r.entry).unwrap_or("-")
            )
        })
        .collect();
    format!("{}  {}", path.display(), hits.join(" | "))
}

fn json_line(path: &Path, a: &Answer, db: &Database) -> String {
    let line = JsonLine {
        query: path,
        features: a.features,
        words: a.words,
        results: a
            .results
            .iter()
            .enumerate()
            .map(|(i, r)| JsonHit {
                rank: i + 1,
                entry: r.entry,
                score: r.score,
                common_words: r.common_words,
                image: db.label(r.entry),
            })
            .collect(),
    };
    serde_json::to_string(&line).expect("serialisable")
}

fn csv_header(top: usize) -> String {
    let mut fields = vec!["query".to_string(), "features".into(), "words".into()];
    for k in 1..=top {
        fields.extend([
            format!("entry_{k}"),
            format!("image_{k}"),
            format!("score_{k}"),
        ]);
    }
    fields.join(",")
}

fn csv_line(path: &Path, a: &Answer, db: &Database) -> String {
    let mut fields = vec![
        csv_field(&path.to_string_lossy()),
        a.features.to_string(),
        a.words.to_string(),
    ];
    for r in &a.results {
        fields.extend([
            r.entry.to_string(),
            csv_field(db.label(r.entry).unwrap_or("")),
            // Shortest representation that reads back to the same f64.
            format!("{:?}", r.score),
        ]);
    }
    fields.join(",")
}

/// A CSV field, quoted (RFC 4180) when it holds a comma, a quote or a line break.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}
