"""Demo loading, normalisation statistics and batch sampling (hypergoal.training.data) on tiny HDF5 files."""

from pathlib import Path

import h5py
import numpy as np
import pytest

from hypergoal.training.data import (STD_FLOOR, DataConfig, DataError, DemoStore, NormStats, iterate_split,
                                     sample_batch)

CFG = DataConfig(image_size_px=16)


def make_demo(length: int, marker: float, *, image_px: int = 32, action_dim: int = 8) -> dict[str, np.ndarray]:
    """One demo whose values encode (marker, frame): actions[:, 0] = marker + frame, images = frame."""
    t = np.arange(length, dtype=np.float32)[:, None]
    return {
        "actions": marker + t + np.arange(action_dim, dtype=np.float32) / 100,
        "agentview_image": np.broadcast_to(t[:, :, None, None].astype(np.uint8), (length, image_px, image_px, 3)),
        "joint_pos": marker + 0.1 * t + np.arange(7, dtype=np.float32) / 10,
        "gripper": np.full((length, 1), 0.5, dtype=np.float32),
        "eef_pos": np.full((length, 3), marker, dtype=np.float32),
        "object_pos": np.full((length, 2, 3), -marker, dtype=np.float32),
        "grasp": t % 2,
    }


def write_demos(path: Path, demos: dict[int, dict[str, np.ndarray]]) -> Path:
    """A robomimic-layout file: data/demo_K/actions and data/demo_K/obs/<key> for every other key."""
    with h5py.File(path, "w") as file:
        data = file.create_group("data")
        for k, demo in demos.items():
            group = data.create_group(f"demo_{k}")
            group.attrs["num_samples"] = len(demo["actions"])
            group.create_dataset("actions", data=demo["actions"])
            obs = group.create_group("obs")
            for key, value in demo.items():
                if key != "actions":
                    obs.create_dataset(key, data=value)
    return path


def lengths_store(tmp_path: Path, lengths: list[int], cfg: DataConfig = CFG) -> DemoStore:
    demos = {k: make_demo(n, 100.0 * k) for k, n in enumerate(lengths)}
    return DemoStore.load([write_demos(tmp_path / "demos.hdf5", demos)], cfg)


def test_files_are_concatenated_in_order_with_demos_sorted_by_number(tmp_path):
    first = write_demos(tmp_path / "a.hdf5", {10: make_demo(7, 30.0), 2: make_demo(6, 20.0), 0: make_demo(5, 10.0)})
    second = write_demos(tmp_path / "b.hdf5", {0: make_demo(4, 40.0)})
    store = DemoStore.load([first, second], CFG)
    assert store.demo_names == [f"{first}:demo_0", f"{first}:demo_2", f"{first}:demo_10", f"{second}:demo_0"]
    assert store.demo_start.tolist() == [0, 5, 11, 18] and store.demo_length.tolist() == [5, 6, 7, 4]
    assert store.num_frames == 22 and store.num_demos == 4
    expected = np.concatenate([marker + np.arange(n) for marker, n in ((10, 5), (20, 6), (30, 7), (40, 4))])
    np.testing.assert_array_equal(store.actions[:, 0], expected)
    assert store.actions.dtype == np.float32 and store.action_dim == 8
    assert store.images.dtype == np.uint8 and store.image_shape == (16, 16, 3)
    np.testing.assert_array_equal(store.images[5:11, 0, 0, 0], np.arange(6))
    summary = store.summary()
    assert summary["files"] == [str(first), str(second)] and summary["frames"] == 22
    assert summary["demos"] == 4 and summary["train_demos"] + summary["valid_demos"] == 4
    assert summary["image_size_px"] == 16


def block_image(length: int) -> np.ndarray:
    """(T, 128, 128, 3): 32-px blocks, block (row i, column j) of frame t holds 10 * (4i + j) + 5 + t."""
    blocks = 10 * np.arange(16).reshape(4, 4) + 5
    image = np.kron(blocks, np.ones((32, 32), dtype=np.int64))
    return (image[None, :, :, None] + np.arange(length)[:, None, None, None]).repeat(3, axis=3).astype(np.uint8)


