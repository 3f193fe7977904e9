"""Vocabulary and Database: training, transform, queries, round trips and hostile files."""

import gzip
import tarfile

import numpy as np
import pytest

import thermal_vpr as tv


def descriptors_of(frames, n=500):
    orb = tv.Orb(n)
    return [orb.extract(tv.preprocess(f))[1] for f in frames]


def test_training_is_deterministic_and_validated(frames):
    d = descriptors_of(frames[:6])
    a = tv.Vocabulary.train(d, k=5, L=2, seed=3, progress=False)
    b = tv.Vocabulary.train(d, k=5, L=2, seed=3, progress=False)
    assert a.fingerprint == b.fingerprint
    assert (a.k, a.L, a.weighting, a.scoring) == (5, 2, "tf-idf", "l1")
    assert 0 < a.word_count <= 25 and len(a.word_weights) == a.word_count
    with pytest.raises(ValueError):
        tv.Vocabulary.train(d, k=1, L=2, progress=False)
    with pytest.raises(ValueError):
        tv.Vocabulary.train(d, weighting="bm25", progress=False)
    with pytest.raises(ValueError):
        tv.Vocabulary.train([np.zeros((3, 31), np.uint8)], progress=False)
    with pytest.raises(ValueError, match="one .* array per training image"):
        tv.Vocabulary.train(np.concatenate(d), progress=False)
    with pytest.raises(tv.ThermalVprError):
        tv.Vocabulary.train([], progress=False)


def test_training_reports_progress(frames):
    events = []
    tv.Vocabulary.train(descriptors_of(frames[:4]), k=4, L=2, progress=events.append)
    assert events and all(isinstance(e, tv.ProgressEvent) for e in events)
    assert all(0 <= e.done <= e.total for e in events)


def test_a_progress_callback_that_raises_is_reraised(frames):
    def boom(event):
        raise KeyError("from the callback")

    with pytest.raises(KeyError, match="from the callback"):
        tv.Vocabulary.train(descriptors_of(frames[:4]), k=4, L=2, progress=boom)


def test_transform(vocabulary, frames):
    d = descriptors_of(frames[:1])[0]
    bow, fv = vocabulary.transform(d, levels_up=1)
    assert isinstance(bow, tv.BowVector) and isinstance(fv, tv.FeatureVector)
    words, weights = bow.words, bow.weights
    assert words.dtype == np.uint32 and weights.dtype == np.float64
    assert (np.diff(words.astype(np.int64)) > 0).all()
    assert abs(weights.sum() - 1.0) < 1e-12  # L1-normalised
    assert bow == vocabulary.bow(d)
    # The feature vector indexes once every feature whose word has a weight (DBoW2 skips
    # words of weight 0, such as those in every training image), under its node.
    indices = np.concatenate([fv.features(n) for n in fv.nodes])
    weighted = np.flatnonzero(vocabulary.word_weights[vocabulary.quantise(d)] > 0)
    assert 0 < len(weighted) < len(d)
    assert sorted(indices.tolist()) == weighted.tolist()
    # quantise gives each descriptor's word; the BoW vector's words are those.
    assert set(vocabulary.quantise(d).tolist()) >= set(words.tolist())
    assert bow.score(bow) == pytest.approx(1.0)
    rebuilt = tv.BowVector(words, weights)
    assert rebuilt == bow and bow[int(words[0])] == weights[0] and len(bow) == len(words)
    with pytest.raises(ValueError):
        tv.BowVector(words[::-1].copy(), weights)


# (file name, format given to save and load, the file's first bytes: TVPRVOC for native,
# "K L " for ORBvoc text, None for ORB-SLAM3's binary, which has no magic)
ROUND_TRIPS = [
    ("v.tvv", None, b"TVPRVOC"),
    ("v.txt", None, "text"),
    ("v.bin", None, None),
    ("v.bin", "orbvoc", "text"),
    ("v.voc", None, b"TVPRVOC"),  # a name that names no format: native
    ("v.dat", "ORBSLAM3-BIN", None),
]


@pytest.mark.parametrize("name,fmt,start", ROUND_TRIPS)
def test_vocabulary_round_trips(tmp_path, vocabulary, frames, name, fmt, start):
    path = tmp_path / name
    vocabulary.save(path, format=fmt)
    data = path.read_bytes()
    if start == "text":
        start = f"{vocabulary.k} {vocabulary.L} ".encode()
    if start is None:
        assert not data.startswith(b"TVPR") and not data[:1].isdigit(), (name, data[:16])
    else:
        assert data.startswith(start), (name, data[:16])
    d = descriptors_of(frames[:1])[0]
    # Read back as the format given, and as the content shows it (whatever the name), also
    # gzipped and inside a tar.gz.
    tarred = tmp_path / "archive.tar.gz"
    with tarfile.open(tarred, "w:gz") as t:
        t.add(path, arcname="inside/" + name)
    gzipped = tmp_path / "renamed.txt"
    gzipped.write_bytes(gzip.compress(data))
    for source, f in [(path, fmt), (path, None), (gzipped, None), (tarred, None)]:
        loaded = tv.Vocabulary.load(source, format=f)
        if start is None:
            # ORB-SLAM3's binary stores the weights as f32: the same tree, rounded weights.
            rounded = vocabulary.word_weights.astype(np.float32).astype(np.float64)
            assert np.array_equal(loaded.word_weights, rounded), (name, source, f)
            assert np.array_equal(loaded.quantise(d), vocabulary.quantise(d))
        else:
            assert loaded.fingerprint == vocabulary.fingerprint, (name, source, f)
            assert loaded.bow(d) == vocabulary.bow(d)


