"""hypergoal-collect and hypergoal-sim goal, run as real processes; the HDF5 read back with plain h5py."""

import json
import signal
import subprocess
import sys
import time

import cv2
import h5py
import numpy as np
import pytest

from hypergoal.sim_bridge.episode import run_expert_episode
from hypergoal.sim_bridge.sim_arm import SimArm
from tests.ctrl_c import ctrl_c_as_at_a_shell


def cli(*args, **kw):
    return subprocess.run([sys.executable, "-m", *args], capture_output=True, text=True, timeout=300, **kw)


def collect(*args):
    return cli("hypergoal.sim_bridge.collect", *args)


@pytest.fixture(scope="module")
def demos(tmp_path_factory):
    out = tmp_path_factory.mktemp("collect") / "demos.hdf5"
    proc = collect("--task", "pick_place", "--difficulty", "d0", "--episodes", "3", "--seed", "20",
                   "--workers", "2", "--out", str(out), "--action-noise", "0.03", "--json")
    assert proc.returncode == 0, proc.stderr
    return out, json.loads(proc.stdout.strip().splitlines()[-1])


def test_hdf5_has_the_robomimic_layout(demos):
    out, summary = demos
    assert summary["episodes"] == 3 and summary["attempted"] == 3 + summary["discarded"]
    with h5py.File(out, "r") as f:
        data = f["data"]
        env = json.loads(data.attrs["env_args"])
        assert env["env_kwargs"]["task"] == "pick_place" and env["env_kwargs"]["action_noise_rad"] == 0.03
        assert env["env_kwargs"]["randomize"] is None and summary["randomize"] is None
        assert json.loads(data.attrs["object_pos_names"]) == ["cube", "plate_a", "plate_b"]
        names = sorted(data.keys(), key=lambda n: int(n.split("_")[1]))
        assert names == ["demo_0", "demo_1", "demo_2"]
        total = 0
        for name in names:
            demo = data[name]
            t = int(demo.attrs["num_samples"])
            total += t
            assert demo["actions"].shape == (t, 8) and demo["actions"].dtype == np.float32
            obs = demo["obs"]
            assert obs["agentview_image"].shape == (t, 128, 128, 3) and obs["agentview_image"].dtype == np.uint8
            assert obs["joint_pos"].shape == (t, 7) and obs["gripper"].shape == (t, 1)
            assert obs["eef_pos"].shape == (t, 3) and obs["object_pos"].shape == (t, 9)
            assert obs["grasp"][:].max() == 1.0  # the cube was held at some point
            assert demo["rewards"][-1] == 1.0 and demo["dones"][-1] == 1
            assert "scene_draw" not in demo.attrs  # only with --randomize
        assert data.attrs["total"] == total == summary["samples"]
        train = {n.decode() for n in f["mask/train"][:]}
        valid = {n.decode() for n in f["mask/valid"][:]}
        assert train | valid == set(names) and not train & valid


def test_stored_demo_equals_the_episode_its_seed_gives(demos):
    out, _ = demos
    with h5py.File(out, "r") as f:
        demo = f["data/demo_1"]
        seed = int(demo.attrs["seed"])
        images, actions = demo["obs/agentview_image"][:], demo["actions"][:]
    with SimArm() as arm:
        ep = run_expert_episode(arm, "pick_place", "d0", seed, action_noise_rad=0.03)
    assert np.array_equal(images, ep.images) and np.array_equal(actions, ep.actions)


@pytest.mark.parametrize("args,code,message", [
    (["--task", "juggle"], 2, "invalid choice"),
    (["--difficulty", "d7"], 2, "invalid choice"),
    (["--episodes", "0"], 2, "must be at least 1"),
    (["--action-noise", "nan"], 2, "must be a number"),
    (["--miss-fraction", "1.5"], 2, "must be a number from 0 to 1"),
])
def test_bad_arguments_are_usage_errors(tmp_path, args, code, message):
    base = {"--task": "reach", "--difficulty": "d0", "--episodes": "1", "--out": str(tmp_path / "x.hdf5")}
    for key, value in zip(args[::2], args[1::2]):
        base[key] = value
    proc = collect(*[x for kv in base.items() for x in kv])
    assert proc.returncode == code and message in proc.stderr
    assert not list(tmp_path.iterdir())


def test_existing_out_is_kept_without_force(tmp_path):
    out = tmp_path / "demos.hdf5"
    out.write_bytes(b"precious")
    proc = collect("--task", "reach", "--difficulty", "d0", "--episodes", "1", "--out", str(out))
    assert proc.returncode == 1
    assert proc.stderr.count("\n") == 1 and "--force" in proc.stderr
    assert out.read_bytes() == b"precious"


