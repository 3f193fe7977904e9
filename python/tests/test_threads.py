"""The GIL is released around heavy calls: two Python threads query one database at once."""

import threading
import time

import numpy as np

import thermal_vpr as tv
from conftest import route


def big_database(vocabulary, n_frames=24, copies=40):
    """A database of `n_frames` × `copies` entries (each frame's vector perturbed per copy)."""
    orb = tv.Orb(500)
    d = [orb.extract(tv.preprocess(f))[1] for f in route(3, n_frames)]
    db = tv.Database(vocabulary)
    rng = np.random.default_rng(0)
    queries = []
    for x in d:
        queries.append(vocabulary.bow(x))
        for _ in range(copies):
            keep = rng.random(len(x)) < 0.8
            db.add(x[keep])
    return db, queries


def test_two_threads_query_at_once(vocabulary):
    db, queries = big_database(vocabulary)
    expected = [db.query(q, top_n=5) for q in queries]
    results = {}
    errors = []

    def worker(name):
        try:
            out = []
            for _ in range(5):
                out.extend(db.query(q, top_n=5) for q in queries)
            results[name] = out
        except Exception as e:  # pragma: no cover - reported below
            errors.append(e)

    threads = [threading.Thread(target=worker, args=(n,)) for n in ("a", "b")]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    for name in ("a", "b"):
        for got, want in zip(results[name], expected * 5):
            assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])


def test_a_long_query_does_not_hold_the_gil(vocabulary):
    """While one thread is inside a long `query_batch`, another thread keeps running Python
    code and querying. With the GIL held during the call, the second thread could not run a
    single bytecode between the call's start and end."""
    db, queries = big_database(vocabulary)
    batch = queries * 60
    window = {}
    done = []
    stop = threading.Event()

    def long_call():
        window["start"] = time.perf_counter()
        db.query_batch(batch, top_n=5)
        window["end"] = time.perf_counter()
        stop.set()

    t = threading.Thread(target=long_call)
    t.start()
    while not stop.is_set():
        db.query(queries[len(done) % len(queries)], top_n=5)
        done.append(time.perf_counter())
    t.join()
    inside = [s for s in done if window["start"] < s < window["end"]]
    assert window["end"] - window["start"] > 0.05, "the batch is too short to tell"
    assert len(inside) >= 5, f"{len(inside)} queries ran during the batch call"
