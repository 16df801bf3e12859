"""evaluate() and statistics() against the CLI on a generated dataset."""

import json

import numpy as np
import pytest

import relocbench as rb
from conftest import run_cli


def quat_wxyz(r):
    """Rotation matrix → unit quaternion (w, x, y, z), w ≥ 0."""
    m = r
    t = np.trace(m)
    if t > 0:
        s = np.sqrt(t + 1.0) * 2
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = np.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k]) * 2
        q = [0.0] * 4
        q[0] = (m[k, j] - m[j, k]) / s
        q[i + 1] = 0.25 * s
        q[j + 1] = (m[j, i] + m[i, j]) / s
        q[k + 1] = (m[k, i] + m[i, k]) / s
    q = np.array(q) / np.linalg.norm(q)
    return q if q[0] >= 0 else -q


def write_predictions(path, preds):
    with open(path, "w") as f:
        for frame, p in preds.items():
            if p is None:
                f.write(f"{frame} nan nan nan nan nan nan nan\n")
            else:
                q, t = quat_wxyz(p[:3, :3]), p[:3, 3]
                f.write(frame + " " + " ".join(f"{v:.17g}" for v in (*q, *t)) + "\n")


@pytest.fixture(scope="module")
def predictions(dataset):
    preds = rb.synth.simulate(dataset, "noisy", split="val", seed=3)
    assert len(preds) == 6 and all(p is None or p.shape == (4, 4) for p in preds.values())
    return preds


def test_evaluate_matches_cli_summary_json(dataset, predictions, cli, tmp_path, gpu):
    pred_file = tmp_path / "noisy.txt"
    write_predictions(pred_file, predictions)
    run_cli(cli, "eval", "--data", dataset, "--predictions", pred_file, "--split", "val", "--out", tmp_path / "cli")
    cli_json = json.loads((tmp_path / "cli" / "summary.json").read_text())

    from_file = rb.evaluate(dataset, pred_file, gpu=gpu)
    assert from_file.to_json() == cli_json
    s = from_file.summary
    assert s.method == "noisy" and s.frames == 6
    assert cli_json["methods"][0]["summary"]["e_f_015"] == s.e_f_015
    assert "E_f" in from_file.table() or "0.15" in from_file.table()

    # Per-frame arrays equal errors.txt (written with 6 decimals).
    rows = [line.split() for line in (tmp_path / "cli" / "noisy" / "errors.txt").read_text().splitlines()] if (tmp_path / "cli" / "noisy" / "errors.txt").exists() else None
    if rows is None:
        rows = [line.split() for line in (tmp_path / "cli" / "errors.txt").read_text().splitlines()]
    m = from_file.methods[0]
    assert m.frames == [r[0] for r in rows]
    np.testing.assert_allclose(m.translation_m, [float(r[1]) for r in rows], atol=5e-7)
    np.testing.assert_allclose(m.rotation_deg, [float(r[2]) for r in rows], atol=5e-7)
    np.testing.assert_allclose(m.dcre, [float(r[3]) for r in rows], atol=5e-7)
    assert m.dcre.dtype == np.float64 and m.object_relocalized.dtype == np.bool_

    # The same poses as a dict give the same numbers (quaternion round trip: ~1e-12).
    from_dict = rb.evaluate(dataset, predictions, gpu=gpu)
    a, b = from_dict.summary, s
    assert a.method == "predictions"
    for field in ("frames", "predicted", "e_a", "e_f_005", "e_f_015", "na", "outliers_a", "outliers_f", "failed"):
        assert getattr(a, field) == getattr(b, field), field
    assert a.median_translation_m == pytest.approx(b.median_translation_m, abs=1e-9)
    np.testing.assert_allclose(from_dict.methods[0].dcre, m.dcre, atol=1e-6, equal_nan=True)

    # Two methods by name; one perfect: E_f(0.05) = 1 on every predicted frame.
    gt = rb.synth.simulate(dataset, "accurate", seed=1)
    two = rb.evaluate(dataset, {"noisy": predictions, "gt": {f: p for f, p in gt.items()}}, gpu=gpu)
    assert [r.summary.method for r in two.methods] == ["noisy", "gt"]
    assert two.methods[1].summary.e_f_015 == 1.0


def test_evaluate_counts_problems(dataset, predictions, gpu):
    preds = dict(predictions)
    first = next(iter(preds))
    preds[first] = np.full((4, 4), np.nan)
    preds["seq01_02/frame-999999"] = np.eye(4)
    r = rb.evaluate(dataset, preds, gpu=gpu)
    assert r.summary.problems["unknown_frames"] == 1
    assert r.summary.problems["nan_predictions"] >= 1
    assert r.methods[0].problems["unknown_frames"]["count"] == 1


def test_evaluate_writes_outputs(dataset, predictions, tmp_path, gpu):
    r = rb.evaluate(dataset, predictions, gpu=gpu)
    plots = r.write(tmp_path / "out")
    assert (tmp_path / "out" / "summary.json").exists()
    assert any(p.endswith(".png") for p in plots)


def test_statistics_match_cli(dataset, cli, tmp_path, gpu):
    run_cli(cli, "stats", "--data", dataset, "--split", "val", "--out", tmp_path / "stats.txt")
    cli_rows = rb.read_stats(tmp_path / "stats.txt")
    ours = rb.statistics(dataset, split="val", gpu=gpu)
    assert list(ours["frame"]) == list(cli_rows["frame"]) and len(ours["frame"]) == 6
    for col in rb.STATS_COLUMNS:
        assert ours[col].dtype == np.float64
        # stats.txt holds the values with limited digits; the values themselves are the same computation.
        np.testing.assert_allclose(ours[col], cli_rows[col], rtol=1e-5, atol=1e-6, equal_nan=True, err_msg=col)
    written = rb.statistics(dataset, split="val", out=tmp_path / "py-stats.txt", gpu=gpu)
    assert (tmp_path / "py-stats.txt").read_text() == (tmp_path / "stats.txt").read_text()
    np.testing.assert_array_equal(written["frame"], cli_rows["frame"])


def test_relocalize_matches_cli(dataset, cli, tmp_path, gpu):
    """The ferns baseline from Python writes the same prediction files as `relocbench relocalize`
    and counts what it predicted; a bad split is a ValueError."""
    run_cli(cli, "relocalize", "--data", dataset, "--split", "val", "--out", tmp_path / "cli")
    got = rb.relocalize(dataset, tmp_path / "py", split="val", gpu=gpu)
    assert got["frames"] == 6 and set(got["predicted"]) == {"ferns", "ferns_icp"}
    assert 0 <= got["predicted"]["ferns_icp"] <= got["predicted"]["ferns"] <= 6
    assert "ms per query" in got["report"]
    for name in ("ferns.txt", "ferns_icp.txt"):
        assert (tmp_path / "py" / name).read_text() == (tmp_path / "cli" / name).read_text(), name
    with pytest.raises(ValueError):
        rb.relocalize(dataset, tmp_path / "bad", split="nope")
