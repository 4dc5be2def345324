"""hypergoal-export on small untrained checkpoints of every variant: valid graphs, torch == onnxruntime, manifest
hashes, epsilon calibration, int8 bound, and bad input that leaves nothing behind."""

import pickle
import subprocess
import sys

import numpy as np
import onnx
import pytest
import torch
import yaml

from hypergoal.export.bundle import export_bundle
from hypergoal.export.calibrate import GoalThresholdError, choose_epsilon, demo_labels
from hypergoal.export.heldout import HeldOutDemo, spread
from hypergoal.training.goal_threshold import SETTLE_TOLERANCE_RAD
from hypergoal.manifest import FORMAT_VERSION, VARIANT_GRAPHS, BundleError, read_manifest, sha256_file
from hypergoal.runtime.sessions import open_session
from hypergoal.theta import mlp_forward
from hypergoal.training.config import TrainConfig
from hypergoal.training.data import NormStats, preprocess_frames
from hypergoal.training.trainer import build_policy
from tests.export_fixtures import make_checkpoint
from tests.train_fixtures import write_demos

VARIANTS = ("full", "goal", "gcbc", "hyperzero")
QUIET = dict(log=lambda *_: None)


@pytest.fixture(scope="module")
def demos(tmp_path_factory):
    return write_demos(tmp_path_factory.mktemp("demos") / "demos.hdf5", demos=8, frames=20)


@pytest.fixture(scope="module")
def bundles(tmp_path_factory, demos):
    """variant -> (checkpoint, bundle folder, export result), exported once for the module."""
    root = tmp_path_factory.mktemp("bundles")
    out = {}
    for variant in VARIANTS:
        ckpt = make_checkpoint(root / f"{variant}.pt", variant, demos)
        out[variant] = (ckpt, root / variant, export_bundle(ckpt, root / variant, **QUIET))
    return out


def _torch_policy(ckpt_path):
    ckpt = torch.load(ckpt_path, weights_only=True)
    cfg = TrainConfig.from_dict(ckpt["config"])
    policy = build_policy(cfg, ckpt["dims"])
    policy.load_state_dict(ckpt["state_dict"])
    return cfg, policy.eval(), NormStats.from_dict(ckpt["norm_stats"])


@pytest.mark.parametrize("variant", VARIANTS)
def test_bundle_graphs_pass_the_checker_and_carry_metadata(bundles, variant):
    _, folder, result = bundles[variant]
    manifest = read_manifest(folder)
    assert set(manifest.raw["graphs"]) == set(VARIANT_GRAPHS[variant])
    for role, graph in manifest.raw["graphs"].items():
        model = onnx.load(str(folder / graph["file"]))
        onnx.checker.check_model(model, full_check=True)
        meta = {p.key: p.value for p in model.metadata_props}
        assert meta["hypergoal.role"] == role and meta["hypergoal.variant"] == variant
        assert meta["hypergoal.format_version"] == str(FORMAT_VERSION)
        assert all(spec["shape"][0] == "batch" for spec in graph["inputs"].values())
    assert result.parity["fp32"]["action_norm_max_abs"] <= 1e-4


@pytest.mark.parametrize("variant", VARIANTS)
def test_onnxruntime_equals_torch_on_fresh_inputs(bundles, variant):
    """Independent of the exporter's own parity code: random frames, torch's act() vs the graphs + numpy MLP."""
    ckpt, folder, _ = bundles[variant]
    cfg, policy, stats = _torch_policy(ckpt)
    manifest = read_manifest(folder)
    sessions = {role: open_session(manifest.graph_path(role)) for role in manifest.raw["graphs"]}
    rng = np.random.default_rng(5)
    images = rng.integers(0, 256, (3, 5, 64, 64, 3), dtype=np.uint8)  # prev, current, goal; batch of 5
    proprio = rng.normal(0, 1, (2, 5, 8)).astype(np.float32)
    z = [sessions["encoder"].run(None, {"image": im})[0] for im in images]
    p = [sessions["proprio"].run(None, {"proprio_norm": s})[0] for s in proprio]
    with torch.no_grad():
        zt = [policy.encode(torch.from_numpy(preprocess_frames(im, cfg.data))) for im in images]
        ref = policy.act(*zt, *map(torch.from_numpy, proprio)).flatten(1).numpy()
    np.testing.assert_allclose(np.concatenate(z), torch.cat(zt).numpy(), atol=1e-5)
    if variant in ("gcbc", "full"):  # the full variant's policy graph: the hypernetwork and the MLP it generates
        got = sessions["policy"].run(None, dict(zip(("latent_prev", "latent_current", "latent_goal",
                                                     "proprio_embed_prev", "proprio_embed"), [*z, *p])))[0]
    else:
        theta = sessions["hypernet_goal"].run(None, {"latent_goal": z[2]})[0]
        assert theta.shape == (5, manifest.raw["theta"]["size"])
        got = mlp_forward(theta.astype(np.float64), manifest.theta_layout,
                          np.concatenate([z[0], z[1], p[0], p[1]], axis=1).astype(np.float64))
    np.testing.assert_allclose(got, ref, atol=1e-4)
    assert np.ptp(ref) > 0.01, "a policy whose actions do not vary would make this comparison vacuous"


