"""hypergoal-eval and hypergoal-collect over worker processes and a Ray instance: the same results as one process.

Real processes throughout: the commands run as subprocesses, the workers are spawned, the Ray instance is started
here and the commands connect to it as they would to a cluster.
"""

import json
import os
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest

from hypergoal.export.bundle import export_bundle
from hypergoal.evaluation.evaluate import evaluate
from hypergoal.runtime.loop import GoalCheck
from hypergoal.runtime.policy import Policy
from tests.ctrl_c import ctrl_c_as_at_a_shell
from tests.export_fixtures import make_checkpoint

#: the report fields that are timings, so differ from run to run
TIMING_KEYS = {"seconds", "step_ms_median", "step_ms_p99"}
SEEDS = [10000, 10001, 10002]


@pytest.fixture(scope="module")
def bundle(tmp_path_factory):
    root = tmp_path_factory.mktemp("parallel")
    export_bundle(make_checkpoint(root / "m.pt", "goal"), root / "b", epsilon=1e-6, log=lambda *_: None)
    return root / "b"


def run(module, *args):
    return subprocess.run([sys.executable, "-m", module, *args], capture_output=True, text=True, timeout=300)


def eval_report(bundle, out, *extra):
    proc = run("hypergoal.evaluation.evaluate", "--bundle", str(bundle), "--task", "reach", "--difficulty", "d0",
               "--episodes", str(len(SEEDS)), "--seed", str(SEEDS[0]), "--max-steps", "8", "--out", str(out),
               "--no-progress", *extra)
    assert proc.returncode == 0, proc.stderr
    report = json.loads(out.read_text())
    assert [r["seed"] for r in report["rollouts"]] == SEEDS
    return {k: v for k, v in report.items() if k not in TIMING_KEYS}


def collect_file(out, *extra):
    proc = run("hypergoal.sim_bridge.collect", "--task", "reach", "--difficulty", "d0", "--episodes", "2",
               "--seed", "0", "--out", str(out), "--json", *extra)
    assert proc.returncode == 0, proc.stderr
    return out


def assert_same_hdf5(a, b):
    with h5py.File(a, "r") as fa, h5py.File(b, "r") as fb:
        names_a, names_b = [], []
        fa.visit(names_a.append)
        fb.visit(names_b.append)
        assert names_a == names_b and len(names_a) > 10
        for name in [""] + names_a:
            obj_a, obj_b = (fa[name], fb[name]) if name else (fa, fb)
            assert dict(obj_a.attrs) == dict(obj_b.attrs), name
            if isinstance(obj_a, h5py.Dataset):
                np.testing.assert_array_equal(obj_a[()], obj_b[()], err_msg=name)


def test_eval_report_is_the_same_whatever_the_workers(bundle, tmp_path):
    one = eval_report(bundle, tmp_path / "w1" / "report.json", "--workers", "1")
    two = eval_report(bundle, tmp_path / "w2" / "report.json", "--workers", "2")
    assert one == two


def test_rollouts_cross_process_boundaries_whole(bundle):
    """evaluate() itself: the per-tick arrays come back from the workers bit for bit, and the goal check the caller
    gives travels to the workers' own control loops."""
    policy = Policy.from_bundle(bundle)
    kw = dict(max_steps=6, progress=False, detection=False, trace_success=True)
    here = evaluate(policy, "reach", "d0", SEEDS[:2], **kw)
    spread = evaluate(policy, "reach", "d0", SEEDS[:2], workers=2, **kw)
    for a, b in zip(here, spread, strict=True):
        assert (a.seed, a.steps, a.env_success, a.final_tcp_from_goal_m) == (b.seed, b.steps, b.env_success,
                                                                              b.final_tcp_from_goal_m)
        np.testing.assert_array_equal(a.distances, b.distances)
        np.testing.assert_array_equal(a.success_trace, b.success_trace)
        assert b.step_ms.shape == (6,)
    hold_ticks = policy.manifest.doc.goal.hold_ticks + 1  # not the manifest's: the workers must get both values
    done = evaluate(policy, "reach", "d0", SEEDS[:2], max_steps=6, progress=False, workers=2,
                    goal=GoalCheck(1e9, hold_ticks))  # "done" as soon as the hold ticks have passed
    assert all(r.auto_success and r.steps == hold_ticks for r in done)