def test_resize_and_crop_area_average_whole_blocks(tmp_path):
    demo = make_demo(3, 0.0)
    demo["agentview_image"] = block_image(3)
    path = write_demos(tmp_path / "d.hdf5", {0: demo})
    whole = DemoStore.load([path], DataConfig(image_size_px=64))
    assert whole.images.shape == (3, 64, 64, 3)
    np.testing.assert_array_equal(whole.images[:, ::16, ::16, 0], block_image(3)[:, ::32, ::32, 0])
    cropped = DemoStore.load([path], DataConfig(image_size_px=32, crop_px=(32, 64, 64, 64)))
    assert cropped.image_shape == (32, 32, 3)
    expected = (10 * np.array([[6, 7], [10, 11]]) + 5)[None] + np.arange(3)[:, None, None]
    np.testing.assert_array_equal(cropped.images[:, ::16, ::16, 1], expected)
    same_size = DemoStore.load([path], DataConfig(image_size_px=64, crop_px=(0, 0, 64, 64)))
    np.testing.assert_array_equal(same_size.images, block_image(3)[:, :64, :64])


def test_proprio_is_joints_then_gripper_and_privileged_is_flattened(tmp_path):
    store = lengths_store(tmp_path, [5, 6])
    demo = make_demo(6, 100.0)
    assert store.proprio.shape == (11, 8) and store.proprio_dim == 8 and store.proprio.dtype == np.float32
    np.testing.assert_array_equal(store.proprio[5:, :7], demo["joint_pos"])
    np.testing.assert_array_equal(store.proprio[5:, 7], demo["gripper"][:, 0])
    assert store.privileged_dim == 3 + 6 + 1
    np.testing.assert_array_equal(store.privileged[6], [100.0] * 3 + [-100.0] * 6 + [1.0])



def test_a_store_without_images_holds_the_same_state_actions_and_split(tmp_path):
    path = write_demos(tmp_path / "s.hdf5", {k: make_demo(5 + k, 100.0 * k) for k in range(6)})
    cfg = DataConfig(image_size_px=16, valid_fraction=0.3)
    full, bare = DemoStore.load([path], cfg), DemoStore.load([path], cfg, with_images=False)
    assert bare.images.shape == (full.num_frames, 0, 0, 3)
    for name in ("actions", "proprio", "privileged", "demo_start", "is_valid", "imitate"):
        np.testing.assert_array_equal(getattr(bare, name), getattr(full, name))
    np.testing.assert_array_equal(bare.split_frames("train"), full.split_frames("train"))

def test_stats_come_from_train_demos_only_and_floor_constant_dims(tmp_path):
    cfg = DataConfig(image_size_px=8, valid_fraction=0.3)
    demos = {k: make_demo(5 + k, float(k)) for k in range(10)}
    is_valid = DemoStore.load([write_demos(tmp_path / "a.hdf5", demos)], cfg).is_valid
    for k in np.flatnonzero(is_valid):
        demos[k]["actions"] = np.full_like(demos[k]["actions"], 1e4)
        demos[k]["joint_pos"] = np.full_like(demos[k]["joint_pos"], -1e4)
    store = DemoStore.load([write_demos(tmp_path / "b.hdf5", demos)], cfg)
    assert store.is_valid.tolist() == is_valid.tolist() and is_valid.sum() == 3
    stats = NormStats.from_store(store)
    train_actions = np.concatenate([demos[k]["actions"] for k in range(10) if not is_valid[k]])
    train_joints = np.concatenate([demos[k]["joint_pos"] for k in range(10) if not is_valid[k]])
    np.testing.assert_allclose(stats.action_mean, train_actions.mean(axis=0), rtol=1e-5)
    np.testing.assert_allclose(stats.action_std, train_actions.std(axis=0), rtol=1e-4)
    np.testing.assert_allclose(stats.proprio_mean[:7], train_joints.mean(axis=0), rtol=1e-5)
    assert stats.proprio_std[7] == np.float32(STD_FLOOR)  # the gripper never moves
    normalized = stats.normalize_proprio(store.proprio)
    assert np.isfinite(normalized).all() and np.all(normalized[:, 7] == 0)
    np.testing.assert_allclose(stats.denormalize_actions(stats.normalize_actions(store.actions)), store.actions,
                               atol=1e-4)
    again = NormStats.from_dict(stats.to_dict())
    assert all(np.array_equal(getattr(again, k), v) for k, v in stats.to_dict().items())


