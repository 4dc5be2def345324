"""One typed schema per file format: the reader refuses every bad value with one sentence (fuzzed with hypothesis:
manifest fields, goal.json, config files, raw bytes, command-line values), the committed JSON Schemas are what the
code generates, and an independent JSON Schema validator (jsonschema) agrees with the reader on the shipped files and
on the bad values the attack list named."""

from __future__ import annotations

import copy
import json
import math
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import jsonschema
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hypergoal.config import CONFIG_DIR, load_config_file, load_runtime_settings, load_sim_config
from hypergoal.drivers.arm_config import load_arm_config
from hypergoal.errors import ConfigError, HypergoalError
from hypergoal.goal_scene import GoalInputError, GoalScene, read_goal_scene
from hypergoal.manifest import BundleError, ManifestDoc, validate_manifest
from hypergoal.robot import RobotFile, load_robot
from hypergoal.schema import Invalid, parse, spec, to_plain

ROOT = Path(__file__).resolve().parents[1]
SCHEMAS = ROOT / "docs" / "schemas"
MANIFEST = yaml.safe_load((ROOT / "models" / "pick_place_full" / "manifest.yaml").read_text())
GOAL_JSON = json.loads((ROOT / "examples" / "stack" / "goal.json").read_text())
FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])

#: any value a YAML or JSON file can hold, the awkward ones included
values = st.recursive(
    st.none() | st.booleans() | st.integers(min_value=-(2**70), max_value=2**70)
    | st.floats(allow_nan=True, allow_infinity=True) | st.text(max_size=12)
    | st.sampled_from(["1e30", "nan", "-inf", "../../../../etc/passwd", "abc", "", "d9", "0x10"]),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=4),
    max_leaves=12)


def _leaf_paths(node, prefix=()):
    """Every key path into a mapping (the first two entries of each list)."""
    if isinstance(node, dict):
        for key, value in node.items():
            yield prefix + (key,)
            yield from _leaf_paths(value, prefix + (key,))
    elif isinstance(node, list):
        for i, value in enumerate(node[:2]):
            yield prefix + (i,)
            yield from _leaf_paths(value, prefix + (i,))


def _replaced(doc, path, value):
    out = copy.deepcopy(doc)
    node = out
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return out


def _all_finite(node) -> bool:
    if isinstance(node, float):
        return math.isfinite(node)
    if isinstance(node, (list, tuple)):
        return all(_all_finite(v) for v in node)
    if isinstance(node, dict):
        return all(_all_finite(v) for v in node.values())
    return True


MANIFEST_PATHS = [p for p in _leaf_paths(MANIFEST) if p[0] not in ("format", "format_version")]


# -- the committed JSON Schemas --------------------------------------------------------------------------------------
def test_the_committed_json_schemas_are_what_the_code_generates():
    proc = subprocess.run([sys.executable, str(SCHEMAS / "make_schemas.py"), "--check"], capture_output=True,
                          text=True)
    assert proc.returncode == 0, proc.stderr
    names = {p.name for p in SCHEMAS.glob("*.schema.json")}
    assert {"manifest.schema.json", "goal.schema.json", "sim.schema.json", "runtime.schema.json",
            "tasks.schema.json", "robot.schema.json", "arm.schema.json", "train.schema.json",
            "lerobot_keys.schema.json"} <= names