def test_ctrl_c_stops_the_workers_without_a_traceback(bundle, tmp_path):
    """Ctrl-C at a terminal reaches the whole process group, workers included, once the first rollouts are in."""
    out = tmp_path / "r" / "report.json"
    proc = subprocess.Popen([sys.executable, "-m", "hypergoal.evaluation.evaluate", "--bundle", str(bundle), "--task",
                             "reach", "--difficulty", "d0", "--episodes", "40", "--max-steps", "100", "--workers",
                             "2", "--out", str(out)], stderr=subprocess.PIPE, start_new_session=True,
                            preexec_fn=ctrl_c_as_at_a_shell)
    seen, deadline = b"", time.monotonic() + 120
    while b" 2/40 " not in seen and time.monotonic() < deadline and proc.poll() is None:
        seen += os.read(proc.stderr.fileno(), 4096)  # the progress bar
    for _ in range(3):  # an impatient user
        os.killpg(proc.pid, signal.SIGINT)
        time.sleep(0.05)
    err = (seen + proc.stderr.read()).decode()
    assert proc.wait(timeout=60) == 130, err
    assert "Traceback" not in err and err.strip().endswith("interrupted; no report was written.")
    assert not out.exists()


def test_ray_without_ray_installed_is_one_sentence(bundle, tmp_path):
    """Ray hidden from the process as if not installed: exit 1, the extra named, no traceback, nothing written."""
    sentence = 'error: --ray needs Ray, which is not installed; install it with pip install "hypergoal[cluster]".'
    for module, args in (("hypergoal.sim_bridge.collect", ["--out", str(tmp_path / "d.hdf5")]),
                         ("hypergoal.evaluation.evaluate", ["--bundle", str(bundle), "--out", str(tmp_path / "r.json")])):
        code = f"import sys; sys.modules['ray'] = None; from {module} import main; sys.exit(main(sys.argv[1:]))"
        proc = subprocess.run([sys.executable, "-c", code, "--task", "reach", "--difficulty", "d0", "--episodes", "1",
                               "--ray", "local", *args], capture_output=True, text=True, timeout=120)
        assert proc.returncode == 1, proc.stderr
        assert proc.stderr.strip().splitlines() == [sentence], module
        assert list(tmp_path.iterdir()) == []


@pytest.fixture(scope="module")
def ray_address():
    """A Ray instance on this machine for this module's tests; the commands connect to it by its address."""
    try:
        import ray
    except ImportError:
        pytest.skip('ray is not installed (pip install "hypergoal[cluster]")')
    sigterm = signal.getsignal(signal.SIGTERM)  # ray.init installs its own and leaves it there
    ray.init(num_cpus=2, include_dashboard=False)
    try:
        yield ray.get_runtime_context().gcs_address
    finally:
        ray.shutdown()
        signal.signal(signal.SIGTERM, sigterm)


def test_eval_on_ray_gives_the_local_report(bundle, ray_address, tmp_path):
    local = eval_report(bundle, tmp_path / "local" / "report.json", "--workers", "1")
    on_ray = eval_report(bundle, tmp_path / "ray" / "report.json", "--ray", ray_address)
    assert on_ray == local


def test_collect_on_ray_gives_the_local_file(ray_address, tmp_path):
    local = collect_file(tmp_path / "local.hdf5", "--workers", "1")
    on_ray = collect_file(tmp_path / "ray.hdf5", "--ray", ray_address)
    assert_same_hdf5(local, on_ray)
