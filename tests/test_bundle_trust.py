"""Bundles that cannot be edited silently: SHA256SUMS over every file (the manifest included), an Ed25519 signature
checked by hypergoal-run --trust, and each finding of the bundle attack list as a real hypergoal-run process that
now refuses in one sentence with exit 1 and moves nothing. The digests and the signature are also checked with
tools that share no code with hypergoal (sha256sum, openssl), and the connect-time check against a real
hypergoal-bridge's ctl/info runs over Zenoh across processes."""

from __future__ import annotations

import json
import re
import shutil
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import pytest
import yaml
from cryptography.hazmat.primitives import serialization
from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey

from hypergoal.digests import DIGESTS_NAME, SIGNATURE_NAME, seal
from hypergoal.export.bundle import export_bundle
from hypergoal.manifest import BundleError, read_manifest
from tests.bridge_fixtures import BridgeProcess, write_arm_config
from tests.bundle_edit import edit_manifest
from tests.export_fixtures import make_checkpoint


def _key_pair(folder: Path, name: str) -> tuple[Path, Path]:
    key = Ed25519PrivateKey.generate()
    private, public = folder / f"{name}.pem", folder / f"{name}.pub"
    private.write_bytes(key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                                          serialization.NoEncryption()))
    public.write_bytes(key.public_key().public_bytes(serialization.Encoding.PEM,
                                                     serialization.PublicFormat.SubjectPublicKeyInfo))
    return private, public


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    """A signed tiny gcbc bundle written by the hypergoal-export command, two key pairs, and a simulator goal."""
    root = tmp_path_factory.mktemp("trust")
    keys = {name: _key_pair(root, name) for name in ("ours", "theirs")}
    ckpt = make_checkpoint(root / "m.pt", "gcbc", seed=5)
    proc = subprocess.run([sys.executable, "-m", "hypergoal.export.cli", str(ckpt), "--out", str(root / "signed"),
                           "--epsilon", "1e-6", "--sign", str(keys["ours"][0])], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    export_bundle(ckpt, root / "unsigned", epsilon=1e-6, log=lambda *_: None)
    subprocess.run([sys.executable, "-m", "hypergoal.sim_bridge.cli", "goal", "--task", "reach", "--difficulty",
                    "d0", "--seed", "3", "--out", str(root / "goal" / "goal.png")], check=True, capture_output=True)
    return {"root": root, "keys": keys, "signed": root / "signed", "unsigned": root / "unsigned",
            "goal": root / "goal" / "goal.png"}


def _run(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "hypergoal.runtime.cli", *map(str, args)], capture_output=True,
                          text=True, timeout=timeout)


