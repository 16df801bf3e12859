"""relocbench from Python: render a scan, score a prediction, print Table 3.

    pip install ./python          # from the repository root; needs Rust and a Vulkan driver
    python examples/python/quickstart.py [workdir]
"""

import sys
import tempfile
from pathlib import Path

import numpy as np

import relocbench as rb

work = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp(prefix="relocbench-"))

# 1. A device: a real GPU when there is one, else lavapipe (software Vulkan).
gpu = rb.Gpu()
print(f"device: {gpu.name} ({gpu.kind}, {gpu.backend})")

# 2. A small synthetic RIO10-layout dataset (one scene: train + val sequences, 8 frames each).
data = rb.synth.generate(work / "data", seed=7, frames=8, scenes=1, splits=["train", "val"], gpu=gpu).root

# 3. Render the validation scan from its first ground-truth pose, with RIO10's 540×960 intrinsics.
seq = Path(data) / "seq01" / "seq01_02"
scan = rb.Model.load(seq / "mesh.obj")
scene = rb.Renderer(gpu).upload(scan)
pose = np.loadtxt(seq / "frame-000000.pose.txt").reshape(4, 4)  # camera-to-world
W, H = rb.RIO10_SIZE
img = scene.render(pose, rb.RIO10_K, W, H)  # color (H,W,4) uint8, depth (H,W) float32 m, ids (H,W) uint32
print(f"rendered {scan.triangle_count} triangles: depth {img.depth.min():.2f}..{img.depth.max():.2f} m, "
      f"{len(np.unique(img.ids))} instance ids")

# 4. Score one prediction: the camera 3 cm to the right and turned 1 degree.
a = np.radians(1.0)
turn = np.array([[np.cos(a), 0, np.sin(a), 0.03], [0, 1, 0, 0], [-np.sin(a), 0, np.cos(a), 0], [0, 0, 0, 1]])
pred = pose @ turn
t, r = rb.pose_errors(pose, pred)
print(f"prediction: Δt = {100 * t:.1f} cm, Δθ = {r:.2f}°, DCRE = {rb.dcre(img.depth, rb.RIO10_K, pose, pred, gpu=gpu):.4f}")

# 5. Evaluate a simulated re-localizer on the validation split and print Table 3.
predictions = rb.synth.simulate(data, "noisy", split="val")
result = rb.evaluate(data, {"noisy": predictions}, gpu=gpu)
print(result.table())
s = result.summary
print(f"E_f(0.15) = {s.e_f_015:.3f}, median Δt = {s.median_translation_m:.3f} m; "
      f"per-frame DCRE array of shape {result.methods[0].dcre.shape}")
