"""hypergoal-eval: closed-loop success of a bundle, through the same Policy and control loop as hypergoal-run.

    hypergoal-eval [--bundle DIR] --task T --difficulty D --episodes N --seed S
                   [--variant full|goal|hyperzero|gcbc] [--perturb SPEC] [--perturb-goal SPEC]
                   [--workers N] [--ray ADDRESS] [--rerun DIR] --out report.json

For each seed S, S+1, ...: the goal image is the scripted expert's final frame of that scene (what
`hypergoal-sim goal` writes), then the policy runs from the reset on the in-process simulated arm until its own
goal detection says done (latent distance < epsilon for the manifest's hold ticks) or the episode limit. Per
rollout: the simulator's success signal at that moment (env success), the runtime's verdict (auto success), steps,
and how far the TCP and the task's objects ended from the goal scene's (simulator state, metres).
Written next to report.json: report.md (a table), success.png (bars) and goal_distance.png (latent distance over
time of the first rollouts). `--workers N` spreads the rollouts over N processes, `--ray ADDRESS` over a Ray
cluster; the report is the same either way. `--rerun DIR` writes each rollout as a Rerun recording
(DIR/<task>_<difficulty>_seed<S>.rrd, docs/rerun.md). `--perturb SPEC` degrades the policy's camera (`camera` is
the `standard` level of config/eval/perturbations.yaml, `camera:strong` another level, `blur:strong` or
`brightness:0.3,noise:8` single degradations; hypergoal.perturbations), `--perturb-goal SPEC` the goal image, with
a draw of its own per rollout. The exit codes are listed by --help.
"""

from __future__ import annotations

import contextlib
import json
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

import cv2
import numpy as np

from hypergoal.cli_util import (EXIT_ERROR, EXIT_INTERRUPTED, EXIT_OK, EXIT_USAGE, make_parser, parse_args,
                                 positive_int, print_summary, run_cli)
from hypergoal.digests import DIGESTS_NAME, sha256_file
from hypergoal.errors import UsageError
from hypergoal.manifest import VARIANT_GRAPHS
from hypergoal.parallel import CLUSTER_EXTRA, import_ray, ordered_map
from hypergoal.perturbations import (NO_PERTURB, CameraPerturbation, Perturb, degrade, draw_photometric,
                                     parse_perturb)
from hypergoal.evaluation.compare import wilson_interval
from hypergoal.runtime.goal import check_variant, default_bundle
from hypergoal.runtime.loop import ControlLoop, GoalCheck, LoopConfig
from hypergoal.runtime.plot import plot_distance
from hypergoal.runtime.policy import Policy

PLOTTED_ROLLOUTS = 6
#: second seed components of a perturbed goal image's streams (the goal scene's camera pose; its photometric draw
#: and noise), so the goal's draw is independent of the live camera's (sim_arm.CAMERA_RNG_STREAM) for the same seed
GOAL_CAMERA_RNG_STREAM = 7927
GOAL_PHOTO_RNG_STREAM = 7933


#: the --perturb help of hypergoal-eval and hypergoal-grid
PERTURB_HELP = ("the policy's camera degraded: none; camera (the standard level of config/eval/perturbations.yaml: "
                "brightness, pixel noise, camera pose); camera:LEVEL (mild, standard, strong); or single "
                "degradations NAME:VALUE joined by commas, NAME one of brightness, contrast, white_balance, blur, "
                "jpeg, noise, pose and VALUE a level name (blur:strong) or a value (brightness:0.3, blur:0.5-1.5, "
                "jpeg:30-90, noise:8, pose:0.01/0.02)")


@dataclass(frozen=True)
class Rollout:
    seed: int
    env_success: bool
    auto_success: bool
    steps: int
    final_distance: float | None
    distances: np.ndarray
    step_ms: np.ndarray
    #: where the rollout ended against the goal scene (the expert's final state), from simulator state: the TCP's
    #: distance [m] and the largest distance of one of the task's keypoints (objects, handles) [m; None: none]
    final_tcp_from_goal_m: float | None = None
    final_keypoint_from_goal_m: float | None = None
    #: with ``evaluate(trace_success=True)``: the simulator's success signal after each tick's command, (steps,) bool
    success_trace: np.ndarray | None = None
    #: the kind of goal the scene drew for a task with a mixture of goals (tabletop: pick_place, ...), else None
    goal_kind: str | None = None


