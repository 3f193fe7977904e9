"""End to end on the real thermal drive frames ($THERMAL_VPR_DATA): Python and the Rust CLI
give bit-identical BoW vectors and scores, and consecutive frames find each other."""

import json
import subprocess

import numpy as np

import thermal_vpr as tv


def test_real_frames_match_the_cli_bit_for_bit(tmp_path, tvpr, real_data):
    drive = real_data / "thermal" / "fieldscale-drive"
    files = sorted(drive.glob("00[0-9][0-9].png"))
    assert len(files) == 100
    p = tv.Pipeline("minmax", 1000)
    # Train on every other frame (Python), index all of them with the CLI and with Python.
    train = [p.features(tv.load_frame(f)[0], role="database")[1] for f in files[::2]]
    vocabulary = tv.Vocabulary.train(train, k=10, L=3, seed=0, progress=False)
    vocab = tmp_path / "drive.tvv"
    vocabulary.save(vocab)
    dbfile = tmp_path / "drive.tvdb"
    subprocess.run([str(tvpr), "index", "--vocab", str(vocab), "--images", str(drive / "00*.png"),
                    "--preprocess", "minmax", "--out", str(dbfile)], check=True,
                   capture_output=True)
    cli_db = tv.Database.load(dbfile, vocabulary)
    p = tv.Pipeline("minmax", 1000, vocabulary=vocabulary)
    py_db = p.index(files, progress=False)
    assert len(cli_db) == len(py_db) == 100
    for i, f in enumerate(files):
        frame, depth = tv.load_frame(f)
        assert depth == 16
        bow = p.bow(frame, role="database")
        a, b = cli_db.entry_bow(i), py_db.entry_bow(i)
        assert np.array_equal(a.words, bow.words) and np.array_equal(a.weights, bow.weights)
        assert a == b
    # One CLI call for every tenth frame: one JSON line per query, in order.
    queried = files[::10]
    out = subprocess.run([str(tvpr), "query", "--vocab", str(vocab), "--db", str(dbfile),
                          *map(str, queried), "--top", "5", "--json"], check=True,
                         capture_output=True, text=True).stdout
    lines = [json.loads(line) for line in out.splitlines()]
    assert [line["query"] for line in lines] == [str(f) for f in queried]
    for f, line in zip(queried, lines):
        hits = line["results"]
        ids, scores = p.query(py_db, tv.load_frame(f)[0], top_n=5)
        assert [h["entry"] for h in hits] == ids.tolist()
        assert [h["score"] for h in hits] == scores.tolist()  # bit for bit
    # Sequential matching: each frame's best other match is a neighbour within 3 frames.
    ids, _ = py_db.query_batch([py_db.entry_bow(i) for i in range(100)], top_n=2)
    near = np.abs(ids[:, 1] - np.arange(100)) <= 3
    assert near.mean() >= 0.9, near.mean()


def test_odd_real_frames_do_not_break_anything(real_data):
    p = tv.Pipeline("minmax", 500)
    for f in sorted((real_data / "thermal").rglob("*.png")) + sorted(
            (real_data / "thermal").rglob("*.tiff")):
        frame, _ = tv.load_frame(f)
        keypoints, descriptors = p.features(frame)
        assert descriptors.shape == (len(keypoints), 32)
