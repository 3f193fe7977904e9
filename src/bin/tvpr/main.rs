//! `tvpr`: the thermal-vpr command-line tool.
//!
//! Every subcommand lives in its own file and only composes the library. Errors are printed
//! as one line (`error: ...`) with exit status 1; bad usage exits with status 2 (clap).

mod apce;
mod build_vocab;
mod common;
mod demo;
mod eval;
mod extract;
mod index;
mod preprocess;
mod query;
#[cfg(feature = "onnx")]
mod select_style;
mod sensor_stats;
mod synth;
mod vocab;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Place recognition on thermal-infrared images.
#[derive(Parser)]
#[command(name = "tvpr", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Extract ORB features from raw thermal frames and report counts and times.
    Extract(extract::Args),
    /// Convert one raw thermal frame to an 8-bit PNG with a preprocessor.
    Preprocess(preprocess::Args),
    /// Train a vocabulary on the ORB descriptors of a set of images.
    BuildVocab(build_vocab::Args),
    /// Inspect or convert a vocabulary (native, ORBvoc.txt, ORB-SLAM3 .bin; DBoW2, DBoW3 and
    /// fbow read).
    Vocab(vocab::Args),
    /// Build a keyframe database from images.
    Index(index::Args),
    /// Query a database with images (files, folders or globs), one line per image.
    Query(query::Args),
    /// APCE (edge consistency) between original frames and their translations.
    Apce(apce::Args),
    /// The Table 1 study on a generated synthetic world, from nothing (the README's command).
    Demo(demo::Args),
    /// The Table 1 study: top-N recall, precision-recall and APCE per preprocessor.
    Eval(eval::Args),
    /// Choose a MUNIT translator's style code on a validation split and store it beside the
    /// model as its default.
    #[cfg(feature = "onnx")]
    SelectStyle(select_style::Args),
    /// Generate a synthetic thermal world and write it in the STheReO layout.
    Synth(synth::SynthArgs),
    /// Measure a camera's noise on a folder of raw frames: temporal σ, static-pattern σ,
    /// column σ and frame range.
    SensorStats(sensor_stats::Args),
}

fn main() -> ExitCode {
    restore_sigpipe();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Extract(args) => extract::run(&args),
        Command::Preprocess(args) => preprocess::run(&args),
        Command::Apce(args) => apce::run(&args),
        Command::BuildVocab(args) => build_vocab::run(&args),
        Command::Vocab(args) => vocab::run(&args),
        Command::Index(args) => index::run(&args),
        Command::Query(args) => match query::run(&args) {
            Ok(true) => Ok(()),
            Ok(false) => return ExitCode::FAILURE,
            Err(e) => Err(e),
        },
        Command::Demo(args) => demo::run(&args),
        Command::Eval(args) => eval::run(&args),
        #[cfg(feature = "onnx")]
        Command::SelectStyle(args) => select_style::run(&args),
        Command::Synth(args) => synth::run(&args),
        Command::SensorStats(args) => sensor_stats::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Lets a closed standard output end the process as it ends `cat` or `grep` (`tvpr vocab info
/// V | head`): Rust programs start with SIGPIPE ignored, so a write to a closed pipe is an
/// error, which `println!` turns into a panic. With the default action restored, the kernel
/// ends the process at that write, silently (exit status 141 in a shell).
fn restore_sigpipe() {
    #[cfg(unix)]
    // SAFETY: setting a signal's disposition to its default before any thread is started;
    // no handler runs Rust code.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}
