//! `tvpr preprocess <in> <out.png> --preprocess SPEC`: one raw frame to an 8-bit PNG.

use std::path::PathBuf;

use super::common::parse_device;
use thermal_vpr::preprocess::ExecutionDevice;
use thermal_vpr::preprocess::{Role, TranslatorOptions};
use thermal_vpr::{Result, ThermalFrame};

/// Arguments of `tvpr preprocess`.
#[derive(clap::Args)]
pub struct Args {
    /// The raw thermal frame (16- or 8-bit PNG or TIFF).
    input: PathBuf,
    /// The 8-bit PNG to write.
    output: PathBuf,
    /// minmax | percentile:LO,HI | fixed:LO,HI | shin:mean=M,std=S | shin:ref=FILE | clahe[:CLIP[,TXxTY]] | histeq | translator:MODEL[:symmetric|:asymmetric][:style=FILE|SEED|NAME]
    #[arg(long, short, default_value = "minmax")]
    preprocess: String,
    /// Process the frame as a query or a database frame (matters for an asymmetric translator).
    #[arg(long, value_enum, default_value = "query")]
    role: RoleArg,
    /// The ONNX Runtime library (file or folder) for translator specs; default: THERMAL_VPR_ORT,
    /// ORT_DYLIB_PATH, third_party/onnxruntime/, the onnxruntime Python package.
    #[arg(long, value_name = "PATH")]
    onnxruntime: Option<PathBuf>,
    /// Where translator models run: cpu (default) or cuda[:N] (needs the GPU build of ONNX
    /// Runtime: scripts/fetch-onnxruntime --gpu); default: THERMAL_VPR_DEVICE, else cpu.
    #[arg(long, value_name = "DEVICE", value_parser = parse_device)]
    device: Option<ExecutionDevice>,
    /// ONNX Runtime threads for translator specs.
    #[arg(long, default_value_t = 2, value_parser = super::common::parse_threads)]
    threads: usize,
    /// Largest image decoded, in pixels (width x height).
    #[arg(long, default_value_t = thermal_vpr::frame::DEFAULT_MAX_PIXELS, value_parser = super::common::parse_max_pixels)]
    max_pixels: u64,
}

/// The `--role` values.
#[derive(Clone, Copy, clap::ValueEnum)]
enum RoleArg {
    Query,
    Database,
}

pub fn run(args: &Args) -> Result<()> {
    super::common::check_output(&args.output, [args.input.as_path()])?;
    let frame = ThermalFrame::load_limited(&args.input, args.max_pixels)?;
    let options = TranslatorOptions {
        onnxruntime: args.onnxruntime.clone(),
        device: super::common::device(args.device)?,
        threads: args.threads,
        ..TranslatorOptions::default()
    };
    let pair = super::common::build_preprocessor(&args.preprocess, &[&frame], &options)?;
    let role = match args.role {
        RoleArg::Query => Role::Query,
        RoleArg::Database => Role::Database,
    };
    let image = pair.for_role(role).apply(&frame)?;
    thermal_vpr::frame::save_gray_png(&image, &args.output)
}