def test_split_is_by_demo_and_seeded(tmp_path):
    path = write_demos(tmp_path / "d.hdf5", {k: make_demo(3, float(k)) for k in range(10)})
    first, again, other = (DemoStore.load([path], DataConfig(image_size_px=8, valid_fraction=0.3, split_seed=seed))
                           for seed in (0, 0, 1))
    assert first.is_valid.tolist() == again.is_valid.tolist() and first.is_valid.sum() == 3
    assert other.is_valid.tolist() != first.is_valid.tolist() and other.is_valid.sum() == 3
    train, valid = first.split_frames("train"), first.split_frames("valid")
    assert set(first.frame_demo[valid]) == set(np.flatnonzero(first.is_valid))
    assert len(train) + len(valid) == first.num_frames and not set(train) & set(valid)
    assert first.summary()["valid_demo_names"] == [first.demo_names[k] for k in np.flatnonzero(first.is_valid)]


@pytest.mark.parametrize("num_demos,fraction,num_valid", [(1, 0.5, 0), (2, 0.1, 1), (3, 0.9, 2), (4, 0.0, 0)])
def test_split_keeps_a_train_demo_and_a_valid_demo(tmp_path, num_demos, fraction, num_valid):
    store = lengths_store(tmp_path, [3] * num_demos, DataConfig(image_size_px=8, valid_fraction=fraction))
    assert store.is_valid.sum() == num_valid


def test_sampled_indices_goals_and_chunks_follow_the_demos(tmp_path):
    lengths = [2, 3, 9, 12, 20]
    store = lengths_store(tmp_path, lengths, DataConfig(image_size_px=8, valid_fraction=0.2))
    stats = NormStats.from_store(store)
    batch = sample_batch(store, stats, "train", 4000, np.random.default_rng(0))
    cur, demo = batch["idx_cur"], store.frame_demo[batch["idx_cur"]]
    start, last = store.demo_start[demo], store.demo_start[demo] + store.demo_length[demo] - 1
    assert not store.is_valid[demo].any() and set(cur) == set(store.split_frames("train"))
    np.testing.assert_array_equal(batch["idx_prev"], np.where(cur == start, cur, cur - 1))
    np.testing.assert_array_equal(batch["idx_next"], np.where(cur == last, cur, cur + 1))
    goal = batch["idx_goal"]
    assert (store.frame_demo[goal] == demo).all() and (goal <= last).all()
    assert (goal[cur < last] > cur[cur < last]).all() and (goal[cur == last] == cur[cur == last]).all()
    assert (goal == last).any() and (goal[cur < last - 1] == cur[cur < last - 1] + 1).any()
    actions = stats.denormalize_actions(batch["actions"])
    assert batch["actions"].shape == (4000, 8, 8) and batch["actions"].dtype == np.float32
    for i in range(200):
        k, frame = demo[i], cur[i] - start[i]
        expected = 100.0 * k + np.minimum(frame + np.arange(8), lengths[k] - 1)  # padded with the last action
        np.testing.assert_allclose(actions[i, :, 0], expected, atol=1e-3)
    np.testing.assert_allclose(batch["proprio_prev"], stats.normalize_proprio(store.proprio[batch["idx_prev"]]))
    np.testing.assert_array_equal(batch["privileged"], store.privileged[cur])
    valid = sample_batch(store, stats, "valid", 50, np.random.default_rng(1))
    assert store.is_valid[store.frame_demo[valid["idx_cur"]]].all()


