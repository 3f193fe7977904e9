"""Unpaired night/day thermal frames: discovery, preprocessing and random sampling.

Layout. A domain is a list of sources; each source is either a sequence name under a root
with the STheReO layout ``<root>/<sequence>/image/stereo_thermal_14_left/*.png`` or a folder
holding PNG frames directly. Frames are sorted by their numeric stem (STheReO names frames by
their nanosecond timestamp) or by name, and every N-th frame is kept (the paper keeps every
10th, Appendix 6.1.1).

Preprocessing (identical for training and inference; the Rust translator preprocessor must do
the same, see ``train/README.md``):

0. Optionally a top crop: only the top ``round(top_crop · H0)`` rows of the raw frame are kept
   (at least one), as the paper's STheReO script keeps the top 640×400 of the 640×512 frames
   (``top_crop = 0.78125``), which leaves the ego car's hood out. Every later step sees the
   cropped frame only; the translation is of the cropped frame.
1. Per-image min-max of the raw counts at full resolution, in double precision:
   ``u = (I − min) / (max − min)``, then ``x = 2u − 1`` as float32 in [−1, 1]. A flat frame
   (``max == min``) becomes all −1, i.e. u = 0 everywhere, as OpenCV's ``normalize``
   (NORM_MINMAX) and the crate's min-max AGC map a flat frame to all zeros.
2. Resize to the model resolution H×W with the antialiased bilinear (triangle) filter of
   ``torch.nn.functional.interpolate(mode='bilinear', align_corners=False, antialias=True)``
   (half-pixel centres; for a downscale by f the triangle is f pixels wide on each side,
   weights normalised to sum 1; an identity when the size is unchanged).
3. ``channels = 3`` replicates the gray image to three channels (the paper's input).

Training alone adds a random crop (when ``crop`` is smaller than the resolution, at the same
scale) and a random horizontal flip.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from PIL import Image

#: Sub-folder of a STheReO sequence that holds the left 14-bit thermal frames.
STHEREO_THERMAL_DIR = Path("image") / "stereo_thermal_14_left"

_IMAGE_SUFFIXES = (".png", ".tif", ".tiff")


class DataError(ValueError):
    """A dataset location or frame that cannot be used, with the reason."""


def read_frame(path: str | os.PathLike) -> np.ndarray:
    """Read one frame as a 2-D array of raw counts (uint16 for 16-bit PNG/TIFF; colour images
    are converted to 8-bit gray first)."""
    with Image.open(path) as im:
        if im.mode in ("RGB", "RGBA", "P", "LA", "CMYK", "YCbCr"):
            im = im.convert("L")
        arr = np.array(im)
    if arr.ndim != 2:
        raise DataError(f"{path}: expected a single-channel image, got shape {arr.shape}")
    if arr.size == 0:
        raise DataError(f"{path}: empty image")
    return arr


def minmax_to_signed(raw: np.ndarray) -> np.ndarray:
    """Per-image min-max of raw counts to float32 in [−1, 1]; a flat frame gives all −1."""
    a = np.asarray(raw, dtype=np.float64)
    lo = float(a.min())
    hi = float(a.max())
    if not np.isfinite(lo) or not np.isfinite(hi):
        raise DataError("frame contains non-finite values")
    if hi > lo:
        u = (a - lo) / (hi - lo)
    else:
        u = np.zeros_like(a)
    return (u * 2.0 - 1.0).astype(np.float32)


def parse_size(text: str) -> tuple[int, int]:
    """Parse ``"HxW"`` (or a single ``"N"`` for N×N) into (H, W)."""
    parts = text.lower().replace("×", "x").split("x")
    try:
        if len(parts) == 1:
            h = w = int(parts[0])
        elif len(parts) == 2:
            h, w = int(parts[0]), int(parts[1])
        else:
            raise ValueError
    except ValueError:
        raise DataError(f"bad size {text!r}: expected HxW, e.g. 128x160") from None
    if h <= 0 or w <= 0:
        raise DataError(f"bad size {text!r}: sides must be positive")
    return h, w


def resize(x: torch.Tensor, size: tuple[int, int]) -> torch.Tensor:
    """Antialiased bilinear resize of [..., H, W] float32 to ``size`` (see module docs)."""
    if tuple(x.shape[-2:]) == tuple(size):
        return x
    lead = x.shape[:-2]
    y = x.reshape(1, -1, *x.shape[-2:])
    y = F.interpolate(y, size=size, mode="bilinear", align_corners=False, antialias=True)
    return y.reshape(*lead, *size)


def top_crop_rows(height: int, top_crop: float | None) -> int:
    """Rows kept by a top crop of fraction ``top_crop`` of a frame ``height`` rows high:
    ``round(top_crop · height)`` (half away from zero), at least 1; all rows for None."""
    if top_crop is None:
        return height
    if not (0.0 < top_crop <= 1.0):
        raise DataError(f"top crop must be in (0, 1], got {top_crop}")
    return max(1, min(height, int(np.floor(top_crop * height + 0.5))))


def preprocess(
    raw: np.ndarray, resolution: tuple[int, int], channels: int = 1, top_crop: float | None = None
) -> torch.Tensor:
    """Raw counts [H0, W0] → model input [channels, H, W] float32 in [−1, 1]."""
    if channels not in (1, 3):
        raise DataError(f"channels must be 1 or 3, got {channels}")
    raw = raw[: top_crop_rows(raw.shape[0], top_crop)]
    x = torch.from_numpy(minmax_to_signed(raw))[None]
    x = resize(x, resolution).clamp_(-1.0, 1.0)
    if channels == 3:
        x = x.expand(3, -1, -1).contiguous()
    return x


def _frame_key(p: Path):
    return (0, int(p.stem), "") if p.stem.isdigit() else (1, 0, p.name)


def list_frames(folder: str | os.PathLike, every: int = 1) -> list[Path]:
    """The image files directly in ``folder``, in frame order, keeping every ``every``-th."""
    folder = Path(folder)
    if every < 1:
        raise DataError(f"every must be ≥ 1, got {every}")
    if not folder.is_dir():
        raise DataError(f"{folder}: not a folder")
    files = [p for p in folder.iterdir() if p.suffix.lower() in _IMAGE_SUFFIXES and p.is_file()]
    files.sort(key=_frame_key)
    return files[::every]


def resolve_sources(root: str | os.PathLike | None, names: str | list[str]) -> list[Path]:
    """Turn ``--night``/``--day`` values into frame folders: each comma-separated name is a
    sequence under ``root`` (STheReO layout) if that exists, else a folder of frames."""
    if isinstance(names, str):
        names = [n for n in (s.strip() for s in names.split(",")) if n]
    if not names:
        raise DataError("no sequence or folder given")
    out = []
    for name in names:
        candidates = []
        if root is not None:
            candidates.append(Path(root) / name / STHEREO_THERMAL_DIR)
            candidates.append(Path(root) / name)
        candidates.append(Path(name))
        for c in candidates:
            if c.is_dir() and list_frames(c):
                out.append(c)
                break
        else:
            tried = ", ".join(str(c) for c in candidates)
            raise DataError(f"no frames for {name!r} (tried {tried})")
    return out


@dataclass
class DomainFrames:
    """All preprocessed frames of one domain, held in memory as [N, C, H, W] float32."""

    name: str
    frames: torch.Tensor
    paths: list[Path]

    @classmethod
    def load(
        cls,
        name: str,
        folders: list[Path],
        resolution: tuple[int, int],
        channels: int = 1,
        every: int = 1,
        limit: int | None = None,
        top_crop: float | None = None,
    ) -> "DomainFrames":
        paths: list[Path] = []
        for folder in folders:
            paths += list_frames(folder, every)
        if limit is not None:
            paths = paths[:limit]
        if not paths:
            raise DataError(f"domain {name}: no frames in {', '.join(map(str, folders))}")
        frames = torch.stack([preprocess(read_frame(p), resolution, channels, top_crop) for p in paths])
        return cls(name, frames, paths)

    def __len__(self) -> int:
        return self.frames.shape[0]

    def sample(
        self,
        batch: int,
        gen: torch.Generator,
        crop: tuple[int, int] | None = None,
        flip: bool = True,
    ) -> torch.Tensor:
        """A random batch [batch, C, h, w] with a random crop of size ``crop`` (None: the full
        frame) and a random horizontal flip per image."""
        idx = torch.randint(len(self), (batch,), generator=gen)
        h, w = self.frames.shape[-2:]
        ch, cw = crop if crop is not None else (h, w)
        if ch > h or cw > w:
            raise DataError(f"crop {ch}x{cw} larger than the resolution {h}x{w}")
        out = []
        for i in idx.tolist():
            top = int(torch.randint(h - ch + 1, (1,), generator=gen))
            left = int(torch.randint(w - cw + 1, (1,), generator=gen))
            x = self.frames[i, :, top : top + ch, left : left + cw]
            if flip and bool(torch.rand((), generator=gen) < 0.5):
                x = x.flip(-1)
            out.append(x)
        return torch.stack(out)
