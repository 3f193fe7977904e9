//! `tvpr apce --source DIR --translated DIR [--json]`: APCE between original frames and their
//! translations, paired by file name. Frames deeper than 8 bits (raw 14-bit) are min-max
//! rescaled first, as the paper's sources are the min-max 8-bit originals.

use std::path::{Path, PathBuf};

use rayon::prelude::*;
use thermal_vpr::eval::apce;
use thermal_vpr::preprocess::{Preprocessor, Rescale};
use thermal_vpr::{Error, GrayImage, Result, ThermalFrame};

/// Arguments of `tvpr apce`.
#[derive(clap::Args)]
pub struct Args {
    /// Folder of source (original night) images.
    #[arg(long)]
    source: PathBuf,
    /// Folder of translated images with the same file names.
    #[arg(long)]
    translated: PathBuf,
    /// Print JSON (value and per-threshold curve) instead of a line of text.
    #[arg(long)]
    json: bool,
}

fn load_8bit(path: &Path) -> Result<GrayImage> {
    let frame = ThermalFrame::load(path)?;
    if frame.bit_depth() <= 8 {
        let data = frame.counts().iter().map(|&v| v as u8).collect();
        return Ok(GrayImage::from_raw(frame.width(), frame.height(), data).expect("size"));
    }
    Rescale::MinMax.apply(&frame)
}

pub fn run(args: &Args) -> Result<()> {
    let sources = super::common::expand_images(std::slice::from_ref(&args.source))?;
    let mut pairs_paths = Vec::new();
    for s in &sources {
        let name = s.file_name().ok_or_else(|| {
            Error::param("source", format!("{} does not name a file", s.display()))
        })?;
        let t = args.translated.join(name);
        if !t.is_file() {
            return Err(Error::Dataset {
                path: t,
                reason: format!("no translation for {}", s.display()),
            });
        }
        pairs_paths.push((s.clone(), t));
    }
    let pairs: Vec<(GrayImage, GrayImage)> = pairs_paths
        .par_iter()
        .map(|(s, t)| {
            let (a, b) = (load_8bit(s)?, load_8bit(t)?);
            // Named here: the APCE itself only knows the images.
            if a.dimensions() != b.dimensions() {
                return Err(Error::param(
                    "translated",
                    format!(
                        "{} is {}x{} but its translation {} is {}x{}",
                        s.display(),
                        a.width(),
                        a.height(),
                        t.display(),
                        b.width(),
                        b.height()
                    ),
                ));
            }
            Ok((a, b))
        })
        .collect::<Result<_>>()?;
    let result = apce(&pairs)?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&result).expect("serialisable")
        );
    } else {
        println!("APCE {:.4} over {} image pairs", result.value, result.pairs);
    }
    Ok(())
}
