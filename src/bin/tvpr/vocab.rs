//! `tvpr vocab info V` and `tvpr vocab convert IN OUT`: any format thermal-vpr reads (by
//! content, or `--format`) to native, ORBvoc.txt or ORB-SLAM3 binary (by `--to`, or an
//! unambiguous extension of OUT).

use std::path::PathBuf;

use clap::Subcommand;
use thermal_vpr::vocabulary::{Vocabulary, VocabularyFormat};
use thermal_vpr::{Error, Result};

use super::common::parse_vocab_format;

/// Arguments of `tvpr vocab`.
#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    command: VocabCommand,
}

#[derive(Subcommand)]
enum VocabCommand {
    /// Print a vocabulary's parameters and size.
    Info {
        /// The vocabulary (any format read, see `vocab convert`).
        vocabulary: PathBuf,
        /// The vocabulary's format, when its content does not show it (as for `convert`).
        #[arg(long, value_parser = parse_vocab_format)]
        format: Option<VocabularyFormat>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Convert a vocabulary. Reads native, ORBvoc.txt, ORB-SLAM3 .bin, DBoW2 YAML, DBoW3 and
    /// fbow files, also gzip- or tar.gz-compressed, telling the format from the content.
    /// Writes native (.tvv), ORBvoc.txt (.txt) or ORB-SLAM3 binary (.bin), chosen by `--to`
    /// or by OUT's extension.
    Convert {
        /// The vocabulary to read.
        input: PathBuf,
        /// The vocabulary to write.
        output: PathBuf,
        /// The input's format, when its content does not show it: native, orbvoc,
        /// orbslam3-bin, dbow2-yaml, dbow3, fbow.
        #[arg(long, value_parser = parse_vocab_format)]
        format: Option<VocabularyFormat>,
        /// The output's format: native, orbvoc or orbslam3-bin (default: by OUT's extension,
        /// .tvv, .txt or .bin).
        #[arg(long, value_parser = parse_vocab_format)]
        to: Option<VocabularyFormat>,
    },
}

#[derive(serde::Serialize)]
struct Info {
    path: PathBuf,
    bytes: u64,
    k: u32,
    depth: u32,
    weighting: String,
    scoring: String,
    nodes: usize,
    words: usize,
    zero_weight_words: usize,
    fingerprint: String,
}

pub fn run(args: &Args) -> Result<()> {
    match &args.command {
        VocabCommand::Info {
            vocabulary,
            format,
            json,
        } => {
            let v = Vocabulary::load_as(vocabulary, *format)?;
            let bytes = std::fs::metadata(vocabulary)
                .map_err(|e| Error::io(vocabulary, e))?
                .len();
            let info = Info {
                path: vocabulary.clone(),
                bytes,
                k: v.k(),
                depth: v.depth(),
                weighting: format!("{:?}", v.weighting()),
                scoring: format!("{:?}", v.scoring()),
                nodes: v.node_count(),
                words: v.word_count(),
                zero_weight_words: v.word_weights().iter().filter(|&&w| w == 0.0).count(),
                fingerprint: format!("{:016x}", v.fingerprint()),
            };
            if *json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&info).expect("serialisable")
                );
            } else {
                println!(
                    "{}\n  k {}  L {}  weighting {}  scoring {}\n  {} nodes, {} words ({} with zero weight)\n  {} bytes, fingerprint {}",
                    info.path.display(),
                    info.k,
                    info.depth,
                    info.weighting,
                    info.scoring,
                    info.nodes,
                    info.words,
                    info.zero_weight_words,
                    info.bytes,
                    info.fingerprint
                );
            }
            Ok(())
        }
        VocabCommand::Convert {
            input,
            output,
            format,
            to,
        } => {
            let to = match to {
                Some(f) => *f,
                None => VocabularyFormat::from_extension(output).ok_or_else(|| {
                    Error::param(
                        "to",
                        format!(
                            "{}: cannot tell the output format from the extension; use .tvv \
                             (native), .txt (ORBvoc.txt) or .bin (ORB-SLAM3 binary), or give \
                             --to native|orbvoc|orbslam3-bin",
                            output.display()
                        ),
                    )
                })?,
            };
            // Checked before reading a possibly large input.
            if !to.is_writable() {
                return Err(Error::param(
                    "to",
                    format!(
                        "{} is read, not written; write native, orbvoc or orbslam3-bin",
                        to.description()
                    ),
                ));
            }
            super::common::check_output(output, [input.as_path()])?;
            let v = Vocabulary::load_as(input, *format)?;
            v.save_as(output, to)?;
            println!(
                "{} -> {} ({}, {} words)",
                input.display(),
                output.display(),
                to.description(),
                v.word_count()
            );
            Ok(())
        }
    }
}
