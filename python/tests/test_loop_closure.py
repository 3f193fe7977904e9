"""LoopDetector: a route driven twice closes its loop; bad input is refused; state round trips."""

import numpy as np
import pytest

import thermal_vpr as tv
from conftest import route


@pytest.fixture(scope="module")
def drive():
    """A 30-frame route, then its first 12 frames again (other noise): the revisit."""
    first = route(11, 30, height=240, width=320, step=16)
    again = route(11, 12, height=240, width=320, step=16, noise=40, length=30, noise_seed=1)
    return first + again


def features(p, frames):
    return [p.features(f) for f in frames]


def test_a_revisit_is_detected_and_verified(vocabulary, drive):
    p = tv.Pipeline("minmax", 1000)
    detector = tv.LoopDetector(vocabulary, "islands", frequency=1.0)
    loops = []
    statuses = set()
    for i, (k, d) in enumerate(features(p, drive)):
        r = detector.insert_and_report(i, float(i), k, d)
        statuses.add(r.status)
        if r.candidate is not None:
            loops.append(r.candidate)
    assert len(detector) == len(drive)
    assert "too_soon" in statuses
    assert loops, f"no loop detected (statuses: {sorted(statuses)})"
    for c in loops:
        assert c.query_id >= 30, "a loop before the revisit"
        # The revisited frame is query_id - 30; the match is within a frame of it.
        assert abs(c.match_id - (c.query_id - 30)) <= 1
        assert c.inlier_count == int(c.inliers.sum()) and c.inlier_count >= 40
        assert c.matches.shape == (len(c.inliers), 2) and c.matches.dtype == np.uint32
        assert c.model in ("fundamental", "homography") and c.matrix.shape == (3, 3)


def test_loop_detector_state_round_trips(tmp_path, vocabulary, drive):
    p = tv.Pipeline("minmax", 1000)
    f = features(p, drive)
    a = tv.LoopDetector(vocabulary, "covisibility")
    for i, (k, d) in enumerate(f[:20]):
        a.insert_and_detect(i, float(i), k, d)
    a.save(tmp_path / "state.tvls")
    b = tv.LoopDetector.load(tmp_path / "state.tvls", vocabulary)
    assert len(b) == 20 and b.params == a.params
    data = (tmp_path / "state.tvls").read_bytes()
    for name, content in {"empty": b"", "truncated": data[: len(data) // 3],
                          "flipped": data[:50] + bytes([data[50] ^ 4]) + data[51:]}.items():
        (tmp_path / name).write_bytes(content)
        with pytest.raises(tv.CorruptFileError):
            tv.LoopDetector.load(tmp_path / name, vocabulary)
    for i, (k, d) in enumerate(f[20:], start=20):
        ra = a.insert_and_report(i, float(i), k, d)
        rb = b.insert_and_report(i, float(i), k, d)
        assert (ra.status, ra.best_match) == (rb.status, rb.best_match)


def test_bad_keyframes_are_refused(vocabulary, drive):
    p = tv.Pipeline("minmax", 500)
    k, d = p.features(drive[0])
    detector = tv.LoopDetector(vocabulary)
    with pytest.raises(ValueError, match="index-aligned"):
        detector.insert_and_detect(0, 0.0, k[:-1], d)
    with pytest.raises(ValueError):
        detector.insert_and_detect(0, 0.0, k, d[:, :16])
    with pytest.raises(ValueError):
        detector.insert_and_detect(0, float("nan"), k, d)
    detector.insert_and_detect(5, 1.0, k, d)
    with pytest.raises(ValueError):
        detector.insert_and_detect(5, 2.0, k, d)  # ids must increase
    # Plain (x, y) keypoints are accepted.
    xy = np.stack([k["x"], k["y"]], axis=1)
    detector.insert_and_detect(6, 2.0, xy, d)
    with pytest.raises(ValueError):
        tv.LoopDetector(vocabulary, "bag-of-islands")
    with pytest.raises(ValueError):
        tv.LoopDetector(vocabulary, params={"strategy": "nonsense"})