def perturbed_goal(goal_image: np.ndarray, perturbation: CameraPerturbation, seed: int) -> np.ndarray:
    """The goal image (H, W, 3) uint8 as a camera perturbed so photographs it in the rollout of ``seed``: its own
    photometric draw, noise and JPEG from the stream (``seed``, GOAL_PHOTO_RNG_STREAM); the pose jitter is the
    goal simulator's."""
    rng = np.random.default_rng([seed, GOAL_PHOTO_RNG_STREAM])
    return degrade(goal_image, perturbation, draw_photometric(perturbation, rng), rng)


def rerun_path(folder: Path | str, task: str, difficulty: str, seed: int) -> Path:
    """Where ``--rerun DIR`` writes the rollout of ``seed``."""
    return Path(folder) / f"{task}_{difficulty}_seed{seed}.rrd"


def scene_offsets_m(now: dict[str, np.ndarray], goal: dict[str, np.ndarray]) -> tuple[float, float | None]:
    """(TCP distance, largest keypoint distance) [m] between two ``SimArm.privileged()`` states: why a success
    went undetected (arm not home: the first is large; object placed elsewhere on its target: the second)."""
    tcp_m = float(np.linalg.norm(now["eef_pos"] - goal["eef_pos"]))
    keypoints = np.linalg.norm(now["object_pos"] - goal["object_pos"], axis=1)
    return tcp_m, float(keypoints.max()) if keypoints.size else None


def goal_stop_tick(distances: np.ndarray, epsilon: float, hold_ticks: int) -> int | None:
    """The tick at which the control loop's goal detection stops a run with this latent-distance trace (steps,):
    the first tick ending ``hold_ticks`` consecutive ticks below ``epsilon``; None if it never does."""
    run = 0
    for tick, below in enumerate(np.asarray(distances) < epsilon):
        run = run + 1 if below else 0
        if run >= hold_ticks:
            return tick
    return None


def evaluate(policy: Policy, task: str, difficulty: str, seeds: list[int], *, max_steps: int | None = None,
             camera_perturbation: CameraPerturbation | None = None,
             goal_perturbation: CameraPerturbation | None = None, progress: bool = True, detection: bool = True,
             trace_success: bool = False, goal: GoalCheck | None = None, workers: int | None = None,
             ray_address: str | None = None, rerun_dir: Path | str | None = None) -> list[Rollout]:
    """One rollout per seed on the in-process simulator (lockstep: as fast as the sim steps); with
    ``camera_perturbation`` the policy's camera is degraded, with ``goal_perturbation`` the goal image (its camera
    pose and photometric draw from streams of their own, seeded by the rollout's seed).
    ``detection=False`` runs every rollout to the episode limit; ``trace_success`` records the simulator's
    success signal after every tick (``Rollout.success_trace``). ``goal``: when the loop calls the goal reached
    (None: the bundle manifest's check; a threshold sweep passes its own).

    ``workers`` > 1 spreads the seeds over that many processes, ``ray_address`` over Ray tasks (``workers`` in
    flight; None: one per CPU of the cluster); each opens the policy's bundle again (one onnxruntime thread) and
    applies the same ``goal`` check. A rollout depends only on its seed, so the
    rollouts, returned in seed order, are the same either way (their ``step_ms`` timings aside). ``rerun_dir``:
    each rollout is also written there as a Rerun recording (:func:`rerun_path`) by the process that runs it."""
    if ray_address is not None:
        import_ray()  # a missing install is told before any work starts
    options = (task, difficulty, max_steps, camera_perturbation, goal_perturbation, detection, trace_success, goal,
               None if rerun_dir is None else str(rerun_dir))
    if (workers or 1) == 1 and ray_address is None:
        stream = _in_process(policy, seeds, options)
    else:
        setup = (str(policy.manifest.folder), options)
        stream = ordered_map(_worker_rollout, seeds, initializer=_init_worker, initargs=setup, workers=workers,
                             ray_address=ray_address)
    rollouts = []
    with stream as results:  # the bar starts once the workers or the Ray cluster are there
        bar = _progress(len(seeds), f"{task} {difficulty}", progress)
        try:
            for rollout in results:
                rollouts.append(rollout)
                bar.update(1)
                bar.set_postfix(success=sum(r.env_success for r in rollouts))
        finally:
            bar.close()
    return rollouts


