//! Indexes keyframes in a database and queries it: every image of a folder becomes an entry
//! (labelled with its file name), the database is saved with its manifest, loaded back, and
//! each query image's best matches are printed.
//!
//! ```sh
//! cargo run --release --example query_database -- VOCAB FOLDER [QUERY...]
//! # e.g., with the shipped thermal vocabulary and the real drive frames (frames 5, 15, ...
//! # queried against the other 90):
//! cargo run --release --example query_database -- vocab/thermal-k10L5.tvv \
//!     ../shared/data/thermal/fieldscale-drive
//! ```
//!
//! Without `QUERY`, every 10th image of the folder is queried against the others. The same
//! as `tvpr index` then `tvpr query`.

use std::path::PathBuf;
use std::sync::Arc;

use thermal_vpr::frame::is_image_file;
use thermal_vpr::vocabulary::Vocabulary;
use thermal_vpr::{Database, Error, NoProgress, PipelineSpec, Result, ThermalFrame};

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 2 {
        eprintln!("usage: query_database VOCAB FOLDER [QUERY...]");
        std::process::exit(2);
    }
    let vocabulary = Arc::new(Vocabulary::load_any(&args[0])?);
    let folder = PathBuf::from(&args[1]);
    let mut images: Vec<PathBuf> = std::fs::read_dir(&folder)
        .map_err(|e| Error::io(&folder, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| is_image_file(p))
        .collect();
    images.sort();
    let (keyframes, queries): (Vec<PathBuf>, Vec<PathBuf>) = if args.len() > 2 {
        (images, args[2..].iter().map(PathBuf::from).collect())
    } else {
        let (q, k): (Vec<_>, Vec<_>) = images
            .into_iter()
            .enumerate()
            .partition(|(i, _)| i % 10 == 5);
        (
            k.into_iter().map(|(_, p)| p).collect(),
            q.into_iter().map(|(_, p)| p).collect(),
        )
    };

    // The pipeline: min-max AGC, native ORB (ORB-SLAM2 selection), 1000 features, the
    // vocabulary. Entry i is keyframe i; its label is the image's path.
    let pipeline = PipelineSpec::default()
        .build(&[], &Default::default())?
        .with_vocabulary(vocabulary.clone());
    let mut db = pipeline.index(&keyframes[..], &NoProgress)?;
    for (id, path) in (0u32..).zip(&keyframes) {
        db.set_label(id, path.display().to_string())?;
    }

    // Save and load back: the manifest (pipeline, labels) travels inside the file, and loading
    // checks the vocabulary's fingerprint.
    let file = std::env::temp_dir().join("thermal-vpr-example.tvdb");
    db.save(&file, vocabulary.fingerprint())?;
    let db = Database::load(&file, Some(vocabulary.fingerprint()))?;
    println!(
        "{}: {} entries, pipeline {:?}",
        file.display(),
        db.len(),
        db.pipeline().map(|p| p.preprocess.as_str())
    );

    for query in &queries {
        let hits = pipeline.query(&db, &ThermalFrame::load(query)?, 3)?;
        println!("{}", query.display());
        for (rank, hit) in hits.iter().enumerate() {
            println!(
                "  {}. {:.4}  {}",
                rank + 1,
                hit.score,
                db.label(hit.entry).unwrap_or("?")
            );
        }
    }
    Ok(())
}
