"""Measures against numpy f64 implementations of the formulas of docs/measures.md, analytic values,
and the crate's backends against each other."""

import numpy as np
import pytest

import relocbench as rb
from conftest import K_of, look_at

W, H = 40, 30
K = K_of(50.0, 52.0, 19.5, 14.5)
DIAG = np.hypot(W, H)


def rigid(rx=0.0, ry=0.0, rz=0.0, t=(0.0, 0.0, 0.0)):
    def rot(axis, a):
        c, s = np.cos(a), np.sin(a)
        m = np.eye(3)
        i, j = [(1, 2), (0, 2), (0, 1)][axis]
        m[i, i], m[i, j], m[j, i], m[j, j] = c, -s, s, c
        return m

    p = np.eye(4)
    p[:3, :3] = rot(0, rx) @ rot(1, ry) @ rot(2, rz)
    p[:3, 3] = t
    return p


def dcre_numpy(depth, K, gt, pred):
    """docs/measures.md (DCRE): mean over pixels with depth of min(‖û − u‖ / diag, 1), f64."""
    r, c = np.nonzero(depth)
    z = depth[r, c].astype(np.float64)
    x = np.stack([(c - K[0, 2]) / K[0, 0] * z, (r - K[1, 2]) / K[1, 1] * z, z, np.ones_like(z)])
    xh = np.linalg.inv(pred) @ gt @ x
    with np.errstate(divide="ignore", invalid="ignore"):
        u = K[0, 0] * xh[0] / xh[2] + K[0, 2]
        v = K[1, 1] * xh[1] / xh[2] + K[1, 2]
        e = np.hypot(u - c, v - r) / np.hypot(depth.shape[1], depth.shape[0])
    e = np.where(np.isfinite(e) & (e < 1), e, 1.0)
    return e.mean()


@pytest.fixture(scope="module")
def depth():
    rng = np.random.default_rng(4)
    d = rng.uniform(1.0, 4.0, (H, W)).astype(np.float32)
    d[rng.random((H, W)) < 0.1] = 0
    return d


def test_dcre_matches_numpy_and_backends_agree(depth, gpu):
    gt = rigid(0.1, -0.2, 0.05, (1.0, 2.0, 0.5))
    rng = np.random.default_rng(9)
    for _ in range(5):
        pred = gt @ rigid(*rng.normal(0, 0.05, 3), t=rng.normal(0, 0.1, 3))
        want = dcre_numpy(depth, K, gt, pred)
        assert rb.dcre(depth, K, gt, pred, backend="reference") == pytest.approx(want, rel=1e-9)
        assert rb.dcre(depth, K, gt, pred, backend="fast") == pytest.approx(want, rel=1e-4)
        assert rb.dcre(depth, K, gt, pred, backend="gpu", gpu=gpu) == pytest.approx(want, rel=1e-4)
        assert rb.dcre(depth, K, gt, pred, gpu=gpu) == pytest.approx(want, rel=1e-4)
    # negative control: a different prediction gives a different value
    assert rb.dcre(depth, K, gt, gt) == pytest.approx(0.0, abs=1e-6)  # f32 kernel
    assert rb.dcre(depth, K, gt, gt @ rigid(t=(0.05, 0, 0))) > 0.01


def test_dcre_map_mean_is_dcre_and_marks_invalid(depth, gpu):
    gt = rigid(0.1, -0.2, 0.05, (1.0, 2.0, 0.5))
    pred = gt @ rigid(0.02, -0.01, 0.03, t=(0.05, -0.02, 0.04))
    want = dcre_numpy(depth, K, gt, pred)
    for backend in ["reference", "fast", "gpu"]:
        m = rb.dcre_map(depth, K, gt, pred, backend=backend, gpu=gpu)
        assert m.shape == (H, W) and m.dtype == np.float32
        assert np.array_equal(np.isnan(m), depth == 0)  # invalid exactly where there is no depth
        assert float(np.nanmean(m.astype(np.float64))) == pytest.approx(want, rel=1e-5)
        assert float(np.nanmean(m)) == pytest.approx(rb.dcre(depth, K, gt, pred, backend=backend, gpu=gpu), abs=1e-6)
    # negative control: the map at the ground truth is zero wherever it is valid
    m0 = rb.dcre_map(depth, K, gt, gt, backend="reference")
    assert np.nanmax(m0) < 1e-9


def test_dcre_analytic_translation():
    # Constant depth z, prediction moved by t along x: every pixel moves by fx·t/z.
    z, t = 2.0, 0.1
    d = np.full((H, W), z, np.float32)
    pred = rigid(t=(t, 0, 0))
    assert rb.dcre(d, K, np.eye(4), pred, backend="reference") == pytest.approx(K[0, 0] * t / z / DIAG, rel=1e-12)
    assert rb.dcre(np.zeros((H, W), np.float32), K, np.eye(4), pred) is None