class _Rollouts:
    """What one process needs to run rollouts: the policy, a simulator for the goal scenes (its camera perturbed
    only by ``goal_perturbation``) and one for the policy's camera, and the loop config. ``options`` are
    ``evaluate``'s (task, difficulty, max_steps, camera_perturbation, goal_perturbation, detection, trace_success,
    goal, rerun_dir)."""

    def __init__(self, policy: Policy, options: tuple):
        from hypergoal.sim_bridge.sim_arm import SimArm
        from hypergoal.sim_bridge.sim_driver import InProcessSimArm

        class TracedSimArm(InProcessSimArm):
            """Records the simulator's success signal after each command."""

            def __init__(self, *args, **kwargs):
                super().__init__(*args, **kwargs)
                self.success_trace: list[bool] = []

            def send(self, joint_targets_rad, gripper):
                sent = super().send(joint_targets_rad, gripper)
                self.success_trace.append(bool(self.sim.success()))
                return sent

        (self.task, self.difficulty, max_steps, camera_perturbation, self.goal_perturbation, detection,
         self.trace_success, goal, self.rerun_dir) = options
        self.policy = policy
        self._arm_class = TracedSimArm if self.trace_success else InProcessSimArm
        # the goal scene's camera pose is jittered by the simulator; its frame degradations only on the goal image
        goal_pose = self.goal_perturbation.pose_only() if self.goal_perturbation else None
        self.goal_sim = SimArm(camera_perturbation=goal_pose, camera_rng_stream=GOAL_CAMERA_RNG_STREAM)
        self.sim = SimArm(camera_perturbation=camera_perturbation)
        cfg = LoopConfig.load(policy, max_steps=max_steps or self.sim.cfg.max_episode_steps, goal=goal)
        self.cfg = cfg if detection else replace(cfg, epsilon=None)

    def rollout(self, seed: int) -> Rollout:
        from hypergoal.sim_bridge.episode import run_expert_episode

        goal = run_expert_episode(self.goal_sim, self.task, self.difficulty, seed).images[-1]  # like goal.png
        goal_state = self.goal_sim.privileged()
        if self.goal_perturbation is not None:
            goal = perturbed_goal(goal, self.goal_perturbation, seed)
        self.policy.set_goal(goal)
        arm = self._arm_class(self.task, self.difficulty, seed, realtime=False, sim=self.sim)
        started_ns, sinks = time.monotonic_ns(), []
        if self.rerun_dir is not None:
            from hypergoal.runtime.rerun_log import RerunLog

            # one slot per tick: the simulator runs as fast as it steps, and a rollout's recording stays whole
            sinks.append(RerunLog(rerun_path(self.rerun_dir, self.task, self.difficulty, seed),
                                  self.policy.image_shape, list(arm.robot.joint_names), self.cfg.epsilon,
                                  started_ns=started_ns, goal_image=goal, slots=self.cfg.max_steps,
                                  recording_name=f"hypergoal-eval {self.task} {self.difficulty} seed {seed}",
                                  config={"bundle": str(self.policy.manifest.folder), "variant": self.policy.variant,
                                          "task": self.task, "difficulty": self.difficulty, "seed": seed}))
        result = None
        try:
            with arm:
                result = ControlLoop(arm, self.policy, self.cfg, sinks=sinks, started_ns=started_ns).run()
                offsets = scene_offsets_m(self.sim.privileged(), goal_state)
        finally:
            for sink in sinks:
                sink.close(None if result is None else result.summary())
        return Rollout(seed, bool(result.env_success), result.auto_success, result.steps, result.final_distance,
                       result.distances, result.compute_ms, *offsets,
                       np.array(arm.success_trace, bool) if self.trace_success else None,
                       (self.goal_sim.scene.goal or {}).get("kind"))

    def close(self) -> None:
        self.goal_sim.close()
        self.sim.close()


