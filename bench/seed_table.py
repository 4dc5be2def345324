"""Two model families compared over their training seeds (evaluation/compare.py, SeedComparison): the seed-level table.

    python bench/seed_table.py --pair sweep fullsharp gcbcsharp [--pair TASK A B ...] [--root docs/results] \\
        [--difficulty d0 d1 d2]

A family is one recipe and variant trained with several seeds. Its seed-0 report of a difficulty is
<root>/<task>_<family>_<d>.json, seed k's <root>/<task>_<family>s<k>_<d>.json (the names bench/results_table.py
uses; a report that records its training_seed must agree with its name). Every seed must be evaluated on the same
rollout seeds. Prints one markdown row per pair and difficulty and one pooled over the difficulties: each seed's
success rate, the rate pooled over seeds with its Wilson 95 % interval (which counts rollouts only, not the spread
between seeds), McNemar's exact p of A's seed s against B's seed s, the same pooled over the seeds, the seed-level
permutation p of the per-seed rates, and the verdict: a lead is established when the pooled McNemar p is below
0.05 and every seed of the leader is above every seed of the other.
Exit codes: 0 printed; 1 a report missing or unpairable (one sentence on stderr); 2 usage.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

from hypergoal.evaluation.compare import (ReportMismatch, SeedComparison, rollout_outcomes, wilson_interval)

COLUMNS = ("task", "A", "B", "difficulty", "A per seed", "B per seed", "A pooled (95 % CI)", "B pooled (95 % CI)",
           "p per seed (McNemar)", "p pooled (McNemar)", "p seed-level (permutation)", "verdict")


def family_reports(root: Path, task: str, family: str, difficulty: str) -> dict[int, dict]:
    """training seed -> the family's report of ``difficulty`` under ``root``."""
    pattern = re.compile(rf"{re.escape(task)}_{re.escape(family)}(?:s(\d+))?_{re.escape(difficulty)}\.json")
    out: dict[int, dict] = {}
    for path in sorted(root.glob(f"{task}_{family}*_{difficulty}.json")):
        match = pattern.fullmatch(path.name)
        if match is None:
            continue
        seed = int(match.group(1) or 0)
        report = json.loads(path.read_text())
        recorded = report.get("training_seed")
        if recorded is not None and recorded != seed:
            raise ReportMismatch(f"{path} records training seed {recorded} but its name says {seed}; rename it "
                                 f"{task}_{family}s{recorded}_{difficulty}.json.")
        out[seed] = report
    return out


def _rates(rates: dict[int, float]) -> str:
    return ", ".join(f"s{s} {r:.2f}" for s, r in rates.items())


def _pooled(successes_n: tuple[int, int]) -> str:
    s, n = successes_n
    low, high = wilson_interval(s, n)
    return f"{s / n:.2f} ({low:.2f}-{high:.2f})"


def row(task: str, a: str, b: str, label: str, cmp: SeedComparison) -> str:
    per_seed = ", ".join(f"s{s} {q.p_value:.2g}" for s, q in cmp.per_seed.items()) or "–"
    pooled = cmp.pooled_paired
    verdict = {"A ahead": f"{a} ahead", "B ahead": f"{b} ahead"}.get(cmp.verdict, cmp.verdict)
    cells = (task, a, b, label, _rates(cmp.rates_a), _rates(cmp.rates_b), _pooled(cmp.pooled_a),
             _pooled(cmp.pooled_b), per_seed, "–" if pooled is None else f"{pooled.p_value:.2g}",
             f"{cmp.seed_p:.2g}", verdict)
    return "| " + " | ".join(cells) + " |"


def comparisons(root: Path, task: str, a: str, b: str, difficulties: list[str]) -> list[tuple[str, SeedComparison]]:
    """(difficulty or "pooled", comparison) for each difficulty and pooled over them."""
    per_d: dict[str, tuple[dict, dict]] = {}
    for d in difficulties:
        found = [family_reports(root, task, family, d) for family in (a, b)]
        for family, reports in zip((a, b), found):
            if not reports:
                raise ReportMismatch(f"no report of {family} on {task} {d} under {root} ({task}_{family}_{d}.json "
                                     f"or {task}_{family}s<seed>_{d}.json); evaluate it or leave {d} out.")
        every = [r for reports in found for r in reports.values()]
        for option in ("perturb", "perturb_goal"):  # absent in a report: none
            runs = sorted({r.get(option, "none") for r in every})
            if len(runs) > 1:
                raise ReportMismatch(f"the {task} {d} reports of {a} and {b} ran with different "
                                     f"--{option.replace('_', '-')} ({', '.join(runs)}); compare reports run alike.")
        per_d[d] = found
    rows = []
    for d, (ra, rb) in per_d.items():
        rows.append((d, SeedComparison({s: rollout_outcomes([r]) for s, r in ra.items()},
                                       {s: rollout_outcomes([r]) for s, r in rb.items()})))
    if len(difficulties) > 1:
        def pooled(side: int) -> dict[int, dict]:
            seeds = set.intersection(*(set(per_d[d][side]) for d in difficulties))
            return {s: rollout_outcomes([per_d[d][side][s] for d in difficulties]) for s in sorted(seeds)}
        rows.append(("pooled", SeedComparison(pooled(0), pooled(1))))
    return rows


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--pair", nargs=3, action="append", required=True, metavar=("TASK", "A", "B"))
    p.add_argument("--root", type=Path, default=Path("docs/results"))
    p.add_argument("--difficulty", nargs="+", default=["d0", "d1", "d2"])
    args = p.parse_args(argv)
    lines = ["| " + " | ".join(COLUMNS) + " |", "| --- " * len(COLUMNS) + "|"]
    try:
        for task, a, b in args.pair:
            lines += [row(task, a, b, label, cmp) for label, cmp in comparisons(args.root, task, a, b, args.difficulty)]
    except ReportMismatch as e:
        print(f"seed_table: {e}", file=sys.stderr)
        return 1
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
