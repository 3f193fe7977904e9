"""ONNX export of trained models, named style codes and reference outputs for parity tests.

Graphs (legacy TorchScript exporter, ``dynamo=False``, opset 17, batch fixed at 1, no dynamic
axes; every normalisation is explicit ReduceMean/Sub/Mul/Sqrt/Div, which
:func:`forbidden_nodes` checks):

* ``translator.onnx`` (kind ``munit``): inputs ``x`` float32 [1, C, H, W] in [−1, 1] and
  ``s`` float32 [1, style_dim, 1, 1]; output ``y`` float32 [1, C, H, W] in (−1, 1) =
  ``decode(content_encoder(x), s)``.
* ``style_encoder_day.onnx`` (kind ``munit``): ``x`` → ``s`` [1, style_dim, 1, 1], the day
  style encoder, to take a style from a reference day image.
* ``cyclegan.onnx`` (kind ``cyclegan``): ``x`` → ``y``, the night→day generator.

Every graph carries ``metadata_props``: ``thermal_vpr.kind`` (munit | cyclegan),
``thermal_vpr.graph``, ``thermal_vpr.channels``, ``thermal_vpr.height``, ``thermal_vpr.width``,
``thermal_vpr.input_range`` = ``-1,1``, ``thermal_vpr.output_range``,
``thermal_vpr.preprocess``, ``thermal_vpr.iterations``, ``thermal_vpr.training_time_s``,
``thermal_vpr.train_command``, for munit graphs ``thermal_vpr.style_dim``, and for models
trained with a top crop ``thermal_vpr.top_crop`` (the kept fraction of the frame's rows, see
``data.preprocess``).

``styles.json`` = ``{"style_dim": D, "codes": {"seed0": [D floats], ...}}``: ``seedK`` is
``torch.randn(D, generator=torch.Generator().manual_seed(K))``, a draw from the N(0, I)
prior as in the paper's §4.3.3; ``day_mean`` (optional) is the mean day style-encoder code
over given day frames.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np
import torch
from torch import nn

from .data import preprocess, read_frame
from .networks import DAY

#: Node types that must not appear in an exported graph (see paper-method.md §1 pitfalls).
FORBIDDEN_OPS = ("BatchNormalization", "InstanceNormalization")

#: Opset of every exported graph.
OPSET = 17

#: Preprocessing the graphs expect, as recorded in their metadata (see ``data.py``).
PREPROCESS = "minmax-to-[-1,1] (flat frame -> -1), bilinear antialias resize, gray replicated to C"


class TranslateGraph(nn.Module):
    """``(x, s) → decode(content_encoder(x), s)`` of a :class:`networks.Translator`."""

    def __init__(self, gen):
        super().__init__()
        self.gen = gen

    def forward(self, x: torch.Tensor, s: torch.Tensor) -> torch.Tensor:
        return self.gen.translate(x, s)


class StyleGraph(nn.Module):
    """``x → style_encoder[domain](x)`` of a :class:`networks.Translator`."""

    def __init__(self, gen, domain: int = DAY):
        super().__init__()
        self.gen = gen
        self.domain = domain

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.gen.encode_style(x, self.domain)


def forbidden_nodes(model) -> list[str]:
    """Names of the nodes whose op type is in :data:`FORBIDDEN_OPS` (including subgraphs)."""
    found = []

    def walk(graph):
        for node in graph.node:
            if node.op_type in FORBIDDEN_OPS:
                found.append(f"{node.op_type}:{node.name}")
            for attr in node.attribute:
                if attr.g is not None and len(attr.g.node):
                    walk(attr.g)

    walk(model.graph)
    return found


def export_graph(
    module: nn.Module,
    inputs: tuple[torch.Tensor, ...],
    input_names: list[str],
    output_names: list[str],
    path: str | os.PathLike,
    metadata: dict[str, str],
):
    """Export ``module`` in eval mode to ``path`` (atomically) with ``metadata`` in
    ``metadata_props``; fails if the graph holds a forbidden normalisation node. Returns the
    loaded ``onnx.ModelProto``."""
    import onnx

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    module = module.eval()
    with tempfile.TemporaryDirectory(dir=path.parent) as tmpdir:
        raw = Path(tmpdir) / "raw.onnx"
        with torch.no_grad():
            torch.onnx.export(
                module,
                inputs,
                str(raw),
                input_names=input_names,
                output_names=output_names,
                opset_version=OPSET,
                dynamo=False,
                do_constant_folding=True,
            )
        model = onnx.load(str(raw))
        bad = forbidden_nodes(model)
        if bad:
            raise RuntimeError(f"exported graph contains forbidden nodes: {bad[:5]}")
        del model.metadata_props[:]
        for k, v in metadata.items():
            entry = model.metadata_props.add()
            entry.key, entry.value = k, str(v)
        onnx.checker.check_model(model)
        tmp = Path(tmpdir) / "final.onnx"
        onnx.save(model, str(tmp))
        os.replace(tmp, path)
    return model


def run_onnx(path: str | os.PathLike, feeds: dict[str, np.ndarray]) -> list[np.ndarray]:
    """Run a graph with ONNX Runtime on the CPU (one intra-op thread, for reproducibility)."""
    import onnxruntime as ort

    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 1
    sess = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
    return sess.run(None, feeds)


def max_abs_diff(a, b) -> float:
    return float(np.max(np.abs(np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64))))


def style_codes(style_dim: int, n: int) -> dict[str, list[float]]:
    """``{"seed0": [...], ..., f"seed{n-1}": [...]}`` drawn from N(0, I) (see module docs)."""
    out = {}
    for k in range(n):
        g = torch.Generator().manual_seed(k)
        out[f"seed{k}"] = [float(v) for v in torch.randn(style_dim, generator=g)]
    return out


def reference_input(shape: tuple[int, ...], seed: int = 1234) -> torch.Tensor:
    """A fixed, image-like test input in [−1, 1]: a smooth random field (random 1/8-size
    noise upsampled bilinearly) plus fine noise, clamped."""
    g = torch.Generator().manual_seed(seed)
    b, c, h, w = shape
    coarse = torch.randn(b, 1, max(1, h // 8), max(1, w // 8), generator=g)
    smooth = torch.nn.functional.interpolate(coarse, size=(h, w), mode="bilinear", align_corners=False)
    x = 0.6 * torch.tanh(smooth) + 0.1 * torch.randn(b, 1, h, w, generator=g)
    return x.clamp(-1.0, 1.0).expand(b, c, h, w).contiguous()


def _write_f32(path: Path, t: torch.Tensor | np.ndarray) -> None:
    a = np.ascontiguousarray(np.asarray(t, dtype="<f4"))
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(a.tobytes())
    os.replace(tmp, path)


def _write_json(path: Path, obj) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(obj, indent=2) + "\n")
    os.replace(tmp, path)


def _metadata(ck: dict, graph: str, channels: int, h: int, w: int, extra: dict) -> dict:
    st = ck.get("state", {})
    md = {
        "thermal_vpr.kind": ck["kind"],
        "thermal_vpr.graph": graph,
        "thermal_vpr.channels": channels,
        "thermal_vpr.height": h,
        "thermal_vpr.width": w,
        "thermal_vpr.input_range": "-1,1",
        "thermal_vpr.preprocess": PREPROCESS,
        "thermal_vpr.iterations": st.get("iteration", 0),
        "thermal_vpr.training_time_s": round(float(st.get("elapsed_s", 0.0)), 1),
        "thermal_vpr.train_command": " && ".join(st.get("commands", [])),
    }
    top_crop = ck["train_config"].get("top_crop")
    if top_crop is not None:
        md["thermal_vpr.top_crop"] = repr(float(top_crop))
    md.update(extra)
    return md


def export_checkpoint(
    ck: dict,
    out_dir: str | os.PathLike,
    *,
    resolution: tuple[int, int] | None = None,
    n_styles: int = 5,
    day_style_frames: torch.Tensor | None = None,
    reference_out: str | os.PathLike | None = None,
    reference_frame: str | os.PathLike | None = None,
    tolerance: float = 1e-4,
) -> dict:
    """Export the generator(s) of a training checkpoint into ``out_dir``, check each graph
    against PyTorch with ONNX Runtime on :func:`reference_input` (fails above ``tolerance``),
    and optionally write reference inputs/outputs to ``reference_out``. Returns a summary
    (files, ORT max abs differences, parameter counts)."""
    from .trainer import trainer_from_checkpoint

    trainer = trainer_from_checkpoint(ck).eval()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    h, w = resolution or tuple(ck["train_config"]["resolution"])
    channels = int(ck["model_config"]["channels"])
    if reference_frame is not None:
        x = preprocess(read_frame(reference_frame), (h, w), channels,
                       ck["train_config"].get("top_crop"))[None]
    else:
        x = reference_input((1, channels, h, w))
    summary: dict = {"kind": ck["kind"], "files": [], "ort_max_abs_diff": {}, "resolution": [h, w]}
    cases = []

    def check(name, path, module, feeds_t: dict[str, torch.Tensor]):
        with torch.no_grad():
            ref = module(*feeds_t.values())
        got = run_onnx(path, {k: v.numpy() for k, v in feeds_t.items()})[0]
        diff = max_abs_diff(got, ref)
        summary["ort_max_abs_diff"][name] = diff
        if not diff <= tolerance:
            raise RuntimeError(f"{name}: ONNX Runtime differs from PyTorch by {diff:.3g} > {tolerance}")
        summary["files"].append(str(path))
        return ref

    if ck["kind"] == "munit":
        gen = trainer.gen
        sd = gen.cfg.style_dim
        codes = style_codes(sd, n_styles)
        if day_style_frames is not None and len(day_style_frames):
            with torch.no_grad():
                s = torch.cat([gen.encode_style(f[None], DAY) for f in day_style_frames])
            codes["day_mean"] = [float(v) for v in s.mean(0).flatten()]
        _write_json(out / "styles.json", {"style_dim": sd, "codes": codes})
        summary["files"].append(str(out / "styles.json"))
        s0 = torch.tensor(codes["seed0"], dtype=torch.float32).reshape(1, sd, 1, 1)
        common = {"thermal_vpr.style_dim": sd, "thermal_vpr.output_range": "-1,1"}
        tr_path = out / "translator.onnx"
        export_graph(
            TranslateGraph(gen), (x, s0), ["x", "s"], ["y"], tr_path,
            _metadata(ck, "translator", channels, h, w, common),
        )
        y = check("translator", tr_path, TranslateGraph(gen), {"x": x, "s": s0})
        se_path = out / "style_encoder_day.onnx"
        export_graph(
            StyleGraph(gen, DAY), (x,), ["x"], ["s"], se_path,
            _metadata(ck, "style_encoder_day", channels, h, w,
                      {"thermal_vpr.style_dim": sd, "thermal_vpr.output_range": "style code"}),
        )
        s_day = check("style_encoder_day", se_path, StyleGraph(gen, DAY), {"x": x})
        cases = [
            ("translator.onnx", {"x": x, "s": s0}, {"y": y}),
            ("style_encoder_day.onnx", {"x": x}, {"s": s_day}),
        ]
        summary["parameters"] = {
            "translator_graph": sum(p.numel() for p in (
                list(gen.content_encoder.parameters()) + list(gen.mlp.parameters())
                + list(gen.decoder.parameters()))),
            "style_encoder": sum(p.numel() for p in gen.style_encoders[DAY].parameters()),
        }
    elif ck["kind"] == "cyclegan":
        g = trainer.gen_n2d
        path = out / "cyclegan.onnx"
        export_graph(
            g, (x,), ["x"], ["y"], path,
            _metadata(ck, "cyclegan", channels, h, w,
                      {"thermal_vpr.output_range": "-1,1", "thermal_vpr.direction": "night2day"}),
        )
        y = check("cyclegan", path, g, {"x": x})
        cases = [("cyclegan.onnx", {"x": x}, {"y": y})]
        summary["parameters"] = {"cyclegan_graph": sum(p.numel() for p in g.parameters())}
    else:
        raise ValueError(f"unknown checkpoint kind {ck['kind']!r}")

    if reference_out is not None:
        summary["reference"] = write_reference(
            Path(reference_out), cases, summary["ort_max_abs_diff"], reference_frame, (h, w), channels
        )
    return summary


def write_reference(
    ref_dir: Path,
    cases: list[tuple[str, dict[str, torch.Tensor], dict[str, torch.Tensor]]],
    diffs: dict[str, float],
    reference_frame,
    resolution: tuple[int, int],
    channels: int,
) -> str:
    """Write each case's inputs and PyTorch outputs as raw little-endian float32 files and a
    ``reference.json`` describing them; returns the JSON's path."""
    ref_dir.mkdir(parents=True, exist_ok=True)
    doc: dict = {"dtype": "float32", "byte_order": "little", "layout": "NCHW, C order", "cases": []}
    for model, inputs, outputs in cases:
        stem = Path(model).stem
        entry = {"model": model, "ort_max_abs_diff": diffs.get(stem), "inputs": [], "outputs": []}
        for kind, tensors in (("inputs", inputs), ("outputs", outputs)):
            for name, t in tensors.items():
                fname = f"{stem}.{name}.f32"
                _write_f32(ref_dir / fname, t.detach())
                entry[kind].append({"name": name, "file": fname, "shape": list(t.shape)})
        doc["cases"].append(entry)
    if reference_frame is not None:
        raw = read_frame(reference_frame)
        if raw.dtype != np.uint16:
            raw = raw.astype(np.uint16)
        tmp = ref_dir / "frame.u16.tmp"
        tmp.write_bytes(np.ascontiguousarray(raw.astype("<u2")).tobytes())
        os.replace(tmp, ref_dir / "frame.u16")
        doc["frame"] = {
            "file": "frame.u16",
            "dtype": "uint16",
            "shape": list(raw.shape),
            "preprocessed": "the x inputs above",
            "resolution": list(resolution),
            "channels": channels,
        }
    else:
        doc["input_note"] = "x = export.reference_input(shape, seed=1234), not a real frame"
    path = ref_dir / "reference.json"
    _write_json(path, doc)
    return str(path)