def _refused(proc, phrase):
    assert proc.returncode == 1, (proc.returncode, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and phrase in lines[0], proc.stderr


def _copy(bundle: Path, tmp_path: Path) -> Path:
    return Path(shutil.copytree(bundle, tmp_path / "bundle", symlinks=True))


def test_the_digest_list_covers_every_file_and_sha256sum_agrees(rig):
    folder = rig["signed"]
    names = [line.split("  ")[1] for line in (folder / DIGESTS_NAME).read_text().splitlines()]
    assert names == sorted(p.name for p in folder.iterdir() if p.name not in (DIGESTS_NAME, SIGNATURE_NAME))
    assert "manifest.yaml" in names and "policy.onnx" in names
    check = subprocess.run(["sha256sum", "--check", "--strict", DIGESTS_NAME], cwd=folder, capture_output=True,
                           text=True)
    assert check.returncode == 0 and check.stdout.count(": OK") == len(names), check.stdout + check.stderr


def test_openssl_verifies_the_signature_and_rejects_another_key(rig):
    """The signature is plain Ed25519 over the digest list's bytes: an independent implementation agrees."""
    folder = rig["signed"]
    verify = ["openssl", "pkeyutl", "-verify", "-pubin", "-rawin", "-in", DIGESTS_NAME, "-sigfile", SIGNATURE_NAME]
    ours = subprocess.run([*verify, "-inkey", str(rig["keys"]["ours"][1])], cwd=folder, capture_output=True, text=True)
    assert ours.returncode == 0 and "Signature Verified Successfully" in ours.stdout, ours.stdout + ours.stderr
    theirs = subprocess.run([*verify, "-inkey", str(rig["keys"]["theirs"][1])], cwd=folder, capture_output=True)
    assert theirs.returncode != 0


def test_trust_runs_a_signed_bundle_and_refuses_unsigned_or_foreign_ones(rig, tmp_path):
    proc = _run("--goal", rig["goal"], "--bundle", rig["signed"], "--trust", rig["keys"]["ours"][1], "--fast",
                "--max-steps", 3)
    assert proc.returncode == 3, proc.stderr  # ran to its step limit: the bundle was accepted
    _refused(_run("--goal", rig["goal"], "--bundle", rig["unsigned"], "--trust", rig["keys"]["ours"][1]),
             "is not signed (SHA256SUMS.sig is missing) and --trust asks for a signed one")
    _refused(_run("--goal", rig["goal"], "--bundle", rig["signed"], "--trust", rig["keys"]["theirs"][1]),
             "does not verify with")
    _refused(_run("--goal", rig["goal"], "--bundle", rig["signed"], "--trust", rig["keys"]["ours"][0]),
             "cannot read the trusted key")


def test_an_edited_manifest_is_refused_and_a_resealed_one_only_passes_without_trust(rig, tmp_path):
    copy = _copy(rig["signed"], tmp_path)
    path = copy / "manifest.yaml"
    path.write_text(path.read_text().replace("hold_ticks: 3", "hold_ticks: 1"))
    _refused(_run("--goal", rig["goal"], "--bundle", copy), "manifest.yaml does not match the sha256 in SHA256SUMS")
    seal(copy)  # a new digest list, as anyone holding the bundle could write; the old signature goes with it
    assert not (copy / SIGNATURE_NAME).exists()
    assert read_manifest(copy).doc.goal.hold_ticks == 1
    _refused(_run("--goal", rig["goal"], "--bundle", copy, "--trust", rig["keys"]["ours"][1]), "is not signed")
    (copy / SIGNATURE_NAME).write_bytes((rig["signed"] / SIGNATURE_NAME).read_bytes())  # the old signature back
    _refused(_run("--goal", rig["goal"], "--bundle", copy, "--trust", rig["keys"]["ours"][1]), "does not verify")


def test_links_folders_and_unlisted_files_are_refused(rig, tmp_path):
    copy = _copy(rig["unsigned"], tmp_path)
    (copy / "notes.txt").write_text("not part of the bundle")
    with pytest.raises(BundleError, match="notes.txt is not in the bundle's digest list"):
        read_manifest(copy)
    (copy / "notes.txt").unlink()
    (copy / "policy.onnx").rename(tmp_path / "elsewhere.onnx")
    (copy / "policy.onnx").symlink_to(tmp_path / "elsewhere.onnx")  # same bytes, same sha256: still refused
    with pytest.raises(BundleError, match="policy.onnx is a symbolic link"):
        read_manifest(copy)
    (copy / "policy.onnx").unlink()
    shutil.copy(tmp_path / "elsewhere.onnx", copy / "policy.onnx")
    (copy / "sub").mkdir()
    with pytest.raises(BundleError, match="sub is not a regular file"):
        read_manifest(copy)
    (copy / "sub").rmdir()
    assert read_manifest(copy).variant == "gcbc"


def _attacks():
    """(edit of the manifest mapping, phrase of the refusal): each a finding of the attack list, resealed so the
    digests pass and the manifest's own checks must catch it."""
    def goal(**values):
        return lambda m: m["goal"].update(values)

    def graph_file(name):
        return lambda m: m["graphs"]["policy"].update(file=name)

    return [
        (goal(epsilon=1e30), "goal.epsilon must be below latent_distance_max"),
        (goal(epsilon=float("nan")), "goal.epsilon must be a finite number"),
        (goal(epsilon="abc"), "goal.epsilon must be a number, got 'abc'"),
        (goal(epsilon=-1.0), "goal.epsilon must be positive"),
        (goal(hold_ticks=0), "goal.hold_ticks must be at least 1"),
        (graph_file("../../../../etc/passwd"), "graphs.policy.file must match"),
        (lambda m: m["action"].update(std=[0.0] * 8), "action.std.0 must be positive"),
        (lambda m: m["proprio"].update(mean=[float("inf")] * 8), "proprio.mean.0 must be a finite number"),
        (lambda m: m["control"].update(rate_hz=0), "control.rate_hz must be positive"),
        (lambda m: m["robot"].update(joint_lower_rad=[5.0] * 7), "must be below joint_upper_rad for 'joint1'"),
        (lambda m: m.update(surprise=1), "surprise is not a known key"),
    ]


#: the attacks run through hypergoal-run itself (the others through the same reader, in this process)
RUN_ATTACKS = (0, 1, 2, 4, 5)


@pytest.mark.parametrize("index", range(len(_attacks())))
def test_each_manifest_attack_is_refused_in_one_sentence_before_anything_starts(rig, tmp_path, index):
    change, phrase = _attacks()[index]
    copy = _copy(rig["unsigned"], tmp_path)
    edit_manifest(copy, change)
    if index in RUN_ATTACKS:
        _refused(_run("--goal", rig["goal"], "--bundle", copy, "--record", tmp_path / "rec", "--fast"), phrase)
        assert not (tmp_path / "rec").exists()
    else:
        with pytest.raises(BundleError, match=re.escape(phrase)):
            read_manifest(copy)


def test_deep_nesting_and_a_huge_manifest_are_one_sentence(rig, tmp_path):
    copy = _copy(rig["unsigned"], tmp_path)
    (copy / "manifest.yaml").write_text("[" * 100_000 + "]" * 100_000 + "\n")
    seal(copy)
    _refused(_run("--goal", rig["goal"], "--bundle", copy), "manifest.yaml")
    (copy / "manifest.yaml").write_text("a: " + "x" * (2 << 20) + "\n")
    seal(copy)
    _refused(_run("--goal", rig["goal"], "--bundle", copy), "far more than a manifest")


def _png_header(width: int, height: int) -> bytes:
    """A PNG whose header claims ``width`` x ``height`` (a decoder would have to inflate all of it)."""
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    chunk = lambda kind, data: (struct.pack(">I", len(data)) + kind + data  # noqa: E731
                                + struct.pack(">I", zlib.crc32(kind + data)))
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\0" * 64)) + chunk(b"IEND", b"")


def test_goal_files_the_attack_list_named(rig, tmp_path):
    big = tmp_path / "big" / "goal.png"
    big.parent.mkdir()
    big.write_bytes(_png_header(8000, 8000))
    _refused(_run("--goal", big, "--bundle", rig["unsigned"]), "is 8000x8000 px, beyond the 4096 px")
    goal = tmp_path / "g" / "goal.png"
    goal.parent.mkdir()
    shutil.copy(rig["goal"], goal)
    scene = json.loads(rig["goal"].with_suffix(".json").read_text())
    for change, phrase in (({"seed": "abc"}, "seed must be a whole number, got 'abc'"),
                           ({"difficulty": "d9"}, "difficulty must be one of d0, d1, d2, got 'd9'"),
                           ({"seed": -1}, "seed must be at least 0"),
                           ({"task": "../x"}, "task must match")):
        goal.with_suffix(".json").write_text(json.dumps({**scene, **change}))
        _refused(_run("--goal", goal, "--bundle", rig["unsigned"], "--fast"), phrase)


def test_connect_checks_the_bundle_against_a_real_bridges_ctl_info(rig, tmp_path):
    """hypergoal-bridge over Zenoh in its own process advertises 20 Hz and its robot's limits in ctl/info: a run
    asking for 50 Hz, and an arm whose limits are not the bundle's, are refused at connect with exit 1."""
    config = write_arm_config(tmp_path, "zenoh", "trust0")
    robot = yaml.safe_load(Path(yaml.safe_load(config.read_text())["description"]).read_text())
    robot["joint_upper_rad"][0] = 2.5  # an arm configured with a narrower joint 1
    (tmp_path / "narrow.yaml").write_text(yaml.safe_dump(robot))
    narrow = tmp_path / "bridge_narrow.yaml"
    narrow.write_text(yaml.safe_dump({**yaml.safe_load(config.read_text()),
                                      "description": str(tmp_path / "narrow.yaml")}))
    bridge = BridgeProcess(config, "zenoh").start()
    try:
        _refused(_run("--goal", rig["goal"], "--bundle", rig["unsigned"], "--robot", config, "--rate-hz", 50),
                 "this run would command the arm at 50 Hz but the arm runs at 20 Hz (ctl/info)")
        proc = _run("--goal", rig["goal"], "--bundle", rig["unsigned"], "--robot", config, "--max-steps", 2)
        assert proc.returncode == 3, proc.stderr  # the bundle at its own rate passes the check and runs
    finally:
        bridge.stop()
    bridge = BridgeProcess(narrow, "zenoh").start()
    try:
        _refused(_run("--goal", rig["goal"], "--bundle", rig["unsigned"], "--robot", config),
                 "the bundle's 'joint1' range [-2.8973, 2.8973] rad is not the one the arm's ctl/info gives "
                 "([-2.8973, 2.5000] rad)")
    finally:
        bridge.stop()


def test_export_refuses_a_bad_epsilon_or_signing_key_before_it_writes_anything(rig, tmp_path):
    ckpt = rig["root"] / "m.pt"
    for extra, phrase in ((["--epsilon", "nan"], "--epsilon must be a positive number, got nan"),
                          (["--epsilon", "-1"], "--epsilon must be a positive number, got -1.0"),
                          (["--epsilon", "1e-6", "--sign", str(tmp_path / "none.pem")], "cannot read the signing key"),
                          (["--epsilon", "1e-6", "--sign", str(rig["keys"]["ours"][1])],
                           "cannot read the signing key")):
        proc = subprocess.run([sys.executable, "-m", "hypergoal.export.cli", str(ckpt), "--out", str(tmp_path / "b"),
                               *extra], capture_output=True, text=True)
        assert proc.returncode == 1 and phrase in proc.stderr, (extra, proc.stderr)
        assert "Traceback" not in proc.stderr and not (tmp_path / "b").exists()


def test_without_cryptography_trust_says_which_extra_to_install(rig, monkeypatch):
    """The package is installed here, so its absence is simulated: Python treats a None entry in sys.modules as
    a module that cannot be imported."""
    for name in [m for m in sys.modules if m == "cryptography" or m.startswith("cryptography.")]:
        monkeypatch.setitem(sys.modules, name, None)
    monkeypatch.setitem(sys.modules, "cryptography", None)
    with pytest.raises(BundleError, match=r"need the cryptography package; install it with pip install "
                                          r"'hypergoal\[trust\]'\.$"):
        read_manifest(rig["signed"], trusted_key=rig["keys"]["ours"][1])
    assert read_manifest(rig["signed"]).variant == "gcbc"  # digests alone need nothing beyond the base install


# -- a file swapped between its digest check and its use ---------------------------------------------------------
def _record_loads(monkeypatch) -> list:
    """What onnxruntime is handed, in order (the real InferenceSession still loads it)."""
    import hypergoal.runtime.sessions as sessions

    loads, real = [], sessions.ort.InferenceSession

    def recording(model, *args, **kwargs):
        loads.append(model)
        return real(model, *args, **kwargs)

    monkeypatch.setattr(sessions.ort, "InferenceSession", recording)
    return loads


def test_a_graph_swapped_after_the_bundle_was_verified_is_never_loaded(rig, tmp_path, monkeypatch):
    """The bundle is verified (every sha256), then policy.onnx is replaced by another valid graph (the shipped
    drawer bundle's) before the policy opens its sessions: it is refused in one sentence and onnxruntime never
    receives the replacement; the graphs it did load are the verified bytes, never a path."""
    from hypergoal.runtime.goal import default_bundle
    from hypergoal.runtime.policy import Policy

    copy = _copy(rig["unsigned"], tmp_path)
    manifest = read_manifest(copy)
    stranger = (default_bundle("drawer") / "policy.onnx").read_bytes()
    assert stranger != (copy / "policy.onnx").read_bytes()
    (copy / "policy.onnx").write_bytes(stranger)
    loads = _record_loads(monkeypatch)
    with pytest.raises(BundleError, match=r"policy\.onnx does not match the sha256 in SHA256SUMS \(changed since "
                                          r"the bundle was verified\)"):
        Policy(manifest)
    assert loads == [(copy / "encoder.onnx").read_bytes(), (copy / "proprio.onnx").read_bytes()]
    assert stranger not in loads


def test_a_graph_swapped_after_it_was_read_changes_nothing(rig, tmp_path, monkeypatch):
    """The swap comes after the bytes were read and checked, before onnxruntime parses them: the session is built
    from the checked bytes, so the policy acts exactly as the pristine bundle's does."""
    import hypergoal.runtime.sessions as sessions
    from hypergoal.runtime.goal import default_bundle
    from hypergoal.runtime.policy import Policy

    copy = _copy(rig["unsigned"], tmp_path)
    pristine = Policy.from_bundle(rig["unsigned"])
    stranger = (default_bundle("drawer") / "policy.onnx").read_bytes()
    real_read = sessions.read_graph

    def read_then_swap(path, sha256=None):
        data = real_read(path, sha256)
        Path(path).write_bytes(stranger)  # too late: the bytes are in hand
        return data

    monkeypatch.setattr(sessions, "read_graph", read_then_swap)
    loads = _record_loads(monkeypatch)
    policy = Policy.from_bundle(copy)
    assert len(loads) == 3 and all(isinstance(model, bytes) for model in loads) and stranger not in loads
    assert (copy / "policy.onnx").read_bytes() == stranger  # the file on disk was swapped
    import numpy as np

    rng = np.random.default_rng(0)
    goal, frame = (rng.integers(0, 256, pristine.image_shape, dtype=np.uint8) for _ in range(2))
    joints = np.linspace(-0.5, 0.5, 7)
    outs = []
    for p in (pristine, policy):
        p.set_goal(goal)
        outs.append(p.step(frame, joints, 0.5))
    assert np.array_equal(outs[0].joint_targets_rad, outs[1].joint_targets_rad)
    assert outs[0].goal_distance == outs[1].goal_distance


def test_a_manifest_swapped_after_its_digest_check_is_refused(rig, tmp_path, monkeypatch):
    """manifest.yaml is replaced by an edited one (hold_ticks 0 -> goal after one step) right after the digest
    list was checked: the manifest is parsed from bytes checked against its digest, so the edit is refused."""
    import hypergoal.manifest as manifest_module

    copy = _copy(rig["unsigned"], tmp_path)
    path = copy / "manifest.yaml"
    edited = path.read_text().replace("hold_ticks: 3", "hold_ticks: 1")
    assert edited != path.read_text()
    real_verify = manifest_module.verify_folder

    def verify_then_swap(folder, trusted_key=None):
        digests = real_verify(folder, trusted_key)
        path.write_text(edited)
        return digests

    monkeypatch.setattr(manifest_module, "verify_folder", verify_then_swap)
    with pytest.raises(BundleError, match=r"manifest\.yaml does not match the sha256 in SHA256SUMS \(changed while "
                                          r"it was being read\)"):
        read_manifest(copy)
