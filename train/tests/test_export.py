"""ONNX export: ONNX Runtime matches PyTorch (max abs diff <= 1e-4), no BatchNormalization /
InstanceNormalization nodes, metadata, style codes and reference files."""

import json
from pathlib import Path

import numpy as np
import onnx
import pytest
import torch
from torch import nn

from thermal_translator.export import (
    TranslateGraph,
    export_checkpoint,
    export_graph,
    forbidden_nodes,
    max_abs_diff,
    run_onnx,
)
from thermal_translator.networks import DAY
from thermal_translator.trainer import trainer_from_checkpoint

TOL = 1e-4


@pytest.fixture(scope="module")
def munit_export(munit_checkpoint, tmp_path_factory):
    out = tmp_path_factory.mktemp("munit_export")
    summary = export_checkpoint(munit_checkpoint, out / "models", reference_out=out / "reference")
    return out, summary


@pytest.fixture(scope="module")
def cyclegan_export(cyclegan_checkpoint, tmp_path_factory):
    out = tmp_path_factory.mktemp("cyc_export")
    summary = export_checkpoint(cyclegan_checkpoint, out / "models", reference_out=out / "reference")
    return out, summary


def _metadata(path):
    return {p.key: p.value for p in onnx.load(str(path)).metadata_props}


def test_translator_matches_pytorch_with_any_style(munit_checkpoint, munit_export):
    out, summary = munit_export
    assert summary["ort_max_abs_diff"]["translator"] <= TOL
    gen = trainer_from_checkpoint(munit_checkpoint).gen.eval()
    g = torch.Generator().manual_seed(7)
    ys = []
    for _ in range(2):  # styles other than the one used at export time: s is a real input
        x = torch.rand(1, 1, 32, 32, generator=g) * 2 - 1
        s = torch.randn(1, 8, 1, 1, generator=g)
        with torch.no_grad():
            ref = gen.translate(x, s)
        (y,) = run_onnx(out / "models" / "translator.onnx", {"x": x.numpy(), "s": s.numpy()})
        assert y.shape == (1, 1, 32, 32) and y.dtype == np.float32
        assert max_abs_diff(y, ref) <= TOL
        assert np.all(np.abs(y) < 1)
        ys.append(y)


def test_translator_output_depends_on_style(munit_export):
    out, _ = munit_export
    x = np.random.default_rng(0).uniform(-1, 1, (1, 1, 32, 32)).astype(np.float32)
    path = out / "models" / "translator.onnx"
    (y1,) = run_onnx(path, {"x": x, "s": np.zeros((1, 8, 1, 1), np.float32)})
    (y2,) = run_onnx(path, {"x": x, "s": np.full((1, 8, 1, 1), 2.0, np.float32)})
    assert max_abs_diff(y1, y2) > 1e-3


def test_style_encoder_matches_pytorch(munit_checkpoint, munit_export):
    out, summary = munit_export
    assert summary["ort_max_abs_diff"]["style_encoder_day"] <= TOL
    gen = trainer_from_checkpoint(munit_checkpoint).gen.eval()
    x = torch.rand(1, 1, 32, 32, generator=torch.Generator().manual_seed(3)) * 2 - 1
    with torch.no_grad():
        ref = gen.encode_style(x, DAY)
    (s,) = run_onnx(out / "models" / "style_encoder_day.onnx", {"x": x.numpy()})
    assert s.shape == (1, 8, 1, 1)
    assert max_abs_diff(s, ref) <= TOL


def test_cyclegan_matches_pytorch(cyclegan_checkpoint, cyclegan_export):
    out, summary = cyclegan_export
    assert summary["ort_max_abs_diff"]["cyclegan"] <= TOL
    g = trainer_from_checkpoint(cyclegan_checkpoint).gen_n2d.eval()
    x = torch.rand(1, 1, 32, 32, generator=torch.Generator().manual_seed(5)) * 2 - 1
    with torch.no_grad():
        ref = g(x)
    (y,) = run_onnx(out / "models" / "cyclegan.onnx", {"x": x.numpy()})
    assert y.shape == (1, 1, 32, 32)
    assert max_abs_diff(y, ref) <= TOL


