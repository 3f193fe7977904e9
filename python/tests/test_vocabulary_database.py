"""Vocabulary and Database: training, transform, queries, round trips and hostile files."""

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


@pytest.mark.parametrize("name,fmt", [("v.tvv", None), ("v.txt", None), ("v.bin", "orbvoc")])
def test_vocabulary_round_trips(tmp_path, vocabulary, frames, name, fmt):
    path = tmp_path / name
    vocabulary.save(path, format=fmt)
    loaded = tv.Vocabulary.load(path, format=fmt)
    assert loaded.fingerprint == vocabulary.fingerprint
    d = descriptors_of(frames[:1])[0]
    assert loaded.bow(d) == vocabulary.bow(d)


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
    with pytest.raises(ValueError):
        tv.Vocabulary.load(good, format="yaml")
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
