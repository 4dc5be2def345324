"""Scene randomisation (sim_bridge/randomize.py, config/randomize.yaml) on the real MuJoCo scene, and
``hypergoal-collect --randomize`` / ``hypergoal-sim goal --randomize`` run as real processes."""

import json
import subprocess
import sys

import cv2
import h5py
import jsonschema
import mujoco
import numpy as np
import pytest

from hypergoal.config import TABLE_TEXTURES, config_path, load_randomize_config, load_sim_config
from hypergoal.errors import ConfigError, UsageError
from hypergoal.goal_scene import read_goal_scene
from hypergoal.sim_bridge import randomize
from hypergoal.sim_bridge import scene as scene_module
from hypergoal.sim_bridge import sim_arm as sim_arm_module
from hypergoal.sim_bridge.dataset import read_scene_draw
from hypergoal.sim_bridge.episode import run_expert_episode
from hypergoal.sim_bridge.sim_arm import SimArm
from hypergoal.sim_bridge.tasks import MANIPULATION_TASKS, get_task, objects


def cli(*args):
    return subprocess.run([sys.executable, "-m", *args], capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def arms():
    """Three arms: no randomisation, level none, level standard."""
    with SimArm() as plain, SimArm(randomize="none") as none, SimArm(randomize="standard") as standard:
        yield plain, none, standard


def _model_arrays(model: mujoco.MjModel) -> dict[str, np.ndarray]:
    """Everything a draw may touch, and the object colours it must not."""
    return {"light_pos": model.light_pos.copy(), "light_dir": model.light_dir.copy(),
            "light_diffuse": model.light_diffuse.copy(), "light_specular": model.light_specular.copy(),
            "head_ambient": model.vis.headlight.ambient.copy(), "head_diffuse": model.vis.headlight.diffuse.copy(),
            "geom_rgba": model.geom_rgba.copy(), "geom_matid": model.geom_matid.copy(),
            "mat_rgba": model.mat_rgba.copy(), "cam_pos": model.cam_pos.copy(), "cam_quat": model.cam_quat.copy(),
            "geom_size": model.geom_size.copy(), "body_mass": model.body_mass.copy()}


def test_the_shipped_levels_and_their_camera_bounds():
    levels = load_randomize_config().levels
    assert {"none", "standard", "strong"} <= set(levels) and levels["none"].is_identity()
    assert (levels["standard"].camera.pos_m, levels["standard"].camera.rot_rad) == (0.01, 0.02)
    assert (levels["strong"].camera.pos_m, levels["strong"].camera.rot_rad) == (0.02, 0.04)
    assert set(levels["strong"].table.textures) == set(TABLE_TEXTURES)
    assert randomize.level_names() == tuple(levels)


def _schema(name: str) -> jsonschema.Draft202012Validator:
    from pathlib import Path

    return jsonschema.Draft202012Validator(json.loads(
        (Path(__file__).resolve().parents[1] / "docs" / "schemas" / name).read_text()))


def test_the_shipped_config_and_a_draw_pass_the_committed_schemas():
    import yaml

    _schema("randomize.schema.json").validate(yaml.safe_load(config_path("randomize.yaml").read_text()))
    goal = {"task": "pick_place", "difficulty": "d0", "seed": 1,
            "scene_draw": randomize.to_json(randomize.episode_draw("strong", 1))}
    _schema("goal.schema.json").validate(goal)
    goal["scene_draw"]["table_texture"] = "marble"
    assert not _schema("goal.schema.json").is_valid(goal)


def test_a_config_whose_none_level_changes_the_scene_is_refused(tmp_path):
    raw = tmp_path / "randomize.yaml"
    shipped = config_path("randomize.yaml").read_text()
    raw.write_text(shipped.replace("none:\n    light: {yaw_rad: 0.0", "none:\n    light: {yaw_rad: 0.1", 1))
    with pytest.raises(ConfigError) as err:
        load_randomize_config(raw)
    assert "levels must hold a level none that leaves the scene as compiled" in str(err.value)
    raw.write_text(shipped.replace("intensity_gain: [0.75, 1.25]", "intensity_gain: [1.25, 0.75]", 1))
    with pytest.raises(ConfigError, match=r"levels\.standard\.light\.intensity_gain must be \[lo, hi\]"):
        load_randomize_config(raw)


def test_draws_are_deterministic_per_seed_within_their_ranges_and_differ_between_seeds():
    standard = load_randomize_config().levels["standard"]
    draws = [randomize.episode_draw("standard", s) for s in range(200)]
    assert draws[7] == randomize.episode_draw("standard", 7)
    assert draws[7] != draws[8]
    a, b = draws[7], draws[8]
    assert a.light_yaw_rad != b.light_yaw_rad and a.camera_offset_m != b.camera_offset_m
    assert a.table_value_gain != b.table_value_gain
    assert max(abs(d.light_yaw_rad) for d in draws) <= standard.light.yaw_rad
    assert max(abs(d.light_yaw_rad) for d in draws) > 0.9 * standard.light.yaw_rad  # the range is used
    assert all(standard.light.intensity_gain[0] <= d.light_intensity_gain <= standard.light.intensity_gain[1]
               for d in draws)
    assert max(abs(v) for d in draws for v in d.camera_offset_m) <= 0.01
    assert max(abs(v) for d in draws for v in d.camera_rotation_rad) <= 0.02
    assert {d.table_texture for d in draws} == set(standard.table.textures)
    # the record is plain JSON and reads back through its schema
    from hypergoal.goal_scene import SceneDraw
    from hypergoal.schema import parse

    text = json.dumps(randomize.to_json(a))
    assert parse(SceneDraw, json.loads(text), what="draw", hint="-") == a


def test_an_unknown_level_is_one_sentence_that_lists_the_levels():
    with pytest.raises(UsageError) as err:
        randomize.episode_draw("bright", 0)
    assert str(err.value) == "unknown randomisation level 'bright'; levels are: none, standard, strong."
    assert err.value.exit_code == 2
    with pytest.raises(UsageError):
        SimArm(randomize="bright")


def test_same_seed_renders_the_same_bytes_and_another_seed_other_lights_table_and_camera(arms):
    _, _, arm = arms
    first = arm.reset("pick_place", "d0", 3).image
    draw3, model3 = arm.scene_draw, _model_arrays(arm.model)
    other = arm.reset("pick_place", "d0", 4).image
    model4 = _model_arrays(arm.model)
    again = arm.reset("pick_place", "d0", 3).image
    assert arm.scene_draw == draw3 == randomize.episode_draw("standard", 3)
    assert np.array_equal(first, again)
    assert not np.array_equal(first, other)
    table = arm.model.geom("table").id
    for key in ("light_pos", "light_dir", "light_diffuse", "head_diffuse", "cam_pos", "cam_quat"):
        assert not np.array_equal(model3[key], model4[key]), key
    assert not np.array_equal(model3["geom_rgba"][table], model4["geom_rgba"][table])


def test_the_layout_is_the_same_with_or_without_randomisation(arms):
    plain, _, standard = arms
    for seed in (0, 11):
        plain.reset("stack", "d2", seed, render=False)
        standard.reset("stack", "d2", seed, render=False)
        assert plain.scene == standard.scene
        assert np.array_equal(plain.data.qpos, standard.data.qpos)


def test_level_none_renders_byte_identical_to_the_scene_without_the_table_materials(arms, monkeypatch):
    plain, none, _ = arms
    image = plain.reset("pick_place", "d0", 5).image
    assert np.array_equal(none.reset("pick_place", "d0", 5).image, image)
    assert none.scene_draw.level == "none" and none.scene_draw.table_texture == "plain"

    def build_without_table_materials(cfg, add_objects, **kw):
        """The scene with no table materials compiled in at all."""
        spec = scene_module._load_robot_spec(True)
        scene_module._add_stage(spec, cfg)
        add_objects(spec)
        for name in scene_module.TABLE_TEXTURE_SPECS:
            spec.delete(spec.material(f"table_{name}"))
            spec.delete(spec.texture(f"table_{name}"))
        return spec.compile()

    monkeypatch.setattr(sim_arm_module, "build_model", build_without_table_materials)
    with SimArm() as bare:
        bare_image = bare.reset("pick_place", "d0", 5).image
        assert bare.model.ntex == plain.model.ntex - len(scene_module.TABLE_TEXTURE_SPECS)
    assert np.array_equal(bare_image, image)


@pytest.mark.parametrize("task", MANIPULATION_TASKS)
def test_the_goal_colours_and_materials_are_untouched(task):
    """Every geom but the table keeps its compiled colour and material, at the strong level, over seeds; the
    named goal carriers keep the task's colours."""
    with SimArm() as plain, SimArm(randomize="strong") as strong:
        plain.reset(task, "d1", 0, render=False)
        compiled = _model_arrays(plain.model)
        table = plain.model.geom("table").id
        others = np.arange(plain.model.ngeom) != table
        table_mats = [i for i in range(plain.model.nmat) if plain.model.material(i).name.startswith("table_")]
        other_mats = np.setdiff1d(np.arange(plain.model.nmat), table_mats)
        textures = set()
        for seed in range(6):
            strong.reset(task, "d1", seed, render=False)
            now = _model_arrays(strong.model)
            assert np.array_equal(now["geom_rgba"][others], compiled["geom_rgba"][others])
            assert np.array_equal(now["geom_matid"][others], compiled["geom_matid"][others])
            assert np.array_equal(now["mat_rgba"][other_mats], compiled["mat_rgba"][other_mats])
            assert np.array_equal(now["geom_size"], compiled["geom_size"])
            assert np.array_equal(now["body_mass"], compiled["body_mass"])
            textures.add(strong.scene_draw.table_texture)
        assert len(textures) >= 2  # the table did change
        model = strong.model
    carriers = {"pick_place": {"plate_a_geom": objects.BLUE, "plate_b_geom": objects.YELLOW},
                "stack": {}, "sweep": {}, "drawer": {"drawer_a_face": objects.BLUE, "drawer_b_face": objects.YELLOW,
                                                   "drawer_a_handle": objects.WHITE}}[task]
    for geom, rgba in carriers.items():
        assert np.allclose(model.geom_rgba[model.geom(geom).id], rgba), geom


def test_restore_puts_the_compiled_scene_back():
    with SimArm() as arm:
        arm.reset("sweep", "d0", 0, render=False)
        before = _model_arrays(arm.model)
        randomize.apply(arm.model, randomize.episode_draw("strong", 1))
        randomize.apply(arm.model, randomize.episode_draw("strong", 2))  # a second draw replaces, never adds
        twice = _model_arrays(arm.model)
        randomize.restore(arm.model)
        randomize.apply(arm.model, randomize.episode_draw("strong", 2))
        assert all(np.array_equal(twice[k], v) for k, v in _model_arrays(arm.model).items())
        randomize.restore(arm.model)
        after = _model_arrays(arm.model)
    assert all(np.array_equal(before[k], after[k]) for k in before)
    assert not np.array_equal(before["light_dir"], twice["light_dir"])


def test_the_expert_acts_the_same_under_randomisation(arms):
    """Randomisation changes only what the camera sees: the scripted expert's actions are the same bit for bit."""
    plain, _, standard = arms
    a = run_expert_episode(plain, "drawer", "d0", 2, record_images=False)
    b = run_expert_episode(standard, "drawer", "d0", 2, record_images=False)
    assert a.succeeded and b.succeeded
    assert np.array_equal(a.actions, b.actions) and np.array_equal(a.joint_pos, b.joint_pos)
    assert a.scene_draw is None and b.scene_draw == randomize.to_json(randomize.episode_draw("standard", 2))


def test_collect_with_randomize_stores_each_demos_draw(tmp_path):
    out = tmp_path / "randomized.hdf5"
    proc = cli("hypergoal.sim_bridge.collect", "--task", "pick_place", "--difficulty", "d0", "--episodes", "2",
               "--seed", "30", "--workers", "2", "--randomize", "standard", "--out", str(out), "--json")
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout.strip().splitlines()[-1])["randomize"] == "standard"
    with h5py.File(out, "r") as f:
        assert json.loads(f["data"].attrs["env_args"])["env_kwargs"]["randomize"] == "standard"
        stored = []
        for name in ("demo_0", "demo_1"):
            demo = f[f"data/{name}"]
            stored.append((int(demo.attrs["seed"]), read_scene_draw(demo), demo["obs/agentview_image"][0]))
    assert [s for s, _, _ in stored] == [30, 31]  # demo K is the K-th successful seed
    with SimArm(randomize="standard") as arm:
        for seed, draw, first_frame in stored:
            assert draw == randomize.episode_draw("standard", seed)
            assert np.array_equal(arm.reset("pick_place", "d0", seed).image, first_frame)
    assert stored[0][1] != stored[1][1]
    # the training side reads the file as any other
    from hypergoal.robot import load_robot
    from hypergoal.training.config import load_train_config
    from hypergoal.training.data_checks import check_datasets

    assert check_datasets([out], load_train_config().data, load_robot("panda")) == 2