def test_a_share_of_goals_is_the_demos_last_frame(tmp_path):
    lengths = [9, 12, 20, 30]
    uniform = lengths_store(tmp_path, lengths, DataConfig(image_size_px=8, valid_fraction=0))
    stats = NormStats.from_store(uniform)
    base = sample_batch(uniform, stats, "train", 20000, np.random.default_rng(0))
    (tmp_path / "demos.hdf5").unlink()
    final = lengths_store(tmp_path, lengths, DataConfig(image_size_px=8, valid_fraction=0, final_goal_fraction=0.5))
    batch = sample_batch(final, stats, "train", 20000, np.random.default_rng(0))
    cur = batch["idx_cur"]
    last = final.demo_start[final.frame_demo[cur]] + final.demo_length[final.frame_demo[cur]] - 1
    np.testing.assert_array_equal(cur, base["idx_cur"])  # the same frames: only the goals differ
    moved = batch["idx_goal"] != base["idx_goal"]
    assert (batch["idx_goal"][moved] == last[moved]).all()  # a changed goal is the last frame
    # half the goals are set to the last frame; the other half keep their uniform draw (1/(last - t) of which
    # already was the last frame), so about half of the goals that were not the last frame move
    was_last = base["idx_goal"] == last
    assert 0.47 < moved[~was_last].mean() < 0.53
    share_last = (batch["idx_goal"] == last).mean()
    assert share_last == pytest.approx(0.5 + 0.5 * was_last.mean(), abs=0.02)
    # off (the default), nothing more is drawn: the batch is the one of a store without the field
    assert DataConfig().final_goal_fraction == 0


def test_iterate_split_visits_every_frame_once(tmp_path):
    store = lengths_store(tmp_path, [4, 7, 9, 5], DataConfig(image_size_px=8, valid_fraction=0.25))
    stats = NormStats.from_store(store)
    for split in ("train", "valid"):
        batches = list(iterate_split(store, stats, split, 4, np.random.default_rng(0)))
        seen = np.concatenate([b["idx_cur"] for b in batches])
        assert sorted(seen) == store.split_frames(split).tolist()
        assert all(len(b["idx_cur"]) == 4 for b in batches[:-1]) and 1 <= len(batches[-1]["idx_cur"]) <= 4
        assert batches[0]["actions"].shape == (len(batches[0]["idx_cur"]), 8, 8)


def test_frames_marked_not_to_imitate_are_never_a_current_frame(tmp_path):
    """A demo's ``imitate`` (a demonstrated missed grasp) drops those frames as samples, not as context."""
    path = write_demos(tmp_path / "demos.hdf5", {k: make_demo(n, 100.0 * k) for k, n in enumerate([10, 12])})
    with h5py.File(path, "r+") as f:
        f["data/demo_1"].create_dataset("imitate", data=(np.arange(12) >= 5).astype(np.uint8))
    store = DemoStore.load([path], DataConfig(image_size_px=8, valid_fraction=0.0))
    assert store.summary()["frames_not_imitated"] == 5
    np.testing.assert_array_equal(store.split_frames("train"), np.r_[0:10, 15:22])
    stats = NormStats.from_store(store)  # from the imitated frames only
    np.testing.assert_allclose(stats.action_mean[0], np.r_[0:10, 105:112].mean(), rtol=1e-6)
    batch = sample_batch(store, stats, "train", 500, np.random.default_rng(0))
    assert set(batch["idx_cur"]) == set(np.r_[0:10, 15:22].tolist())
    assert 14 in batch["idx_prev"]  # the last missed frame is still the context of the first imitated one
    with h5py.File(path, "r+") as f:
        del f["data/demo_1/imitate"]
        f["data/demo_1"].create_dataset("imitate", data=np.ones(11, np.uint8))
    with pytest.raises(DataError, match="'imitate' of demo .* has shape"):
        DemoStore.load([path], DataConfig(image_size_px=8, valid_fraction=0.0))


