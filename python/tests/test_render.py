"""Rendering: shapes and dtypes, analytic depth, the crate's own renders (the generated dataset's
depth and instance PNGs), batches, principal point, threads."""

import threading

import numpy as np
import pytest

import relocbench as rb
from conftest import K_of, look_at, read_intrinsics, read_png16, read_pose_txt

W, H = 64, 48
K = K_of(60.0, 62.0, 31.5, 23.5)


def plane_model(z=2.0, half=50.0, ident=7):
    v = np.array([[-half, -half, z], [half, -half, z], [half, half, z], [-half, half, z]])
    f = np.array([[0, 1, 2], [0, 2, 3]])
    return rb.Model.from_arrays(v, f, instance_ids=np.full(4, ident), colors=np.full((4, 3), 200, np.uint8))


def test_shapes_and_dtypes(room):
    model, scene = room
    pose = look_at((1.0, 1.0, 1.5), (3.0, 3.0, 1.0))
    img = scene.render(pose, K, W, H)
    assert img.color.shape == (H, W, 4) and img.color.dtype == np.uint8
    assert img.depth.shape == (H, W) and img.depth.dtype == np.float32
    assert img.ids.shape == (H, W) and img.ids.dtype == np.uint32
    assert (img.depth > 0).mean() > 0.99  # inside a closed room
    only = scene.render(pose, K, W, H, targets=["depth"])
    assert only.color is None and only.ids is None
    np.testing.assert_array_equal(only.depth, img.depth)
    many = scene.render_many(np.stack([pose] * 3), K, W, H, targets=("color", "ids"))
    assert many.color.shape == (3, H, W, 4) and many.ids.shape == (3, H, W) and many.depth is None
    assert model.vertices.dtype == np.float32 and model.faces.dtype == np.uint32
    assert model.texture is not None and model.texture.shape[2] == 4


def test_analytic_plane_depth(renderer):
    # A fronto-parallel plane at z = 2 m seen from the identity pose: z-depth (not ray length) is
    # 2 at every pixel, and the id is the plane's.
    img = renderer.upload(plane_model()).render(np.eye(4), K, W, H)
    np.testing.assert_allclose(img.depth, 2.0, rtol=1e-6)
    assert (img.ids == 7).all()
    # A tilted plane x + z = 3: at pixel (c, r) the ray x = z (c - cx) / fx gives z = 3 / (1 + (c - cx) / fx).
    v = np.array([[-5.0, -40, 8.0], [2.9, -40, 0.1], [2.9, 40, 0.1], [-5.0, 40, 8.0]])
    img = renderer.upload(rb.Model.from_arrays(v, [[0, 1, 2], [0, 2, 3]])).render(np.eye(4), K, W, H, "depth")
    c = np.arange(W)
    expected = 3.0 / (1.0 + (c - K[0, 2]) / K[0, 0])
    np.testing.assert_allclose(img.depth, np.broadcast_to(expected, (H, W)), rtol=2e-5)


def test_principal_point_shifts_the_image(renderer):
    # An edge at x = 0 (plane only for x > 0) lies half a pixel left of column cx + 0.5; moving cx by 9 px moves the edge by 9.
    v = np.array([[0.0, -9, 2], [9, -9, 2], [9, 9, 2], [0.0, 9, 2]])
    scene = renderer.upload(rb.Model.from_arrays(v, [[0, 1, 2], [0, 2, 3]]))
    first = []
    for cx in (20.5, 29.5):
        d = scene.render(np.eye(4), K_of(60, 60, cx, 23.5), W, H, "depth").depth
        first.append(int(np.argmax(d[H // 2] > 0)))
    assert first == [21, 30]


def test_equals_the_crates_dataset_renders(dataset, renderer):
    # The generator wrote depth (mm, rounded) and instance PNGs with the crate's renderer from
    # mesh.obj: rendering the same mesh at the same pose from Python gives the same images.
    seq = dataset / "seq01" / "seq01_02"
    scene = renderer.upload(rb.Model.load(seq / "mesh.obj"))
    K_seq = read_intrinsics(dataset, "seq01_02")
    frames = sorted(seq.glob("frame-*.pose.txt"))[:3]
    assert frames
    for pose_file in frames:
        stem = pose_file.name[: -len(".pose.txt")]
        img = scene.render(read_pose_txt(pose_file), K_seq, 135, 240, ("depth", "ids"))
        mm = read_png16(seq / f"{stem}.rendered.depth.png")
        assert mm.shape == img.depth.shape
        ours = np.where(img.depth > 0, np.round(img.depth.astype(np.float64) * 1000.0), 0)
        assert np.abs(ours - mm).max() <= 1, "depth differs from the crate's by more than rounding"
        assert (ours == mm).mean() > 0.999
        ids = read_png16(seq / f"{stem}.instances.png")
        np.testing.assert_array_equal(img.ids, ids)


def test_render_many_equals_single_renders(room):
    _, scene = room
    poses = np.stack([look_at((1.0 + 0.3 * i, 1.5, 1.4), (4.0, 3.0, 1.0)) for i in range(10)])
    many = scene.render_many(poses, K, W, H)
    for i in (0, 7, 9):
        one = scene.render(poses[i], K, W, H)
        np.testing.assert_array_equal(many.depth[i], one.depth)
        np.testing.assert_array_equal(many.color[i], one.color)
        np.testing.assert_array_equal(many.ids[i], one.ids)
    assert not np.array_equal(many.depth[0], many.depth[9])  # negative control: poses differ


def test_render_from_threads(room):
    _, scene = room
    poses = [look_at((1.0 + 0.2 * i, 1.2, 1.5), (4.0, 4.0, 0.8)) for i in range(8)]
    expected = [scene.render(p, K, W, H, "depth").depth for p in poses]
    results = [None] * len(poses)
    errors = []

    def work(i):
        try:
            for _ in range(3):
                results[i] = scene.render(poses[i], K, W, H, "depth").depth
        except Exception as e:  # pragma: no cover - reported below
            errors.append(e)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(len(poses))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    for a, b in zip(results, expected):
        np.testing.assert_array_equal(a, b)


def test_gpu_is_described(gpu):
    assert gpu.name
    assert gpu.kind in ("discrete-gpu", "integrated-gpu", "virtual-gpu", "cpu", "other")
    assert gpu.backend == "vulkan"
    assert isinstance(gpu.is_cpu, bool) and gpu.is_cpu == (gpu.kind == "cpu")
