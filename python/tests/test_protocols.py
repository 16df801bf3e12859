"""relocbench.protocols: the other benchmarks' pose files and protocols, numpy in, dict out,
checked against hand-computed cases and a float64 numpy reference of each error."""

import math

import numpy as np
import pytest

import relocbench
from relocbench.protocols import read_poses, score_protocols


def _rot(axis, deg):
    a = np.asarray(axis, dtype=np.float64)
    a = a / np.linalg.norm(a)
    t = math.radians(deg)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(t) * k + (1 - math.cos(t)) * k @ k


def _pose(r, t):
    m = np.eye(4)
    m[:3, :3] = r
    m[:3, 3] = t
    return m


def _reference(gt, est):
    """Centre distance (m) and rotation angle (°) from the definitions, float64."""
    t = np.linalg.norm(gt[:, :3, 3] - est[:, :3, 3], axis=1)
    rel = np.einsum("nji,njk->nik", gt[:, :3, :3], est[:, :3, :3])
    cos = np.clip((np.trace(rel, axis1=1, axis2=2) - 1) / 2, -1, 1)
    return t, np.degrees(np.arccos(cos))


def test_a_known_error_and_a_missing_frame():
    gt = np.stack([_pose(_rot([0, 1, 0], 10 * i), [i, 0, 1]) for i in range(4)])
    est = gt.copy()
    # Frame 1: 3 cm along x and 2.5° about z (camera-to-world, so the centre moves 3 cm).
    est[1] = gt[1] @ _pose(_rot([0, 0, 1], 2.5), [0, 0, 0])
    est[1, :3, 3] += [0.03, 0, 0]
    est[3] = np.nan  # no estimate
    s = score_protocols(gt, est, ("ace", "hloc", "pgt", "ltvl"))
    ace = s["ace"]["scenes"][0]
    assert (ace["frames"], ace["missing"]) == (4, 1)
    # 10cm/5°, 5cm/5°: frames 0, 1, 2 of 4; 2cm/2° and 1cm/1°: frames 0 and 2.
    assert ace["accuracy"] == pytest.approx([75.0, 75.0, 50.0, 50.0])
    # sorted([0, 2.5, 0, inf])[4 // 2] = 2.5 (ACE's index, not np.median).
    assert ace["median_rotation_deg"] == pytest.approx(2.5, abs=1e-9)
    assert ace["median_translation_cm"] == pytest.approx(3.0, abs=1e-9)
    hloc = s["hloc"]["scenes"][0]
    assert hloc["localized"] == 3
    # np.median([0, 0.03, 0, inf]) = 0.015; rotation np.median([0, 2.5, 0, 180]) = 1.25.
    assert hloc["median_translation_m"] == pytest.approx(0.015, abs=1e-12)
    assert hloc["median_rotation_deg"] == pytest.approx(1.25, abs=1e-9)
    pgt = s["pgt"]["scenes"][0]
    # max(2.5°, 3 cm) = 3 < 5: three of four.
    assert pgt["recall"] == pytest.approx(0.75) and s["pgt"]["mean_recall"] == pytest.approx(0.75)
    assert s["ltvl"]["all"]["percent"] == pytest.approx([50.0, 75.0, 75.0])
    only = score_protocols(gt, est, ("hloc",), hloc_only_localized=True)["hloc"]["scenes"][0]
    assert only["median_translation_m"] == pytest.approx(0.0, abs=1e-12)
    # Negative control: a correct estimate for frame 3 changes the numbers.
    est[3] = gt[3]
    assert score_protocols(gt, est, ("ace",))["ace"]["scenes"][0]["accuracy"] == pytest.approx([100, 100, 75, 75])


