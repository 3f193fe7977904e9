"""thermal-vpr quickstart: generate a small synthetic day/night thermal world, train a
vocabulary, index the day drive, query it with the night drive, and measure recall@N (and
plot it, if matplotlib is installed).

    pip install ./python            # from the repository root (needs cargo)
    python python/examples/quickstart.py [OUT_DIR]

Takes about a minute on two cores. Set THERMAL_VPR_DATA to also query the real drive frames.
"""

import os
import sys
import time
from pathlib import Path

import numpy as np

import thermal_vpr as tv

out = Path(sys.argv[1] if len(sys.argv) > 1 else "quickstart-out")
t0 = time.time()

# 1. A synthetic world (the demo's small town), driven at 08:30 (database) and 23:15
#    (queries), written in the STheReO layout; one frame per 2 m of each drive.
world = out / "world"
if not (world / "world.json").exists():
    tv.synth.generate(world, demo=True, length_m=300, times=["08:30", "23:15"])
day = tv.dataset.load_sequence(world / "synth_t0830").sample_by_distance(2.0)
night = tv.dataset.load_sequence(world / "synth_t2315").sample_by_distance(2.0)
print(f"world: {len(day)} day frames, {len(night)} night frames ({time.time() - t0:.0f} s)")

# 2. Features and a vocabulary (k = 10, L = 4) trained on the day frames. CLAHE makes the
#    low-contrast night frames usable; try "minmax" to see the difference.
pipeline = tv.Pipeline("clahe", features=1000)
descriptors = [pipeline.features(tv.load_frame(f)[0], role="database")[1] for f in day.files]
vocabulary = tv.Vocabulary.train(descriptors, k=10, L=4, seed=0)
vocabulary.save(out / "vocabulary.tvv")
print(vocabulary)

# 3. Index the day drive, query it with the night drive.
pipeline = tv.Pipeline("clahe", features=1000, vocabulary=vocabulary)
database = pipeline.index(day.files)
database.save(out / "day.tvdb")
night_bows = [pipeline.bow(tv.load_frame(f)[0]) for f in night.files]
ids, scores = database.query_batch(night_bows, top_n=10)

# 4. Recall@N against the ground truth: positives are day frames within 10 m of the query.
distance = np.linalg.norm(night.positions[:, None, :] - day.positions[None, :, :], axis=2)
positives = [np.flatnonzero(d <= 10.0) for d in distance]
recall = tv.eval.recall_at_n(ids, positives, n=[1, 5, 10])
print("recall@N within 10 m:", {n: round(r, 3) for n, r in recall.items()})
correct = [bool(len(p) and ids[q, 0] in p) for q, p in enumerate(positives)]
pr = tv.eval.pr_curve(scores[:, 0], correct)
print(f"top-1 PR AUC: {pr['auc']:.3f} ({time.time() - t0:.0f} s in all)")

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(9, 3.5))
    ax[0].plot(list(recall), list(recall.values()), "o-")
    ax[0].set(xlabel="N", ylabel="recall@N", ylim=(0, 1), title="night → day, 10 m")
    ax[1].plot(pr["recall"], pr["precision"])
    ax[1].set(xlabel="recall", ylabel="precision", xlim=(0, 1), ylim=(0, 1.02),
              title=f"top-1 PR (AUC {pr['auc']:.2f})")
    fig.tight_layout()
    fig.savefig(out / "recall.png", dpi=120)
    print(f"plot: {out / 'recall.png'}")
except ImportError:
    print("(install matplotlib for the plot)")

if os.environ.get("THERMAL_VPR_DATA"):
    drive = Path(os.environ["THERMAL_VPR_DATA"]) / "thermal" / "fieldscale-drive"
    frames = sorted(drive.glob("00*.png"))
    real = tv.Pipeline("minmax", 1000, vocabulary=vocabulary).index(frames)
    ids, _ = real.query(real.entry_bow(50), top_n=5)
    print(f"real drive: frame 50's top 5 are frames {ids.tolist()}")