def _validator(name: str) -> jsonschema.Draft202012Validator:
    schema = json.loads((SCHEMAS / name).read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


def test_an_independent_validator_accepts_every_shipped_file():
    manifest = _validator("manifest.schema.json")
    for path in sorted(ROOT.glob("models/*/manifest.yaml")):
        manifest.validate(yaml.safe_load(path.read_text()))
    goal = _validator("goal.schema.json")
    for path in sorted(ROOT.glob("examples/**/goal.json")):  # examples/<task>/ and examples/tabletop/<kind>/
        goal.validate(json.loads(path.read_text()))
        assert read_goal_scene(path).task == path.relative_to(ROOT / "examples").parts[0]
    for schema, files in (("sim.schema.json", ["sim.yaml"]), ("runtime.schema.json", ["runtime.yaml"]),
                          ("tasks.schema.json", ["tasks.yaml"]), ("robot.schema.json", ["robots/panda.yaml"]),
                          ("arm.schema.json", ["robots/zenoh.yaml", "robots/can.yaml", "robots/sim.yaml"])):
        for name in files:
            _validator(schema).validate(yaml.safe_load((CONFIG_DIR / name).read_text()))


def test_every_shipped_training_config_and_the_default_key_mapping_pass_the_committed_schemas():
    from hypergoal.formats.keys import KeyMap
    from hypergoal.training.config import TrainConfig, load_train_config

    train = _validator("train.schema.json")
    shipped = sorted((CONFIG_DIR / "train").glob("*.yaml"))
    assert len(shipped) >= 10
    for path in shipped:
        train.validate(yaml.safe_load(path.read_text()))
        cfg = load_train_config(path)
        train.validate(cfg.to_dict())  # what a checkpoint stores passes too, every default filled in
        assert TrainConfig.from_dict(cfg.to_dict()) == cfg
    assert train.is_valid({}) and TrainConfig.from_dict({}) == TrainConfig()  # every section is optional
    keys = _validator("lerobot_keys.schema.json")
    assert keys.is_valid({}) and keys.is_valid(KeyMap().to_dict())
    assert KeyMap.from_dict(KeyMap().to_dict()).state_parts == (("joint_pos", 7), ("gripper", 1))


@pytest.mark.parametrize("raw, words", [
    ({"optim": {"lr": 0}}, "optim.lr must be positive, got 0.0"),
    ({"optim": {"batch_size": 2.5}}, "optim.batch_size must be a whole number, got 2.5"),
    ({"losses": {"shaping_fraction": 1.5}}, "losses.shaping_fraction must be at most 1, got 1.5"),
    ({"losses": {"privileged_weights": [1, -1]}}, "losses.privileged_weights.1 must be at least 0, got -1.0"),
    ({"stages": {"policy_epochs": -1}}, "stages.policy_epochs must be at least 0, got -1"),
    ({"augment_pixel_noise_std": 255}, "augment_pixel_noise_std must be below 255, got 255.0"),
    ({"threads": 0}, "threads must be positive, got 0"),
    ({"optimm": {}}, "optimm is not a known key"),
    ({"data": {"chunk": "8"}}, "data.chunk must be a whole number, got '8'"),
    ({"model": {"policy_hidden": 256}}, "model.policy_hidden must be a list, got 256"),
    ({"model": {"variant": "big"}}, "model.variant must be one of 'full', 'goal', 'gcbc', 'hyperzero', got 'big'"),
    ({"model": {"policy_hidden": [256]}}, "model.policy_hidden must hold at least 2 values, got 1"),
    ({"model": {"latent_dim": 0}}, "model.latent_dim must be positive, got 0"),
    ({"model": {"encoder_keypoint_temperature": -1}}, "model.encoder_keypoint_temperature must be positive, got -1"),
    ({"data": {"context": 3}}, "data.context must be one of 2, got 3"),
    ({"data": {"valid_fraction": 1}}, "data.valid_fraction must be below 1, got 1.0"),
    ({"data": {"crop_px": [0, -4, 32, 32]}}, "data.crop_px.1 must be at least 0, got -4"),
    ({"data": {"crop_px": [0, 0, 32]}}, "data.crop_px must hold at least 4 values, got 3"),
    ({"data": {"image_size_px": 0}}, "data.image_size_px must be positive, got 0"),
])
def test_the_json_schema_and_the_reader_both_refuse_a_bad_training_setting(tmp_path, raw, words):
    from hypergoal.training.config import load_train_config

    base = yaml.safe_load((CONFIG_DIR / "train" / "default.yaml").read_text())
    bad = {**base, **{k: {**base.get(k, {}), **v} if isinstance(v, dict) and k in base else v
                      for k, v in raw.items()}}
    assert not _validator("train.schema.json").is_valid(bad)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(bad))
    with pytest.raises(ConfigError) as err:
        load_train_config(path)
    message = str(err.value)
    assert message.startswith(f"config file {path}: {words}") and "\n" not in message
    assert message.endswith("; see the shipped config/train/default.yaml.")


