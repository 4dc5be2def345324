"""How far apart two models really are: success rates of hypergoal-eval reports with their uncertainty.

Two reports of the same task and difficulty run on the same seeds (hypergoal-eval --seed S) face the same scenes,
so they are compared rollout by rollout (paired): the rollouts only one of them solved decide the difference, and
McNemar's exact test says how likely a split at least that lopsided is if both models were equally good.
A single rate gets Wilson's 95 % interval (at 50 rollouts and a rate of 0.7: 0.56-0.81).
"""

from __future__ import annotations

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