def test_g_variant_graph_takes_only_the_goal(bundles):
    manifest = read_manifest(bundles["goal"][1])
    assert list(manifest.raw["graphs"]["hypernet_goal"]["inputs"]) == ["latent_goal"]
    assert manifest.conditioning == "per_goal"
    assert read_manifest(bundles["full"][1]).conditioning == "per_step"


def test_manifest_hashes_match_and_describe_the_model(bundles):
    ckpt, folder, _ = bundles["full"]
    raw = read_manifest(folder).raw
    listed = dict(reversed(line.split("  ")) for line in (folder / "SHA256SUMS").read_text().splitlines())
    assert set(listed) == {p.name for p in folder.iterdir()} - {"SHA256SUMS"}  # the manifest is covered too
    for name, digest in listed.items():
        assert sha256_file(folder / name) == digest
    assert raw["checkpoint"]["sha256"] == sha256_file(ckpt)
    cfg, policy, stats = _torch_policy(ckpt)
    assert raw["theta"]["size"] == policy.layout.size
    np.testing.assert_allclose(raw["action"]["mean"], stats.action_mean)
    np.testing.assert_allclose(raw["proprio"]["std"], stats.proprio_std)
    assert raw["action"]["chunk"] == cfg.data.chunk and raw["latent_dim"] == cfg.model.latent_dim
    assert raw["image"]["height_px"] == 64 and raw["image"]["size_px"] == 32
    assert len(raw["robot"]["joint_names"]) == 7 and raw["control"]["rate_hz"] > 0
    assert raw["goal"]["epsilon"] == pytest.approx(raw["goal"]["calibration"]["epsilon"])
    assert raw["goal"]["epsilon_source"] == "held-out demos"


