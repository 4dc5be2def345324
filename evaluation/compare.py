"""How far apart two models really are: success rates of hypergoal-eval reports with their uncertainty.

Two reports of the same task and difficulty run on the same seeds (hypergoal-eval --seed S) face the same scenes,
so they are compared rollout by rollout (paired): the rollouts only one of them solved decide the difference, and
McNemar's exact test says how likely a split at least that lopsided is if both models were equally good.
A single rate gets Wilson's 95 % interval (at 50 rollouts and a rate of 0.7: 0.56-0.81).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

from hypergoal.errors import HypergoalError

Z_95 = 1.959964  # two-sided 95 % quantile of the standard normal


class ReportMismatch(HypergoalError):
    """Two reports that cannot be paired: other task, difficulty, seeds or perturbation (of the camera or the goal
    image)."""


def wilson_interval(successes: int, n: int, z: float = Z_95) -> tuple[float, float]:
    """Wilson score interval (low, high) of a success rate ``successes / n``; (0, 1) when ``n`` is 0."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def mcnemar_exact_p(only_a: int, only_b: int) -> float:
    """Two-sided exact McNemar p-value: the chance, if both models were equally good, of a split of the discordant
    rollouts (solved by one model only) at least as lopsided as ``only_a`` : ``only_b`` (binomial, p = 1/2)."""
    n = only_a + only_b
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, k) for k in range(min(only_a, only_b) + 1)) / 2 ** n
    return min(1.0, 2 * tail)


@dataclass(frozen=True)
class Paired:
    """Two models on the same seeds: rollouts both solved, only A, only B, neither; each one's count and rate."""
    both: int
    only_a: int
    only_b: int
    neither: int

    @property
    def n(self) -> int:
        return self.both + self.only_a + self.only_b + self.neither

    @property
    def solved_a(self) -> int:
        return self.both + self.only_a

    @property
    def solved_b(self) -> int:
        return self.both + self.only_b

    @property
    def rate_a(self) -> float:
        return self.solved_a / self.n

    @property
    def rate_b(self) -> float:
        return self.solved_b / self.n

    @property
    def p_value(self) -> float:
        return mcnemar_exact_p(self.only_a, self.only_b)

    def __add__(self, other: Paired) -> Paired:
        return Paired(self.both + other.both, self.only_a + other.only_a, self.only_b + other.only_b,
                      self.neither + other.neither)


def pair_reports(a: dict, b: dict) -> Paired:
    """Pair two hypergoal-eval reports (their ``rollouts``) seed by seed on the env success signal.

    Raises ReportMismatch unless both ran the same task and difficulty on the same seeds, unperturbed or alike."""
    for key in ("task", "difficulty"):
        if a[key] != b[key]:
            raise ReportMismatch(f"the reports are of a different {key} ({a[key]} and {b[key]}); compare reports "
                                 f"of one {key}.")
    for option in ("perturb", "perturb_goal"):  # absent in a report: none
        if a.get(option, "none") != b.get(option, "none"):
            flag = "--" + option.replace("_", "-")
            raise ReportMismatch(f"the reports ran with different {flag} ({a.get(option, 'none')} and "
                                 f"{b.get(option, 'none')}); compare reports run alike.")
    ok_a = {r["seed"]: bool(r["env_success"]) for r in a["rollouts"]}
    ok_b = {r["seed"]: bool(r["env_success"]) for r in b["rollouts"]}
    if ok_a.keys() != ok_b.keys():
        raise ReportMismatch(f"the reports ran on different seeds ({min(ok_a)}.. and {min(ok_b)}.., {len(ok_a)} and "
                             f"{len(ok_b)} rollouts); rerun one with the other's --seed and --episodes.")
    count = lambda x, y: sum(ok_a[s] == x and ok_b[s] == y for s in ok_a)  # noqa: E731
    return Paired(both=count(True, True), only_a=count(True, False), only_b=count(False, True),
                  neither=count(False, False))


# ----- over training seeds -------------------------------------------------------------------------------------------
#
# One training seed per model says little: a second seed of the same recipe moved sweep's closed-loop success by up
# to 0.28. A model family (one recipe and variant) is trained with several seeds and every seed evaluated on the same
# rollout seeds. The rollout-level test (McNemar on A's seed s against B's seed s, and pooled over seeds) treats the
# rollouts as the only noise; the seed-level test treats each seed's rate as one draw of the recipe. A lead counts
# as established only when both agree.

#: a pooled McNemar p-value below this, with every seed of the leader above every seed of the other, establishes a lead
ESTABLISHED_P = 0.05


