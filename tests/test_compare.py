"""Comparing two models' closed-loop success: Wilson intervals, McNemar's exact test, reports paired by seed."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from hypergoal.evaluation.compare import (Paired, ReportMismatch, SeedComparison, mcnemar_exact_p, pair_reports,
                                          permutation_p, rollout_outcomes, wilson_interval)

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


def test_permutation_p_counts_the_splits_at_least_as_far_apart():
    # 3 + 3 seeds: 20 splits; the observed one and its mirror are the two most extreme
    assert permutation_p([0.9, 0.8, 0.85], [0.5, 0.6, 0.55]) == pytest.approx(2 / 20)
    assert permutation_p([0.7, 0.7], [0.7, 0.7, 0.7]) == 1.0
    # 2 + 3: 10 splits; {0.9, 0.1} against {0.5, 0.5, 0.5} has gap 0 -> every split is as far apart
    assert permutation_p([0.9, 0.1], [0.5, 0.5, 0.5]) == 1.0
    # the two lowest of five on one side: only that split has the largest gap (the mirror is another size)
    assert permutation_p([0.1, 0.2], [0.8, 0.9, 1.0]) == pytest.approx(1 / 10)


def _outcomes(*rates, n=20, difficulty="d0"):
    """training seed -> rollouts, seed s solving the first round(rate * n) of n rollout seeds"""
    return {s: {(difficulty, 10000 + i): i < round(r * n) for i in range(n)} for s, r in enumerate(rates)}


def test_a_lead_is_established_only_when_rollouts_and_seeds_agree():
    ahead = SeedComparison(_outcomes(0.95, 1.0, 0.9), _outcomes(0.5, 0.6, 0.55))
    assert ahead.rates_a == {0: 0.95, 1: 1.0, 2: 0.9} and ahead.pooled_a == (57, 60) and ahead.pooled_b == (33, 60)
    assert ahead.per_seed[0] == Paired(both=10, only_a=9, only_b=0, neither=1)
    assert ahead.pooled_paired.only_a == 24 and ahead.pooled_paired.only_b == 0 and ahead.pooled_paired.n == 60
    assert ahead.seed_p == pytest.approx(0.1) and ahead.verdict == "A ahead"
    assert SeedComparison(ahead.outcomes_b, ahead.outcomes_a).verdict == "B ahead"
    # one bad seed of the better family: the rollouts still say A, the seeds overlap -> not established
    overlap = SeedComparison(_outcomes(0.95, 1.0, 0.5), _outcomes(0.5, 0.6, 0.55))
    assert overlap.pooled_paired.p_value < 0.05 and overlap.verdict == "not established"
    # one seed a side is never enough, however lopsided
    assert SeedComparison(_outcomes(1.0), _outcomes(0.0)).verdict == "not established"
    # seeds apart but the rollouts too few to say so
    close = SeedComparison(_outcomes(0.6, 0.65, n=20), _outcomes(0.5, 0.55, n=20))
    assert close.pooled_paired.p_value >= 0.05 and close.verdict == "not established"


def test_seeds_evaluated_on_other_rollouts_are_refused():
    with pytest.raises(ReportMismatch, match="different rollouts"):
        SeedComparison(_outcomes(0.5, 0.5), _outcomes(0.5, n=19))
    with pytest.raises(ReportMismatch, match="in two reports"):
        rollout_outcomes([_report([True]), _report([False])])
    with pytest.raises(ReportMismatch, match="several tasks"):
        rollout_outcomes([_report([True]), _report([True], task="stack", difficulty="d1")])


def test_seed_table_prints_each_difficulty_and_the_pooled_row(tmp_path):
    # family "full": seeds 0 and 1 (sweep_full_d0.json, sweep_fulls1_d0.json); "gcbc": seeds 0, 1, 2
    rates = {"full": (1.0, 0.9), "gcbc": (0.4, 0.5, 0.3)}
    for d in ("d0", "d1"):
        for family, seeds in rates.items():
            for s, rate in enumerate(seeds):
                name = f"sweep_{family}{f's{s}' if s else ''}_{d}.json"
                outcomes = [i < round(rate * 10) for i in range(10)]
                (tmp_path / name).write_text(json.dumps(_report(outcomes, difficulty=d, training_seed=s)))
    (tmp_path / "sweep_fullsharp_d0.json").write_text(json.dumps(_report([False] * 10)))  # another family
    run = subprocess.run([sys.executable, str(REPO / "bench/seed_table.py"), "--pair", "sweep", "full", "gcbc",
                          "--root", str(tmp_path), "--difficulty", "d0", "d1"], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    rows = {cells[3]: cells for cells in (line.split(" | ") for line in run.stdout.splitlines()[2:])}
    d0 = rows["d0"]
    assert d0[4:6] == ["s0 1.00, s1 0.90", "s0 0.40, s1 0.50, s2 0.30"]
    assert d0[6].startswith("0.95 (") and d0[7].startswith("0.40 (")
    # seed 0: 6 only A of 10 -> 2/64; seed 1: 4 only A -> 2/16; pooled 10 : 0 -> 2/1024
    assert d0[8] == "s0 0.031, s1 0.12" and d0[9] == "0.002" and d0[10] == "0.1"
    assert d0[11] == "full ahead |"
    assert rows["pooled"][6].startswith("0.95") and rows["pooled"][9] == "1.9e-06"  # 20 : 0 -> 2/2^20
    (tmp_path / "sweep_fulls1_d1.json").write_text(json.dumps(_report([True] * 10, difficulty="d1", training_seed=2)))
    wrong = subprocess.run([sys.executable, str(REPO / "bench/seed_table.py"), "--pair", "sweep", "full", "gcbc",
                            "--root", str(tmp_path), "--difficulty", "d1"], capture_output=True, text=True)
    assert wrong.returncode == 1 and "records training seed 2 but its name says 1" in wrong.stderr
    (tmp_path / "sweep_gcbcs2_d0.json").write_text(json.dumps(_report([True] * 10, training_seed=2, perturb="camera")))
    unlike = subprocess.run([sys.executable, str(REPO / "bench/seed_table.py"), "--pair", "sweep", "full", "gcbc",
                             "--root", str(tmp_path), "--difficulty", "d0"], capture_output=True, text=True)
    assert unlike.returncode == 1 and "different --perturb (camera, none)" in unlike.stderr
    missing = subprocess.run([sys.executable, str(REPO / "bench/seed_table.py"), "--pair", "sweep", "full", "goal",
                              "--root", str(tmp_path), "--difficulty", "d0"], capture_output=True, text=True)
    assert missing.returncode == 1 and "no report of goal on sweep d0" in missing.stderr
