//! Helpers of the tests that run the `tvpr` binary (those with `required-features = ["cli"]`;
//! include with `#[path = "common/cli.rs"] mod cli;`, since `CARGO_BIN_EXE_tvpr` exists only
//! where the binary is built).
#![allow(dead_code)]

use std::path::Path;
use std::process::{Command, Output};

use thermal_vpr::ThermalFrame;

/// Runs `tvpr args` to completion.
pub fn tvpr(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tvpr"))
        .args(args)
        .output()
        .expect("run tvpr")
}

/// `tvpr args`, which must succeed (its standard error is the failure message).
pub fn tvpr_ok(args: &[&str]) -> Output {
    let out = tvpr(args);
    assert!(
        out.status.success(),
        "tvpr {}: {}",
        args.join(" "),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// A path as the `&str` an argument list takes.
pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A 160×128 14-bit frame of 4×4-pixel blocks of hashed intensity, another pattern per
/// `seed` (plenty of corners).
pub fn textured_frame(seed: u64) -> ThermalFrame {
    let (w, h) = (160u32, 128u32);
    let counts = (0..w * h)
        .map(|i| {
            let z = (((i % w) / 4) as u64) | (((i / w) / 4) as u64) << 16 | seed << 32;
            let z = (z ^ (z >> 30)).wrapping_mul(0xbf58476d1ce4e5b9);
            let z = (z ^ (z >> 27)).wrapping_mul(0x94d049bb133111eb);
            (3000 + (z >> 52) % 2000) as u16
        })
        .collect();
    ThermalFrame::new(w, h, 14, counts).unwrap()
}
