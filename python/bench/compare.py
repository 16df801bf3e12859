"""relocbench against what a Python user would pick instead, for headless depth rendering.

Same mesh (a generated room subdivided to ~100k and ~500k triangles), same RIO10 540×960
intrinsics, same camera-to-world poses. Measures depth frames/s and agreement with relocbench's
depth: the fraction of pixels whose z-depth is within 1 mm of relocbench's (pixels where both
see nothing agree; a pixel seen by one and not the other does not).

Conventions (docs/conventions.md): OpenCV camera frame (x right, y down, z forward), pixel (c, r)
has its centre at (c, r), depth is z-depth in metres. For the ray casters the rays are built here
from those conventions (direction R·K⁻¹·(c, r, 1), so the hit distance t is the z-depth); pyrender
gets the OpenGL camera (pose · diag(1, −1, −1, 1)) and its IntrinsicsCamera.

    pip install ./python open3d-cpu trimesh embreex pyrender     # not installed by CI
    python python/bench/compare.py [--frames 20] [--sizes 100000,500000] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
import traceback

import numpy as np

import relocbench as rb

W, H = rb.RIO10_SIZE
K = rb.RIO10_K


def subdivide(v: np.ndarray, f: np.ndarray):
    """Splits every triangle into four at its edge midpoints (midpoints are computed the same on
    both sides of an edge, so no cracks appear)."""
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    ab, bc, ca = (a + b) * 0.5, (b + c) * 0.5, (c + a) * 0.5
    tris = np.stack(
        [np.stack(t, 1) for t in ((a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca))], 1
    ).reshape(-1, 3, 3)
    verts = tris.reshape(-1, 3)
    faces = np.arange(len(verts), dtype=np.uint32).reshape(-1, 3)
    return verts, faces


def dense_room(target: int):
    """A synthetic room subdivided k times (×4 triangles each time), with the seed and k whose
    triangle count is closest to `target`: returns vertices, faces, the room's bounds, the seed."""
    best = None
    for seed in range(1, 41):
        n = rb.synth.room_model(seed).triangle_count
        for k in range(0, 8):
            if best is None or abs(n * 4**k - target) < abs(best[0] - target):
                best = (n * 4**k, seed, k)
    _, seed, k = best
    m = rb.synth.room_model(seed)
    v = m.vertices.astype(np.float64)[m.faces.astype(np.int64)].reshape(-1, 3)  # unshared vertices
    f = np.arange(len(v)).reshape(-1, 3)
    for _ in range(k):
        v, f = subdivide(v, f)
    # Share vertices again (an indexed mesh, as scans are): midpoints are bit-identical on both sides.
    v, inverse = np.unique(v.astype(np.float32), axis=0, return_inverse=True)
    f = inverse.reshape(-1, 3)
    lo, hi = m.vertices.min(0), m.vertices.max(0)
    return v, f.astype(np.uint32), lo, hi, seed


def poses_in(lo, hi, n: int, seed: int = 0):
    """n camera-to-world poses inside the room box, at eye height, looking at random points."""
    rng = np.random.default_rng(seed)
    out = []
    span = hi - lo
    while len(out) < n:
        eye = lo + span * np.array([rng.uniform(0.25, 0.75), rng.uniform(0.25, 0.75), 0.0])
        eye[2] = lo[2] + rng.uniform(1.2, 1.7)
        target = lo + span * rng.uniform(0.05, 0.95, 3)
        target[2] = lo[2] + rng.uniform(0.3, 1.5)
        z = target - eye
        if np.linalg.norm(z[:2]) < 0.5:
            continue
        z /= np.linalg.norm(z)
        x = np.cross([0.0, 0.0, -1.0], z)
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        p = np.eye(4)
        p[:3, 0], p[:3, 1], p[:3, 2], p[:3, 3] = x, y, z, eye
        out.append(p)
    return np.stack(out)


def pixel_rays():
    """Camera-frame directions K⁻¹·(c, r, 1) for every pixel centre, (H·W, 3), z = 1."""
    c, r = np.meshgrid(np.arange(W, dtype=np.float64), np.arange(H, dtype=np.float64))
    d = np.stack([(c - K[0, 2]) / K[0, 0], (r - K[1, 2]) / K[1, 1], np.ones_like(c)], -1)
    return d.reshape(-1, 3)


def agreement(ref: np.ndarray, other: np.ndarray) -> float:
    both_empty = (ref == 0) & (other == 0)
    close = (ref > 0) & (other > 0) & (np.abs(ref.astype(np.float64) - other) <= 1e-3)
    return float((both_empty | close).mean())


def timed(fn, poses, warmup: int = 1):
    for p in poses[:warmup]:
        fn(p)
    t0 = time.perf_counter()
    out = [fn(p) for p in poses]
    return out, time.perf_counter() - t0


# ---------------------------------------------------------------------------------------------


def run_relocbench(gpu, v, f, poses):
    scene = rb.Renderer(gpu).upload(rb.Model.from_arrays(v, f))
    single, t_single = timed(lambda p: scene.render(p, K, W, H, "depth").depth, poses)
    scene.render_many(poses[:2], K, W, H, "depth")
    t0 = time.perf_counter()
    many = scene.render_many(poses, K, W, H, "depth").depth
    t_many = time.perf_counter() - t0
    assert all(np.array_equal(a, b) for a, b in zip(single, many))
    return single, t_single, t_many


