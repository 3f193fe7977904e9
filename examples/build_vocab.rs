//! Builds a vocabulary from your own thermal (or 8-bit) images: each image is preprocessed
//! (min-max AGC by default), described with ORB, and the descriptors are clustered into a
//! k-ary tree of depth L with TF-IDF weights (DBoW2's algorithm; see
//! [`thermal_vpr::vocabulary`]).
//!
//! ```sh
//! cargo run --release --example build_vocab -- FOLDER OUT.tvv [K L] [PREPROCESS]
//! # e.g., on the real drive frames:
//! cargo run --release --example build_vocab -- \
//!     ../shared/data/thermal/fieldscale-drive /tmp/drive-k10L4.tvv 10 4
//! ```
//!
//! `OUT` ending in `.txt` is written in ORB-SLAM's `ORBvoc.txt` layout, anything else in the
//! native checksummed format. The same as `tvpr build-vocab --images FOLDER --out OUT -k K -L L`.

use std::path::PathBuf;
use std::sync::Arc;

use thermal_vpr::frame::is_image_file;
use thermal_vpr::preprocess::Role;
use thermal_vpr::vocabulary::{TrainParams, Vocabulary};
use thermal_vpr::{Error, NoProgress, PipelineSpec, Result};

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 2 {
        eprintln!("usage: build_vocab FOLDER OUT [K L] [PREPROCESS]");
        std::process::exit(2);
    }
    let (folder, out) = (PathBuf::from(&args[0]), PathBuf::from(&args[1]));
    let number = |i: usize, default: u32| -> Result<u32> {
        args.get(i).map_or(Ok(default), |s| {
            s.parse()
                .map_err(|_| Error::param("k/L", format!("'{s}' is not a number")))
        })
    };
    let params = TrainParams {
        k: number(2, 10)?,
        depth: number(3, 5)?,
        ..TrainParams::default()
    };
    let spec = PipelineSpec {
        preprocess: args.get(4).cloned().unwrap_or_else(|| "minmax".into()),
        ..PipelineSpec::default()
    };

    // The images, in name order.
    let mut images: Vec<PathBuf> = std::fs::read_dir(&folder)
        .map_err(|e| Error::io(&folder, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| is_image_file(p))
        .collect();
    images.sort();

    // Preprocess and describe them in parallel (files are decoded as they are described).
    let pipeline = spec.build(&[], &Default::default())?;
    let features = pipeline.features_all(&images[..], Role::Database, &NoProgress)?;
    let descriptors: Vec<_> = features.into_iter().map(|f| f.descriptors).collect();
    let total: usize = descriptors.iter().map(Vec::len).sum();

    // Cluster, weight, save (atomically).
    let vocabulary = Arc::new(Vocabulary::train(&descriptors, &params, &NoProgress)?);
    vocabulary.save_any(&out)?;
    println!(
        "{}: k = {}, L = {}, {} words from {total} descriptors of {} images",
        out.display(),
        vocabulary.k(),
        vocabulary.depth(),
        vocabulary.word_count(),
        images.len()
    );
    Ok(())
}
