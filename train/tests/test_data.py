"""Frame discovery, preprocessing (min-max to [-1, 1], resize) and random sampling."""

import numpy as np
import pytest
import torch

from conftest import write_png16
from thermal_translator.data import (
    DataError,
    DomainFrames,
    list_frames,
    minmax_to_signed,
    parse_size,
    preprocess,
    read_frame,
    resize,
    resolve_sources,
    top_crop_rows,
)


def test_png16_round_trip(tmp_path):
    a = np.arange(12 * 10, dtype=np.uint16).reshape(12, 10) * 500
    write_png16(tmp_path / "f.png", a)
    b = read_frame(tmp_path / "f.png")
    assert b.dtype == np.uint16 and np.array_equal(a, b)


def test_minmax_maps_extremes_to_minus_one_and_one():
    raw = np.array([[3000, 3500], [4000, 3250]], dtype=np.uint16)
    x = minmax_to_signed(raw)
    assert x.dtype == np.float32
    assert np.allclose(x, [[-1.0, 0.0], [1.0, -0.5]])


def test_flat_frame_is_finite_and_all_minus_one():
    x = minmax_to_signed(np.full((4, 5), 2900, dtype=np.uint16))
    assert np.isfinite(x).all() and np.all(x == -1.0)
    t = preprocess(np.full((8, 8), 7, dtype=np.uint16), (4, 4), channels=3)
    assert t.shape == (3, 4, 4) and torch.isfinite(t).all() and torch.all(t == -1.0)


def test_top_crop_keeps_the_top_rows_and_normalises_them_alone():
    assert top_crop_rows(512, 0.78125) == 400
    assert top_crop_rows(256, 0.78125) == 200
    assert top_crop_rows(10, None) == 10
    assert top_crop_rows(3, 0.01) == 1
    with pytest.raises(DataError):
        top_crop_rows(10, 0.0)
    with pytest.raises(DataError):
        top_crop_rows(10, 1.5)
    raw = np.random.default_rng(1).integers(2000, 3000, (32, 40)).astype(np.uint16)
    raw[20:] = 60000  # a hot "hood" below the kept rows
    x = preprocess(raw, (20, 40), top_crop=0.625)
    assert x.shape == (1, 20, 40)
    assert torch.equal(x[0], torch.from_numpy(minmax_to_signed(raw[:20])))


def test_preprocess_resizes_and_replicates():
    raw = np.random.default_rng(0).integers(2000, 5000, (64, 80)).astype(np.uint16)
    t1 = preprocess(raw, (32, 40), channels=1)
    t3 = preprocess(raw, (32, 40), channels=3)
    assert t1.shape == (1, 32, 40) and t3.shape == (3, 32, 40)
    assert torch.equal(t3[0], t1[0]) and torch.equal(t3[2], t1[0])
    assert t1.min() >= -1 and t1.max() <= 1
    # Same size: identity on the min-max image.
    same = preprocess(raw, (64, 80))
    assert torch.equal(same[0], torch.from_numpy(minmax_to_signed(raw)))


def test_antialiased_resize_averages_blocks():
    # A 2x downscale of a checkerboard with the triangle filter gives a flat mid value inside.
    x = torch.zeros(1, 8, 8)
    x[:, ::2, ::2] = 1
    x[:, 1::2, 1::2] = 1
    y = resize(x, (4, 4))
    assert torch.allclose(y[0, 1:-1, 1:-1], torch.full((2, 2), 0.5), atol=1e-6)


def test_parse_size():
    assert parse_size("128x160") == (128, 160)
    assert parse_size("64") == (64, 64)
    for bad in ("12x", "0x4", "axb", "1x2x3"):
        with pytest.raises(DataError):
            parse_size(bad)


def test_list_frames_sorts_numerically_and_subsamples(tmp_path):
    for stem in (9, 10, 100, 1, 2):
        write_png16(tmp_path / f"{stem}.png", np.zeros((2, 2)))
    (tmp_path / "notes.txt").write_text("x")
    assert [p.stem for p in list_frames(tmp_path)] == ["1", "2", "9", "10", "100"]
    assert [p.stem for p in list_frames(tmp_path, every=2)] == ["1", "9", "100"]
    with pytest.raises(DataError):
        list_frames(tmp_path, every=0)


def test_resolve_sources_sthereo_layout_and_plain_folders(tmp_path):
    seq = tmp_path / "root" / "synth_evening" / "image" / "stereo_thermal_14_left"
    write_png16(seq / "1000.png", np.zeros((4, 4)))
    plain = tmp_path / "plain"
    write_png16(plain / "0.png", np.zeros((4, 4)))
    got = resolve_sources(tmp_path / "root", f"synth_evening,{plain}")
    assert got == [seq, plain]
    with pytest.raises(DataError, match="no frames for 'missing'"):
        resolve_sources(tmp_path / "root", "missing")
    with pytest.raises(DataError):
        resolve_sources(None, "")


def test_domain_frames_load_and_sample(frames_dir):
    d = DomainFrames.load("day", [frames_dir / "day"], (32, 32), channels=1, every=2)
    assert len(d) == 3 and d.frames.shape == (3, 1, 32, 32)
    g = torch.Generator().manual_seed(0)
    b = d.sample(4, g, crop=(16, 24))
    assert b.shape == (4, 1, 16, 24)
    full = d.sample(2, g)
    assert full.shape == (2, 1, 32, 32)
    # Every sample is a (possibly flipped) frame from the set.
    for img in full:
        assert any(torch.equal(img, f) or torch.equal(img, f.flip(-1)) for f in d.frames)
    with pytest.raises(DataError):
        d.sample(1, g, crop=(64, 64))


def _triangle_weights(n_in: int, n_out: int) -> np.ndarray:
    """The README's resize rule: output i samples at c = (i + 0.5)·f, f = n_in/n_out; weight
    of source j is max(0, 1 − |j + 0.5 − c| / max(f, 1)), normalised per output pixel."""
    f = n_in / n_out
    s = max(f, 1.0)
    w = np.zeros((n_out, n_in))
    for i in range(n_out):
        c = (i + 0.5) * f
        for j in range(n_in):
            w[i, j] = max(0.0, 1.0 - abs(j + 0.5 - c) / s)
        w[i] /= w[i].sum()
    return w


@pytest.mark.parametrize("src,dst", [((37, 53), (16, 20)), ((512, 640), (256, 320)), ((10, 12), (23, 29))])
def test_resize_follows_the_documented_triangle_filter(src, dst):
    x = np.random.default_rng(1).uniform(-1, 1, src)
    want = _triangle_weights(src[0], dst[0]) @ x @ _triangle_weights(src[1], dst[1]).T
    got = resize(torch.from_numpy(x.astype(np.float32))[None], dst)[0].numpy()
    assert np.max(np.abs(got - want)) < 1e-5
