"""hypergoal-train end to end on small demo files: learning, checkpoints, resume, determinism, DDP, bad input."""

import json
import pickle
import signal
import subprocess
import sys
import time

import pytest
import torch

from hypergoal.training.checkpoint import CheckpointError, load_checkpoint
from hypergoal.training.config import load_train_config
from hypergoal.training.trainer import Trainer, build_policy
from tests.train_fixtures import TINY_CONFIG, write_config, write_demos


def train(*args, **kw):
    return subprocess.run([sys.executable, "-m", "hypergoal.training.cli", *map(str, args)], capture_output=True,
                          text=True, timeout=600, **kw)


@pytest.fixture(scope="module")
def demos(tmp_path_factory):
    return write_demos(tmp_path_factory.mktemp("demos") / "demos.hdf5")


@pytest.fixture(scope="module")
def config(tmp_path_factory):
    return write_config(tmp_path_factory.mktemp("cfg") / "tiny.yaml")


@pytest.mark.parametrize("variant", ["full", "goal", "gcbc", "hyperzero"])
def test_a_tiny_run_lowers_the_bc_loss(tmp_path, demos, config, variant):
    cfg = load_train_config(config).with_overrides(variant=variant, policy_epochs=25)
    trainer = Trainer(cfg, [demos], tmp_path / "model.pt", seed=0, progress_bar=False)
    summary = trainer.run()
    policy_epochs = [h for h in trainer.progress.history if h["stage"] == "policy"]
    assert policy_epochs[-1]["train"]["policy"] < 0.6 * policy_epochs[0]["train"]["policy"]
    assert summary["valid"]["policy"] < 1.0 and summary["valid"]["joint_rmse_rad"] > 0


def test_checkpoint_round_trip(tmp_path, demos, config):
    out = tmp_path / "model.pt"
    proc = train("--data", demos, "--out", out, "--config", config, "--max-steps", "3", "--json")
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    ckpt = load_checkpoint(out)
    assert ckpt["variant"] == "full" and ckpt["norm_stats"]["action_mean"]
    assert ckpt["data_summary"]["demos"] == 8 and summary["steps"] == ckpt["progress"]["step"]
    cfg = load_train_config(config)
    policy = build_policy(cfg, ckpt["dims"])
    policy.load_state_dict(ckpt["state_dict"])
    z = torch.randn(2, 16)
    s = torch.randn(2, 8)
    with torch.no_grad():
        a = policy.act(z, z, z, s, s)
        policy.load_state_dict(load_checkpoint(out)["state_dict"])
        assert torch.equal(a, policy.act(z, z, z, s, s))


def test_same_seed_same_weights(tmp_path, demos, config):
    outs = [tmp_path / f"m{i}.pt" for i in range(3)]
    for out, seed in zip(outs, (7, 7, 8)):
        assert train("--data", demos, "--out", out, "--config", config, "--max-steps", "2", "--seed", seed,
                     ).returncode == 0
    a, b, c = (load_checkpoint(o)["state_dict"] for o in outs)
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert not all(torch.equal(a[k], c[k]) for k in a)