def test_other_key_names_load_through_the_config(tmp_path):
    t = np.arange(6, dtype=np.float32)[:, None]
    demo = {"actions": np.tile(t, (1, 7)), "agentview_image": np.zeros((6, 84, 84, 3), np.uint8),
            "robot0_joint_pos": np.tile(t, (1, 7)), "robot0_gripper_qpos": np.tile(-t, (1, 2)),
            "robot0_eef_pos": np.ones((6, 3), np.float32)}
    path = write_demos(tmp_path / "mimicgen.hdf5", {0: demo, 1: demo})
    cfg = DataConfig.from_dict({"joint_key": "robot0_joint_pos", "gripper_key": "robot0_gripper_qpos",
                                "privileged_keys": ["robot0_eef_pos"], "image_size_px": 32, "chunk": 4})
    store = DemoStore.load([path], cfg)
    assert store.proprio_dim == 9 and store.action_dim == 7 and store.privileged_dim == 3
    np.testing.assert_array_equal(store.proprio[:6, 7:], np.tile(-t, (1, 2)))
    assert store.image_shape == (32, 32, 3)
    assert DataConfig.from_dict(cfg.to_dict()) == cfg
    batch = sample_batch(store, NormStats.from_store(store), "train", 5, np.random.default_rng(0))
    assert batch["actions"].shape == (5, 4, 7) and batch["proprio_cur"].shape == (5, 9)


def test_privileged_is_none_when_one_demo_lacks_a_key(tmp_path):
    bare = make_demo(5, 1.0)
    del bare["grasp"]
    store = DemoStore.load([write_demos(tmp_path / "d.hdf5", {0: make_demo(5, 0.0), 1: bare})], CFG)
    assert store.privileged is None and store.privileged_dim == 0
    batch = sample_batch(store, NormStats.from_store(store), "train", 3, np.random.default_rng(0))
    assert "privileged" not in batch


def broken(tmp_path: Path, case: str) -> Path:
    """A demo file with one thing wrong, named by ``case``."""
    path = tmp_path / f"{case}.hdf5"
    demo = make_demo(5, 0.0)
    if case == "missing":
        return path
    if case == "not_hdf5":
        path.write_text("joint_pos,gripper\n0,1\n")
    elif case == "truncated":
        write_demos(path, {0: make_demo(20, 0.0, image_px=64)})
        path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    elif case == "no_data":
        with h5py.File(path, "w") as file:
            file.create_group("mask")
    elif case == "empty":
        with h5py.File(path, "w") as file:
            file.create_group("data")
    else:
        if case == "no_key":
            del demo["joint_pos"]
        elif case == "short":
            demo = make_demo(1, 0.0)
        elif case == "float_image":
            demo["agentview_image"] = demo["agentview_image"].astype(np.float32)
        elif case == "gray_image":
            demo["agentview_image"] = demo["agentview_image"][..., 0]
        elif case == "nan_action":
            demo["actions"][2, 3] = np.nan
        elif case == "short_obs":
            demo["gripper"] = demo["gripper"][:4]
        write_demos(path, {0: make_demo(5, 0.0), 3: demo})
    return path


@pytest.mark.parametrize("case,words", [
    ("missing", ["does not exist"]),
    ("not_hdf5", ["not a readable HDF5 file"]),
    ("truncated", ["HDF5", "truncated.hdf5"]),
    ("no_data", ["no 'data' group", "mask"]),
    ("empty", ["holds no demos"]),
    ("no_key", ["'joint_pos'", "demo_3", "it has: agentview_image, eef_pos, grasp, gripper, object_pos"]),
    ("short", ["demo_3 has 1 frame(s)", "context"]),
    ("float_image", ["float32", "not (T, H, W, 3) uint8"]),
    ("gray_image", ["(5, 32, 32)", "not (T, H, W, 3) uint8"]),
    ("nan_action", ["demo_3", "non-finite actions"]),
    ("short_obs", ["'gripper'", "demo_3", "5 actions"]),
])
def test_bad_files_raise_one_line_data_errors(tmp_path, case, words):
    with pytest.raises(DataError) as err:
        DemoStore.load([broken(tmp_path, case)], CFG)
    message = str(err.value)
    assert "\n" not in message and all(word in message for word in words), message
    assert err.value.exit_code == 1