def test_errors_equal_the_float64_reference_on_random_poses():
    rng = np.random.default_rng(5)
    n = 200
    gt = np.stack([_pose(_rot(rng.normal(size=3), rng.uniform(0, 180)), rng.normal(size=3)) for _ in range(n)])
    est = np.stack([g @ _pose(_rot(rng.normal(size=3), rng.uniform(0, 40)), rng.normal(size=3) * 0.3) for g in gt])
    t, r = _reference(gt, est)
    s = score_protocols(gt, est, ("hloc",), median_all=True)
    h = s["hloc"]["scenes"][0]
    assert h["median_translation_m"] == pytest.approx(np.median(t), rel=1e-9)
    assert h["median_rotation_deg"] == pytest.approx(np.median(r), rel=1e-9)
    ace = score_protocols(gt, est, ("ace",))["ace"]["scenes"][0]
    assert ace["median_translation_cm"] == pytest.approx(np.sort(t)[n // 2] * 100, rel=1e-9)
    assert ace["median_rotation_deg"] == pytest.approx(np.sort(r)[n // 2], rel=1e-6)


def test_conventions_scenes_and_mapfree():
    rng = np.random.default_rng(9)
    gt = np.stack([_pose(_rot(rng.normal(size=3), 30), rng.normal(size=3)) for _ in range(10)])
    est = np.stack([g @ _pose(_rot([1, 0, 0], 1.0), [0.01, 0, 0]) for g in gt])
    c2w = score_protocols(gt, est, ("hloc",))
    w2c = score_protocols(np.linalg.inv(gt), np.linalg.inv(est), ("hloc",), convention="world-to-camera")
    assert w2c["hloc"]["scenes"][0]["median_rotation_deg"] == pytest.approx(c2w["hloc"]["scenes"][0]["median_rotation_deg"], rel=1e-9)
    two = score_protocols(gt, est, ("ace",), scenes=["a"] * 4 + ["b"] * 6)
    assert [s["scene"] for s in two["ace"]["scenes"]] == ["a", "b"]
    assert [s["frames"] for s in two["ace"]["scenes"]] == [4, 6]
    k = np.array([590.0, 590.0, 270.0, 360.0, 540, 720])
    m = score_protocols(gt, est, ("mapfree",), confidence=np.arange(10.0), intrinsics=k)["mapfree"]
    # Every 5th frame: frames 0 and 5.
    assert (m["frames"], m["failures"]) == (2, 0)
    assert m["estimated_fraction"] == 1.0 and m["avg_median_vcre_px"] > 0
    with pytest.raises(ValueError, match="protocol 'rio10'"):
        score_protocols(gt, est, ("rio10",))
    with pytest.raises(ValueError, match=r"estimates: expected shape \(10, 4, 4\)"):
        score_protocols(gt, est[:3], ("ace",))
    with pytest.raises(ValueError, match="ground_truth: non-finite"):
        score_protocols(est * np.nan, est, ("ace",))


def test_read_poses_of_each_convention(tmp_path):
    hloc = tmp_path / "hloc.txt"
    hloc.write_text("query/a.jpg 1 0 0 0 1 2 3\nquery/b.jpg nan 0 0 0 0 0 0\n")
    f = read_poses(hloc, "hloc")
    assert (f.format, f.convention, f.names) == ("hloc", "world-to-camera", ["query/a.jpg", "query/b.jpg"])
    # World-to-camera t = (1, 2, 3), identity rotation: the camera centre is −t.
    assert f.poses[0, :3, 3] == pytest.approx([-1, -2, -3])
    assert np.isnan(f.poses[1]).all() and f.confidence is None and f.lines == [1, 2]
    mapfree = tmp_path / "pose_s1.txt"
    mapfree.write_text("seq1/frame_00000.jpg 1 0 0 0 0 0 0 0.5\n")
    assert read_poses(mapfree, "mapfree").confidence == pytest.approx([0.5])
    bad = tmp_path / "bad.txt"
    bad.write_text("query/a.jpg 1 0 0 0 1 2 3\nquery/b.jpg 1 0 0\n")
    with pytest.raises(ValueError, match=r"bad.txt:2"):
        read_poses(bad, "hloc")
    with pytest.raises(ValueError, match="format 'nope'"):
        read_poses(bad, "nope")
    with pytest.raises(FileNotFoundError):
        read_poses(tmp_path / "missing.txt", "hloc")
    assert relocbench.protocols.PROTOCOLS == ("pgt", "ace", "hloc", "mapfree", "ltvl")
