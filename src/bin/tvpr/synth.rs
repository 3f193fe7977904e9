//! `tvpr synth`: generate a synthetic thermal world and write its traversals in the STheReO
//! layout.

use std::path::PathBuf;
use std::sync::Mutex;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use thermal_vpr::progress::{ProgressEvent, Stage};
use thermal_vpr::synth::{
    contact_sheet, parse_drives, reference_frames, write_sthereo, Climate, ClimateName, Drive,
    SceneKind, SheetParams, World, WorldParams,
};

/// Arguments of `tvpr synth`.
#[derive(clap::Args, Debug, Clone)]
pub struct SynthArgs {
    /// Output folder (created if missing); one sequence folder per time of day goes inside.
    #[arg(long)]
    pub out: PathBuf,
    /// Seed of the world (same seed and options → byte-identical files) [default: 1, or the
    /// seed in --params].
    #[arg(long)]
    pub seed: Option<u64>,
    /// Start from the parameters in this JSON file (a `WorldParams` object, e.g. the
    /// "params" field of a world.json); the other options override it.
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// The scene: town (a street grid) or valley (a two-lane road through forested hills)
    /// [default: town, or the scene in --params].
    #[arg(long)]
    pub scene: Option<SceneKind>,
    /// Minimum route length in metres [default: 1500, or 1000 with --demo].
    #[arg(long)]
    pub length_m: Option<f64>,
    /// Comma-separated times of day, one traversal each: morning (09:00), afternoon (15:00),
    /// evening (20:00), HH:MM or a decimal hour.
    #[arg(long, default_value = "morning,afternoon,evening")]
    pub times: String,
    /// The climate: october-dry (mid-October, dry: the original world) or sthereo-august
    /// (late August in Daejeon, humid: STheReO's recording days) [default: october-dry, or
    /// the climate in --params].
    #[arg(long)]
    pub climate: Option<ClimateName>,
    /// The day of each traversal (comma-separated, one for all or one per time; 0 is the
    /// climate's day 0, days may be negative): each day has its own air and humidity.
    #[arg(long, default_value = "")]
    pub days: String,
    /// The sky of each traversal's day: clear, cirrus, overcast[:BASE_M] (default base
    /// 500 m) or fog[:VISIBILITY_M] (night fog, default 200 m); one for all or one per time.
    #[arg(long, default_value = "")]
    pub sky: String,
    /// The surfaces: natural (dew as the energy balance leaves it), dry (no condensation) or
    /// wet:HH:MM (after a shower that ended at HH:MM on the traversal's day); one for all or
    /// one per time.
    #[arg(long, default_value = "")]
    pub surface: String,
    /// The demo size: a 1 km route with a frame about every 2 m (4 Hz).
    #[arg(long)]
    pub demo: bool,
    /// Frame rate in Hz [default: 10, or 4 with --demo].
    #[arg(long)]
    pub frame_rate: Option<f64>,
    /// Mean driving speed in m/s [default: 8].
    #[arg(long)]
    pub speed: Option<f64>,
    /// Frame size WxH (intrinsics scaled from STheReO's 640x512).
    #[arg(long, value_parser = parse_size)]
    pub size: Option<(u32, u32)>,
    /// Leave the ego car's hood out of view.
    #[arg(long)]
    pub no_hood: bool,
    /// Prefix of the sequence folder names (`<prefix>_morning`, ...).
    #[arg(long, default_value = "synth")]
    pub prefix: String,
    /// Also write a contact sheet (8-bit PNG): 4 places along the route (rows) at each time
    /// (columns), each frame min–max normalised, cells 256 px wide.
    #[arg(long)]
    pub contact_sheet: Option<PathBuf>,
    /// With --contact-sheet: do not generate, read the sequences already in --out.
    #[arg(long, requires = "contact_sheet")]
    pub sheet_only: bool,
    /// With --contact-sheet: a last column of frames from this folder (one per row, spread
    /// over its files), e.g. real frames of the camera.
    #[arg(long, requires = "contact_sheet")]
    pub sheet_reference: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("{s:?} is not WxH"))?;
    let w: u32 = w.parse().map_err(|_| format!("{s:?} is not WxH"))?;
    let h: u32 = h.parse().map_err(|_| format!("{s:?} is not WxH"))?;
    Ok((w, h))
}

