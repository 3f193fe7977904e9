"""Pipeline and the `tvpr` CLI: the same files give the same databases, vectors and answers."""

import json
import subprocess

import numpy as np
import pytest

import thermal_vpr as tv


def run(tvpr, *args):
    p = subprocess.run([str(tvpr), *map(str, args)], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    return p.stdout


def test_pipeline_index_and_query(vocabulary, frames):
    p = tv.Pipeline("clahe", 500, vocabulary=vocabulary)
    assert p.spec == {"preprocess": "clahe", "extractor": "native", "features": 500,
                      "selection": "orbslam"}
    db = p.index(frames, labels=[f"f{i}" for i in range(len(frames))], progress=False)
    assert db.pipeline == p.spec and db.label(2) == "f2"
    for i, f in enumerate(frames):
        ids, scores = p.query(db, f, top_n=3)
        assert ids[0] == i and scores[0] == pytest.approx(1.0)
        assert p.bow(f, role="database") == db.entry_bow(i)
    keypoints, descriptors = p.features(frames[0])
    assert len(keypoints) == len(descriptors) > 0
    with pytest.raises(ValueError):
        tv.Pipeline("minmax").index(frames)  # no vocabulary
    with pytest.raises(ValueError):
        p.index(frames, labels=["just one"])


def test_python_and_cli_give_the_same_answers(tmp_path, tvpr, frame_dir):
    files = sorted(frame_dir.glob("*.png"))
    vocab = tmp_path / "v.tvv"
    run(tvpr, "build-vocab", "--images", frame_dir, "--preprocess", "minmax", "-k", "5",
        "-L", "3", "--seed", "0", "--features", "500", "--out", vocab)
    dbfile = tmp_path / "db.tvdb"
    run(tvpr, "index", "--vocab", vocab, "--images", frame_dir, "--preprocess", "minmax",
        "--features", "500", "--out", dbfile)
    v = tv.Vocabulary.load(vocab)
    cli_db = tv.Database.load(dbfile, v)
    p = tv.Pipeline(**{"preprocess": "minmax", "features": 500}, vocabulary=v)
    assert cli_db.pipeline == p.spec
    # The vocabulary trained from Python on the same files is the CLI's, bit for bit.
    trained = tv.Vocabulary.train([p.features(tv.load_frame(f)[0], role="database")[1]
                                   for f in files], k=5, L=3, seed=0, progress=False)
    assert trained.fingerprint == v.fingerprint
    # Python's database of the same files: the same entries, labels and vectors.
    py_db = p.index(files, progress=False)
    assert len(py_db) == len(cli_db) == len(files)
    for i, f in enumerate(files):
        assert py_db.entry_bow(i) == cli_db.entry_bow(i)
        assert py_db.label(i) == cli_db.label(i) == str(f)
    # And the same answer to a query, scores bit for bit.
    for f in files[::3]:
        hits = json.loads(run(tvpr, "query", "--vocab", vocab, "--db", dbfile, f, "--top", "4",
                              "--json"))["results"]
        ids, scores = p.query(py_db, tv.load_frame(f)[0], top_n=4)
        assert [h["entry"] for h in hits] == ids.tolist()
        assert [h["score"] for h in hits] == scores.tolist()
        assert [h["image"] for h in hits] == [py_db.label(int(i)) for i in ids]