def run_open3d(v, f, poses):
    import open3d as o3d

    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(v), o3d.core.Tensor(f))
    dirs = pixel_rays()

    def render(p):
        d = dirs @ p[:3, :3].T
        rays = np.concatenate([np.broadcast_to(p[:3, 3], d.shape), d], 1).astype(np.float32)
        t = scene.cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy().reshape(H, W)
        return np.where(np.isfinite(t), t, 0).astype(np.float32)

    out, t = timed(render, poses)
    return out, t, f"open3d {o3d.__version__}"


def run_trimesh(v, f, poses):
    import trimesh

    mesh = trimesh.Trimesh(vertices=v, faces=f, process=False)
    engine = type(mesh.ray).__module__
    dirs = pixel_rays()

    def render(p):
        d = dirs @ p[:3, :3].T
        origins = np.broadcast_to(p[:3, 3], d.shape)
        loc, idx, _ = mesh.ray.intersects_location(origins, d, multiple_hits=False)
        depth = np.zeros(H * W, np.float32)
        depth[idx] = (loc - p[:3, 3]) @ p[:3, 2]
        return depth.reshape(H, W)

    out, t = timed(render, poses)
    return out, t, f"trimesh {trimesh.__version__} ({engine})"


def run_pyrender(v, f, poses, platform_name, offset):
    os.environ["PYOPENGL_PLATFORM"] = platform_name
    import pyrender
    import trimesh

    mesh = pyrender.Mesh.from_trimesh(trimesh.Trimesh(vertices=v, faces=f, process=False))
    scene = pyrender.Scene()
    scene.add(mesh)
    # `offset` 0.5: pixel edges at integers in pyrender's IntrinsicsCamera (the OpenCV centre (cx, cy)
    # is at (cx + 0.5, cy + 0.5) there); 0: the principal point passed as it is.
    cam = pyrender.IntrinsicsCamera(K[0, 0], K[1, 1], K[0, 2] + offset, K[1, 2] + offset, znear=0.05, zfar=100.0)
    node = scene.add(cam, pose=np.eye(4))
    r = pyrender.OffscreenRenderer(W, H)
    flip = np.diag([1.0, -1.0, -1.0, 1.0])

    def render(p):
        scene.set_pose(node, p @ flip)
        return r.render(scene, flags=pyrender.RenderFlags.DEPTH_ONLY).astype(np.float32)

    out, t = timed(render, poses)
    r.delete()
    return out, t, f"pyrender {pyrender.__version__} ({platform_name}, principal point + {offset})"


def probe_osmesa():
    """PyOpenGL reads PYOPENGL_PLATFORM once per process: OSMesa is tried in a child process."""
    import subprocess

    code = "import pyrender; pyrender.OffscreenRenderer(8, 8).delete()"
    env = dict(os.environ, PYOPENGL_PLATFORM="osmesa")
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError("pyrender with OSMesa: " + (r.stderr.strip().splitlines() or ["failed"])[-1])
    raise RuntimeError("pyrender with OSMesa starts; not timed (EGL row above)")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=20)
    ap.add_argument("--sizes", default="100000,500000")
    ap.add_argument("--json")
    ap.add_argument("--skip", default="", help="comma-separated: open3d,trimesh,pyrender")
    args = ap.parse_args()
    skip = set(filter(None, args.skip.split(",")))
    gpu = rb.Gpu()
    print(f"relocbench on {gpu.name} ({gpu.kind}); {platform.processor() or platform.machine()}, {os.cpu_count()} cores", flush=True)
    rows = []
    for target in map(int, args.sizes.split(",")):
        v, f, lo, hi, seed = dense_room(target)
        print(f"room seed {seed}: {len(f):,} triangles", flush=True)
        poses = poses_in(lo, hi, args.frames)
        ref, t1, tn = run_relocbench(gpu, v, f, poses)
        n = len(poses)
        rows.append(dict(tool="relocbench (render, 1 frame/call)", triangles=len(f), fps=n / t1, agreement=1.0))
        rows.append(dict(tool="relocbench (render_many, batch)", triangles=len(f), fps=n / tn, agreement=1.0))
        print(rows[-2], rows[-1], flush=True)
        others = [
            ("open3d", lambda: run_open3d(v, f, poses)),
            ("trimesh", lambda: run_trimesh(v, f, poses)),
            ("pyrender", lambda: run_pyrender(v, f, poses, "egl", 0.0)),
            ("pyrender", lambda: run_pyrender(v, f, poses, "egl", 0.5)),
            ("pyrender-osmesa", lambda: probe_osmesa()),
        ]
        for name, fn in others:
            if name in skip:
                continue
            try:
                out, t, label = fn()
                agree = float(np.mean([agreement(a, b) for a, b in zip(ref, out)]))
                rows.append(dict(tool=label, triangles=len(f), fps=n / t, agreement=agree))
            except Exception as e:  # a finding: record it
                msg = f"{type(e).__name__}: {e}".splitlines()[0][:200]
                rows.append(dict(tool=name, triangles=len(f), fps=None, agreement=None, error=msg))
                traceback.print_exc(limit=2, file=sys.stderr)
            print(rows[-1], flush=True)
    print()
    print("| tool | triangles | depth frames/s | pixels within 1 mm of relocbench |")
    print("|---|---:|---:|---:|")
    for r in rows:
        if r.get("error"):
            print(f"| {r['tool']} | {r['triangles']:,} | — | {r['error']} |")
        else:
            print(f"| {r['tool']} | {r['triangles']:,} | {r['fps']:.2f} | {100 * r['agreement']:.2f}% |")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    main()
