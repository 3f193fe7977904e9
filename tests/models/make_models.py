#!/usr/bin/env python3
"""Builds the tiny ONNX test models of tests/translator.rs and their reference outputs.

Run from the repository root with onnx 1.23.2, onnxruntime 1.31.1, numpy and pillow:

    python3 -m venv .venv && .venv/bin/pip install onnx==1.23.2 onnxruntime==1.31.1 numpy pillow
    .venv/bin/python tests/models/make_models.py

The output is deterministic (fixed seeds); the files are committed, so the Rust tests need
none of these packages. Models (opset 17, IR 8, a few KB each):

  munit_gray.onnx      x [1,1,64,80], s [1,8,1,1] -> y [1,1,64,80]; Conv, explicit instance
                       norm (ReduceMean/Sub/Mul/Sqrt/Div), AdaIN-like affine from s via MatMul,
                       Relu, Conv, Tanh; thermal_vpr.* metadata; munit_gray.styles.json beside it
  munit_rgb.onnx       the same with 3 channels in and out, no metadata (shapes only)
  munit_gray_512x640.onnx  munit_gray's graph at 512x640 (the bench model; no reference)
  cyclegan_gray.onnx   x [1,1,64,80] -> y; Conv/Relu/Conv/Tanh, no style input
  invert.onnx          x [1,1,24,32] -> y = -x (mode tests: its output is predictable)
  invert_topcrop.onnx  x [1,1,20,32] -> y = -x with thermal_vpr.top_crop = 0.625 (the top 20
                       of 32 rows: the top-crop tests)
  dynamic_meta.onnx    x [1,1,H,W] symbolic, metadata height=24 width=32 -> y = -x
  dynamic_nometa.onnx  the same without metadata (must be refused)
  nan.onnx             x [1,1,16,16] -> y = sqrt(|x| - 2) (NaN everywhere)
  rank3.onnx           x [1,16,16] -> y = -x (wrong input rank)
  uint8_input.onnx     x uint8 [1,1,16,16] -> y = Cast(x) (wrong element type)
  corrupt.onnx         the first half of munit_gray.onnx's bytes

reference/ holds, in the format of train/thermal_translator/export.py --reference-out
(reference.json + raw little-endian f32 files), the inputs and the Python ONNX Runtime outputs
of munit_gray, munit_rgb and cyclegan_gray, with x computed from reference/frame.u16 by the
training side's preprocessing (per-image min-max to [-1, 1], antialiased bilinear resize with
Pillow's BILINEAR filter on a float image, clamp, replicate channels).

seeded_styles.json holds style codes computed with the generator documented in
src/preprocess/translator/style.rs (`seeded_style`), transcribed independently below.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import onnx
import onnxruntime as ort
from onnx import TensorProto, helper, numpy_helper
import PIL
from PIL import Image

HERE = Path(__file__).resolve().parent
REF = HERE / "reference"
OPSET = 17


def save(model: onnx.ModelProto, name: str) -> None:
    onnx.checker.check_model(model)
    tmp = HERE / (name + ".tmp")
    tmp.write_bytes(model.SerializeToString())
    os.replace(tmp, HERE / name)


def make_model(nodes, inputs, outputs, inits, metadata=None, name="g") -> onnx.ModelProto:
    graph = helper.make_graph(nodes, name, inputs, outputs, initializer=inits)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)])
    model.ir_version = 8
    model.producer_name = "thermal-vpr tests/models/make_models.py"
    for k, v in (metadata or {}).items():
        p = model.metadata_props.add()
        p.key, p.value = k, str(v)
    return model


def f32(rng, shape, scale):
    return (rng.standard_normal(shape) * scale).astype(np.float32)


def munit_like(c: int, h: int, w: int, seed: int, metadata: bool) -> onnx.ModelProto:
    """Conv(c->4) -> instance norm -> gamma/beta from s (MatMul) -> Relu -> Conv(4->c) -> Tanh."""
    rng = np.random.default_rng(seed)
    f, d = 4, 8
    inits = [
        numpy_helper.from_array(f32(rng, (f, c, 3, 3), 0.5), "w1"),
        numpy_helper.from_array(f32(rng, (f,), 0.1), "b1"),
        numpy_helper.from_array(f32(rng, (d, 2 * f), 0.3), "wm"),
        numpy_helper.from_array(np.concatenate([np.ones(f), np.zeros(f)]).astype(np.float32), "bm"),
        numpy_helper.from_array(f32(rng, (c, f, 3, 3), 0.4), "w2"),
        numpy_helper.from_array(f32(rng, (c,), 0.05), "b2"),
        numpy_helper.from_array(np.array([1e-5], np.float32), "eps"),
        numpy_helper.from_array(np.array([1, d], np.int64), "s_shape"),
        numpy_helper.from_array(np.array([1, f, 1, 1], np.int64), "ab_shape"),
        numpy_helper.from_array(np.array([f, f], np.int64), "split"),
    ]
    n = helper.make_node
    nodes = [
        n("Conv", ["x", "w1", "b1"], ["c1"], pads=[1, 1, 1, 1], kernel_shape=[3, 3]),
        n("ReduceMean", ["c1"], ["mu"], axes=[2, 3], keepdims=1),
        n("Sub", ["c1", "mu"], ["xc"]),
        n("Mul", ["xc", "xc"], ["sq"]),
        n("ReduceMean", ["sq"], ["var"], axes=[2, 3], keepdims=1),
        n("Add", ["var", "eps"], ["ve"]),
        n("Sqrt", ["ve"], ["sd"]),
        n("Div", ["xc", "sd"], ["xn"]),
        n("Reshape", ["s", "s_shape"], ["s2"]),
        n("MatMul", ["s2", "wm"], ["ab0"]),
        n("Add", ["ab0", "bm"], ["ab"]),
        n("Split", ["ab", "split"], ["g0", "be0"], axis=1),
        n("Reshape", ["g0", "ab_shape"], ["g"]),
        n("Reshape", ["be0", "ab_shape"], ["be"]),
        n("Mul", ["xn", "g"], ["xg"]),
        n("Add", ["xg", "be"], ["xa"]),
        n("Relu", ["xa"], ["r"]),
        n("Conv", ["r", "w2", "b2"], ["c2"], pads=[1, 1, 1, 1], kernel_shape=[3, 3]),
        n("Tanh", ["c2"], ["y"]),
    ]
    inputs = [
        helper.make_tensor_value_info("x", TensorProto.FLOAT, [1, c, h, w]),
        helper.make_tensor_value_info("s", TensorProto.FLOAT, [1, d, 1, 1]),
    ]
    outputs = [helper.make_tensor_value_info("y", TensorProto.FLOAT, [1, c, h, w])]
    md = None
    if metadata:
        md = {
            "thermal_vpr.kind": "munit",
            "thermal_vpr.style_dim": d,
            "thermal_vpr.channels": c,
            "thermal_vpr.height": h,
            "thermal_vpr.width": w,
            "thermal_vpr.input_range": "-1,1",
        }
    return make_model(nodes, inputs, outputs, inits, md, "munit_like")


def cyclegan_like(c: int, h: int, w: int, seed: int) -> onnx.ModelProto:
    rng = np.random.default_rng(seed)
    f = 4
    inits = [
        numpy_helper.from_array(f32(rng, (f, c, 3, 3), 0.5), "w1"),
        numpy_helper.from_array(f32(rng, (f,), 0.1), "b1"),
        numpy_helper.from_array(f32(rng, (c, f, 3, 3), 0.4), "w2"),
        numpy_helper.from_array(f32(rng, (c,), 0.05), "b2"),
    ]
    n = helper.make_node
    nodes = [
        n("Conv", ["x", "w1", "b1"], ["c1"], pads=[1, 1, 1, 1], kernel_shape=[3, 3]),
        n("Relu", ["c1"], ["r"]),
        n("Conv", ["r", "w2", "b2"], ["c2"], pads=[1, 1, 1, 1], kernel_shape=[3, 3]),
        n("Tanh", ["c2"], ["y"]),
    ]
    inputs = [helper.make_tensor_value_info("x", TensorProto.FLOAT, [1, c, h, w])]
    outputs = [helper.make_tensor_value_info("y", TensorProto.FLOAT, [1, c, h, w])]
    md = {"thermal_vpr.kind": "cyclegan", "thermal_vpr.direction": "night2day"}
    return make_model(nodes, inputs, outputs, inits, md, "cyclegan_like")


def unary(op_nodes, in_shape, out_shape, in_type=TensorProto.FLOAT, metadata=None, inits=()):
    inputs = [helper.make_tensor_value_info("x", in_type, in_shape)]
    outputs = [helper.make_tensor_value_info("y", TensorProto.FLOAT, out_shape)]
    return make_model(op_nodes, inputs, outputs, list(inits), metadata)


def minmax_to_signed(raw: np.ndarray) -> np.ndarray:
    a = raw.astype(np.float64)
    lo, hi = a.min(), a.max()
    u = (a - lo) / (hi - lo) if hi > lo else np.zeros_like(a)
    return (u * 2.0 - 1.0).astype(np.float32)


def preprocess(raw: np.ndarray, h: int, w: int, c: int) -> np.ndarray:
    x = minmax_to_signed(raw)
    if x.shape != (h, w):
        x = np.asarray(Image.fromarray(x, mode="F").resize((w, h), Image.BILINEAR), np.float32)
    x = np.clip(x, -1.0, 1.0)
    return np.ascontiguousarray(np.broadcast_to(x, (1, c, h, w)), np.float32)


def test_frame(h0: int = 100, w0: int = 120) -> np.ndarray:
    """A smooth 14-bit field with a warm blob and fine noise, as uint16 [h0, w0]."""
    rng = np.random.default_rng(7)
    yy, xx = np.mgrid[0:h0, 0:w0].astype(np.float64)
    field = 6000 + 800 * np.sin(xx / 9.0) * np.cos(yy / 13.0)
    field += 2500 * np.exp(-((xx - 70) ** 2 + (yy - 40) ** 2) / 300.0)
    field += rng.normal(0, 30, size=field.shape)
    return np.clip(np.round(field), 0, 16383).astype(np.uint16)


def seeded_style(seed: int, dim: int) -> list[float]:
    """The generator of style.rs::seeded_style, transcribed from its documentation."""
    mask = 2**64 - 1
    state = seed

    def nxt() -> float:
        nonlocal state
        state = (state + 0x9E3779B97F4A7C15) & mask
        z = state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & mask
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & mask
        z ^= z >> 31
        return ((z >> 11) + 0.5) / 2.0**53

    out: list[float] = []
    while len(out) < dim:
        u1, u2 = nxt(), nxt()
        r = math.sqrt(-2.0 * math.log(u1))
        out += [r * math.cos(2 * math.pi * u2), r * math.sin(2 * math.pi * u2)]
    return [float(np.float32(v)) for v in out[:dim]]


def run(model: str, feeds: dict[str, np.ndarray]) -> np.ndarray:
    so = ort.SessionOptions()
    so.intra_op_num_threads = 1
    sess = ort.InferenceSession(str(HERE / model), so, providers=["CPUExecutionProvider"])
    return sess.run(None, feeds)[0]


def write_f32(path: Path, a: np.ndarray) -> None:
    path.write_bytes(np.ascontiguousarray(a, dtype="<f4").tobytes())


def main() -> None:
    REF.mkdir(exist_ok=True)
    save(munit_like(1, 64, 80, 1, metadata=True), "munit_gray.onnx")
    save(munit_like(3, 64, 80, 2, metadata=False), "munit_rgb.onnx")
    save(munit_like(1, 512, 640, 1, metadata=True), "munit_gray_512x640.onnx")
    save(cyclegan_like(1, 64, 80, 3), "cyclegan_gray.onnx")
    neg = [helper.make_node("Neg", ["x"], ["y"])]
    save(unary(neg, [1, 1, 24, 32], [1, 1, 24, 32]), "invert.onnx")
    save(unary(neg, [1, 1, 20, 32], [1, 1, 20, 32], metadata={"thermal_vpr.top_crop": "0.625"}),
         "invert_topcrop.onnx")
    dyn_md = {"thermal_vpr.kind": "cyclegan", "thermal_vpr.channels": 1,
              "thermal_vpr.height": 24, "thermal_vpr.width": 32}
    save(unary(neg, [1, 1, "H", "W"], [1, 1, "H", "W"], metadata=dyn_md), "dynamic_meta.onnx")
    save(unary(neg, [1, 1, "H", "W"], [1, 1, "H", "W"]), "dynamic_nometa.onnx")
    two = numpy_helper.from_array(np.array([2.0], np.float32), "two")
    nan_nodes = [
        helper.make_node("Abs", ["x"], ["a"]),
        helper.make_node("Sub", ["a", "two"], ["b"]),
        helper.make_node("Sqrt", ["b"], ["y"]),
    ]
    save(unary(nan_nodes, [1, 1, 16, 16], [1, 1, 16, 16], inits=[two]), "nan.onnx")
    save(unary(neg, [1, 16, 16], [1, 16, 16]), "rank3.onnx")
    cast = [helper.make_node("Cast", ["x"], ["y"], to=TensorProto.FLOAT)]
    save(unary(cast, [1, 1, 16, 16], [1, 1, 16, 16], in_type=TensorProto.UINT8), "uint8_input.onnx")
    whole = (HERE / "munit_gray.onnx").read_bytes()
    (HERE / "corrupt.onnx").write_bytes(whole[: len(whole) // 2])

    rng = np.random.default_rng(11)
    styles = {
        "style_dim": 8,
        "codes": {
            "calm": [float(np.float32(v)) for v in rng.standard_normal(8)],
            "bold": [float(np.float32(v)) for v in 2.0 * rng.standard_normal(8)],
        },
        "default": "bold",
    }
    (HERE / "munit_gray.styles.json").write_text(json.dumps(styles, indent=2) + "\n")

    seeds = {str(s): seeded_style(s, 8) for s in (0, 1, 3, 42, 2**64 - 1)}
    (HERE / "seeded_styles.json").write_text(
        json.dumps({"generator": "style.rs seeded_style (SplitMix64 + Box-Muller)",
                    "style_dim": 8, "codes": seeds}, indent=2) + "\n"
    )

    # Reference outputs, in export.py's reference format.
    raw = test_frame()
    (REF / "frame.u16").write_bytes(np.ascontiguousarray(raw, dtype="<u2").tobytes())
    s0 = np.asarray(styles["codes"]["calm"], np.float32).reshape(1, 8, 1, 1)
    doc = {"dtype": "float32", "byte_order": "little", "layout": "NCHW, C order", "cases": []}
    for model, c, style in (("munit_gray.onnx", 1, s0), ("munit_rgb.onnx", 3, s0),
                            ("cyclegan_gray.onnx", 1, None)):
        stem = Path(model).stem
        x = preprocess(raw, 64, 80, c)
        feeds = {"x": x} if style is None else {"x": x, "s": style}
        y = run(model, feeds)
        entry = {"model": model, "inputs": [], "outputs": []}
        for kind, tensors in (("inputs", feeds), ("outputs", {"y": y})):
            for name, t in tensors.items():
                fname = f"{stem}.{name}.f32"
                write_f32(REF / fname, t)
                entry[kind].append({"name": name, "file": fname, "shape": list(t.shape)})
        doc["cases"].append(entry)
    doc["frame"] = {"file": "frame.u16", "dtype": "uint16", "shape": list(raw.shape),
                    "preprocessed": "the x inputs above (channels per case)",
                    "resolution": [64, 80]}
    doc["generator"] = "tests/models/make_models.py (Python onnxruntime %s, Pillow %s)" % (
        ort.__version__, PIL.__version__)
    (REF / "reference.json").write_text(json.dumps(doc, indent=2) + "\n")


if __name__ == "__main__":
    main()