def test_graphs_have_explicit_normalisation_only(munit_export, cyclegan_export):
    for out, names in ((munit_export[0], ("translator", "style_encoder_day")), (cyclegan_export[0], ("cyclegan",))):
        for name in names:
            model = onnx.load(str(out / "models" / f"{name}.onnx"))
            ops = {n.op_type for n in model.graph.node}
            assert not ops & {"BatchNormalization", "InstanceNormalization"}, (name, ops)
            assert forbidden_nodes(model) == []
            assert model.opset_import[0].version == 17
    ops = {n.op_type for n in onnx.load(str(munit_export[0] / "models" / "translator.onnx")).graph.node}
    assert {"ReduceMean", "Sqrt", "Sub", "Mul", "Resize", "Tanh"} <= ops
    # Inputs/outputs with fixed batch 1.
    m = onnx.load(str(munit_export[0] / "models" / "translator.onnx"))
    dims = {i.name: [d.dim_value for d in i.type.tensor_type.shape.dim] for i in m.graph.input}
    assert dims == {"x": [1, 1, 32, 32], "s": [1, 8, 1, 1]}
    assert [o.name for o in m.graph.output] == ["y"]


def test_forbidden_node_check_catches_torch_instance_norm(tmp_path):
    net = nn.Sequential(nn.Conv2d(1, 2, 3), nn.InstanceNorm2d(2))
    raw = tmp_path / "raw.onnx"
    torch.onnx.export(net.eval(), (torch.rand(1, 1, 8, 8),), str(raw), dynamo=False, opset_version=17)
    assert forbidden_nodes(onnx.load(str(raw)))
    with pytest.raises(RuntimeError, match="forbidden"):
        export_graph(net, (torch.rand(1, 1, 8, 8),), ["x"], ["y"], tmp_path / "m.onnx", {})


def test_metadata(munit_export, cyclegan_export):
    md = _metadata(munit_export[0] / "models" / "translator.onnx")
    assert md["thermal_vpr.kind"] == "munit"
    assert md["thermal_vpr.graph"] == "translator"
    assert md["thermal_vpr.style_dim"] == "8"
    assert md["thermal_vpr.channels"] == "1"
    assert (md["thermal_vpr.height"], md["thermal_vpr.width"]) == ("32", "32")
    assert md["thermal_vpr.input_range"] == "-1,1"
    assert md["thermal_vpr.iterations"] == "3"
    assert md["thermal_vpr.train_command"] == "pytest tiny run"
    assert "thermal_vpr.top_crop" not in md
    md = _metadata(munit_export[0] / "models" / "style_encoder_day.onnx")
    assert md["thermal_vpr.graph"] == "style_encoder_day"
    md = _metadata(cyclegan_export[0] / "models" / "cyclegan.onnx")
    assert md["thermal_vpr.kind"] == "cyclegan" and "thermal_vpr.style_dim" not in md
    assert md["thermal_vpr.direction"] == "night2day"


def test_styles_json(munit_export):
    doc = json.loads((munit_export[0] / "models" / "styles.json").read_text())
    assert doc["style_dim"] == 8
    assert list(doc["codes"]) == [f"seed{k}" for k in range(5)]
    for code in doc["codes"].values():
        assert len(code) == 8 and all(isinstance(v, float) for v in code)
    assert doc["codes"]["seed0"] == [float(v) for v in torch.randn(8, generator=torch.Generator().manual_seed(0))]
    assert doc["codes"]["seed0"] != doc["codes"]["seed1"]


def test_reference_files_reproduce_with_onnx_runtime(munit_export, cyclegan_export):
    for out in (munit_export[0], cyclegan_export[0]):
        ref = out / "reference"
        doc = json.loads((ref / "reference.json").read_text())
        assert doc["dtype"] == "float32" and doc["byte_order"] == "little"
        for case in doc["cases"]:
            feeds = {}
            for i in case["inputs"]:
                a = np.fromfile(ref / i["file"], dtype="<f4")
                assert a.size == np.prod(i["shape"])
                feeds[i["name"]] = a.reshape(i["shape"])
            got = run_onnx(out / "models" / case["model"], feeds)
            for o, g in zip(case["outputs"], got):
                want = np.fromfile(ref / o["file"], dtype="<f4").reshape(o["shape"])
                assert max_abs_diff(g, want) <= TOL