def test_a_changed_byte_or_a_missing_file_is_refused(bundles, tmp_path):
    import shutil
    copy = tmp_path / "b"
    shutil.copytree(bundles["full"][1], copy)
    graph = "policy.onnx"  # the full variant's hypernetwork and target MLP in one graph
    data = bytearray((copy / graph).read_bytes())
    data[len(data) // 2] ^= 0x01
    (copy / graph).write_bytes(bytes(data))
    with pytest.raises(BundleError, match="does not match the sha256"):
        read_manifest(copy)
    (copy / graph).unlink()
    with pytest.raises(BundleError, match=f"lacks {graph}"):
        read_manifest(copy)


def test_encoder_graph_reproduces_the_training_pixels_at_factor_4(tmp_path):
    """128 px frames into a 32 px model: the graph's block mean must equal training's preprocessing exactly."""
    ckpt = make_checkpoint(tmp_path / "m.pt", "goal")  # no demos: the camera size comes from config/sim.yaml
    export_bundle(ckpt, tmp_path / "b", epsilon=1e-6, **QUIET)
    cfg, policy, _ = _torch_policy(ckpt)
    images = np.random.default_rng(1).integers(0, 256, (6, 128, 128, 3), dtype=np.uint8)
    z = open_session(tmp_path / "b" / "encoder.onnx").run(None, {"image": images})[0]
    with torch.no_grad():
        ref = policy.encode(torch.from_numpy(preprocess_frames(images, cfg.data))).numpy()
    np.testing.assert_allclose(z, ref, atol=1e-5)


def test_a_learned_keypoint_temperature_is_exported_with_the_encoder(tmp_path):
    ckpt = make_checkpoint(tmp_path / "m.pt", "gcbc", model={"encoder_keypoint_temperature": 6.0})
    export_bundle(ckpt, tmp_path / "b", epsilon=1e-6, **QUIET)
    cfg, policy, _ = _torch_policy(ckpt)
    assert float(policy.encoder.log_keypoint_temperature.detach().exp()) == pytest.approx(6.0)
    images = np.random.default_rng(2).integers(0, 256, (4, 128, 128, 3), dtype=np.uint8)
    z = open_session(tmp_path / "b" / "encoder.onnx").run(None, {"image": images})[0]
    with torch.no_grad():
        ref = policy.encode(torch.from_numpy(preprocess_frames(images, cfg.data)))
        policy.encoder.log_keypoint_temperature.zero_()  # the same weights without the gain give another latent
        plain = policy.encode(torch.from_numpy(preprocess_frames(images, cfg.data)))
    np.testing.assert_allclose(z, ref.numpy(), atol=1e-5)
    assert np.abs(z - plain.numpy()).max() > 1e-2


def test_without_demos_or_carried_frames_epsilon_is_required_and_parity_uses_random_inputs(tmp_path):
    ckpt = make_checkpoint(tmp_path / "m.pt", "full")
    with pytest.raises(GoalThresholdError, match="carries no goal threshold"):
        export_bundle(ckpt, tmp_path / "b", **QUIET)
    assert not (tmp_path / "b").exists()
    result = export_bundle(ckpt, tmp_path / "b", epsilon=1e-3, **QUIET)
    assert result.parity["samples"].startswith("random inputs")
    assert read_manifest(tmp_path / "b").epsilon == 1e-3
    assert read_manifest(tmp_path / "b").raw["goal"]["epsilon_source"] == "--epsilon"


def test_int8_reports_joint_error_and_refuses_beyond_its_bound(tmp_path, demos):
    ckpt = make_checkpoint(tmp_path / "m.pt", "full", demos)
    result = export_bundle(ckpt, tmp_path / "ok", int8=True, int8_max_error_rad=1.0, **QUIET)
    err = result.parity["int8"]["joint_max_abs_rad"]
    assert 0 < err <= 1.0  # quantisation changes something, and not by much
    assert read_manifest(tmp_path / "ok").raw["graphs"]["policy"]["int8"] is True
    model = onnx.load(str(tmp_path / "ok" / "policy.onnx"))
    assert {"DynamicQuantizeLinear", "MatMulInteger"} <= {n.op_type for n in model.graph.node}
    # the read-outs whose quadratic forms give the updates' variance stay float32 (a coarser copy cancels)
    kept = {i.name: i.data_type for i in model.graph.initializer if i.name in ("readout", "readout_quad")}
    assert kept == {"readout": onnx.TensorProto.FLOAT, "readout_quad": onnx.TensorProto.FLOAT}
    proc = _cli(ckpt, tmp_path / "tight", "--int8", "--int8-max-error-rad", str(err / 10))
    assert proc.returncode == 1 and "int8 quantisation moves joint targets" in proc.stderr
    assert not (tmp_path / "tight").exists()
    assert not list(tmp_path.glob(".tight.partial*"))


def test_fp16_halves_the_policy_graph_and_keeps_its_actions(tmp_path, demos, bundles):
    """--fp16: the weights are stored as float16 (file about half), casts bring them back to float32; the
    actions stay within a tight bound of the fp32 bundle's on fresh inputs; --int8 with it is a usage error."""
    ckpt, fp32_folder, _ = bundles["gcbc"]
    result = export_bundle(ckpt, tmp_path / "half", fp16=True, **QUIET)
    err = result.parity["fp16"]["joint_max_abs_rad"]
    assert 0 < err <= result.parity["fp16"]["limit_joint_max_abs_rad"] == 0.005
    graphs = read_manifest(tmp_path / "half").raw["graphs"]
    assert graphs["policy"]["fp16_weights"] is True and graphs["encoder"]["fp16_weights"] is False
    half, full = tmp_path / "half" / "policy.onnx", fp32_folder / "policy.onnx"
    assert 0.45 < half.stat().st_size / full.stat().st_size < 0.6
    model = onnx.load(str(half))
    assert any(i.data_type == onnx.TensorProto.FLOAT16 for i in model.graph.initializer)
    assert any(n.op_type == "Cast" for n in model.graph.node)
    feeds = {spec.name: np.random.default_rng(3).standard_normal((4, spec.shape[1])).astype(np.float32)
             for spec in open_session(full).get_inputs()}
    ours, reference = open_session(half).run(None, feeds)[0], open_session(full).run(None, feeds)[0]
    assert ours.dtype == np.float32 and 0 < np.abs(ours - reference).max() < 1e-2
    proc = _cli(ckpt, tmp_path / "both", "--int8", "--fp16")
    assert proc.returncode == 2 and "not allowed with argument" in proc.stderr
    assert not (tmp_path / "both").exists()


def test_epsilon_separates_goal_frames_from_the_rest():
    rng = np.random.default_rng(0)
    d = np.concatenate([rng.uniform(0, 1, 50), rng.uniform(2, 5, 200)])
    y = np.concatenate([np.ones(50), np.zeros(200)]).astype(int)
    report = choose_epsilon(d, y)
    assert 1 < report["epsilon"] < 2 and report["accuracy"] == 1.0 and report["recall"] == 1.0
    d[:5] = 3.0  # five goal frames far away: they cannot all be recalled without losing many negatives
    report = choose_epsilon(d, y)
    assert report["recall"] == pytest.approx(0.9) and report["specificity"] == 1.0


def test_goal_frames_are_those_with_the_task_done_and_the_arm_at_rest():
    # 10 frames: the arm leaves home, the task is done from frame 4, the arm comes back home and is at rest at the end
    offset_rad = np.array([0.0, 0.3, 0.6, 0.3, 0.1, 0.04, 0.015, 0.005, 0.0, 0.0])
    proprio = np.zeros((10, 8), np.float32)
    proprio[:, :7] = offset_rad[:, None]
    done = np.arange(10) >= 4
    demo = HeldOutDemo("d", np.zeros((10, 4, 4, 3), np.uint8), proprio, done)
    labels = demo_labels(demo, joints=7)
    # not done -> negative, even frame 0 with the arm exactly where it ends (the hardest negative);
    # done but 0.1 / 0.04 rad from rest -> left out; done and within the tolerance -> goal
    assert SETTLE_TOLERANCE_RAD < 0.04
    assert labels.tolist() == [0, 0, 0, 0, -1, -1, 1, 1, 1, 1]


def test_calibration_demos_are_spread_over_every_training_file():
    # the validation split is listed file by file (d0 first): the first 20 names of a 3-file split were all d0/d1,
    # so d2's start scenes never reached the threshold; evenly spaced names cover each file
    names = [f"data/t_d{d}.hdf5:demo_{i}" for d in range(3) for i in range(40)]
    picked = spread(names, 12)
    assert len(picked) == 12 and len(set(picked)) == 12 and picked[0] == names[0] and picked[-1] == names[-1]
    assert [sum(n.startswith(f"data/t_d{d}") for n in picked) for d in range(3)] == [4, 4, 4]
    assert picked == sorted(picked, key=names.index)
    assert spread(names[:5], 12) == names[:5]


def test_calibration_on_demos_is_recorded(bundles):
    cal = read_manifest(bundles["full"][1]).raw["goal"]["calibration"]
    assert cal["positives"] > 0 and cal["negatives"] > cal["positives"]
    assert 0 <= cal["recall"] <= 1 and 0 <= cal["accuracy"] <= 1 and cal["demos"] == 2


# -- bad input: one sentence, exit 1, nothing half-written ---------------------------------------------------------

def _cli(*args):
    return subprocess.run([sys.executable, "-m", "hypergoal.export.cli", *map(str, args[:1]), "--out",
                           *map(str, args[1:])], capture_output=True, text=True)


def _assert_refused(proc, out, phrase):
    assert proc.returncode == 1, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and phrase in lines[0], proc.stderr
    assert not out.exists() or not any(p.name != "keep.txt" for p in out.iterdir())
    assert not list(out.parent.glob(f".{out.name}.partial*"))


def test_not_a_checkpoint(tmp_path):
    bad = tmp_path / "notes.pt"
    bad.write_text("hello")
    _assert_refused(_cli(bad, tmp_path / "b"), tmp_path / "b", "not a readable checkpoint")


def test_truncated_checkpoint(tmp_path):
    ckpt = make_checkpoint(tmp_path / "m.pt", "full")
    data = ckpt.read_bytes()
    ckpt.write_bytes(data[: len(data) // 2])
    _assert_refused(_cli(ckpt, tmp_path / "b"), tmp_path / "b", "not a readable checkpoint")


def test_unknown_variant(tmp_path):
    ckpt = make_checkpoint(tmp_path / "m.pt", "full")
    payload = torch.load(ckpt, weights_only=True)
    payload["config"]["model"]["variant"] = "transformer"
    torch.save(payload, ckpt)
    _assert_refused(_cli(ckpt, tmp_path / "b"), tmp_path / "b",
                    "model.variant must be one of 'full', 'goal', 'gcbc', 'hyperzero', got 'transformer'")


class _RunsCode:
    def __reduce__(self):
        return (print, ("this ran while loading",))


def test_a_checkpoint_whose_unpickling_would_run_code_is_refused(tmp_path):
    bad = tmp_path / "evil.pt"
    torch.save({"format": "hypergoal-checkpoint", "version": 1, "payload": _RunsCode()}, bad, pickle_module=pickle)
    proc = _cli(bad, tmp_path / "b")
    _assert_refused(proc, tmp_path / "b", "could run code")
    assert "this ran" not in proc.stdout


def test_non_empty_out_needs_force(tmp_path):
    ckpt = make_checkpoint(tmp_path / "m.pt", "goal")
    out = tmp_path / "b"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    _assert_refused(_cli(ckpt, out), out, "pass --force")
    assert (out / "keep.txt").read_text() == "mine"
    proc = _cli(ckpt, out, "--force", "--json", "--epsilon", "1e-6")
    assert proc.returncode == 0, proc.stderr
    summary = yaml.safe_load(proc.stdout.strip().splitlines()[-1])
    assert summary["variant"] == "goal" and not (out / "keep.txt").exists()
    read_manifest(out)


@pytest.mark.parametrize("blocks, rank, probe_rank", [(2, 4, 4), (3, 2, 3)])
def test_the_full_policy_graph_gives_the_actions_of_policy_act_for_moved_parameters(tmp_path, blocks, rank,
                                                                                    probe_rank):
    """The hypernetwork + target-MLP graph of the full variant against ``policy.act``: in torch and through
    onnxruntime at batch 1 and 3, with every parameter moved off its start (one step size negative, so the sign of
    the refinement steps is taken through the graph too)."""
    from hypergoal.export.graphs import build_graph
    from hypergoal.export.onnx_io import export_graph
    from tests.export_fixtures import tiny_config

    cfg = tiny_config("full", {"blocks": blocks, "rank": rank, "probe_rank": probe_rank})
    policy = build_policy(cfg, {"proprio_dim": 8, "action_dim": 8, "privileged_dim": 0, "image_size_px": 32})
    g = torch.Generator().manual_seed(blocks)
    with torch.no_grad():
        for name, p in policy.named_parameters():
            p.add_(0.2 * torch.randn(p.shape, generator=g))
        policy.hyper.steps.copy_(torch.linspace(-0.05, 0.08, blocks))
    policy.eval()
    graph = build_graph("policy", policy)
    z_dim, e_dim = cfg.model.latent_dim, cfg.model.proprio_embed_dim
    inputs = [torch.randn(3, z_dim, generator=g) for _ in range(3)] + [torch.randn(3, e_dim, generator=g)
                                                                       for _ in range(2)]
    with torch.no_grad():
        x = torch.cat([inputs[0], inputs[1], inputs[3], inputs[4]], -1)
        ref = policy.theta(inputs[1], inputs[2]).forward(x).numpy()
        torch.testing.assert_close(graph(*inputs), torch.from_numpy(ref), atol=1e-5, rtol=1e-5)
    path = tmp_path / "policy.onnx"
    export_graph(graph, "policy", tuple(t[:2] for t in inputs), path, metadata={})
    names = ("latent_prev", "latent_current", "latent_goal", "proprio_embed_prev", "proprio_embed")
    for batch in (1, 3):
        session = open_session(path, batch=batch)
        got = session.run(None, {n: t[:batch].numpy() for n, t in zip(names, inputs)})[0]
        np.testing.assert_allclose(got, ref[:batch], atol=1e-5)
    assert np.ptp(ref) > 0.1, "actions that do not vary would make the comparison vacuous"