@pytest.mark.parametrize("raw, words", [
    ({"images": {}}, "images must hold at least 1 values, got 0"),
    ({"state_parts": {"joint_pos": 0}}, "state_parts.joint_pos must be positive, got 0"),
    ({"state_parts": [["joint_pos", 7]]}, "state_parts must be a mapping"),
    ({"speed": 1}, "speed is not a known key"),
])
def test_the_json_schema_and_the_reader_both_refuse_a_bad_key_mapping(raw, words):
    from hypergoal.formats.keys import FormatError, KeyMap

    assert not _validator("lerobot_keys.schema.json").is_valid(raw)
    with pytest.raises(FormatError, match=r"^key mapping: " + words):
        KeyMap.from_dict(raw)


def test_a_key_mapping_that_names_a_feature_twice_is_refused():
    from hypergoal.formats.keys import FormatError, KeyMap

    with pytest.raises(FormatError, match=r"^key mapping: names LeRobot feature\(s\) observation.state more than once"):
        KeyMap.from_dict({"action_key": "observation.state"})
    with pytest.raises(FormatError, match=r"^key mapping: images maps 'a' to ''"):
        KeyMap.from_dict({"images": {"a": ""}})


@pytest.mark.parametrize("path, value", [
    (("goal", "epsilon"), -1.0), (("goal", "hold_ticks"), 0), (("graphs", "policy_x"), {}),
    (("graphs", "hypernet", "file"), "../../../../etc/passwd"), (("action", "std", 0), 0.0),
    (("control", "rate_hz"), 5000.0), (("image", "height_px"), 8000), (("variant",), "big"), (("surprise",), 1),
    (("robot", "joint_velocity_max_rad_s", 2), -2.0), (("goal", "metric"), "cosine"),
])
def test_the_json_schema_and_the_reader_both_refuse_a_bad_field(path, value):
    bad = _replaced(MANIFEST, path, value)
    assert not _validator("manifest.schema.json").is_valid(bad)
    with pytest.raises(BundleError, match=r"^the test manifest: "):
        validate_manifest(bad, "the test manifest")


# -- fuzzing: every bad value is one sentence, never a traceback -----------------------------------------------------
@FUZZ
@given(path=st.sampled_from(MANIFEST_PATHS), value=values)
def test_any_value_in_any_manifest_field_is_accepted_finite_or_refused_in_one_sentence(path, value):
    raw = _replaced(MANIFEST, path, value)
    try:
        doc = validate_manifest(raw, "fuzzed manifest.yaml")
    except BundleError as err:
        message = str(err)
        assert message.startswith("fuzzed manifest.yaml") and message.endswith(".") and "\n" not in message
        return
    plain = to_plain(doc)
    assert _all_finite(plain)
    goal = doc.goal
    assert goal.hold_ticks >= 1 and (goal.epsilon is None or goal.epsilon < goal.calibration.non_goal_distance_median)
    assert all(s > 0 for s in doc.action.std + doc.proprio.std) and 0 < doc.control.rate_hz <= 1000
    assert all("/" not in g.file and not g.file.startswith(".") for g in doc.graphs.values())


@FUZZ
@given(text=st.text(max_size=200) | st.binary(max_size=200).map(lambda b: b.decode("latin-1")))
def test_any_manifest_text_is_refused_in_one_sentence(tmp_path, text):
    from hypergoal.manifest import read_manifest

    (tmp_path / "manifest.yaml").write_text(text, encoding="utf-8", errors="surrogateescape")
    with pytest.raises(BundleError):
        read_manifest(tmp_path, verify=False)


@FUZZ
@given(key=st.sampled_from(sorted(GOAL_JSON)), value=values)
def test_any_goal_json_value_is_taken_or_refused_in_one_sentence(tmp_path, key, value):
    path = tmp_path / "goal.json"
    path.write_text(json.dumps({**GOAL_JSON, key: value}))
    try:
        scene = read_goal_scene(path)
    except GoalInputError as err:
        assert str(err).startswith(str(path)) and "\n" not in str(err)
        return
    assert scene.difficulty in ("d0", "d1", "d2") and isinstance(scene.seed, int) and scene.seed >= 0


