"""Frames, preprocessors and ORB: arrays in and out, and their errors."""

import numpy as np
import pytest

import thermal_vpr as tv


def test_preprocess_specs_give_uint8_images(frames):
    f = frames[0]
    for spec in ["minmax", "percentile:1,99", "fixed:4000,12000", "clahe", "clahe:3,4x4", "histeq"]:
        image = tv.preprocess(f, spec)
        assert image.dtype == np.uint8 and image.shape == f.shape, spec
        assert image.flags.c_contiguous
    # min–max AGC maps the frame's minimum to 0 and its maximum to 255.
    image = tv.preprocess(f, "minmax")
    assert image.min() == 0 and image.max() == 255


def test_preprocessor_roles_and_shin_reference(frames):
    p = tv.Preprocessor("shin", reference=frames[:4])
    assert p.spec == "shin" and p.is_symmetric
    a = p.apply(frames[5], role="query")
    b = p.apply(frames[5], role="database")
    assert np.array_equal(a, b)
    assert "Shin" in p.name() or "shin" in p.name().lower()


def test_uint8_frames_and_non_contiguous_arrays(frames):
    f8 = (frames[0] >> 6).astype(np.uint8)
    assert tv.preprocess(f8).shape == f8.shape
    wide = np.zeros((128, 320), np.uint16)
    wide[:, ::2] = frames[0]
    view = wide[:, ::2]  # a strided view: copied, same answer
    assert not view.flags.c_contiguous
    assert np.array_equal(tv.preprocess(view), tv.preprocess(frames[0]))


def test_bad_frames_and_specs_raise_value_errors(frames):
    with pytest.raises(tv.InvalidArgumentError):
        tv.preprocess(np.zeros((4, 4, 3), np.uint16))
    with pytest.raises(ValueError):
        tv.preprocess(frames[0].astype(np.float32))
    with pytest.raises(ValueError, match="bits"):
        tv.preprocess(frames[0], bit_depth=8)  # counts above 255
    with pytest.raises(tv.ThermalVprError):
        tv.Preprocessor("no-such-preprocessor")
    with pytest.raises(ValueError):
        tv.preprocess(frames[0], "percentile:99,1")


def test_orb_keypoints_and_descriptors(frames):
    orb = tv.Orb(300)
    keypoints, descriptors = orb.extract(tv.preprocess(frames[0]))
    assert keypoints.dtype == tv.KEYPOINT_DTYPE
    assert descriptors.dtype == np.uint8 and descriptors.shape == (len(keypoints), 32)
    assert 50 < len(keypoints) <= 300
    assert ((keypoints["x"] >= 0) & (keypoints["x"] < 160)).all()
    assert ((keypoints["angle"] >= 0) & (keypoints["angle"] < 360)).all()
    # Deterministic.
    k2, d2 = orb.extract(tv.preprocess(frames[0]))
    assert np.array_equal(keypoints, k2) and np.array_equal(descriptors, d2)


def test_orb_on_a_flat_image_gives_empty_arrays():
    keypoints, descriptors = tv.Orb(500).extract(np.full((120, 160), 128, np.uint8))
    assert len(keypoints) == 0 and descriptors.shape == (0, 32)


def test_orb_modes_and_bad_parameters():
    assert tv.Orb(100, "opencv").n_features == 100
    with pytest.raises(ValueError):
        tv.Orb(100, "sift")
    with pytest.raises(ValueError):
        tv.Orb(0)


def test_frames_round_trip_through_png(tmp_path, frames):
    path = tmp_path / "f.png"
    tv.save_frame(path, frames[3])
    counts, depth = tv.load_frame(path)
    assert depth == 16 and counts.dtype == np.uint16
    assert np.array_equal(counts, frames[3])
    with pytest.raises(tv.FileError) as e:
        tv.load_frame(tmp_path / "missing.png")
    assert isinstance(e.value, OSError) and e.value.filename == str(tmp_path / "missing.png")
    (tmp_path / "bad.png").write_bytes(b"\x89PNG\r\n\x1a\n not really")
    with pytest.raises(tv.CorruptFileError):
        tv.load_frame(tmp_path / "bad.png")


def test_the_translator_spec_runs_the_shipped_model(frames):
    """`translator:MODEL[:symmetric|:asymmetric]` as in the CLI, through ONNX Runtime
    ($ORT_DYLIB_PATH, which scripts/test sets to the library it fetched)."""
    import os
    from conftest import REPO

    if not os.environ.get("ORT_DYLIB_PATH"):
        pytest.skip("ORT_DYLIB_PATH is not set (scripts/fetch-onnxruntime fetches the library)")
    model = REPO / "data" / "models" / "translator" / "translator.onnx"
    frame = np.tile(frames[0], (4, 4))[:512, :640]
    p = tv.Preprocessor(f"translator:{model}:asymmetric")
    assert not p.is_symmetric
    night = p.apply(frame, role="query")
    # The model sees the top 400 rows (the hood of the STheReO car is cropped away).
    assert night.dtype == np.uint8 and night.shape == (400, 640)
    assert np.array_equal(p.apply(frame, role="database"), tv.preprocess(frame, "minmax"))
    with pytest.raises(tv.ThermalVprError):
        tv.Preprocessor("translator:/no/such/model.onnx")