def test_dcre_many_and_batch(depth, gpu):
    gt = rigid(t=(0.5, 0, 0))
    preds = np.stack([gt @ rigid(0.01 * i, t=(0.02 * i, 0, 0)) for i in range(6)])
    many = rb.dcre_many(depth, K, gt, preds, gpu=gpu)
    assert many.shape == (6,) and many.dtype == np.float64
    for i in range(6):
        assert many[i] == pytest.approx(rb.dcre(depth, K, gt, preds[i], gpu=gpu), rel=1e-6)
    depths = np.stack([depth, depth * 2, np.zeros_like(depth)])
    gts = np.stack([gt] * 3)
    batch = rb.dcre_batch(depths, K, gts, preds[:3], backend="reference")
    assert batch[0] == pytest.approx(dcre_numpy(depths[0], K, gt, preds[0]), rel=1e-9)
    assert batch[1] == pytest.approx(dcre_numpy(depths[1], K, gt, preds[1]), rel=1e-9)
    assert np.isnan(batch[2])


def test_pose_errors():
    gt = rigid(0.2, 0.1, -0.3, (1.0, 2.0, 3.0))
    pred = rigid(0.2, 0.1, -0.3, (1.0, 2.0, 3.0)) @ rigid(ry=np.radians(30), t=(0, 0, 0))
    pred[:3, 3] += (0.3, 0.4, 0.0)
    t, r = rb.pose_errors(gt, pred)
    assert t == pytest.approx(0.5, abs=1e-12)
    assert r == pytest.approx(30.0, abs=1e-9)
    ts, rs = rb.pose_errors(np.stack([gt, gt]), np.stack([gt, pred]))
    np.testing.assert_allclose(ts, [0.0, 0.5], atol=1e-12)
    np.testing.assert_allclose(rs, [0.0, 30.0], atol=1e-6)


def gray(img):
    return np.round(0.299 * img[..., 0] + 0.587 * img[..., 1] + 0.114 * img[..., 2])


def vol_numpy(img):
    g = np.pad(gray(img.astype(np.float64)), 1, mode="reflect")  # numpy "reflect" = BORDER_REFLECT_101
    lap = g[:-2, 1:-1] + g[2:, 1:-1] + g[1:-1, :-2] + g[1:-1, 2:] - 4 * g[1:-1, 1:-1]
    return lap.var()


def test_variance_of_laplacian(gpu):
    rng = np.random.default_rng(1)
    img = rng.integers(0, 256, (31, 45, 3), dtype=np.uint8)
    want = vol_numpy(img)
    assert rb.variance_of_laplacian(img) == pytest.approx(want, rel=1e-12)
    assert rb.variance_of_laplacian(img, gpu=gpu) == pytest.approx(want, rel=1e-5)
    assert rb.variance_of_laplacian(np.full((8, 8, 4), 77, np.uint8)) == 0.0


def test_context_volume_pyramid():
    # Constant depth z over the whole image: the hull of the back-projected pixel centres and the
    # camera centre is a pyramid of height z over a (W-1)·z/fx × (H-1)·z/fy rectangle.
    z = 3.0
    d = np.full((H, W), z, np.float32)
    want = (W - 1) * z / K[0, 0] * (H - 1) * z / K[1, 1] * z / 3.0
    assert rb.context_volume(d, K, stride=1) == pytest.approx(want, rel=1e-6)  # f32 back-projection
    assert rb.context_volume(d * 2, K, stride=1) == pytest.approx(want * 8, rel=1e-6)
    assert rb.context_volume(d, K, stride=1) != pytest.approx(want * 1.01, rel=1e-6)


def test_pose_novelty(depth, gpu):
    gt = rigid(t=(0.1, 0.2, 0.3))
    train = np.stack([gt @ rigid(t=(0.2 * (i + 1), 0, 0)) for i in range(4)])
    want = min(dcre_numpy(depth, K, gt, p) for p in train) * DIAG
    assert rb.pose_novelty(depth, K, gt, train, backend="reference") == pytest.approx(want, rel=1e-9)
    assert rb.pose_novelty(depth, K, gt, train, gpu=gpu) == pytest.approx(want, rel=1e-4)
    assert rb.pose_novelty(depth, K, gt, np.concatenate([train, gt[None]])) == pytest.approx(0.0, abs=1e-4)


def test_change_measures(renderer, room):
    model, scene = room
    pose = look_at((1.0, 1.2, 1.5), (4.0, 4.0, 0.8))
    same = rb.change_measures(scene, scene, pose, K, W, H)
    assert same.zeta_v == pytest.approx(0.0, abs=1e-9)
    assert same.rho_v == pytest.approx(1.0, abs=1e-9)
    assert same.zeta_s == 0.0 and same.zeta_g_mm == pytest.approx(0.0, abs=1e-9)
    # The same room moved 10 cm towards the camera's right: geometry changes.
    v = model.vertices + np.array([0.1, -0.1, 0.0], np.float32)
    moved = renderer.upload(rb.Model.from_arrays(v, model.faces, uv=model.uv, texture=model.texture, instance_ids=model.instance_ids))
    diff = rb.change_measures(moved, scene, pose, K, W, H)
    assert diff.zeta_g_mm > 5.0 and diff.zeta_v > 0.0
    # ζ_g against the renders: mean |Δdepth| in mm over pixels with depth in both.
    a = moved.render(pose, K, W, H, "depth").depth.astype(np.float64)
    b = scene.render(pose, K, W, H, "depth").depth.astype(np.float64)
    both = (a > 0) & (b > 0)
    assert diff.zeta_g_mm == pytest.approx(np.abs(a - b)[both].mean() * 1000, rel=1e-4)