@FUZZ
@given(data=st.binary(max_size=300))
def test_any_goal_json_bytes_are_taken_or_refused(tmp_path, data):
    path = tmp_path / "goal.json"
    path.write_bytes(data)
    try:
        read_goal_scene(path)
    except GoalInputError:
        pass


def test_deeply_nested_goal_json_is_one_sentence(tmp_path):
    path = tmp_path / "goal.json"
    path.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(GoalInputError, match="nests too deeply|must be a mapping|larger than"):
        read_goal_scene(path)


CONFIGS = {
    "runtime.yaml": lambda p: load_runtime_settings(p),
    "sim.yaml": lambda p: load_sim_config(p),
    "robots/panda.yaml": lambda p: load_robot(p),
    "robots/zenoh.yaml": lambda p: load_arm_config(p),
    "robots/can.yaml": lambda p: load_arm_config(p),
}


@FUZZ
@given(name=st.sampled_from(sorted(CONFIGS)), data=st.data())
def test_any_value_in_any_config_file_is_taken_or_refused_in_one_sentence(tmp_path, name, data):
    raw = yaml.safe_load((CONFIG_DIR / name).read_text())
    if name.startswith("robots/") and "description" in raw:
        raw["description"] = str(CONFIG_DIR / "robots" / "panda.yaml")
    path_in = data.draw(st.sampled_from(list(_leaf_paths(raw))))
    value = data.draw(values)
    path = tmp_path / Path(name).name
    path.write_text(yaml.safe_dump(_replaced(raw, path_in, value)))
    try:
        CONFIGS[name](path)
    except ConfigError as err:
        assert "\n" not in str(err) and str(err).endswith(".")


@FUZZ
@given(name=st.sampled_from(["default.yaml", "task_chunk8_sharp_aug.yaml", "keys"]), data=st.data())
def test_any_value_in_a_training_config_or_key_mapping_is_taken_or_refused_in_one_sentence(tmp_path, name, data):
    from hypergoal.formats.keys import FormatError, KeyMap
    from hypergoal.training.config import TrainConfig, load_train_config
    from hypergoal.training.data import DataError

    raw = KeyMap().to_dict() if name == "keys" else yaml.safe_load((CONFIG_DIR / "train" / name).read_text())
    path_in = data.draw(st.sampled_from(list(_leaf_paths(raw))))
    path = tmp_path / "config.yaml"
    path.write_text(yaml.safe_dump(_replaced(raw, path_in, data.draw(values))))
    try:
        loaded = KeyMap.load(path) if name == "keys" else load_train_config(path)
    except (ConfigError, DataError, FormatError) as err:
        assert "\n" not in str(err) and str(err).endswith(".")
        return
    assert _all_finite(to_plain(loaded)) and type(loaded).from_dict(loaded.to_dict()) == loaded
    if isinstance(loaded, TrainConfig):
        assert loaded.optim.lr > 0 and loaded.stages.policy_epochs >= 0 and 0 <= loaded.augment_brightness < 1
    else:
        assert loaded.images and all(width >= 1 for _, width in loaded.state_parts)


@FUZZ
@given(data=st.binary(max_size=300) | st.text(max_size=300).map(str.encode))
def test_any_config_file_bytes_are_taken_or_refused_in_one_sentence(tmp_path, data):
    path = tmp_path / "runtime.yaml"
    path.write_bytes(data)
    for load in (load_runtime_settings, load_arm_config):
        try:
            load(path)
        except ConfigError as err:
            assert "\n" not in str(err)


def test_a_config_value_names_its_key_and_the_shipped_file(tmp_path):
    raw = yaml.safe_load((CONFIG_DIR / "runtime.yaml").read_text())
    (tmp_path / "runtime.yaml").write_text(yaml.safe_dump({**raw, "stop_timeout_s": 0.1}))
    with pytest.raises(ConfigError, match=r"stop_timeout_s must be at least obs_timeout_s \(0.25 s\); see the "
                                          r"shipped config/runtime.yaml\.$"):
        load_runtime_settings(tmp_path / "runtime.yaml")
    (tmp_path / "runtime.yaml").write_text(yaml.safe_dump({**raw, "obs_timout_s": 0.1}))
    with pytest.raises(ConfigError, match="obs_timout_s is not a known key"):
        load_runtime_settings(tmp_path / "runtime.yaml")
    text = (CONFIG_DIR / "robots" / "panda.yaml").read_text().replace("gripper_width_max_m: 0.08",
                                                                      "gripper_width_max_m: 1e-2")
    (tmp_path / "panda.yaml").write_text(text)  # PyYAML reads 1e-2 as text: taken as the number it spells
    assert load_robot(tmp_path / "panda.yaml").gripper_width_max_m == 0.01
    with pytest.raises(ConfigError, match="config file .*joint_names must hold at least 1 values"):
        load_config_file(RobotFile, _write(tmp_path, {**yaml.safe_load(text), "joint_names": []}), "x")


