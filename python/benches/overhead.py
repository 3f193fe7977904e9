"""The Python bindings' overhead over the Rust library, on the workloads of the Rust benches.

Run by `scripts/bench-python`, which first runs the Rust criterion benches (the 10k-entry real
query workload, top 5, L1, one thread: `query_real_top5/L1/1_thread`; and the transform of
1000 descriptors: `transform_1000_wall/thermal-vpr` and `.../thermal-vpr_direct_index_levelsup4`)
with `TVPR_BENCH_EXPORT` set, so that the query bench writes its database and queries. This
script then times the same calls from Python on the same inputs, in the same order (the
benches cycle through their inputs), alternating with the same library calls looped in Rust
inside the extension (`_native._time_*`: same binary, same inputs, same machine state), and
prints the Python figure, the Rust figure and their ratio, with criterion's median estimate
(`target/criterion/.../new/estimates.json`) beside for reference. Python and Rust samples
alternate because this shared 2-core machine drifts by up to ±40 % between runs a minute apart
(two runs of the sequential version gave ratios of 0.6 to 1.8 for the same code).

Timing: per call, the median over 30 pairs of samples (each sample whole passes of the inputs
lasting at least 0.1 s). The transforms are timed before the 10k-entry database is loaded (the
Rust transform bench is a process of its own, without that database in memory). The target of
issue 17 is a Python/Rust ratio ≤ 1.1.
"""

from __future__ import annotations

import argparse
import gc
import json
import sys
import time
from pathlib import Path

import numpy as np

import thermal_vpr as tv
from thermal_vpr import _native


def read_dump(path: Path):
    """A TVPRDSC1 descriptor dump (benches/common): per image, its (N, 32) uint8 array."""
    data = path.read_bytes()
    assert data[:8] == b"TVPRDSC1", f"{path}: not a descriptor dump"
    n = int.from_bytes(data[8:12], "little")
    at, images = 12, []
    for _ in range(n):
        count = int.from_bytes(data[at:at + 4], "little")
        at += 4
        images.append(np.frombuffer(data, np.uint8, 32 * count, at).reshape(count, 32).copy())
        at += 32 * count
    return images


def paired(python_pass, rust_passes, inputs, samples=30, min_sample_seconds=0.1):
    """Median seconds per call, Python and Rust, over `samples` pairs of samples taken
    alternately (a Python sample, then a Rust one: both see the same machine state). A sample
    is whole passes over `inputs` lasting at least `min_sample_seconds`; `python_pass()` runs
    one pass in Python, `rust_passes(n)` returns the seconds of n passes looped in Rust inside
    the extension. The garbage collector is off while timing, as in timeit."""
    python_pass()  # warm-up
    t0 = time.perf_counter()
    python_pass()
    passes = max(1, int(np.ceil(min_sample_seconds / (time.perf_counter() - t0))))
    py_times, rust_times = [], []
    gc.disable()
    try:
        for _ in range(samples):
            t0 = time.perf_counter()
            for _ in range(passes):
                python_pass()
            py_times.append((time.perf_counter() - t0) / (passes * len(inputs)))
            rust_times.append(rust_passes(passes) / (passes * len(inputs)))
    finally:
        gc.enable()
    return float(np.median(py_times)), float(np.median(rust_times))


def criterion_median(root: Path, group: str, function: str) -> float:
    """Criterion's median estimate in seconds for `group`/`function`."""
    d = root / group / function.replace("/", "_") / "new" / "estimates.json"
    return json.loads(d.read_text())["median"]["point_estimate"] * 1e-9


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--export", type=Path, default=Path("target/bench-export"))
    ap.add_argument("--cache", type=Path, default=Path("target/bench-cache"))
    ap.add_argument("--criterion", type=Path, default=Path("target/criterion"))
    args = ap.parse_args()

    rows = []
    tvoc = tv.Vocabulary.load(args.cache / "drive-k10l5.tvoc")
    descs = read_dump(args.cache / "drive-opencv-orb1000-fast4.bin")
    descs = descs[1:] + descs[:1]  # the bench's order: i = 1, 2, ..., 0
    assert all(len(d) == 1000 for d in descs)

    def bow_pass():
        for d in descs:
            tvoc.bow(d)

    def transform_pass():
        for d in descs:
            tvoc.transform(d, 4)

    rows.append(("Vocabulary.bow, 1000 descriptors",
                 *paired(bow_pass, lambda n: _native._time_transform(tvoc, descs, n), descs),
                 criterion_median(args.criterion, "transform_1000_wall", "thermal-vpr")))
    rows.append(("Vocabulary.transform, 1000 descriptors, levels_up 4",
                 *paired(transform_pass,
                         lambda n: _native._time_transform(tvoc, descs, n, levels_up=4), descs),
                 criterion_median(args.criterion, "transform_1000_wall",
                                  "thermal-vpr_direct_index_levelsup4")))

    voc = tv.Vocabulary.load(args.export / "query-real-l1.tvv")
    db = tv.Database.load(args.export / "query-real-l1.tvdb", voc)
    qdb = tv.Database.load(args.export / "query-real-l1-queries.tvdb", voc)
    queries = [qdb.entry_bow(i) for i in range(len(qdb))]
    queries = queries[1:] + queries[:1]  # the bench's order: k = 1, 2, ..., 0
    assert len(db) == 10_000 and len(queries) == 64

    def query_pass():
        for q in queries:
            db.query(q, 5)

    rows.append(("Database.query, 10k entries, top 5 (L1)",
                 *paired(query_pass, lambda n: _native._time_query(db, queries, 5, n), queries),
                 criterion_median(args.criterion, "query_real_top5", "L1/1_thread")))

    print(f"{'call':52} {'Python':>10} {'Rust':>10} {'ratio':>6} {'criterion':>10} {'ratio':>6}")
    worst = 0.0
    for name, py, rust, crit in rows:
        worst = max(worst, py / rust)
        print(f"{name:52} {py * 1e6:7.1f} µs {rust * 1e6:7.1f} µs {py / rust:6.3f} "
              f"{crit * 1e6:7.1f} µs {py / crit:6.3f}")
    print(f"worst ratio to the interleaved Rust loop {worst:.3f} (target ≤ 1.1); the criterion "
          "column is the bench run just before, for reference")
    return 0


if __name__ == "__main__":
    sys.exit(main())