def test_reference_frame_and_day_mean(munit_checkpoint, frames_dir, tmp_path):
    from thermal_translator.data import DomainFrames

    frame = sorted((frames_dir / "night").glob("*.png"))[0]
    day = DomainFrames.load("day", [frames_dir / "day"], (32, 32)).frames
    summary = export_checkpoint(munit_checkpoint, tmp_path / "m", reference_out=tmp_path / "r",
                                reference_frame=frame, day_style_frames=day, n_styles=2)
    doc = json.loads((tmp_path / "r" / "reference.json").read_text())
    raw = np.fromfile(tmp_path / "r" / "frame.u16", dtype="<u2").reshape(doc["frame"]["shape"])
    assert raw.shape == (48, 40) and raw.min() > 2000
    styles = json.loads((tmp_path / "m" / "styles.json").read_text())
    assert set(styles["codes"]) == {"seed0", "seed1", "day_mean"}
    assert summary["ort_max_abs_diff"]["translator"] <= TOL


def test_translate_graph_wraps_generator(munit_checkpoint):
    gen = trainer_from_checkpoint(munit_checkpoint).gen.eval()
    x, s = torch.rand(1, 1, 32, 32), torch.randn(1, 8, 1, 1)
    with torch.no_grad():
        assert torch.equal(TranslateGraph(gen)(x, s), gen.translate(x, s))


def test_a_top_crop_is_recorded_in_the_metadata(cyclegan_checkpoint, tmp_path):
    import copy

    ck = copy.deepcopy(cyclegan_checkpoint)
    ck["train_config"]["top_crop"] = 0.625
    export_checkpoint(ck, tmp_path)
    assert _metadata(tmp_path / "cyclegan.onnx")["thermal_vpr.top_crop"] == "0.625"


def test_int8_quantisation_keeps_the_metadata_and_the_output(munit_export, frames_dir, tmp_path):
    from thermal_translator.quantize import quantize_model

    model = munit_export[0] / "models" / "translator.onnx"
    out = tmp_path / "translator.int8.onnx"
    summary = quantize_model(model, out, None, str(frames_dir / "night"), every=1, limit=4)
    assert summary["calibration_frames"] == 4
    md = _metadata(out)
    assert md["thermal_vpr.kind"] == "munit" and "int8 QDQ" in md["thermal_vpr.quantized"]
    ops = {n.op_type for n in onnx.load(str(out)).graph.node}
    assert "QuantizeLinear" in ops and "DequantizeLinear" in ops
    styles = json.loads((model.parent / "styles.json").read_text())
    s = np.asarray(styles["codes"]["seed0"], np.float32).reshape(1, -1, 1, 1)
    from thermal_translator.data import DomainFrames

    x = DomainFrames.load("n", [frames_dir / "night"], (32, 32)).frames[:1].numpy()
    a = run_onnx(model, {"x": x, "s": s})[0]
    b = run_onnx(out, {"x": x, "s": s})[0]
    assert np.corrcoef(a.ravel(), b.ravel())[0, 1] > 0.95


@pytest.mark.parametrize("folder", ["translator", "cyclegan"])
def test_shipped_models_match_their_pytorch_reference_outputs(folder):
    """The PyTorch outputs saved at export (reference/) against ONNX Runtime now, ≤ 1e-4."""
    ref = Path(__file__).resolve().parents[2] / "data" / "models" / folder / "reference"
    doc = json.loads((ref / "reference.json").read_text())
    checked = 0
    for case in doc["cases"]:
        feeds = {
            t["name"]: np.fromfile(ref / t["file"], dtype="<f4").reshape(t["shape"])
            for t in case["inputs"]
        }
        got = run_onnx(ref.parent / case["model"], feeds)
        for out, g in zip(case["outputs"], got):
            want = np.fromfile(ref / out["file"], dtype="<f4").reshape(out["shape"])
            assert max_abs_diff(g, want) <= 1e-4, case["model"]
            checked += 1
    assert checked >= 1