impl SynthArgs {
    /// The world parameters these arguments describe.
    pub fn params(&self) -> thermal_vpr::Result<WorldParams> {
        let mut p = match &self.params {
            Some(path) => {
                let text =
                    std::fs::read_to_string(path).map_err(|e| thermal_vpr::Error::io(path, e))?;
                let value: serde_json::Value = serde_json::from_str(&text).map_err(|e| {
                    thermal_vpr::Error::format(path.display().to_string(), e.to_string())
                })?;
                let value = value.get("params").cloned().unwrap_or(value);
                let p = serde_json::from_value::<WorldParams>(value).map_err(|e| {
                    thermal_vpr::Error::format(path.display().to_string(), e.to_string())
                })?;
                // The file's own values are checked here, so that an error names it; the
                // options below are checked with the world.
                p.validate().map_err(|e| {
                    thermal_vpr::Error::format(path.display().to_string(), e.to_string())
                })?;
                p
            }
            None if self.demo => WorldParams::demo(1),
            None => WorldParams::default(),
        };
        if self.demo && self.params.is_some() {
            let d = WorldParams::demo(p.seed);
            p.length_m = d.length_m;
            p.frame_rate_hz = d.frame_rate_hz;
        }
        if let Some(s) = self.seed {
            p.seed = s;
        }
        if let Some(k) = self.scene {
            p.scene = k;
        }
        if let Some(l) = self.length_m {
            p.length_m = l;
        }
        if let Some(r) = self.frame_rate {
            p.frame_rate_hz = r;
        }
        if let Some(v) = self.speed {
            p.speed_m_s = v;
        }
        if let Some((w, h)) = self.size {
            p.camera = p.camera.scaled(w, h);
        }
        if self.no_hood {
            p.camera.hood = false;
        }
        if let Some(c) = self.climate {
            p.climate = Climate::named(c);
        }
        Ok(p)
    }

    /// The drives these arguments describe.
    pub fn drives(&self) -> thermal_vpr::Result<Vec<Drive>> {
        parse_drives(&self.times, &self.days, &self.sky, &self.surface)
    }
}

/// Runs `tvpr synth`.
pub fn run(args: &SynthArgs) -> thermal_vpr::Result<()> {
    let times = args.drives()?;
    // Every argument is checked before the world is generated.
    super::common::check_output_folder(&args.out, "out")?;
    args.params()?.validate()?;
    if let Some(sheet) = &args.contact_sheet {
        thermal_vpr::atomic::check_output(sheet)?;
    }
    if !args.sheet_only {
        generate(args, &times)?;
    }
    if let Some(path) = &args.contact_sheet {
        let names: Vec<String> = times
            .iter()
            .map(|t| format!("{}_{}", args.prefix, t.name()))
            .collect();
        let mut sheet_params = SheetParams::default();
        if let Some(dir) = &args.sheet_reference {
            sheet_params.reference = reference_frames(dir, sheet_params.places)?;
        }
        let sheet = contact_sheet(&args.out, &names, &sheet_params)?;
        thermal_vpr::frame::save_gray_png(&sheet, path)?;
        if !args.quiet {
            eprintln!(
                "contact sheet {} ({}x{}): rows = places, columns = {}{}",
                path.display(),
                sheet.width(),
                sheet.height(),
                names.join(", "),
                args.sheet_reference
                    .as_ref()
                    .map(|d| format!(", frames of {}", d.display()))
                    .unwrap_or_default()
            );
        }
    }
    Ok(())
}

fn generate(args: &SynthArgs, times: &[Drive]) -> thermal_vpr::Result<()> {
    let params = args.params()?;
    let t0 = Instant::now();
    let world = World::generate(&params)?;
    let t_world = t0.elapsed().as_secs_f64();
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        let b = ProgressBar::new(0);
        b.set_style(
            ProgressStyle::with_template(
                "{msg:28} [{bar:40}] {pos}/{len} {elapsed_precise} eta {eta}",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        b
    };
    let bar = Mutex::new(bar);
    let report = |e: &ProgressEvent<'_>| {
        let b = bar.lock().expect("progress bar lock");
        let message = match e.task {
            Some(t) if e.stage == Stage::WorldFrames => t.to_string(),
            _ => e.stage.name().to_string(),
        };
        if b.message() != message {
            b.set_message(message);
        }
        b.set_length(e.total);
        b.set_position(e.done);
    };
    let summary = write_sthereo(&world, &args.out, times, &args.prefix, &report)?;
    bar.lock().expect("progress bar lock").finish_and_clear();
    if !args.quiet {
        let total: usize = summary.sequences.iter().map(|s| s.frames).sum();
        let render: f64 = summary.sequences.iter().map(|s| s.seconds).sum();
        eprintln!(
            "world: {} scene ({}), {:.0} m route, {} buildings, {} trees, {} texels ({t_world:.1} s); thermal {:.1} s; {} frames in {:.1} s ({:.1} ms/frame)",
            params.scene,
            params.climate.name,
            world.route_length(),
            world.town.buildings.len(),
            world.town.trees.len(),
            world.atlas.n_texels,
            summary.thermal_seconds,
            total,
            render,
            1000.0 * render / total.max(1) as f64
        );
        for s in &summary.sequences {
            eprintln!(
                "  {}: {} frames",
                args.out.join(&s.name).display(),
                s.frames
            );
        }
    }
    Ok(())
}
