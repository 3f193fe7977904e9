//! Where a translator model runs: ONNX Runtime's CPU execution provider (the default) or its
//! CUDA execution provider.
//!
//! CUDA needs a GPU build of ONNX Runtime: the `onnxruntime-gpu` wheel
//! (`scripts/fetch-onnxruntime --gpu` puts its library in `third_party/onnxruntime-gpu/`),
//! with the CUDA and cuDNN libraries it was built against on the loader's path. A model asked
//! to run on CUDA where ONNX Runtime cannot register the CUDA provider (a CPU-only library, no
//! driver, no GPU, a bad device index) fails to load with an error that says so: it never
//! falls back to the CPU unnoticed.

use std::fmt;
use std::str::FromStr;

use crate::error::{Error, Result};

/// The environment variable that chooses the device where no option does
/// ([`ExecutionDevice::from_env`]): `cpu`, `cuda` or `cuda:N`.
pub const DEVICE_ENV: &str = "THERMAL_VPR_DEVICE";

/// An ONNX Runtime execution provider for translator models.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum ExecutionDevice {
    /// The CPU execution provider, with [`TranslatorOptions::threads`](super::TranslatorOptions::threads) threads.
    #[default]
    Cpu,
    /// The CUDA execution provider on GPU `device_id` (0 for `cuda`).
    Cuda {
        /// The CUDA device index.
        device_id: i32,
    },
}

impl ExecutionDevice {
    /// The device named by [`DEVICE_ENV`], `None` when it is unset or empty. Errors:
    /// [`Error::InvalidParameter`] for a value that does not parse.
    pub fn from_env() -> Result<Option<Self>> {
        match std::env::var(DEVICE_ENV) {
            Ok(v) if !v.trim().is_empty() => v.parse().map(Some),
            _ => Ok(None),
        }
    }
}

impl fmt::Display for ExecutionDevice {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Cpu => f.write_str("cpu"),
            Self::Cuda { device_id: 0 } => f.write_str("cuda"),
            Self::Cuda { device_id } => write!(f, "cuda:{device_id}"),
        }
    }
}

impl FromStr for ExecutionDevice {
    type Err = Error;

    /// `cpu`, `cuda` or `cuda:N` (N ≥ 0), case-insensitive.
    fn from_str(s: &str) -> Result<Self> {
        let t = s.trim().to_ascii_lowercase();
        let bad = || {
            Error::param(
                "device",
                format!("'{s}' is not cpu, cuda or cuda:N (N a device index ≥ 0)"),
            )
        };
        match t.as_str() {
            "cpu" => Ok(Self::Cpu),
            "cuda" => Ok(Self::Cuda { device_id: 0 }),
            _ => match t.strip_prefix("cuda:") {
                Some(n) => match n.parse::<i32>() {
                    Ok(device_id) if device_id >= 0 => Ok(Self::Cuda { device_id }),
                    _ => Err(bad()),
                },
                None => Err(bad()),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_prints() {
        for (text, d) in [
            ("cpu", ExecutionDevice::Cpu),
            ("CUDA", ExecutionDevice::Cuda { device_id: 0 }),
            (" cuda:2 ", ExecutionDevice::Cuda { device_id: 2 }),
        ] {
            let got: ExecutionDevice = text.parse().unwrap();
            assert_eq!(got, d);
            assert_eq!(got.to_string().parse::<ExecutionDevice>().unwrap(), d);
        }
        for bad in ["gpu", "cuda:", "cuda:-1", "cuda:x", ""] {
            let e = bad.parse::<ExecutionDevice>().unwrap_err();
            assert!(e.to_string().contains("cpu, cuda or cuda:N"), "{e}");
        }
        assert_eq!(ExecutionDevice::default(), ExecutionDevice::Cpu);
    }
}
