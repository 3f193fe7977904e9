"""Static int8 quantisation of an exported generator with ONNX Runtime's own tools.

``onnxruntime.quantization``: ``quant_pre_process`` (shape inference and graph cleanup), then
``quantize_static`` in the QDQ format with unsigned 8-bit activations and signed 8-bit weights,
per output channel, only the convolutions quantised (the explicit instance/layer norms, AdaIN
and the upsampling stay in float32, where 8 bits would cost accuracy for no speed).
Activation ranges are calibrated (MinMax) on real frames preprocessed exactly as for inference
(``data.preprocess`` with the model's own top crop and resolution) and, for a MUNIT-type graph,
with the style code the Rust side will use (``styles.json``'s ``default``, else ``seed0``, as the Rust side resolves the default style).

A MUNIT-type graph's activation ranges depend on the style code, so the quantised graph is
calibrated for one code (recorded as ``thermal_vpr.quantized_style``); another code may clip.

The quantised graph keeps the float32 graph's ``metadata_props`` and adds
``thermal_vpr.quantized``; inputs and outputs stay float32, so the Rust translator loads it as
any other model.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np
import onnx

from .data import DomainFrames, resolve_sources


def _style_for(model: Path) -> tuple[np.ndarray | None, str | None]:
    styles = model.with_name("styles.json")
    if not styles.is_file():
        return None, None
    doc = json.loads(styles.read_text())
    codes = doc["codes"]
    name = doc.get("default") or ("default" if "default" in codes else "seed0")
    code = np.asarray(codes[name], dtype=np.float32)
    return code.reshape(1, -1, 1, 1), name


def quantize_model(
    model: str | os.PathLike,
    out: str | os.PathLike,
    root: str | os.PathLike | None,
    frames: str,
    every: int = 10,
    limit: int = 64,
) -> dict:
    """Quantise ``model`` into ``out`` (written atomically) calibrated on ``limit`` frames
    evenly spread over every ``every``-th frame of ``frames``; returns a summary."""
    from onnxruntime.quantization import (
        CalibrationDataReader,
        QuantFormat,
        QuantType,
        quant_pre_process,
        quantize_static,
    )

    model = Path(model)
    out = Path(out)
    m = onnx.load(str(model))
    md = {p.key: p.value for p in m.metadata_props}
    h, w = int(md["thermal_vpr.height"]), int(md["thermal_vpr.width"])
    channels = int(md.get("thermal_vpr.channels", "1"))
    top_crop = float(md["thermal_vpr.top_crop"]) if "thermal_vpr.top_crop" in md else None
    inputs = [i.name for i in m.graph.input]
    style, style_name = _style_for(model) if len(inputs) > 1 else (None, None)
    pool = DomainFrames.load(
        "calibration", resolve_sources(root, frames), (h, w), channels, every, None, top_crop
    ).frames
    # `limit` frames evenly spread over every source (not the first source's first frames).
    pick = np.unique(np.linspace(0, len(pool) - 1, num=min(limit, len(pool))).round().astype(int))
    calib = pool[pick]

    class Reader(CalibrationDataReader):
        def __init__(self):
            self.i = 0

        def get_next(self):
            if self.i >= len(calib):
                return None
            feeds = {inputs[0]: calib[self.i : self.i + 1].numpy()}
            if style is not None:
                feeds[inputs[1]] = style
            self.i += 1
            return feeds

    with tempfile.TemporaryDirectory() as tmp:
        pre = Path(tmp) / "pre.onnx"
        quant_pre_process(str(model), str(pre))
        q = Path(tmp) / "q.onnx"
        quantize_static(
            str(pre), str(q), Reader(),
            quant_format=QuantFormat.QDQ,
            activation_type=QuantType.QUInt8,
            weight_type=QuantType.QInt8,
            per_channel=True,
            op_types_to_quantize=["Conv"],
        )
        qm = onnx.load(str(q))
        del qm.metadata_props[:]
        md["thermal_vpr.quantized"] = (
            f"int8 QDQ (onnxruntime.quantization, Conv only, per-channel, u8 activations, "
            f"MinMax calibration on {len(calib)} frames of {frames}) from {model.name}"
        )
        if style_name is not None:
            # Activation ranges depend on the style code: another code may clip.
            md["thermal_vpr.quantized_style"] = style_name
        for k, v in md.items():
            e = qm.metadata_props.add()
            e.key, e.value = k, v
        tmp_out = out.with_name(out.name + ".tmp")
        onnx.save(qm, str(tmp_out))
        os.replace(tmp_out, out)
    return {
        "model": str(model),
        "quantized": str(out),
        "calibration_frames": len(calib),
        "bytes": out.stat().st_size,
        "style": None if style is None else style.flatten().tolist(),
    }
