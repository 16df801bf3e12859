"""Bad inputs: clear Python exceptions with the crate's messages, never a panic."""

import numpy as np
import pytest

import relocbench as rb
from conftest import K_of

K = K_of(50.0, 50.0, 15.5, 11.5)
D = np.full((24, 32), 2.0, np.float32)


def test_pose_shapes_and_values():
    with pytest.raises(ValueError, match="shape"):
        rb.dcre(D, K, np.eye(3), np.eye(4))
    with pytest.raises(ValueError, match="non-finite"):
        rb.dcre(D, K, np.eye(4), np.full((4, 4), np.nan))
    bad = np.eye(4)
    bad[3, 0] = 1
    with pytest.raises(ValueError, match="rigid"):
        rb.pose_errors(np.eye(4), bad)
    with pytest.raises(ValueError, match="dtype"):
        rb.pose_errors(np.eye(4).astype(complex), np.eye(4))
    with pytest.raises(ValueError, match="rotation"):
        rb.pose_errors(np.eye(4), np.diag([2.0, 1, 1, 1]))
    with pytest.raises(ValueError, match=r"\(N, 4, 4\)"):
        rb.dcre_many(D, K, np.eye(4), np.eye(4))


def test_depth_and_intrinsics():
    with pytest.raises(ValueError, match="float"):
        rb.dcre(D.astype(np.int32), K, np.eye(4), np.eye(4))
    with pytest.raises(ValueError, match="non-finite"):
        d = D.copy()
        d[0, 0] = np.inf
        rb.dcre(d, K, np.eye(4), np.eye(4))
    with pytest.raises(ValueError, match="skew"):
        k = K.copy()
        k[0, 1] = 1
        rb.dcre(D, k, np.eye(4), np.eye(4))
    with pytest.raises(ValueError, match="focal"):
        rb.dcre(D, K_of(0.0, 50, 15.5, 11.5), np.eye(4), np.eye(4))
    with pytest.raises(ValueError, match="3×3"):
        rb.context_volume(D, np.eye(4))
    with pytest.raises(ValueError, match="stride"):
        rb.context_volume(D, K, stride=0)
    with pytest.raises(ValueError, match="backend"):
        rb.dcre(D, K, np.eye(4), np.eye(4), backend="cuda")
    with pytest.raises(ValueError, match="training pose"):
        rb.pose_novelty(D, K, np.eye(4), np.zeros((0, 4, 4)))
    with pytest.raises(ValueError, match="uint8"):
        rb.variance_of_laplacian(np.zeros((4, 4, 3), np.float32))


def test_render_arguments(room):
    _, scene = room
    with pytest.raises(ValueError, match="targets"):
        scene.render(np.eye(4), K, 32, 24, targets=["normals"])
    with pytest.raises(ValueError, match="width"):
        scene.render(np.eye(4), K, 0, 24)
    with pytest.raises(ValueError, match="width"):
        scene.render(np.eye(4), K, 20000, 24)
    with pytest.raises(ValueError, match="non-finite"):
        scene.render_many(np.stack([np.eye(4), np.full((4, 4), np.nan)]), K, 32, 24)
    with pytest.raises(ValueError):
        rb.Renderer(None)
    with pytest.raises(ValueError, match="adapter"):
        rb.Gpu("tpu")


def test_model_arrays():
    v = np.zeros((3, 3))
    with pytest.raises(ValueError, match="indices"):
        rb.Model.from_arrays(v, [[0, 1, 3]])
    with pytest.raises(ValueError, match="non-finite"):
        rb.Model.from_arrays(np.full((3, 3), np.nan), [[0, 1, 2]])
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        rb.Model.from_arrays(np.zeros((3, 2)), [[0, 1, 2]])
    with pytest.raises(ValueError, match="together"):
        rb.Model.from_arrays(v, [[0, 1, 2]], uv=np.zeros((3, 2)))
    with pytest.raises(ValueError, match="empty mesh"):
        rb.Model.from_arrays(v, np.zeros((0, 3), int))
    with pytest.raises(ValueError, match="instance_ids"):
        rb.Model.from_arrays(v, [[0, 1, 2]], instance_ids=[-1, 0, 0])


def test_files(tmp_path):
    missing = tmp_path / "nope.obj"
    with pytest.raises(FileNotFoundError, match="nope.obj"):
        rb.Model.load(missing)
    bad = tmp_path / "bad.obj"
    bad.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n")
    with pytest.raises(ValueError, match=r"bad.obj:4"):
        rb.Model.load(bad)
    with pytest.raises((FileNotFoundError, OSError), match="nowhere"):
        rb.evaluate(tmp_path / "nowhere", {"seq01_02/frame-000000": np.eye(4)})
    with pytest.raises(ValueError, match="split"):
        rb.evaluate(tmp_path, {}, split="dev")
    with pytest.raises(FileNotFoundError, match="stats.txt"):
        rb.read_stats(tmp_path / "stats.txt")
    (tmp_path / "s.txt").write_text("frame\tNSSD\nseq01_01/frame-000000\tabc\n")
    with pytest.raises(ValueError, match="s.txt:"):
        rb.read_stats(tmp_path / "s.txt")


def test_bad_prediction_file(dataset, tmp_path):
    p = tmp_path / "m.txt"
    p.write_text("seq01_02/frame-000000 1 0 0\n")
    with pytest.raises(ValueError, match="m.txt:1"):
        rb.evaluate(dataset, p)


def test_synth_arguments(tmp_path):
    with pytest.raises(ValueError, match="frames"):
        rb.synth.generate(tmp_path, frames=1)
    with pytest.raises(ValueError, match="size"):
        rb.synth.generate(tmp_path, size="huge")
    with pytest.raises(ValueError, match="kind"):
        rb.synth.simulate(tmp_path, kind="psychic")
