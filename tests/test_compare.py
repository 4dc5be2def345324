"""Comparing two models' closed-loop success: Wilson intervals, McNemar's exact test, reports paired by seed."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from hypergoal.evaluation.compare import Paired, ReportMismatch, mcnemar_exact_p, pair_reports, wilson_interval

REPO = Path(__file__).resolve().parents[1]


def _report(outcomes, task="sweep", difficulty="d0", first_seed=10000, **extra):
    return {"task": task, "difficulty": difficulty, **extra,
            "rollouts": [{"seed": first_seed + i, "env_success": ok} for i, ok in enumerate(outcomes)]}


def test_wilson_interval_matches_the_closed_form():
    # 35 of 50: centre (0.7 + z^2/100) / (1 + z^2/50) = 0.6857, half-width 0.1232
    low, high = wilson_interval(35, 50)
    assert low == pytest.approx(0.5625, abs=5e-4) and high == pytest.approx(0.8090, abs=5e-4)
    # all solved: the upper end is 1, the lower n / (n + z^2)
    low, high = wilson_interval(50, 50)
    assert high == pytest.approx(1.0) and low == pytest.approx(50 / (50 + 1.959964 ** 2), abs=1e-6)
    assert wilson_interval(0, 0) == (0.0, 1.0)


def test_mcnemar_exact_p_is_the_two_sided_binomial_tail():
    assert mcnemar_exact_p(7, 0) == pytest.approx(2 / 2 ** 7)
    assert mcnemar_exact_p(0, 7) == mcnemar_exact_p(7, 0)
    # 3 : 14 of 17 discordant rollouts: 2 * (C(17,0) + C(17,1) + C(17,2) + C(17,3)) / 2^17
    assert mcnemar_exact_p(3, 14) == pytest.approx(2 * (1 + 17 + 136 + 680) / 2 ** 17)
    assert mcnemar_exact_p(5, 5) == 1.0 and mcnemar_exact_p(0, 0) == 1.0


def test_reports_are_paired_seed_by_seed():
    a = _report([True, True, False, False, True])
    b = _report([True, False, True, False, False])
    q = pair_reports(a, b)
    assert q == Paired(both=1, only_a=2, only_b=1, neither=1)
    assert (q.n, q.rate_a, q.rate_b) == (5, 0.6, 0.4)
    # the order of the rollouts does not matter, the seeds do
    b["rollouts"].reverse()
    assert pair_reports(a, b) == q
    assert (q + q).only_a == 4 and (q + q).n == 10


@pytest.mark.parametrize("other, said", [
    (_report([True] * 5, difficulty="d1"), "a different difficulty"),
    (_report([True] * 5, task="stack"), "a different task"),
    (_report([True] * 5, first_seed=20000), "different seeds"),
    (_report([True] * 4), "different seeds"),
    (_report([True] * 5, perturb="camera"), "different --perturb \\(none and camera\\)"),
])
def test_reports_that_cannot_be_paired_are_refused(other, said):
    with pytest.raises(ReportMismatch, match=said):
        pair_reports(_report([True] * 5), other)


def test_compare_models_prints_each_difficulty_and_the_pooled_row(tmp_path):
    for d, (a, b) in {"d0": ([True] * 10, [True] * 3 + [False] * 7), "d1": ([True] * 10, [True] * 10)}.items():
        (tmp_path / f"sweep_full_{d}.json").write_text(json.dumps(_report(a, difficulty=d)))
        (tmp_path / f"sweep_gcbc_{d}.json").write_text(json.dumps(_report(b, difficulty=d)))
    run = subprocess.run([sys.executable, str(REPO / "bench/compare_models.py"), "--pair", "sweep", "full", "gcbc",
                          "--root", str(tmp_path), "--difficulty", "d0", "d1"], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    rows = {line.split(" | ")[3]: line.split(" | ") for line in run.stdout.splitlines()[2:]}
    assert rows["d0"][4].startswith("1.00 (") and rows["d0"][5].startswith("0.30 (")
    assert rows["d0"][6:8] == ["7", "0"] and rows["d0"][8] == "0.016 |"
    assert rows["pooled"][4].startswith("1.00") and rows["pooled"][5].startswith("0.65") and rows["pooled"][6] == "7"
    missing = subprocess.run([sys.executable, str(REPO / "bench/compare_models.py"), "--pair", "sweep", "full", "goal",
                              "--root", str(tmp_path)], capture_output=True, text=True)
    assert missing.returncode == 1 and "no report" in missing.stderr and "sweep_goal_d0.json" in missing.stderr