@pytest.mark.parametrize("command", [
    ["hypergoal.sim_bridge.collect", "--task", "reach", "--difficulty", "d0", "--episodes", "1"],
    ["hypergoal.sim_bridge.cli", "goal", "--task", "reach"],
])
def test_a_bad_level_name_is_one_sentence_and_the_usage_exit_code(tmp_path, command):
    out = tmp_path / ("x.hdf5" if "collect" in command[0] else "goal.png")
    proc = cli(*command, "--randomize", "bright", "--out", str(out))
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr == "error: unknown randomisation level 'bright'; levels are: none, standard, strong.\n"
    assert not list(tmp_path.iterdir())


def test_goal_under_a_randomisation_records_its_draw(tmp_path):
    out = tmp_path / "goal.png"
    proc = cli("hypergoal.sim_bridge.cli", "goal", "--task", "reach", "--seed", "2", "--randomize", "strong",
               "--randomize-seed", "9", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    goal = read_goal_scene(out.with_suffix(".json"))
    assert goal.seed == 2 and goal.scene_draw == randomize.episode_draw("strong", 9)
    image = cv2.cvtColor(cv2.imread(str(out)), cv2.COLOR_BGR2RGB)
    with SimArm(randomize="strong", randomize_seed=9) as arm:
        assert np.array_equal(run_expert_episode(arm, "reach", "d0", 2).images[-1], image)
    with SimArm() as arm:  # the same scene without the randomisation looks otherwise
        assert not np.array_equal(run_expert_episode(arm, "reach", "d0", 2).images[-1], image)
    lone = cli("hypergoal.sim_bridge.cli", "goal", "--task", "reach", "--randomize-seed", "9",
               "--out", str(tmp_path / "other.png"))
    assert lone.returncode == 1 and lone.stderr.count("\n") == 1 and "needs --randomize" in lone.stderr