@contextlib.contextmanager
def _in_process(policy: Policy, seeds: list[int], options: tuple):
    rollouts = _Rollouts(policy, options)
    try:
        yield (rollouts.rollout(seed) for seed in seeds)
    finally:
        rollouts.close()


_worker: _Rollouts | None = None  # a worker process's own policy and simulators, made by _init_worker


def _init_worker(bundle: str, options: tuple) -> None:
    global _worker
    if _worker is not None:  # a Ray worker process reused for another evaluation
        _worker.close()
        _worker = None
    _worker = _Rollouts(Policy.from_bundle(bundle, threads=1), options)


def _worker_rollout(seed: int) -> Rollout:
    return _worker.rollout(seed)


def _progress(total: int, desc: str, enabled: bool):
    try:
        from tqdm import tqdm
    except ImportError:  # the robot-side install has no tqdm; a silent stand-in
        enabled = False
    if enabled:
        return tqdm(total=total, desc=desc, unit="rollout")

    class _Silent:
        def update(self, _n): ...
        def set_postfix(self, **_kw): ...
        def close(self): ...

    return _Silent()


def detection_rates(env_success, auto_success) -> dict:
    """Success and auto-success rates, and detection accuracy, recall (successes detected) and precision
    (detections the simulator confirms; None without any), from per-rollout bools (N,)."""
    env, auto = np.asarray(env_success, bool), np.asarray(auto_success, bool)
    return {"success_rate": float(env.mean()), "auto_success_rate": float(auto.mean()),
            "detection_accuracy": float((env == auto).mean()),
            "detection_recall": float(auto[env].mean()) if env.any() else None,
            "detection_precision": float(env[auto].mean()) if auto.any() else None}


def summarise(rollouts: list[Rollout]) -> dict:
    """Aggregate rates, the success rate's Wilson 95 % interval; detection accuracy/recall compare the runtime's
    verdict with the simulator's. For a task with a mixture of goals, ``per_goal_kind`` holds the same rates per
    goal kind (:func:`per_goal_kind`)."""
    steps_ms = np.concatenate([r.step_ms for r in rollouts]) if rollouts else np.zeros(0)
    summary = {"episodes": len(rollouts),
               **detection_rates([r.env_success for r in rollouts], [r.auto_success for r in rollouts]),
               "success_ci95": list(wilson_interval(sum(r.env_success for r in rollouts), len(rollouts))),
               "steps_median": float(np.median([r.steps for r in rollouts])),
               "step_ms_median": float(np.median(steps_ms)) if steps_ms.size else None,
               "step_ms_p99": float(np.percentile(steps_ms, 99)) if steps_ms.size else None}
    kinds = per_goal_kind(rollouts)
    return summary if kinds is None else {**summary, "per_goal_kind": kinds}


def per_goal_kind(rollouts: list[Rollout]) -> dict[str, dict] | None:
    """Goal kind (sorted) -> episodes, the rates of :func:`detection_rates` and the success rate's Wilson 95 %
    interval over that kind's rollouts; None when no rollout has a goal kind (a task without a mixture)."""
    kinds = sorted({r.goal_kind for r in rollouts if r.goal_kind is not None})
    if not kinds:
        return None
    out = {}
    for kind in kinds:
        of_kind = [r for r in rollouts if r.goal_kind == kind]
        out[kind] = {"episodes": len(of_kind),
                     **detection_rates([r.env_success for r in of_kind], [r.auto_success for r in of_kind]),
                     "success_ci95": list(wilson_interval(sum(r.env_success for r in of_kind), len(of_kind)))}
    return out