def test_unwritable_out_is_a_clear_error(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    proc = collect("--task", "reach", "--difficulty", "d0", "--episodes", "1", "--out", str(blocker / "d.hdf5"))
    assert proc.returncode == 1 and proc.stderr.startswith("error: cannot write")
    assert [p.name for p in tmp_path.iterdir()] == ["file"]


def test_ctrl_c_leaves_a_valid_file_or_nothing(tmp_path):
    out = tmp_path / "demos.hdf5"
    proc = subprocess.Popen([sys.executable, "-m", "hypergoal.sim_bridge.collect", "--task", "reach",
                             "--difficulty", "d0", "--episodes", "200", "--workers", "1", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=ctrl_c_as_at_a_shell)
    deadline = time.monotonic() + 120
    partial = tmp_path / ".demos.hdf5.partial"
    while time.monotonic() < deadline and (not partial.exists() or partial.stat().st_size < 400_000):
        time.sleep(0.2)
    for _ in range(3):  # an impatient user: the later presses must not cut the shutdown short
        proc.send_signal(signal.SIGINT)
        time.sleep(0.05)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert not partial.exists()
    if not out.exists():  # interrupted before the first demo was finished: nothing at all
        assert "nothing was written" in err
        return
    with h5py.File(out, "r") as f:
        stored = len(f["data"].keys())
        assert 1 <= stored < 200
        assert f["data"].attrs["interrupted"]
        assert len(f["mask/train"]) + len(f["mask/valid"]) == stored
        for name in f["data"]:
            assert f[f"data/{name}/obs/agentview_image"].shape[0] == f[f"data/{name}"].attrs["num_samples"]


def test_goal_command_writes_the_experts_final_frame(tmp_path):
    out = tmp_path / "examples" / "stack" / "goal.png"  # folders that do not exist yet are made
    proc = cli("hypergoal.sim_bridge.cli", "goal", "--task", "stack", "--difficulty", "d1", "--seed", "4",
               "--out", str(out), "--json")
    assert proc.returncode == 0, proc.stderr
    meta = json.loads((out.parent / "goal.json").read_text())
    assert (meta["task"], meta["difficulty"], meta["seed"]) == ("stack", "d1", 4)
    assert meta["camera"]["width_px"] == 128 and meta["camera"]["name"] == "front"
    image = cv2.cvtColor(cv2.imread(str(out)), cv2.COLOR_BGR2RGB)
    with SimArm() as arm:
        ep = run_expert_episode(arm, "stack", "d1", 4)
    assert np.array_equal(image, ep.images[-1])
    again = cli("hypergoal.sim_bridge.cli", "goal", "--task", "stack", "--seed", "4", "--out", str(out))
    assert again.returncode == 1 and "--force" in again.stderr


def test_ctrl_c_during_a_write_waits_for_the_demo_to_be_whole():
    import os

    from hypergoal.sim_bridge.collect import _sigint_deferred

    finished = []
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:  # a suite started in the background ignores Ctrl-C
        signal.signal(signal.SIGINT, signal.default_int_handler)
    with pytest.raises(KeyboardInterrupt):
        with _sigint_deferred():
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)
            finished.append(True)  # the write goes on to its end
    assert finished == [True]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_a_missed_grasp_is_demonstrated_then_recovered_and_marked_not_to_imitate(tmp_path):
    """--miss-fraction 1: the first descent closes beside the cube (nothing held), the expert opens, lifts and
    grasps it on the retry; only the missed descent and its closing are stored with imitate = 0."""
    out = tmp_path / "missed.hdf5"
    proc = collect("--task", "pick_place", "--difficulty", "d1", "--episodes", "2", "--seed", "1000",
                   "--out", str(out), "--miss-fraction", "1", "--json")
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout.strip().splitlines()[-1])["missed_grasps"] == 2
    with h5py.File(out, "r") as f:
        assert json.loads(f["data"].attrs["env_args"])["env_kwargs"]["miss_fraction"] == 1.0
        demo = f["data/demo_0"]
        imitate, grasp = demo["imitate"][:].astype(bool), demo["obs/grasp"][:, 0]
        gripper_cmd, seed = demo["actions"][:, 7], int(demo.attrs["seed"])
        assert demo.attrs["missed_grasp"] and demo["rewards"][-1] == 1.0
    missed = np.flatnonzero(~imitate)
    assert missed[0] == 0 and np.array_equal(missed, np.arange(missed.size))  # one block, from the first action
    end = missed.size
    assert 20 < end < 0.4 * len(imitate)
    assert gripper_cmd[end - 1] == 0.0 and grasp[:end + 1].max() == 0.0  # closed, on nothing
    assert gripper_cmd[end] == 1.0  # the first imitated action opens the hand again
    assert grasp[end:].max() == 1.0  # ... and the retry holds the cube
    with SimArm() as arm:  # same seed without the miss: nothing to skip, and the cube is held sooner
        clean = run_expert_episode(arm, "pick_place", "d1", seed, record_images=False)
    assert clean.imitate.all() and clean.miss_offset_m is None
    assert np.flatnonzero(clean.grasp[:, 0])[0] < np.flatnonzero(grasp)[0] - 20


def test_a_task_without_a_grasp_is_unchanged_by_the_miss_fraction():
    with SimArm() as arm:
        plain = run_expert_episode(arm, "sweep", "d0", 3, record_images=False)
        asked = run_expert_episode(arm, "sweep", "d0", 3, miss_fraction=1.0, record_images=False)
    assert asked.imitate.all() and asked.miss_offset_m is None
    assert np.array_equal(plain.actions, asked.actions)
