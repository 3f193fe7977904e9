//! `tvpr demo`: the Table 1 study on the synthetic world (see `thermal_vpr::eval::demo`), by
//! default on the STheReO cell (the valley in late August, 23:15 queries against 08:30 +
//! 18:00), or on the original mid-October town with `--world october`: generates or reuses
//! the evaluation and training worlds, evaluates every classical preprocessor and, when a
//! model is in `data/models/`, the translator rows; prints the table and writes the report
//! files.

use std::path::PathBuf;

use super::common::parse_device;
use thermal_vpr::eval::{write_outputs, Demo, DemoConfig};
use thermal_vpr::preprocess::ExecutionDevice;
use thermal_vpr::Result;

use super::eval::Bars;

/// Arguments of `tvpr demo`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Cache folder for the generated worlds and trained vocabularies.
    #[arg(long, default_value = ".cache/demo")]
    cache: PathBuf,
    /// Output folder for report.md, results.json, pr.png and the retrievals [default:
    /// CACHE/report].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Folder searched for translator models (*.onnx, and one level of subfolders).
    #[arg(long, default_value = "data/models")]
    models: PathBuf,
    /// The reduced size of the tests (320x256 frames, 300 m route): a quick look.
    #[arg(long)]
    quick: bool,
    /// Which world: sthereo (the STheReO cell: the valley in late August, 23:15 queries
    /// against 08:30 + 18:00 on other days) or october (the original town on one
    /// mid-October day, 20:00 queries against 09:00 + 15:00).
    #[arg(long, value_enum, default_value_t = DemoWorld::Sthereo)]
    world: DemoWorld,
    /// Worker threads, 1 to 1024 [default: all cores].
    #[arg(long, value_parser = super::common::parse_threads)]
    threads: Option<usize>,
    /// The ONNX Runtime library (file or folder) for translator rows.
    #[arg(long)]
    onnxruntime: Option<PathBuf>,
    /// Where translator models run: cpu (default) or cuda[:N] (needs the GPU build of ONNX
    /// Runtime: scripts/fetch-onnxruntime --gpu); default: THERMAL_VPR_DEVICE, else cpu.
    #[arg(long, value_name = "DEVICE", value_parser = parse_device)]
    device: Option<ExecutionDevice>,
    /// No progress bars.
    #[arg(long)]
    quiet: bool,
}

/// The demo's worlds.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
enum DemoWorld {
    /// The STheReO cell.
    Sthereo,
    /// The original mid-October town.
    October,
}

pub fn run(args: &Args) -> Result<()> {
    let mut config = match args.world {
        DemoWorld::Sthereo => DemoConfig::standard(&args.cache),
        DemoWorld::October => DemoConfig::october(&args.cache),
    };
    if args.quick {
        config = config.reduce();
    }
    config.models_dir = Some(args.models.clone());
    config.threads = args.threads;
    // The configuration's translator options keep their cache folder (<cache>/translations).
    config.translator.onnxruntime = args.onnxruntime.clone();
    config.translator.device = super::common::device(args.device)?;
    // The output folder is checked before minutes of work, not after.
    if let Some(out) = &args.out {
        super::common::check_output_folder(out, "out")?;
    }
    super::common::check_output_folder(&args.cache, "cache")?;
    let demo = Demo::new(config)?;
    let bars = Bars::new(args.quiet);
    let outcome = demo.run(&bars);
    bars.finish();
    let outcome = outcome?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.cache.join("report"));
    write_outputs(&outcome.result, &out)?;
    print!("{}", outcome.render());
    let t = &outcome.timings;
    let cached = |c: bool| if c { "cached" } else { "generated" };
    println!(
        "\n{:.1} s (evaluation world {} {:.1} s, training world {} {:.1} s, study {:.1} s); \
         report in {}",
        t.total_s,
        cached(t.world_cached),
        t.world_s,
        cached(t.training_world_cached),
        t.training_world_s,
        t.study_s,
        out.join("report.md").display()
    );
    Ok(())
}
