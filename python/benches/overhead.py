"""The Python bindings' overhead over the Rust library, on the workloads of the Rust benches.

Run by `scripts/bench-python`, which first runs the Rust criterion benches (the 10k-entry real
query workload, top 5, L1, one thread: `query_real_top5/L1/1_thread`; and the transform of
1000 descriptors: `transform_1000_wall/thermal-vpr` and `.../thermal-vpr_direct_index_levelsup4`)
with `TVPR_BENCH_EXPORT` set, so that the query bench writes its database and queries. This
script then times the same calls from Python on the same inputs, in the same order (the
benches cycle through their inputs), and prints each Python figure beside criterion's
estimate (mean, from `target/criterion/.../new/estimates.json`) and their ratio.

Timing: `timeit` over whole passes of the inputs, best of 7 repeats of at least 0.5 s each
(per call = pass time / inputs). The target of issue 17 is a ratio ≤ 1.1.
"""

from __future__ import annotations

import argparse
import json
import sys
import timeit
from pathlib import Path

import numpy as np

import thermal_vpr as tv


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


def per_call(fn, inputs, min_seconds=0.5, repeats=7):
    """Best-of-`repeats` seconds per call of `fn` over whole passes of `inputs`."""

    def one_pass():
        for x in inputs:
            fn(x)

    timer = timeit.Timer(one_pass)
    number, _ = timer.autorange()
    number = max(number, int(np.ceil(min_seconds / max(timer.timeit(1), 1e-9))))
    best = min(timer.repeat(repeat=repeats, number=number))
    return best / (number * len(inputs))


def criterion_mean(root: Path, group: str, function: str) -> float:
    """Criterion's mean estimate in seconds for `group`/`function`."""
    d = root / group / function.replace("/", "_") / "new" / "estimates.json"
    return json.loads(d.read_text())["mean"]["point_estimate"] * 1e-9


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--export", type=Path, default=Path("target/bench-export"))
    ap.add_argument("--cache", type=Path, default=Path("target/bench-cache"))
    ap.add_argument("--criterion", type=Path, default=Path("target/criterion"))
    args = ap.parse_args()

    rows = []
    voc = tv.Vocabulary.load(args.export / "query-real-l1.tvv")
    db = tv.Database.load(args.export / "query-real-l1.tvdb", voc)
    qdb = tv.Database.load(args.export / "query-real-l1-queries.tvdb", voc)
    queries = [qdb.entry_bow(i) for i in range(len(qdb))]
    queries = queries[1:] + queries[:1]  # the bench's order: k = 1, 2, ..., 0
    assert len(db) == 10_000 and len(queries) == 64
    rows.append(("Database.query, 10k entries, top 5 (L1)",
                 per_call(lambda q: db.query(q, 5), queries),
                 criterion_mean(args.criterion, "query_real_top5", "L1/1_thread")))

    tvoc = tv.Vocabulary.load(args.cache / "drive-k10l5.tvoc")
    descs = read_dump(args.cache / "drive-opencv-orb1000-fast4.bin")
    descs = descs[1:] + descs[:1]
    assert all(len(d) == 1000 for d in descs)
    rows.append(("Vocabulary.bow, 1000 descriptors",
                 per_call(tvoc.bow, descs),
                 criterion_mean(args.criterion, "transform_1000_wall", "thermal-vpr")))
    rows.append(("Vocabulary.transform, 1000 descriptors, levels_up 4",
                 per_call(lambda d: tvoc.transform(d, 4), descs),
                 criterion_mean(args.criterion, "transform_1000_wall",
                                "thermal-vpr_direct_index_levelsup4")))

    print(f"{'call':52} {'Python':>10} {'Rust':>10} {'ratio':>6}")
    worst = 0.0
    for name, py, rust in rows:
        ratio = py / rust
        worst = max(worst, ratio)
        print(f"{name:52} {py * 1e6:8.1f} µs {rust * 1e6:8.1f} µs {ratio:6.3f}")
    print(f"worst ratio {worst:.3f} (target ≤ 1.1)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
