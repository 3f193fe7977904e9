"""Shared fixtures: small generated thermal frames and datasets (no data files needed), the
`tvpr` binary, and the real frames where THERMAL_VPR_DATA points at them."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path
from typing import List

import numpy as np
import pytest

import thermal_vpr as tv

REPO = Path(__file__).resolve().parents[2]


def texture(seed: int, height: int, width: int) -> np.ndarray:
    """A smooth random 14-bit scene: band-limited noise at several scales (an FFT filter),
    scaled to counts 4000–12000."""
    rng = np.random.default_rng(seed)
    fy = np.fft.fftfreq(height)[:, None]
    fx = np.fft.rfftfreq(width)[None, :]
    f = np.hypot(fy, fx)
    spectrum = np.fft.rfft2(rng.normal(size=(height, width)))
    field = np.zeros((height, width))
    for scale, weight in ((0.02, 1.0), (0.06, 0.6), (0.18, 0.35)):
        field += weight * np.fft.irfft2(spectrum * np.exp(-((f / scale) ** 2)), s=(height, width))
    field = (field - field.min()) / (field.max() - field.min())
    return (4000 + 8000 * field).astype(np.uint16)


def route(seed: int, n: int, height: int = 128, width: int = 160, step: int = 12,
          gain: float = 1.0, offset: float = 0.0, noise: float = 20.0, length: int = 0,
          noise_seed: int = 0) -> List[np.ndarray]:
    """The first `n` frames of a camera sliding along a strip of scene `seed` (long enough
    for `max(n, length)` frames), `step` pixels (one metre) apart; counts mapped by
    `gain`·c + `offset` (a different time of day) plus Gaussian noise drawn from
    `noise_seed`, clipped to 14 bits."""
    strip = texture(seed, height, width + step * max(n, length)).astype(np.float64)
    rng = np.random.default_rng(seed * 1000 + noise_seed)
    frames = []
    for i in range(n):
        c = strip[:, i * step:i * step + width] * gain + offset
        c = c + rng.normal(0.0, noise, c.shape)
        frames.append(np.clip(c, 0, 2**14 - 1).astype(np.uint16))
    return frames


@pytest.fixture(scope="session")
def frames() -> List[np.ndarray]:
    """Twelve consecutive frames of one route (128×160, uint16)."""
    return route(1, 12)


@pytest.fixture(scope="session")
def vocabulary() -> tv.Vocabulary:
    """A small k=6, L=3 vocabulary trained on another scene's frames."""
    orb = tv.Orb(500)
    descriptors = [orb.extract(tv.preprocess(f))[1] for f in route(7, 16)]
    return tv.Vocabulary.train(descriptors, k=6, L=3, seed=0, progress=False)


@pytest.fixture(scope="session")
def frame_dir(tmp_path_factory, frames) -> Path:
    """The `frames` fixture as 16-bit PNG files 0000.png … 0011.png."""
    d = tmp_path_factory.mktemp("frames")
    for i, f in enumerate(frames):
        tv.save_frame(d / f"{i:04d}.png", f)
    return d


def write_sequence(root: Path, name: str, frames: List[np.ndarray], x0: float = 0.0) -> None:
    """A sequence in the generic layout: frames/ and poses.csv, frame i at x = x0 + i m."""
    d = root / name / "frames"
    d.mkdir(parents=True)
    rows = ["file,x,y"]
    for i, f in enumerate(frames):
        tv.save_frame(d / f"{i:04d}.png", f)
        rows.append(f"{i:04d}.png,{x0 + i:.3f},0")
    (root / name / "poses.csv").write_text("\n".join(rows) + "\n")


@pytest.fixture(scope="session")
def dataset_dir(tmp_path_factory) -> Path:
    """A generic-layout dataset: `day` (database) and `night` (queries: the same route at
    low contrast and an offset) of scene 1, and `train` on scene 7."""
    root = tmp_path_factory.mktemp("dataset")
    write_sequence(root, "day", route(1, 20))
    write_sequence(root, "night", route(1, 20, gain=0.25, offset=6000, noise=15, noise_seed=1))
    write_sequence(root, "train", route(7, 20))
    return root


@pytest.fixture(scope="session")
def tvpr() -> Path:
    """The `tvpr` binary: $TVPR_BIN, else target/release/tvpr (built here if missing)."""
    explicit = os.environ.get("TVPR_BIN")
    if explicit:
        return Path(explicit)
    binary = REPO / "target" / "release" / "tvpr"
    if not binary.exists():
        cargo = shutil.which("cargo")
        if cargo is None:
            pytest.fail("the tvpr binary is not built and cargo is not on PATH")
        subprocess.run([cargo, "build", "--release", "--bin", "tvpr"], cwd=REPO, check=True)
    return binary


@pytest.fixture(scope="session")
def real_data() -> Path:
    """$THERMAL_VPR_DATA (the folder holding thermal/); skips when it is not set."""
    value = os.environ.get("THERMAL_VPR_DATA")
    if not value:
        pytest.skip("THERMAL_VPR_DATA is not set (the real thermal frames)")
    root = Path(value)
    if not (root / "thermal" / "fieldscale-drive").is_dir():
        pytest.fail(f"THERMAL_VPR_DATA={value} has no thermal/fieldscale-drive")
    return root