def test_crop_outside_the_image_and_mismatched_action_dims_are_refused(tmp_path):
    path = write_demos(tmp_path / "a.hdf5", {0: make_demo(3, 0.0)})
    with pytest.raises(DataError, match=r"crop_px \[0, 8, 32, 32\].*outside the 32x32 images"):
        DemoStore.load([path], DataConfig(crop_px=(0, 8, 32, 32)))
    other = write_demos(tmp_path / "b.hdf5", {0: make_demo(3, 0.0, action_dim=7)})
    with pytest.raises(DataError, match=r"b\.hdf5:demo_0 has 7-d actions but demo .*a\.hdf5:demo_0 has 8-d"):
        DemoStore.load([path, other], CFG)
    with pytest.raises(DataError, match="no demo files"):
        DemoStore.load([], CFG)


@pytest.mark.parametrize("raw,words", [
    ({"image_px": 64}, ["data config: image_px is not a known key (known: image_key,", "split_seed, split_from_masks)"]),
    ({"image_size_px": 0}, ["image_size_px must be positive, got 0"]),
    ({"chunk": "8"}, ["chunk must be a whole number, got '8'"]),
    ({"valid_fraction": 1.0}, ["valid_fraction must be below 1, got 1.0"]),
    ({"valid_fraction": -0.1}, ["valid_fraction must be at least 0, got -0.1"]),
    ({"crop_px": [-1, 0, 10, 10]}, ["crop_px.0 must be at least 0, got -1"]),
    ({"crop_px": [0, 0, 10, 0]}, ["crop_px must be [top, left, height, width] with height and width at least 1 px, "
                                  "got [0, 0, 10, 0]"]),
    ({"crop_px": [0, 0, 10]}, ["crop_px must hold at least 4 values, got 3"]),
    ({"context": 3}, ["context must be one of 2, got 3"]),
    ({"privileged_keys": "eef_pos"}, ["privileged_keys must be a list, got 'eef_pos'"]),
    ({"privileged_keys": ["eef_pos", ""]}, ["privileged_keys must list non-empty obs key names"]),
    ({"joint_key": ""}, ["joint_key must be a non-empty obs key name"]),
    ({"split_seed": -1}, ["split_seed must be at least 0, got -1"]),
])
def test_data_config_is_validated(raw, words):
    with pytest.raises(DataError) as err:
        DataConfig.from_dict(raw)
    message = str(err.value)
    assert all(word in message for word in words), message
    assert message.startswith("data config: ") and "\n" not in message
    assert message.endswith("; see the data section of config/train/default.yaml.")
    assert DataConfig.from_dict({"valid_fraction": 0}).valid_fraction == 0.0


@pytest.mark.parametrize("change,words", [
    ({"action_std": [1.0, float("nan")]}, ["action_mean/action_std", "NaN"]),
    ({"proprio_std": [1.0, 0.0]}, ["proprio_std must be positive"]),
    ({"action_mean": [0.0]}, ["same length", "shapes (1,) and (2,)"]),
    ({"proprio_mean": None}, ["lack proprio_mean"]),
])
def test_loaded_statistics_are_checked(change, words):
    raw = {"action_mean": [0.0, 1.0], "action_std": [1.0, 2.0], "proprio_mean": [0.0, 1.0], "proprio_std": [1.0, 1.0]}
    raw.update(change)
    raw = {k: v for k, v in raw.items() if v is not None}
    with pytest.raises(DataError) as err:
        NormStats.from_dict(raw)
    assert all(word in str(err.value) for word in words), str(err.value)


def test_empty_split_and_unknown_split_are_refused(tmp_path):
    store = lengths_store(tmp_path, [4], CFG)
    stats = NormStats.from_store(store)
    with pytest.raises(DataError, match="valid split has no demos"):
        sample_batch(store, stats, "valid", 4, np.random.default_rng(0))
    with pytest.raises(DataError, match="splits are: train, valid"):
        iterate_split(store, stats, "test", 4, np.random.default_rng(0))
    with pytest.raises(DataError, match="batch size"):
        sample_batch(store, stats, "train", 0, np.random.default_rng(0))