def _write_bars(summary: dict, path: Path, title: str) -> None:
    names = ("success_rate", "auto_success_rate", "detection_accuracy", "detection_recall")
    img = np.full((300, 520, 3), 255, np.uint8)
    font = cv2.FONT_HERSHEY_SIMPLEX
    cv2.putText(img, title, (12, 22), font, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
    base, top = 250, 40
    cv2.line(img, (20, base), (500, base), (0, 0, 0), 1)
    for k, name in enumerate(names):
        value = summary[name] or 0.0
        x = 40 + k * 120
        cv2.rectangle(img, (x, int(base - (base - top) * value)), (x + 70, base), (200, 120, 40), -1)
        cv2.putText(img, f"{value:.2f}", (x + 12, int(base - (base - top) * value) - 6), font, 0.45, (0, 0, 0), 1,
                    cv2.LINE_AA)
        cv2.putText(img, name.replace("_rate", "").replace("detection_", "det. ").replace("_", " "),
                    (x - 4, base + 20), font, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
    cv2.imwrite(str(path), img)


@dataclass(frozen=True)
class EvalRun:
    """One evaluated cell (bundle x task x difficulty x seeds): the report's header and summary, the rollouts, and
    what the plots need from the policy."""

    header: dict
    summary: dict
    rollouts: list[Rollout]
    epsilon: float | None
    control_hz: float


def run_eval(bundle: Path | str, task: str, difficulty: str, first_seed: int, episodes: int, *,
             variant: str | None = None, max_steps: int | None = None,
             perturb: Perturb = NO_PERTURB, perturb_goal: Perturb = NO_PERTURB, threads: int = 1,
             progress: bool = True, goal: GoalCheck | None = None, workers: int | None = None,
             ray_address: str | None = None, rerun_dir: Path | str | None = None) -> EvalRun:
    """What one ``hypergoal-eval`` run computes (``hypergoal-grid`` runs it per cell): open and verify ``bundle``,
    check it holds ``variant`` (if given), run seeds ``first_seed`` .. ``first_seed + episodes - 1`` with the
    policy's camera perturbed by ``perturb`` and the goal image by ``perturb_goal`` (``parse_perturb``; ``goal``
    None: the manifest's goal check) and summarise. The header records both, each with its level and values."""
    policy = Policy.from_bundle(bundle, threads=threads)
    check_variant(variant, policy.variant, bundle)
    fingerprint = sha256_file(Path(bundle) / DIGESTS_NAME)  # which bundle: the sha256 of its SHA256SUMS
    goal = goal if goal is not None else GoalCheck.of(policy.manifest)
    start = time.monotonic()
    rollouts = evaluate(policy, task, difficulty, list(range(first_seed, first_seed + episodes)),
                        max_steps=max_steps, camera_perturbation=perturb.camera,
                        goal_perturbation=perturb_goal.camera, progress=progress,
                        goal=goal, workers=workers, ray_address=ray_address, rerun_dir=rerun_dir)
    header = {"bundle": str(bundle), "bundle_sha256": fingerprint, "variant": policy.variant,
              "training_seed": policy.manifest.doc.checkpoint.seed, "task": task, "difficulty": difficulty,
              "first_seed": first_seed, "perturb": perturb.name, "perturb_goal": perturb_goal.name,
              "epsilon": goal.epsilon, "seconds": round(time.monotonic() - start, 1),
              **perturb.header(), **perturb_goal.header("goal_")}
    return EvalRun(header, summarise(rollouts), rollouts, goal.epsilon, policy.manifest.control_hz)


def write_report(out: Path, run: EvalRun, *, extras: bool = True) -> None:
    """``out`` (the JSON report, written whole or not at all); with ``extras`` also report.md, success.png and
    goal_distance.png next to it."""
    header, summary, rollouts = run.header, run.summary, run.rollouts
    out.parent.mkdir(parents=True, exist_ok=True)
    per = [{"seed": r.seed, "env_success": r.env_success, "auto_success": r.auto_success, "steps": r.steps,
            "final_distance": r.final_distance, "final_tcp_from_goal_m": r.final_tcp_from_goal_m,
            "final_keypoint_from_goal_m": r.final_keypoint_from_goal_m,
            **({} if r.goal_kind is None else {"goal_kind": r.goal_kind})} for r in rollouts]
    report = {**header, **summary, "rollouts": per}
    tmp = out.with_name(out.name + ".partial")
    tmp.write_text(json.dumps(report, indent=2))
    tmp.replace(out)
    if not extras:
        return
    fmt = lambda v: "-" if v is None else f"{v:.2f}"  # noqa: E731
    low, high = summary["success_ci95"]
    md = ["| bundle | task | difficulty | episodes | success (95 % CI) | auto success | detection acc. | "
          "detection recall | step ms (median / p99) |", "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
          f"| {header['variant']} | {header['task']} | {header['difficulty']} | {summary['episodes']} | "
          f"{fmt(summary['success_rate'])} ({low:.2f}-{high:.2f}) | {fmt(summary['auto_success_rate'])} | "
          f"{fmt(summary['detection_accuracy'])} | {fmt(summary['detection_recall'])} | "
          f"{fmt(summary['step_ms_median'])} / {fmt(summary['step_ms_p99'])} |"]
    if "per_goal_kind" in summary:
        md += ["", "| goal kind | episodes | success (95 % CI) | auto success | detection acc. | detection recall |",
               "| --- | --- | --- | --- | --- | --- |"]
        for kind, rates in summary["per_goal_kind"].items():
            low, high = rates["success_ci95"]
            md.append(f"| {kind} | {rates['episodes']} | {fmt(rates['success_rate'])} ({low:.2f}-{high:.2f}) | "
                      f"{fmt(rates['auto_success_rate'])} | {fmt(rates['detection_accuracy'])} | "
                      f"{fmt(rates['detection_recall'])} |")
    if header.get("perturb", "none") != "none" or header.get("perturb_goal", "none") != "none":
        md.append(f"\nCamera: --perturb {header.get('perturb', 'none')}, goal image: --perturb-goal "
                  f"{header.get('perturb_goal', 'none')} (values in {out.name}).")
    out.with_suffix(".md").write_text("\n".join(md) + "\n")
    _write_bars(summary, out.with_name("success.png"),
                f"{header['variant']} {header['task']} {header['difficulty']}, {summary['episodes']} rollouts")
    plot_distance([r.distances for r in rollouts[:PLOTTED_ROLLOUTS]], run.epsilon, run.control_hz,
                  out.with_name("goal_distance.png"), title=f"latent distance to goal, first {PLOTTED_ROLLOUTS} "
                                                            f"rollouts (solid: env success)",
                  solid=[r.env_success for r in rollouts[:PLOTTED_ROLLOUTS]])


def _main(argv: list[str] | None) -> int:
    p = make_parser("hypergoal-eval", __doc__.splitlines()[0],
                    codes=(EXIT_OK, EXIT_ERROR, EXIT_USAGE, EXIT_INTERRUPTED),
                    meanings={EXIT_OK: "done: the report is written (whatever the success rate)",
                              EXIT_INTERRUPTED: "stopped with Ctrl-C; no report was written"})
    p.add_argument("--bundle", help="bundle folder (default: the one shipped for the task and variant)")
    p.add_argument("--task", required=True, help="simulated task, as hypergoal-sim names them (e.g. pick_place)")
    p.add_argument("--difficulty", required=True, choices=("d0", "d1", "d2"),
                   help="scene randomisation: d0 fixed layout, d1 and d2 wider")
    p.add_argument("--episodes", type=int, default=50, help="rollouts, one per seed (default 50)")
    p.add_argument("--seed", type=int, default=10000, help="first seed (default 10000; keep clear of the training seeds)")
    p.add_argument("--variant", choices=tuple(VARIANT_GRAPHS), default=None,
                   help="which shipped bundle (default: the task's first in models/index.yaml)")
    p.add_argument("--max-steps", type=int, default=None, help="episode limit in ticks (default: the sim's)")
    p.add_argument("--perturb", default="none", metavar="SPEC",
                   help=PERTURB_HELP + " (default none)")
    p.add_argument("--perturb-goal", default="none", metavar="SPEC",
                   help="the goal image taken under other conditions: SPEC as --perturb, its own draw per rollout "
                        "(default none)")
    p.add_argument("--threads", type=int, default=1, help="onnxruntime threads of the policy (with --workers 1)")
    p.add_argument("--workers", type=positive_int, default=None, metavar="N",
                   help="worker processes sharing the rollouts, one policy (1 thread) and simulator each; the report "
                        "is the same for any number (default 1; with --ray: Ray tasks in flight, default one per "
                        "CPU of the cluster)")
    p.add_argument("--ray", metavar="ADDRESS", default=None,
                   help=f"run the rollouts as Ray tasks on the cluster at ADDRESS (host:6379, ray://host:10001, "
                        f"auto) or on a Ray instance started here ('local'); needs {CLUSTER_EXTRA}")
    p.add_argument("--out", required=True, help="report.json (report.md and PNG plots are written next to it)")
    p.add_argument("--rerun", metavar="DIR", default=None,
                   help="write each rollout as a Rerun recording DIR/<task>_<difficulty>_seed<S>.rrd "
                        "(docs/rerun.md; needs the viz extra; with --ray, DIR must be a folder every worker can "
                        "write)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    args = parse_args(p, argv)
    if args.episodes < 1:
        raise UsageError("--episodes must be at least 1.")
    perturb, perturb_goal = parse_perturb(args.perturb), parse_perturb(args.perturb_goal)
    if args.rerun is not None:
        from hypergoal.runtime.rerun_log import import_rerun

        import_rerun()  # a missing extra is told before any rollout runs
    bundle = args.bundle or default_bundle(args.task, args.variant)
    try:
        run = run_eval(bundle, args.task, args.difficulty, args.seed, args.episodes, variant=args.variant,
                       max_steps=args.max_steps, perturb=perturb, perturb_goal=perturb_goal, threads=args.threads, progress=not args.no_progress, workers=args.workers,
                       ray_address=args.ray, rerun_dir=args.rerun)
    except KeyboardInterrupt:
        print("interrupted; no report was written.", file=sys.stderr)
        return EXIT_INTERRUPTED
    write_report(Path(args.out), run)
    header, summary = run.header, run.summary
    lines = [f"{header['variant']} on {args.task} {args.difficulty}: success {summary['success_rate']:.2f}, auto "
             f"success {summary['auto_success_rate']:.2f}, detection accuracy {summary['detection_accuracy']:.2f}, "
             f"recall {summary['detection_recall'] if summary['detection_recall'] is None else round(summary['detection_recall'], 2)}"
             f" over {len(run.rollouts)} rollouts{_perturbed(header)} ({header['seconds']:.0f} s) -> {args.out}"]
    lines += [f"  {kind}: success {rates['success_rate']:.2f}, detection accuracy "
              f"{rates['detection_accuracy']:.2f} over {rates['episodes']} rollouts"
              for kind, rates in summary.get("per_goal_kind", {}).items()]
    print_summary(lines, {**header, **summary}, args.json)
    return 0


def _perturbed(header: dict) -> str:
    """" under --perturb camera:strong, --perturb-goal camera" for the summary line; "" unperturbed."""
    words = [f"--{key.replace('_', '-')} {header[key]}" for key in ("perturb", "perturb_goal") if header[key] != "none"]
    return f" under {', '.join(words)}" if words else ""


def main(argv: list[str] | None = None) -> int:
    """hypergoal-eval."""
    return run_cli(_main, argv)


if __name__ == "__main__":
    sys.exit(main())