def _write(tmp_path: Path, raw: dict) -> Path:
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


# -- command-line values ---------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def run_inputs():
    bundle = ROOT / "models" / "pick_place_gcbc"
    return bundle, ROOT / "examples" / "pick_place" / "goal.png"


bad_rates = (st.floats(allow_nan=True, allow_infinity=True).filter(lambda r: not 0 < r <= 1000).map(repr)
             | st.text(max_size=8).filter(lambda t: not _is_float(t)))


def _is_float(text: str) -> bool:
    try:
        float(text)
        return True
    except ValueError:
        return False


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(rate=bad_rates, steps=st.sampled_from(["0", "-3", str(10**12), "x", "1.5"]))
def test_bad_command_line_values_exit_2_with_one_sentence(run_inputs, capsys, rate, steps):
    from hypergoal.runtime.cli import main

    bundle, goal = run_inputs
    for argv in (["--rate-hz", rate], ["--max-steps", steps]):
        try:
            code = main(["--goal", str(goal), "--bundle", str(bundle), *argv, "--fast"])
        except SystemExit as exit_:  # argparse: a value that is no number at all
            code = exit_.code
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2, (argv, err)
        assert err and "Traceback" not in "\n".join(err)


# -- the schema machinery itself ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Inner:
    gain: float = spec("a gain", gt=0, le=2)


@dataclass(frozen=True)
class Outer:
    inner: tuple[Inner, ...] = spec("inners", min_items=1)
    label: str | None = spec("a label", default=None, pattern="[a-z]+")

    def check(self) -> None:
        if len(self.inner) > 2:
            raise Invalid("inner", "may hold two at most")


def test_parse_names_the_path_and_json_schema_has_the_same_limits():
    assert parse(Outer, {"inner": [{"gain": 1}]}, what="t", hint="h").inner[0].gain == 1.0
    for raw, words in (({"inner": [{"gain": 3}]}, "t: inner.0.gain must be at most 2, got 3.0; h."),
                       ({"inner": [{"gain": True}]}, "t: inner.0.gain must be a number, got True; h."),
                       ({"inner": []}, "t: inner must hold at least 1 values, got 0; h."),
                       ({"inner": [{"gain": 1}], "label": "A"}, "t: label must match [a-z]+, got 'A'; h."),
                       ({"inner": [{"gain": 1}] * 3}, "t: inner may hold two at most; h."),
                       ({}, "t: inner is missing; h.")):
        with pytest.raises(HypergoalError) as err:
            parse(Outer, raw, what="t", hint="h")
        assert str(err.value) == words
    from hypergoal.schema import json_schema

    schema = json_schema(Outer, title="t", schema_id="t.json")
    inner = schema["$defs"]["Inner"]["properties"]["gain"]
    assert inner == {"description": "a gain", "type": "number", "exclusiveMinimum": 0, "maximum": 2}
    assert schema["required"] == ["inner"] and schema["properties"]["label"]["default"] is None
    validator = jsonschema.Draft202012Validator(schema)
    assert validator.is_valid({"inner": [{"gain": 2}]}) and not validator.is_valid({"inner": [{"gain": 0}]})


def test_goal_scene_and_manifest_round_trip_through_their_schemas():
    doc = validate_manifest(MANIFEST, "m")
    assert isinstance(doc, ManifestDoc) and validate_manifest(to_plain(doc), "m") == doc
    scene = parse(GoalScene, GOAL_JSON, what="g", hint="h")
    assert scene.as_dict() == {"task": "stack", "difficulty": "d0", "seed": 10003}
