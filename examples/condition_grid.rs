//! The condition study of issue 14 (its grid is fixed in `thermal_vpr::eval::condition_grid`):
//! place recognition on the synthetic town with queries on a third day at six hours, clear or
//! overcast, in two climates, plus fog, wet after rain and dew at 23:00 in late August; and
//! the STheReO cell (the valley in late August, 23:15 queries against 08:30 + 18:00) beside
//! afternoon → morning on the same world.
//!
//! ```text
//! cargo run --release --example condition_grid -- [--out data/condition-grid] [--cache .cache/grid] [--reduced]
//! ```
//!
//! Writes `grid.md`, `grid.json`, `heatmap.png`, `sthereo-cell.md` and `sthereo-cell.json`
//! into `--out`. Worlds and vocabularies are cached in `--cache`. `--reduced` runs the same
//! grid on tiny worlds (a check of the machinery, not a result).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use thermal_vpr::eval::condition_grid::{
    render_grid_markdown, render_sthereo_markdown, run_grid, run_sthereo_cell, GridConfig,
};
use thermal_vpr::progress::{Progress, ProgressEvent, Stage};

struct Log {
    start: Instant,
    last: AtomicU64,
}

impl Progress for Log {
    fn report(&self, e: &ProgressEvent<'_>) {
        if e.stage == Stage::WorldFrames && e.done == e.total {
            self.last.fetch_add(e.total, Ordering::Relaxed);
        }
        if e.done == e.total {
            eprintln!(
                "[{:6.0} s] {} {} ({} units)",
                self.start.elapsed().as_secs_f64(),
                e.task.unwrap_or("-"),
                e.stage.name(),
                e.total
            );
        }
    }
}

/// Writes `bytes` to `path`.
fn write(path: &Path, bytes: &[u8]) -> thermal_vpr::Result<()> {
    std::fs::write(path, bytes).map_err(|e| thermal_vpr::Error::io(path, e))
}

fn main() -> thermal_vpr::Result<()> {
    let mut out = PathBuf::from("data/condition-grid");
    let mut cache = PathBuf::from(".cache/grid");
    let mut reduced = false;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--out" => out = args.next().map(PathBuf::from).unwrap_or(out),
            "--cache" => cache = args.next().map(PathBuf::from).unwrap_or(cache),
            "--reduced" => reduced = true,
            other => {
                eprintln!("unknown argument {other:?}; see the example's doc comment");
                std::process::exit(2);
            }
        }
    }
    let config = if reduced {
        GridConfig::reduced(&cache)
    } else {
        GridConfig::standard(&cache)
    };
    std::fs::create_dir_all(&out).map_err(|e| thermal_vpr::Error::io(&out, e))?;
    let log = Log {
        start: Instant::now(),
        last: AtomicU64::new(0),
    };
    let grid = run_grid(&config, &log)?;
    let md = render_grid_markdown(&grid);
    print!("{md}");
    let json = serde_json::to_string_pretty(&grid)
        .map_err(|e| thermal_vpr::Error::format("grid.json", e.to_string()))?;
    write(&out.join("grid.md"), md.as_bytes())?;
    write(&out.join("grid.json"), json.as_bytes())?;
    thermal_vpr::eval::heat_map::write_heat_map(&grid, &out.join("heatmap.png"))?;
    let cell = run_sthereo_cell(&config, &log)?;
    let md = render_sthereo_markdown(&cell);
    print!("\n{md}");
    let json = serde_json::to_string_pretty(&cell)
        .map_err(|e| thermal_vpr::Error::format("sthereo-cell.json", e.to_string()))?;
    write(&out.join("sthereo-cell.md"), md.as_bytes())?;
    write(&out.join("sthereo-cell.json"), json.as_bytes())?;
    eprintln!(
        "grid and STheReO cell: {} cells in {:.0} s; {} frames rendered; wrote {}",
        grid.cells.len(),
        log.start.elapsed().as_secs_f64(),
        log.last.load(Ordering::Relaxed),
        out.display()
    );
    Ok(())
}
