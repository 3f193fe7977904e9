"""The study over a dataset folder, the recall and PR helpers, and the synthetic world."""

import json

import numpy as np
import pytest

import thermal_vpr as tv
from thermal_vpr import eval as tve


def test_recall_at_n_on_arrays():
    ranked = np.array([[3, 1, 2], [0, 2, -1], [5, 6, 7], [1, 0, 2]])
    positives = [[1], [2], [9], []]
    r = tve.recall_at_n(ranked, positives, n=[1, 2, 3])
    # Query 0: first positive at rank 1; query 1 at rank 1; query 2 never; query 3 has none
    # (a failure: recall is over all queries).
    assert r == {1: 0.0, 2: 0.5, 3: 0.5}
    assert tve.recall_at_n([[1]], [[1]], n=[1]) == {1: 1.0}
    with pytest.raises(ValueError):
        tve.recall_at_n(ranked, positives[:2])


def test_pr_curve_on_arrays():
    scores = np.array([0.9, 0.8, 0.7, 0.6])
    correct = np.array([True, False, True, True])
    c = tve.pr_curve(scores, correct)
    assert c["precision"][0] == 1.0 and c["recall"][-1] == pytest.approx(0.75)
    assert len(c["threshold"]) == len(c["precision"]) == len(c["recall"])
    assert 0.0 <= c["auc"] <= 1.0
    perfect = tve.pr_curve([0.9, 0.8], [True, True])
    assert perfect["auc"] == pytest.approx(1.0)
    with pytest.raises(ValueError):
        tve.pr_curve([0.9], [True, False])


def test_study_on_a_dataset_folder(tmp_path, dataset_dir):
    study = tve.Study(dataset_dir, "night", ["day"], ["minmax", "clahe"],
                      train_sequences=["train"], k=6, L=3, sample_m=1.0, radii=[2.5],
                      top_n=[1, 5], features=500, cache_dir=tmp_path / "vocab")
    events = []
    result = study.run(progress=events.append)
    assert events
    assert result.queries == 20 and result.database == 20
    d = result.to_dict()
    assert [r["label"] for r in d["rows"]] == ["minmax", "clahe"]
    table = result.table()
    assert len(table) == 2 and table.columns[:4] == ["label", "spec", "recall@1", "recall@5"]
    assert table["recall@1"].dtype == np.float64
    assert ((table["recall@5"] >= table["recall@1"]) & (table["recall@5"] <= 1)).all()
    # The night queries are the day route at a quarter of the contrast: CLAHE finds them.
    assert table["recall@5"][1] >= 0.5
    assert "minmax" in result.markdown() and "|" in table.to_markdown()
    files = result.write(tmp_path / "out")
    written = json.loads(files["results"].read_text())
    assert written["rows"][0]["radii"][0]["recall"] == d["rows"][0]["radii"][0]["recall"]
    with pytest.raises(tv.ThermalVprError):
        tve.Study(dataset_dir, "no_such_sequence", ["day"], train_sequences=["train"])
    with pytest.raises(ValueError):
        tve.Study(dataset_dir, "night", ["day"], vocabulary=tmp_path, train_sequences=["t"])


def test_synth_refuses_bad_values(tmp_path):
    with pytest.raises(ValueError):
        tv.synth.generate(tmp_path / "w", scene="moon")
    with pytest.raises(ValueError):
        tv.synth.generate(tmp_path / "w", times=["25:99"])
    with pytest.raises(ValueError):
        tv.synth.generate(tmp_path / "w", params={"no_such_field": 1})


def test_synth_generates_a_world_in_the_sthereo_layout(tmp_path):
    events = []
    summary = tv.synth.generate(tmp_path / "w", demo=True, length_m=100, size=(160, 128),
                                times=["08:30", "23:15"], progress=events.append)
    assert events and summary["route_length_m"] >= 100
    names = [s["name"] for s in summary["sequences"]]
    assert names == ["synth_t0830", "synth_t2315"]
    day = tv.dataset.load_sequence(tmp_path / "w" / "synth_t0830")
    night = tv.dataset.load_sequence(tmp_path / "w" / "synth_t2315")
    assert day.layout == "sthereo" and len(day) == summary["sequences"][0]["frames"]
    assert day.positions.shape == (len(day), 2)
    assert (np.diff(day.timestamps_ns.astype(np.int64)) > 0).all()
    counts, depth = tv.load_frame(day.files[0])
    assert counts.shape == (128, 160) and counts.max() < 2**14
    # Night frames of the same place have a smaller spread of counts (the paper's problem).
    night_counts, _ = tv.load_frame(night.files[0])
    assert np.percentile(night_counts, 99) - np.percentile(night_counts, 1) < (
        np.percentile(counts, 99) - np.percentile(counts, 1))
    thinned = day.sample_by_distance(5.0)
    assert 0 < len(thinned) < len(day)
