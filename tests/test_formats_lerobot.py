"""LeRobot v3.0 datasets in and out, checked against the ``lerobot`` package's own LeRobotDataset (0.4.x).

Every lerobot call runs in its own interpreter, offline (no hub), on a local folder. One stand-in there: lerobot
imports torchvision when it loads, but the only torchvision wheel for torch 2.13 on PyPI is the CUDA build, which
cannot load against the CPU torch this project pins. lerobot uses torchvision only for image-typed features and
for its pyav decoder; the datasets here are video-typed and decoded by torchcodec, so the stand-in module is never
called (it raises if it is).
"""

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml

from hypergoal.formats.cache import demo_file
from hypergoal.formats.lerobot_reader import LeRobotReader
from tests.train_fixtures import write_config, write_demos

pytest.importorskip("lerobot", reason="lerobot 0.4 installs with: pip install --no-deps 'lerobot==0.4.4'")

FPS = 20
#: error of camera frames after an MP4 round trip (libsvtav1, crf 30, yuv420p) on the 64 px test images, whose
#: sharp-edged square is the hard case for 4:2:0 colour; docs/lerobot.md has the figures for simulator frames
MEAN_ABS_ERROR_MAX = 2.0  # [0-255 levels], mean over every pixel of a frame (measured: at most 0.52)
PSNR_MIN_DB = 30.0  # of every frame (measured: at least 35.0 dB)

LEROBOT_PRELUDE = """
import importlib.machinery, sys, types
try:
    import torchvision  # noqa: F401  (a working build, where there is one)
except Exception:
    for name in [n for n in sys.modules if n.split(".")[0] == "torchvision"]:
        del sys.modules[name]
    def _never(*args, **kwargs):
        raise RuntimeError("torchvision stand-in called: this dataset needs a real torchvision build")
    tv, tr = types.ModuleType("torchvision"), types.ModuleType("torchvision.transforms")
    tv.__spec__ = importlib.machinery.ModuleSpec("torchvision", None)
    tr.__spec__ = importlib.machinery.ModuleSpec("torchvision.transforms", None)
    tr.ToTensor, tv.transforms = _never, tr
    sys.modules.update({"torchvision": tv, "torchvision.transforms": tr})
import numpy as np
from lerobot.datasets.lerobot_dataset import LeRobotDataset
"""

READ_WITH_LEROBOT = LEROBOT_PRELUDE + """
root, out, camera = sys.argv[1], sys.argv[2], sys.argv[3]
ds = LeRobotDataset("local/converted", root=root, video_backend="torchcodec")
items = [ds[i] for i in range(len(ds))]
np.savez(out, num_episodes=ds.meta.total_episodes, fps=ds.fps,
         images=np.stack([(it[camera].numpy().transpose(1, 2, 0) * 255).round() for it in items]).astype(np.uint8),
         **{name: np.stack([it[name].numpy() for it in items]) for name in
            ("observation.state", "action", "observation.eef_pos", "observation.grasp", "next.reward", "imitate",
             "episode_index", "frame_index", "timestamp")},
         tasks=np.array([it["task"] for it in items]))
"""

WRITE_WITH_LEROBOT = LEROBOT_PRELUDE + """
root, out = sys.argv[1], sys.argv[2]
features = {
    "observation.images.front": {"dtype": "video", "shape": (64, 64, 3), "names": ["height", "width", "channels"]},
    "observation.state": {"dtype": "float32", "shape": (8,), "names": [f"joint{i}.pos" for i in range(7)] + ["grip"]},
    "action": {"dtype": "float32", "shape": (8,), "names": None},
    "observation.velocity": {"dtype": "float32", "shape": (7,), "names": None},
}
ds = LeRobotDataset.create("local/recorded", fps=20, root=root, features=features, use_videos=True,
                           image_writer_threads=0)
rng = np.random.default_rng(0)
written = {"images": [], "state": [], "action": []}
for episode in range(6):
    start = rng.uniform(-0.5, 0.5, 7)
    for t in range(20):
        joints = (start + 0.3 * t / 19).astype(np.float32)
        state = np.concatenate([joints, [1.0 if t < 10 else 0.0]]).astype(np.float32)
        action = np.concatenate([joints + 0.015, state[7:]]).astype(np.float32)
        image = np.zeros((64, 64, 3), np.uint8)
        x = int((joints[0] + 1) / 2 * 56)
        image[20:28, x:x + 8] = (255, 60, 30)
        ds.add_frame({"observation.images.front": image, "observation.state": state, "action": action,
                      "observation.velocity": np.zeros(7, np.float32), "task": "move the square"})
        for key, value in (("images", image), ("state", state), ("action", action)):
            written[key].append(value)
    ds.save_episode()
ds.finalize()
np.savez(out, **{k: np.stack(v) for k, v in written.items()})
"""