def test_vocabulary_formats_that_are_read_only_or_unknown(tmp_path, vocabulary):
    for fmt in ["dbow2-yaml", "dbow3", "fbow"]:
        with pytest.raises(ValueError, match="read, not written"):
            vocabulary.save(tmp_path / "v.yml", format=fmt)
        assert not (tmp_path / "v.yml").exists()
    with pytest.raises(ValueError, match="unknown vocabulary format"):
        vocabulary.save(tmp_path / "v.tvv", format="yuml")
    with pytest.raises(ValueError, match="unknown vocabulary format"):
        tv.Vocabulary.load(tmp_path / "v.tvv", format="yuml")


def test_hostile_vocabulary_files(tmp_path, vocabulary):
    good = tmp_path / "v.tvv"
    vocabulary.save(good)
    data = good.read_bytes()
    cases = {
        "empty.tvv": b"",
        "truncated.tvv": data[: len(data) // 2],
        "garbage.tvv": b"\x00\x01not a vocabulary at all" * 10,
        "flipped.tvv": data[:-9] + bytes([data[-9] ^ 0x40]) + data[-8:],
        "bad.txt": b"10 5 0 0\n0 0 not numbers\n",
    }
    for name, content in cases.items():
        (tmp_path / name).write_bytes(content)
        with pytest.raises(tv.CorruptFileError) as e:
            tv.Vocabulary.load(tmp_path / name)
        assert isinstance(e.value, OSError) and isinstance(e.value, tv.ThermalVprError), name
        assert name in str(e.value)
    with pytest.raises(tv.FileError) as e:
        tv.Vocabulary.load(tmp_path / "missing.tvv")
    assert e.value.errno == 2 and e.value.filename == str(tmp_path / "missing.tvv")
    # A native file read as DBoW2 YAML is a corrupt YAML file.
    with pytest.raises(tv.CorruptFileError):
        tv.Vocabulary.load(good, format="yaml")
    with pytest.raises(ValueError):
        tv.Vocabulary.load(good, format="yuml")
    # A failed save leaves nothing behind and does not touch what is there.
    with pytest.raises(tv.FileError):
        vocabulary.save(tmp_path / "no" / "such" / "dir" / "v.tvv")
    assert good.read_bytes() == data


def test_database_add_query_remove(vocabulary, frames):
    d = descriptors_of(frames)
    db = tv.Database(vocabulary)
    ids = [db.add(x, label=f"frame {i}") for i, x in enumerate(d)]
    assert ids == list(range(len(d))) and len(db) == len(d)
    bows = [vocabulary.bow(x) for x in d]
    for i, b in enumerate(bows):
        top, scores = db.query(b, top_n=3)
        assert top.dtype == np.uint32 and scores.dtype == np.float64
        assert top[0] == i and scores[0] == pytest.approx(1.0)
        assert (np.diff(scores) <= 0).all()
        # Descriptors are transformed with the database's vocabulary: the same answer.
        top2, scores2 = db.query(d[i], top_n=3)
        assert np.array_equal(top, top2) and np.array_equal(scores, scores2)
        # The scores are the vectors' own.
        assert scores[1] == bows[top[1]].score(b)
    assert db.label(4) == "frame 4" and db.entry_bow(4) == bows[4]
    db.remove(4)
    assert 4 not in db and len(db) == len(d) - 1
    assert 4 not in db.query(bows[4], top_n=len(d))[0]
    with pytest.raises(ValueError):
        db.remove(4)
    top, _ = db.query(bows[9], top_n=20, max_id=5)
    assert (top <= 5).all()


def test_query_batch_equals_single_queries(vocabulary, frames):
    d = descriptors_of(frames)
    db = tv.Database(vocabulary)
    for x in d:
        db.add(x)
    bows = [vocabulary.bow(x) for x in d]
    ids, scores = db.query_batch(bows, top_n=len(d) + 3)
    assert ids.shape == (len(d), len(d) + 3) and ids.dtype == np.int64
    for i, b in enumerate(bows):
        t, s = db.query(b, top_n=len(d) + 3)
        assert np.array_equal(ids[i, : len(t)], t) and np.array_equal(scores[i, : len(s)], s)
        assert (ids[i, len(t):] == -1).all() and np.isnan(scores[i, len(s):]).all()


def test_database_round_trip_and_hostile_files(tmp_path, vocabulary, frames):
    d = descriptors_of(frames)
    db = tv.Database(vocabulary, direct_index_levels=1)
    for i, x in enumerate(d):
        db.add(x, label=str(i))
    path = tmp_path / "db.tvdb"
    db.save(path)
    loaded = tv.Database.load(path, vocabulary)
    assert len(loaded) == len(db) and loaded.label(3) == "3"
    assert loaded.feature_vector(3) == db.feature_vector(3)
    for x in d:
        a, b = db.query(x, top_n=5), loaded.query(x, top_n=5)
        assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    other = tv.Vocabulary.train(descriptors_of(frames[:5]), k=4, L=2, seed=9, progress=False)
    with pytest.raises(tv.VocabularyMismatchError) as e:
        tv.Database.load(path, other)
    assert isinstance(e.value, OSError)
    data = path.read_bytes()
    for name, content in {
        "empty.tvdb": b"",
        "truncated.tvdb": data[:100],
        "flipped.tvdb": data[:200] + bytes([data[200] ^ 1]) + data[201:],
    }.items():
        (tmp_path / name).write_bytes(content)
        with pytest.raises(tv.CorruptFileError):
            tv.Database.load(tmp_path / name, vocabulary)
    # A vocabulary where a database is expected.
    vocabulary.save(tmp_path / "v.tvv")
    with pytest.raises(tv.CorruptFileError):
        tv.Database.load(tmp_path / "v.tvv", vocabulary)