def rollout_outcomes(reports: list[dict]) -> dict[tuple[str, int], bool]:
    """(difficulty, rollout seed) -> env success over ``reports`` (one model's reports, e.g. one per difficulty).

    Raises ReportMismatch when the reports are of several tasks or the same cell comes twice."""
    out: dict[tuple[str, int], bool] = {}
    tasks = {r["task"] for r in reports}
    if len(tasks) > 1:
        raise ReportMismatch(f"the reports of one model are of several tasks ({', '.join(sorted(tasks))}); give "
                             f"one task's reports.")
    for r in reports:
        for rollout in r["rollouts"]:
            key = (r["difficulty"], rollout["seed"])
            if key in out:
                raise ReportMismatch(f"rollout seed {key[1]} at {key[0]} is in two reports of one model; keep one "
                                     f"report per difficulty.")
            out[key] = bool(rollout["env_success"])
    return out


def permutation_p(rates_a: list[float], rates_b: list[float]) -> float:
    """Two-sided exact permutation p-value of the difference of the mean per-seed rates: the share of the ways of
    splitting all the rates into groups of ``len(rates_a)`` and ``len(rates_b)`` whose mean difference is at least
    as large (in size) as the observed one. With three seeds a side the smallest value is 2/20 = 0.1."""
    pooled = list(rates_a) + list(rates_b)
    n_a, total = len(rates_a), sum(pooled)
    if n_a == 0 or len(rates_b) == 0:
        return 1.0

    def gap(sum_a: float) -> float:
        return abs(sum_a / n_a - (total - sum_a) / len(rates_b))

    observed = gap(sum(rates_a))
    splits = list(itertools.combinations(pooled, n_a))
    return sum(gap(sum(group)) >= observed - 1e-12 for group in splits) / len(splits)


@dataclass(frozen=True)
class SeedComparison:
    """Two model families over training seeds, on the same rollout seeds.

    ``outcomes_a`` / ``outcomes_b``: training seed -> (difficulty, rollout seed) -> success (:func:`rollout_outcomes`);
    every seed of both must hold the same rollouts."""

    outcomes_a: dict[int, dict[tuple[str, int], bool]]
    outcomes_b: dict[int, dict[tuple[str, int], bool]]

    def __post_init__(self):
        keys = {frozenset(o) for o in (*self.outcomes_a.values(), *self.outcomes_b.values())}
        if len(keys) > 1:
            raise ReportMismatch("the training seeds were evaluated on different rollouts; evaluate every seed on "
                                 "the same difficulties, --seed and --episodes.")

    @staticmethod
    def _rates(outcomes: dict[int, dict]) -> dict[int, float]:
        return {s: sum(o.values()) / len(o) for s, o in sorted(outcomes.items())}

    @property
    def rates_a(self) -> dict[int, float]:
        """training seed -> A's success rate over its rollouts"""
        return self._rates(self.outcomes_a)

    @property
    def rates_b(self) -> dict[int, float]:
        return self._rates(self.outcomes_b)

    def _pooled(self, outcomes: dict[int, dict]) -> tuple[int, int]:
        return sum(sum(o.values()) for o in outcomes.values()), sum(len(o) for o in outcomes.values())

    @property
    def pooled_a(self) -> tuple[int, int]:
        """A's successes and rollouts over all its seeds"""
        return self._pooled(self.outcomes_a)

    @property
    def pooled_b(self) -> tuple[int, int]:
        return self._pooled(self.outcomes_b)

    @property
    def per_seed(self) -> dict[int, Paired]:
        """training seed -> A's seed s against B's seed s rollout by rollout (the seeds both have)"""
        out = {}
        for s in sorted(self.outcomes_a.keys() & self.outcomes_b.keys()):
            a, b = self.outcomes_a[s], self.outcomes_b[s]
            count = lambda x, y: sum(a[k] == x and b[k] == y for k in a)  # noqa: E731
            out[s] = Paired(count(True, True), count(True, False), count(False, True), count(False, False))
        return out

    @property
    def pooled_paired(self) -> Paired | None:
        """the per-seed pairs summed (McNemar over every seed's rollouts); None when no seed is common"""
        pairs = list(self.per_seed.values())
        return sum(pairs[1:], pairs[0]) if pairs else None

    @property
    def seed_p(self) -> float:
        """seed-level: :func:`permutation_p` of the per-seed rates"""
        return permutation_p(list(self.rates_a.values()), list(self.rates_b.values()))

    @property
    def verdict(self) -> str:
        """"A ahead" / "B ahead" when the pooled McNemar p is below ESTABLISHED_P and every seed of the leader is
        above every seed of the other (two seeds a side at least); else "not established"."""
        ra, rb = list(self.rates_a.values()), list(self.rates_b.values())
        pooled = self.pooled_paired
        if len(ra) < 2 or len(rb) < 2 or pooled is None or pooled.p_value >= ESTABLISHED_P:
            return "not established"
        if min(ra) > max(rb):
            return "A ahead"
        if min(rb) > max(ra):
            return "B ahead"
        return "not established"