def offline_env(tmp_path: Path) -> dict[str, str]:
    """The environment of every lerobot and hypergoal process here: no hub, caches inside the test's folder."""
    return {**os.environ, "HF_HUB_OFFLINE": "1", "HF_DATASETS_OFFLINE": "1", "HF_HOME": str(tmp_path / "hf"),
            "HF_LEROBOT_HOME": str(tmp_path / "lerobot_home"), "HYPERGOAL_CACHE_DIR": str(tmp_path / "cache"),
            "MUJOCO_GL": "egl", "OMP_NUM_THREADS": "1"}


def run_python(script: str, *args, env: dict[str, str]) -> subprocess.CompletedProcess:
    proc = subprocess.run([sys.executable, "-c", textwrap.dedent(script), *map(str, args)], capture_output=True,
                          text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc


def hypergoal_dataset(*args, env: dict[str, str]) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "hypergoal.formats.cli", *map(str, args)], capture_output=True,
                          text=True, timeout=300, env=env)


def write_project_demos(path: Path, demos: int = 4, frames: int = 20) -> Path:
    """Small demos with every key this project's files carry (tests/train_fixtures.py plus rewards, dones,
    imitate, demo attributes, env metadata and the masks)."""
    write_demos(path, demos=demos, frames=frames)
    with h5py.File(path, "r+") as f:
        f["data"].attrs["env_args"] = json.dumps({"env_name": "pick_place", "env_kwargs": {"control_hz": FPS}})
        f["data"].attrs["attempted"] = demos
        for d in range(demos):
            g = f[f"data/demo_{d}"]
            g.attrs.update({"seed": d, "task": "pick_place", "difficulty": "d0", "target": d % 2,
                            "missed_grasp": d == 1, "action_noise_rad": 0.03})
            g["rewards"] = (np.arange(frames) >= frames - 3).astype(np.float32)
            g["dones"] = (np.arange(frames) == frames - 1).astype(np.uint8)
            g["imitate"] = np.where((d == 1) & (np.arange(frames) < 5), 0, 1).astype(np.uint8)
        f["mask/train"] = np.array([f"demo_{d}" for d in range(demos - 1)], dtype="S")
        f["mask/valid"] = np.array([f"demo_{demos - 1}"], dtype="S")
    return path