def test_resume_continues_where_a_killed_run_stopped(tmp_path, demos, config):
    """A run killed mid-way and resumed ends with the same history and the same weights as one never stopped."""
    args = ["--data", demos, "--config", config, "--epochs", "40", "--seed", "3"]
    whole = tmp_path / "whole.pt"
    assert train(*args, "--out", whole).returncode == 0
    cut = tmp_path / "cut.pt"
    proc = subprocess.Popen([sys.executable, "-m", "hypergoal.training.cli", *map(str, args), "--out", str(cut)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:
        try:
            if load_checkpoint(cut)["progress"]["stage"] == 1 and load_checkpoint(cut)["progress"]["epoch"] >= 2:
                break
        except CheckpointError:
            pass
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    stopped = load_checkpoint(cut)["progress"]
    assert stopped["stage"] == 1 and 2 <= stopped["epoch"] < 40
    assert train(*args, "--out", cut, "--resume").returncode == 0
    a, b = load_checkpoint(whole), load_checkpoint(cut)
    assert [(h["stage"], h["epoch"]) for h in a["history"]] == [(h["stage"], h["epoch"]) for h in b["history"]]
    assert all(torch.equal(a["state_dict"][k], b["state_dict"][k]) for k in a["state_dict"])
    mismatch = train(*args[:-4], "--epochs", "9", "--out", cut, "--resume")
    assert mismatch.returncode == 1 and "another config" in mismatch.stderr


def test_self_supervised_path_without_privileged_state(tmp_path, config):
    demos = write_demos(tmp_path / "plain.hdf5", privileged=False)
    proc = train("--data", demos, "--out", tmp_path / "m.pt", "--config", config, "--json")
    assert proc.returncode == 0, proc.stderr
    history = load_checkpoint(tmp_path / "m.pt")["history"]
    assert "privileged" not in history[0]["train"] and "policy" in history[0]["train"]


def test_runs_unchanged_under_torchrun_with_two_processes(tmp_path, demos, config):
    out = tmp_path / "ddp.pt"
    proc = subprocess.run([sys.executable, "-m", "torch.distributed.run", "--nproc_per_node", "2",
                           "--master_port", "29531", "-m", "hypergoal.training.cli", "--data", str(demos), "--out",
                           str(out), "--config", str(config), "--max-steps", "3", "--json"],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    ckpt = load_checkpoint(out)
    assert ckpt["progress"]["step"] >= 3
    assert all(torch.isfinite(v).all() for v in ckpt["state_dict"].values() if v.is_floating_point())


@pytest.mark.parametrize("case,message", [
    ("missing", "does not exist"), ("no_keys", "joint_pos"), ("short", "fewer than the 2"), ("empty", "no demos")])
def test_bad_input_is_one_sentence_and_exit_1(tmp_path, config, case, message):
    path = tmp_path / "d.hdf5"
    if case == "no_keys":
        write_demos(path, drop_key="joint_pos")
    elif case == "short":
        write_demos(path, frames=1)
    elif case == "empty":
        import h5py
        with h5py.File(path, "w") as f:
            f.create_group("data")
    proc = train("--data", path, "--out", tmp_path / "m.pt", "--config", config)
    assert proc.returncode == 1
    assert proc.stderr.startswith("error: ") and proc.stderr.count("\n") == 1
    assert message in proc.stderr.lower()
    assert not (tmp_path / "m.pt").exists()


def test_existing_out_needs_resume_or_force(tmp_path, demos, config):
    out = tmp_path / "m.pt"
    out.write_bytes(b"x")
    proc = train("--data", demos, "--out", out, "--config", config)
    assert proc.returncode == 1 and "--resume" in proc.stderr and out.read_bytes() == b"x"


class _Evil:
    def __reduce__(self):
        return (print, ("pwned",))


def test_checkpoint_that_would_run_code_is_refused(tmp_path):
    path = tmp_path / "evil.pt"
    torch.save({"format": "hypergoal-checkpoint", "payload": _Evil()}, path)
    with pytest.raises(CheckpointError, match="could run code"):
        load_checkpoint(path)
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError, match="not a readable checkpoint"):
        load_checkpoint(tmp_path / "junk.pt")
    torch.save({"format": "hypergoal-checkpoint", "version": 1, "x": torch.zeros(1000)}, tmp_path / "ok.pt")
    data = (tmp_path / "ok.pt").read_bytes()
    (tmp_path / "cut.pt").write_bytes(data[: len(data) // 2])
    with pytest.raises(CheckpointError, match="not a readable checkpoint"):
        load_checkpoint(tmp_path / "cut.pt")
    torch.save({"format": "something-else"}, tmp_path / "other.pt")
    with pytest.raises(CheckpointError, match="not a hypergoal checkpoint"):
        load_checkpoint(tmp_path / "other.pt")
    assert pickle  # pickle is what torch.load(weights_only=True) refuses to run


@pytest.fixture(scope="module")
def source_run(tmp_path_factory, demos, config):
    """A finished full-variant run whose encoder the next two tests start from."""
    source = tmp_path_factory.mktemp("source") / "full.pt"
    assert train("--data", demos, "--out", source, "--config", config, "--epochs", "1").returncode == 0
    return source


def _train_from(source, out, demos, config, flag, epochs):
    """Train gcbc from ``source`` via ``flag`` (--encoder-from or --pretrain-from).

    Returns (source checkpoint, new checkpoint, the encoder's weight names)."""
    proc = train("--data", demos, "--out", out, "--config", config, "--variant", "gcbc", "--epochs", str(epochs),
                 flag, source)
    assert proc.returncode == 0, proc.stderr
    a, b = load_checkpoint(source), load_checkpoint(out)
    return a, b, [k for k in a["state_dict"] if k.startswith("encoder.")]


def test_variants_can_share_one_pretrained_encoder(tmp_path, demos, config, source_run):
    a, b, enc = _train_from(source_run, tmp_path / "gcbc.pt", demos, config, "--encoder-from", epochs=2)
    assert enc and all(torch.equal(a["state_dict"][k], b["state_dict"][k]) for k in enc)
    stages = [(h["stage"], "adopted_from" in h) for h in b["history"]]
    assert stages == [("pretrain", True), ("policy", False), ("policy", False)]


def test_pretraining_can_continue_from_another_runs_encoder(tmp_path, demos, config, source_run):
    a, b, enc = _train_from(source_run, tmp_path / "longer.pt", demos, config, "--pretrain-from", epochs=1)
    # the encoder trained on from the source's weights: changed, and the history holds both runs' pretraining
    assert enc and not all(torch.equal(a["state_dict"][k], b["state_dict"][k]) for k in enc)
    adopted = [h for h in b["history"] if "adopted_from" in h]
    own = [h["stage"] for h in b["history"] if "adopted_from" not in h]
    source_pretrain = [h for h in a["history"] if h["stage"] == "pretrain"]
    assert len(adopted) == len(source_pretrain) > 0
    assert own == ["pretrain"] * len(source_pretrain) + ["policy"]
    both = train("--data", demos, "--out", tmp_path / "x.pt", "--config", config, "--encoder-from", source_run,
                 "--pretrain-from", source_run)
    assert both.returncode != 0 and "pass one" in both.stderr and not (tmp_path / "x.pt").exists()


def test_an_encoder_with_other_keypoint_settings_is_refused(tmp_path, demos, source_run):
    sharp = write_config(tmp_path / "sharp.yaml", model={**TINY_CONFIG["model"], "encoder_keypoint_temperature": 4.0})
    proc = train("--data", demos, "--out", tmp_path / "x.pt", "--config", sharp, "--variant", "gcbc",
                 "--encoder-from", source_run)
    assert proc.returncode != 0 and "encoder_keypoint_temperature" in proc.stderr
    assert not (tmp_path / "x.pt").exists()


@pytest.mark.parametrize("section,change,message", [
    ("model", {"variant": "transformer"},
     "model.variant must be one of 'full', 'goal', 'gcbc', 'hyperzero', got 'transformer'"),
    ("model", {"policy_hidden": [32, 32, 32]}, "model.policy_hidden must hold at most 2 values, got 3"),
    ("data", {"crop_px": [0, 0, 0, 16]}, "data.crop_px must be [top, left, height, width] with height and width at "
                                         "least 1 px, got [0, 0, 0, 16]"),
    ("data", {"valid_fraction": 1.0}, "data.valid_fraction must be below 1, got 1.0"),
])
def test_a_bad_data_or_model_setting_is_one_sentence_naming_its_key(tmp_path, demos, section, change, message):
    bad = write_config(tmp_path / "bad.yaml", **{section: {**TINY_CONFIG[section], **change}})
    proc = train("--data", demos, "--out", tmp_path / "x.pt", "--config", bad)
    assert proc.returncode == 1 and proc.stderr.count("\n") == 1, proc.stderr
    assert proc.stderr.startswith(f"error: config file {bad}: {message}; "), proc.stderr
    assert not (tmp_path / "x.pt").exists()


def test_privileged_weights_must_match_the_demos_privileged_state(tmp_path, demos):
    bad = write_config(tmp_path / "bad.yaml", losses={"privileged_weights": [1.0, 5.0]})
    proc = train("--data", demos, "--out", tmp_path / "x.pt", "--config", bad)
    assert proc.returncode == 1 and "has 2 weights but" in proc.stderr and not (tmp_path / "x.pt").exists()


def test_a_checkpoint_from_before_a_setting_existed_still_resumes(tmp_path, demos, config):
    """Settings added later (the keypoint gain, privileged weights) read back as their defaults on --resume."""
    from hypergoal.training.checkpoint import save_checkpoint

    out = tmp_path / "old.pt"
    args = ["--data", demos, "--config", config, "--out", out]
    assert train(*args, "--max-steps", "2").returncode == 0
    ckpt = load_checkpoint(out)
    del ckpt["config"]["model"]["encoder_keypoint_temperature"], ckpt["config"]["losses"]["privileged_weights"]
    save_checkpoint(out, {k: v for k, v in ckpt.items() if k not in ("format", "version")})
    proc = train(*args, "--max-steps", "2", "--resume")
    assert proc.returncode == 0 and "another config" not in proc.stderr, proc.stderr