def frame_errors(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """(largest per-frame mean absolute error [levels], smallest per-frame PSNR [dB]) of frames (T, H, W, 3)."""
    diff = a.astype(np.float64) - b.astype(np.float64)
    mse = np.maximum(np.square(diff).mean(axis=(1, 2, 3)), 1e-12)
    return float(np.abs(diff).mean(axis=(1, 2, 3)).max()), float((10 * np.log10(255.0**2 / mse)).min())


def read_demos(path: Path) -> list[dict]:
    with h5py.File(path, "r") as f:
        names = sorted(f["data"], key=lambda n: int(n.split("_")[1]))
        return [{"obs": {k: v[()] for k, v in f["data"][n]["obs"].items()},
                 "arrays": {k: v[()] for k, v in f["data"][n].items() if isinstance(v, h5py.Dataset)},
                 "attrs": dict(f["data"][n].attrs)} for n in names]


@pytest.fixture(scope="module")
def converted(tmp_path_factory):
    """A project demo file, converted by hypergoal-dataset into a LeRobot folder."""
    tmp = tmp_path_factory.mktemp("to_lerobot")
    src = write_project_demos(tmp / "demos.hdf5")
    proc = hypergoal_dataset("convert", src, tmp / "lerobot", "--to", "lerobot", "--json", env=offline_env(tmp))
    assert proc.returncode == 0, proc.stderr
    return src, tmp / "lerobot", json.loads(proc.stdout), tmp


def test_lerobot_reads_the_converted_dataset_with_the_same_frames_and_actions(converted):
    src, folder, summary, tmp = converted
    assert summary["episodes"] == 4 and summary["frames"] == 80 and summary["fps"] == FPS
    info = json.loads((folder / "meta" / "info.json").read_text())
    assert info["codebase_version"] == "v3.0" and info["features"]["observation.images.agentview"]["info"][
        "video.codec"] == "av1"
    run_python(READ_WITH_LEROBOT, folder, tmp / "read.npz", "observation.images.agentview", env=offline_env(tmp))
    got = np.load(tmp / "read.npz")
    demos = read_demos(src)
    assert int(got["num_episodes"]) == 4 and int(got["fps"]) == FPS
    per_demo = {
        "state": [np.concatenate([d["obs"]["joint_pos"], d["obs"]["gripper"]], axis=1) for d in demos],
        "actions": [d["arrays"]["actions"] for d in demos], "eef": [d["obs"]["eef_pos"] for d in demos],
        "grasp": [d["obs"]["grasp"][:, 0] for d in demos], "rewards": [d["arrays"]["rewards"] for d in demos],
        "imitate": [d["arrays"]["imitate"] for d in demos], "images": [d["obs"]["agentview_image"] for d in demos]}
    cat = {key: np.concatenate(values) for key, values in per_demo.items()}
    np.testing.assert_array_equal(got["observation.state"], cat["state"])
    np.testing.assert_array_equal(got["action"], cat["actions"])
    np.testing.assert_array_equal(got["observation.eef_pos"], cat["eef"])
    np.testing.assert_array_equal(got["observation.grasp"], cat["grasp"])
    np.testing.assert_array_equal(got["next.reward"], cat["rewards"])
    np.testing.assert_array_equal(got["imitate"], cat["imitate"])
    np.testing.assert_array_equal(got["episode_index"], np.repeat(np.arange(4), 20))
    np.testing.assert_array_equal(got["frame_index"], np.tile(np.arange(20), 4))
    np.testing.assert_allclose(got["timestamp"], np.tile(np.arange(20) / FPS, 4), atol=1e-6)
    assert set(got["tasks"]) == {"pick_place"}
    mean_abs, psnr = frame_errors(got["images"], cat["images"])
    assert mean_abs <= MEAN_ABS_ERROR_MAX and psnr >= PSNR_MIN_DB, (mean_abs, psnr)
    # lerobot finds each frame by its timestamp, hypergoal's reader by its index: the same frame either way
    reader = LeRobotReader(folder)
    ours = np.concatenate([reader.camera(meta, "observation.images.agentview") for meta in reader.episodes()])
    assert np.abs(ours.astype(int) - got["images"].astype(int)).max() <= 1


def test_a_round_trip_through_lerobot_keeps_every_value(converted):
    src, folder, _, tmp = converted
    back = tmp / "back.hdf5"
    proc = hypergoal_dataset("convert", folder, back, "--to", "robomimic", env=offline_env(tmp))
    assert proc.returncode == 0, proc.stderr
    before, after = read_demos(src), read_demos(back)
    assert len(after) == len(before)
    for a, b in zip(before, after):
        assert b["attrs"] == a["attrs"]
        assert set(b["obs"]) == set(a["obs"]) and set(b["arrays"]) == set(a["arrays"])
        for key in a["arrays"]:
            assert b["arrays"][key].dtype == a["arrays"][key].dtype, key
            np.testing.assert_array_equal(b["arrays"][key], a["arrays"][key])
        for key in set(a["obs"]) - {"agentview_image"}:
            assert b["obs"][key].shape == a["obs"][key].shape, key
            np.testing.assert_array_equal(b["obs"][key], a["obs"][key])
        mean_abs, psnr = frame_errors(b["obs"]["agentview_image"], a["obs"]["agentview_image"])
        assert mean_abs <= MEAN_ABS_ERROR_MAX and psnr >= PSNR_MIN_DB, (mean_abs, psnr)
    with h5py.File(src, "r") as f, h5py.File(back, "r") as g:
        assert json.loads(g["data"].attrs["env_args"]) == json.loads(f["data"].attrs["env_args"])
        assert g["data"].attrs["attempted"] == 4 and g["data"].attrs["total"] == 80
        assert list(g["mask/valid"][()]) == [b"demo_3"] and list(g["mask/train"][()]) == [b"demo_0", b"demo_1",
                                                                                          b"demo_2"]


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A dataset written by lerobot's own writer, with its own key names (one MP4 for all episodes)."""
    tmp = tmp_path_factory.mktemp("from_lerobot")
    run_python(WRITE_WITH_LEROBOT, tmp / "recorded", tmp / "written.npz", env=offline_env(tmp))
    return tmp / "recorded", np.load(tmp / "written.npz"), tmp


def test_a_dataset_written_by_lerobot_converts_with_its_own_key_names(recorded):
    folder, written, tmp = recorded
    videos = list((folder / "videos").rglob("*.mp4"))
    assert len(videos) == 1  # lerobot packs the six episodes into one file: each is found by its time range
    out = tmp / "demos.hdf5"
    proc = hypergoal_dataset("convert", folder, out, "--to", "robomimic", "--json", env=offline_env(tmp))
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    assert summary["keys"]["images"] == {"agentview_image": "observation.images.front"}
    assert summary["ignored_features"] == ["observation.velocity"]
    demos = read_demos(out)
    assert len(demos) == 6 and all(d["attrs"]["task"] == "move the square" for d in demos)
    joints = np.concatenate([d["obs"]["joint_pos"] for d in demos])
    np.testing.assert_array_equal(joints, written["state"][:, :7])
    np.testing.assert_array_equal(np.concatenate([d["obs"]["gripper"] for d in demos]), written["state"][:, 7:])
    np.testing.assert_array_equal(np.concatenate([d["arrays"]["actions"] for d in demos]), written["action"])
    mean_abs, psnr = frame_errors(np.concatenate([d["obs"]["agentview_image"] for d in demos]), written["images"])
    assert mean_abs <= MEAN_ABS_ERROR_MAX and psnr >= PSNR_MIN_DB, (mean_abs, psnr)


def test_hypergoal_train_takes_a_lerobot_folder_directly(recorded, monkeypatch):
    folder, _, tmp = recorded
    config = write_config(tmp / "tiny.yaml", data={"privileged_keys": []})
    env = offline_env(tmp)
    proc = subprocess.run([sys.executable, "-m", "hypergoal.training.cli", "--data", str(folder), "--out",
                           str(tmp / "run" / "model.pt"), "--config", str(config), "--max-steps", "2", "--json"],
                          capture_output=True, text=True, timeout=600, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    assert summary["steps"] >= 2
    cached = list((tmp / "cache" / "lerobot").glob("recorded-*.hdf5"))
    assert len(cached) == 1 and len(read_demos(cached[0])) == 6
    monkeypatch.setenv("HYPERGOAL_CACHE_DIR", env["HYPERGOAL_CACHE_DIR"])
    mtime_ns = cached[0].stat().st_mtime_ns
    assert demo_file(folder) == cached[0] and cached[0].stat().st_mtime_ns == mtime_ns  # not converted again


def test_bad_input_is_one_sentence_and_leaves_nothing(converted, tmp_path):
    src, folder, _, _ = converted
    env = offline_env(tmp_path)
    empty = tmp_path / "empty"
    empty.mkdir()
    cases = [
        (("convert", empty, tmp_path / "x.hdf5", "--to", "robomimic"), "is not a LeRobot dataset folder"),
        (("convert", src, folder, "--to", "lerobot"), "already exists; pass --force"),
        (("convert", src, tmp_path / "y", "--to", "lerobot", "--keys",
          _keys(tmp_path, "widths", state_parts={"joint_pos": 6, "gripper": 1})), "set state_parts in the key mapping"),
        (("convert", folder, tmp_path / "z.hdf5", "--to", "robomimic", "--keys",
          _keys(tmp_path, "cameras", images={"agentview_image": "observation.images.wrist", "wrist": "observation.x"})),
         "has no camera 'observation.images.wrist'"),
        (("convert", src, tmp_path / "w", "--to", "lerobot", "--keys", _keys(tmp_path, "unknown", speed=1)),
         "speed is not a known key"),
    ]
    for args, expected in cases:
        proc = hypergoal_dataset(*args, env=env)
        assert proc.returncode == 1, (args, proc.stderr)
        assert "Traceback" not in proc.stderr and expected in proc.stderr, (args, proc.stderr)
        assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    left = {p.name for p in tmp_path.iterdir()} - {"empty", "hf", "lerobot_home", "cache"}
    assert left == {"keys_widths.yaml", "keys_cameras.yaml", "keys_unknown.yaml"}  # no partial output left


def _keys(folder: Path, name: str, **fields) -> Path:
    path = folder / f"keys_{name}.yaml"
    path.write_text(yaml.safe_dump(fields))
    return path
