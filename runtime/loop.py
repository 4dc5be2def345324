"""The fixed-rate control loop (DESIGN §5): newest frame + joint state -> policy -> safety filter -> send -> goal check.

Deadlines: tick k is due at start + k * period; a tick that starts more than one period late counts the skipped
ticks as missed and the schedule moves on (no burst of catch-up commands). An arm with ``lockstep`` (the in-process
simulator, which advances one control period per command) is driven as fast as it answers.
Stale observation (older than ``obs_timeout_s``, or implausible: non-finite joints, a frame of another size) ->
hold the last good measured position; stale for ``stop_timeout_s`` -> stop (exit 4). E-stop -> stop at once (exit 4).
Joint feedback that fails :class:`FeedbackCheck` (a joint faster than the arm can move, or far from its last
command), an arm that reports it lost this host (HOST_LOST), or one that reports holding for ``stop_timeout_s``
while commanded -> hold the last command and stop (exit 4). Goal: latent distance < epsilon for ``goal_hold_ticks``
consecutive ticks (exit 0). No goal within ``max_steps`` -> exit 3. A stop request (Ctrl-C) -> hold, exit 130.
With ``camera_check`` warn or strict, :class:`CameraHealth` looks at each fresh frame (a sampled hash per frame, the
frame statistics on the first ticks and once a second); in strict mode a camera outside what the model was trained
on (dark, overexposed, blurred, frozen) -> hold the measured position and stop (exit 4).
Nothing is logged or allocated per tick beyond small scalars; telemetry goes to the sinks (``--record``'s
:class:`Recorder`, ``--rerun``'s :class:`RerunLog`), which copy a tick into a preallocated ring and write it from
their own thread, never blocking the loop.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np

from hypergoal.cli_util import EXIT_INTERRUPTED, EXIT_OK, EXIT_SAFETY_STOP, EXIT_TIMEOUT
from hypergoal.config import MAX_RATE_HZ, CameraCheckSettings, load_runtime_settings
from hypergoal.errors import UsageError
from hypergoal.drivers.arm import Arm, ArmFault
from hypergoal.runtime.camera_health import MODES as CAMERA_CHECK_MODES
from hypergoal.runtime.camera_health import CameraHealth
from hypergoal.runtime.policy import Policy
from hypergoal.runtime.safety import REASONS, FeedbackCheck, SafetyFilter

EXIT_GOAL = EXIT_OK
#: the safety-flag bit of a hold for want of a fresh observation (bit k: ``REASONS[k]``)
STALE_FLAG = 1 << REASONS.index("stale_observation")
#: the most ticks one run may have (the loop preallocates its per-tick arrays): 2.8 h at 1 kHz
MAX_STEPS = 10_000_000
RESULT_EXIT_CODES = {"goal": EXIT_GOAL, "timeout": EXIT_TIMEOUT, "safety_stop": EXIT_SAFETY_STOP,
                     "interrupted": EXIT_INTERRUPTED}


@dataclass(frozen=True)
class GoalCheck:
    """When the loop calls the goal reached: the latent distance stays below ``epsilon`` for ``hold_ticks``
    consecutive ticks; ``epsilon`` None turns goal detection off. A bundle's own check is its manifest's ``goal``
    section (:meth:`of`); threshold sweeps pass others."""

    epsilon: float | None
    hold_ticks: int

    def __post_init__(self) -> None:
        if self.epsilon is not None and not self.epsilon > 0:  # NaN fails too
            raise UsageError(f"the goal threshold epsilon must be positive or None (detection off), got "
                             f"{self.epsilon}.")
        if isinstance(self.hold_ticks, bool) or not isinstance(self.hold_ticks, int) or self.hold_ticks < 1:
            raise UsageError(f"the goal hold ticks must be a whole number of at least 1, got {self.hold_ticks!r}.")

    @classmethod
    def of(cls, manifest) -> GoalCheck:
        """The check a bundle's ``manifest.yaml`` sets (``goal.epsilon``, ``goal.hold_ticks``)."""
        return cls(manifest.doc.goal.epsilon, manifest.doc.goal.hold_ticks)


@dataclass(frozen=True)
class LoopConfig:
    """Timing and limits of one run; seconds unless named otherwise. ``epsilon`` None turns goal detection off."""

    rate_hz: float
    max_steps: int
    ready_timeout_s: float
    obs_timeout_s: float
    stop_timeout_s: float
    epsilon: float | None
    goal_hold_ticks: int
    max_step_fraction: float
    joint_limit_margin_rad: float
    feedback_speed_fraction: float
    tracking_error_max_steps: float
    camera_check: CameraCheckSettings | None = None

    @classmethod
    def load(cls, policy: Policy, *, rate_hz: float | None = None, max_steps: int | None = None,
             path: Path | str | None = None, goal: GoalCheck | None = None) -> LoopConfig:
        """From ``config/runtime.yaml`` (or ``path``), the bundle's manifest (control rate; the goal check unless
        ``goal`` is given), and command-line overrides."""
        settings = load_runtime_settings(path)
        goal = goal if goal is not None else GoalCheck.of(policy.manifest)
        rate = rate_hz if rate_hz is not None else policy.manifest.control_hz
        if not 0 < rate <= MAX_RATE_HZ:  # NaN fails too
            raise UsageError(f"--rate-hz must be above 0 and at most {MAX_RATE_HZ:g} Hz, got {rate}.")
        steps = max_steps if max_steps is not None else int(round(settings.episode_timeout_s * rate))
        if not 1 <= steps <= MAX_STEPS:
            raise UsageError(f"--max-steps must be within 1-{MAX_STEPS}, got {steps}.")
        return cls(rate_hz=float(rate), max_steps=int(steps), epsilon=goal.epsilon,
                   goal_hold_ticks=goal.hold_ticks, ready_timeout_s=settings.ready_timeout_s,
                   obs_timeout_s=settings.obs_timeout_s, stop_timeout_s=settings.stop_timeout_s,
                   max_step_fraction=settings.max_step_fraction,
                   joint_limit_margin_rad=settings.joint_limit_margin_rad,
                   feedback_speed_fraction=settings.feedback_speed_fraction,
                   tracking_error_max_steps=settings.tracking_error_max_steps,
                   camera_check=settings.camera_check)


@dataclass
class RunResult:
    """How a run ended. ``compute_ms`` (steps,): per tick, reading the arm + policy + safety filter (the send is
    not included: on the in-process simulator it steps the physics and renders); ``lateness_ms``: tick start delay;
    ``commands_sent``: commands written to the link, holds included (one the driver could not write while its link
    was down is not counted)."""

    result: str
    reason: str
    steps: int
    env_success: bool | None
    auto_success: bool
    final_distance: float | None
    compute_ms: np.ndarray
    lateness_ms: np.ndarray
    missed_ticks: int
    safety_counts: dict[str, int]
    first_command_s: float | None
    distances: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    commands_sent: int = 0
    camera: dict | None = None

    @property
    def exit_code(self) -> int:
        return RESULT_EXIT_CODES[self.result]

    def summary(self) -> dict:
        pct = lambda a, q: round(float(np.percentile(a, q)), 3) if len(a) else None  # noqa: E731
        return {"result": self.result, "reason": self.reason, "exit_code": self.exit_code, "steps": self.steps,
                "env_success": self.env_success, "auto_success": self.auto_success,
                "final_distance": self.final_distance,
                "step_ms_median": pct(self.compute_ms, 50), "step_ms_p99": pct(self.compute_ms, 99),
                "lateness_ms_median": pct(self.lateness_ms, 50), "lateness_ms_p99": pct(self.lateness_ms, 99),
                "missed_ticks": self.missed_ticks, "safety": self.safety_counts,
                "first_command_s": None if self.first_command_s is None else round(self.first_command_s, 3),
                "commands_sent": self.commands_sent,
                **({} if self.camera is None else {"camera": self.camera})}


def _plausible(state, frame, policy: Policy) -> bool:
    """A state with finite joints and gripper and a frame of the bundle's size; anything else counts as no
    observation (hold, and stop if it lasts)."""
    return (bool(np.all(np.isfinite(state.joint_pos_rad))) and np.isfinite(state.gripper)
            and frame.image.shape == policy.image_shape and frame.image.dtype == np.uint8)


class TickSink(Protocol):
    """Where the loop hands each tick (``Recorder``, ``RerunLog``); both calls copy and return at once."""

    def record(self, step: int, time_s: float, joint_pos_rad: np.ndarray, gripper: float, target_rad: np.ndarray,
               gripper_cmd: float, policy_target_rad: np.ndarray, policy_gripper: float, goal_distance: float,
               compute_ms: float, lateness_ms: float, safety_flags: int, image: np.ndarray | None) -> None:
        """A tick that ran the policy; ``time_s`` from the loop's ``started_ns``, ``safety_flags`` bit k set when
        the filter changed the command for ``REASONS[k]``."""

    def record_hold(self, step: int, time_s: float, safety_flags: int) -> None:
        """A tick without a fresh, plausible observation: the arm was told to hold."""


class ControlLoop:
    """Runs ``policy`` on ``arm`` until goal, timeout, safety stop or a stop request; each tick goes to ``sinks``.
    ``camera_check`` (off, warn, strict) turns the camera health monitor on (``cfg.camera_check`` sets its
    thresholds)."""

    def __init__(self, arm: Arm, policy: Policy, cfg: LoopConfig, *, sinks: Sequence[TickSink] = (),
                 stop: threading.Event | None = None, started_ns: int | None = None, camera_check: str = "off"):
        self.arm, self.policy, self.cfg, self.sinks = arm, policy, cfg, tuple(sinks)
        if camera_check not in CAMERA_CHECK_MODES:
            raise UsageError(f"--camera-check must be one of {', '.join(CAMERA_CHECK_MODES)}, got {camera_check!r}.")
        if camera_check != "off" and cfg.camera_check is None:
            raise UsageError("the camera check needs the camera_check section of config/runtime.yaml; add it as "
                             "shipped or pass --camera-check off.")
        self.camera = (None if camera_check == "off" else
                       CameraHealth(policy.manifest.doc.camera, camera_check, cfg.rate_hz, cfg.camera_check,
                                    policy.image_shape))
        self.stop = stop or threading.Event()
        self.started_ns = started_ns or time.monotonic_ns()
        self.safety = SafetyFilter.for_robot(arm.robot, cfg.rate_hz, max_step_fraction=cfg.max_step_fraction,
                                             joint_limit_margin_rad=cfg.joint_limit_margin_rad)
        self.feedback = FeedbackCheck.for_robot(arm.robot, cfg.rate_hz, self.safety,
                                                feedback_speed_fraction=cfg.feedback_speed_fraction,
                                                tracking_error_max_steps=cfg.tracking_error_max_steps)

    def _not_listening(self, now_ns: int, holding_since_ns: int | None) -> str | None:
        """One sentence when the arm reports it stopped following this host, else None."""
        if self.arm.host_lost:
            return ("the arm reports it lost this host's heartbeat (HOST_LOST) and ignores its commands; check the "
                    "link to the arm and start the run again")
        if holding_since_ns is not None and now_ns - holding_since_ns > self.cfg.stop_timeout_s * 1e9:
            return (f"the arm has held position for {self.cfg.stop_timeout_s:g} s while commanded (its watchdog, a "
                    f"disable or a missed-command stop); it does not follow this host")
        return None

    def _hold_commanded(self, state) -> int:
        """Tell the arm to stay at its last command; 1 if that went out, 0 if the arm is gone."""
        if state is None:
            return 0
        hold = np.zeros(self.arm.robot.n_joints)
        g = self.safety.hold_commanded(state.joint_pos_rad, state.gripper, hold)
        try:
            return int(self.arm.send(hold, g).written)
        except ArmFault:
            return 0

    def _hold_measured(self, joint_pos_rad: np.ndarray, gripper: float, hold: np.ndarray) -> int:
        """Tell the arm to stay where it is measured (``hold`` (J,) is the preallocated target buffer [rad]); 1 if
        that went out, 0 if the arm is gone."""
        g = self.safety.hold(joint_pos_rad, gripper, hold)
        try:
            return int(self.arm.send(hold, g).written)
        except ArmFault:
            return 0

    def run(self) -> RunResult:
        cfg, arm, policy, camera = self.cfg, self.arm, self.policy, self.camera
        arm.wait_ready(cfg.ready_timeout_s)
        n = cfg.max_steps
        # filled now, not as the ticks come: np.zeros' pages count towards RSS only once written, which would look
        # like a leak over a long run
        compute_ms, lateness_ms, distances = np.full(n, 0.0), np.full(n, 0.0), np.full(n, 0.0)
        targets = np.zeros(arm.robot.n_joints)
        hold = np.zeros(arm.robot.n_joints)
        period_ns = int(round(1e9 / cfg.rate_hz))
        obs_timeout_ns, stop_timeout_ns = int(cfg.obs_timeout_s * 1e9), int(cfg.stop_timeout_s * 1e9)
        result, reason = "timeout", f"no goal within {n} steps"
        missed, below, stale_since, first_command_ns, last_state = 0, 0, None, None, None
        holding_since = None
        steps, sent = 0, 0
        next_ns = time.monotonic_ns()
        for step in range(n):
            if not arm.lockstep:
                wait_ns = next_ns - time.monotonic_ns()
                if wait_ns > 0:
                    time.sleep(wait_ns * 1e-9)
                late_ns = time.monotonic_ns() - next_ns
                if late_ns >= period_ns:  # skip the ticks we slept through instead of bursting
                    skipped = late_ns // period_ns
                    missed += int(skipped)
                    next_ns += skipped * period_ns
                    late_ns -= skipped * period_ns
                lateness_ms[step] = late_ns * 1e-6
            tick_start = time.perf_counter_ns()
            next_ns += period_ns
            if self.stop.is_set():
                if last_state is not None:
                    sent += self._hold_measured(last_state.joint_pos_rad, last_state.gripper, hold)
                result, reason = "interrupted", "stopped by the operator (Ctrl-C); the arm holds position"
                break
            if arm.estopped:
                result, reason = "safety_stop", "e-stop raised; the arm holds position"
                break
            state, frame = arm.read_state(), arm.read_image()
            now_ns = time.monotonic_ns()
            commanded = first_command_ns is not None and state is not None and state.stamp_ns > first_command_ns
            holding_since = (holding_since or now_ns) if commanded and arm.holding else None
            problem = self._not_listening(now_ns, holding_since)
            if problem:
                sent += self._hold_commanded(last_state)
                result, reason, steps = "safety_stop", problem, step
                break
            if (state is None or frame is None or now_ns - state.stamp_ns > obs_timeout_ns
                    or now_ns - frame.stamp_ns > obs_timeout_ns or not _plausible(state, frame, policy)):
                stale_since = stale_since if stale_since is not None else now_ns
                self.safety.counts["stale_observation"] += 1
                for sink in self.sinks:
                    sink.record_hold(step, (now_ns - self.started_ns) * 1e-9, STALE_FLAG)
                if last_state is not None:
                    sent += self._hold_measured(last_state.joint_pos_rad, last_state.gripper, hold)
                if now_ns - stale_since > stop_timeout_ns:
                    result = "safety_stop"
                    reason = (f"no fresh joint state and camera frame for {cfg.stop_timeout_s:g} s; the arm is "
                              f"gone or stalled")
                    steps = step
                    break
                steps = step + 1
                continue
            stale_since = None
            problem = self.feedback.check(state.joint_pos_rad, state.stamp_ns, self.safety.last_rad)
            if problem:
                self.safety.counts["implausible_feedback"] += 1
                sent += self._hold_commanded(last_state or state)
                result, reason, steps = "safety_stop", problem, step
                break
            last_state = state
            if camera is not None:
                problem = camera.observe(step, frame.image, frame.stamp_ns, state.joint_pos_rad)
                if problem:
                    sent += self._hold_measured(state.joint_pos_rad, state.gripper, hold)
                    result, steps = "safety_stop", step
                    reason = (f"camera check (strict): {problem}; the arm holds position (check the camera, or run "
                              f"with --camera-check warn)")
                    break
            out = policy.step(frame.image, state.joint_pos_rad, state.gripper)
            counts_before = [self.safety.counts[r] for r in REASONS] if self.sinks else None
            g = self.safety.filter(out.joint_targets_rad, out.gripper, state.joint_pos_rad, state.gripper, targets)
            compute_ms[step] = (time.perf_counter_ns() - tick_start) * 1e-6
            sent += arm.send(targets, g).written
            if first_command_ns is None:
                first_command_ns = time.monotonic_ns()
            distances[step] = out.goal_distance
            steps = step + 1
            if self.sinks:
                flags = sum(1 << k for k, r in enumerate(REASONS) if self.safety.counts[r] != counts_before[k])
                for sink in self.sinks:
                    sink.record(step, (now_ns - self.started_ns) * 1e-9, state.joint_pos_rad, state.gripper,
                                targets, g, out.joint_targets_rad, out.gripper, out.goal_distance, compute_ms[step],
                                lateness_ms[step], flags, frame.image)
            if cfg.epsilon is not None:
                below = below + 1 if out.goal_distance < cfg.epsilon else 0
                if below >= cfg.goal_hold_ticks:
                    result = "goal"
                    reason = (f"latent distance {out.goal_distance:.3f} below epsilon {cfg.epsilon:.3f} for "
                              f"{below} ticks")
                    break
        valid = compute_ms[:steps] > 0
        return RunResult(
            result=result, reason=reason, steps=steps, env_success=arm.env_success(), auto_success=result == "goal",
            final_distance=float(distances[:steps][valid][-1]) if valid.any() else None,
            compute_ms=compute_ms[:steps][valid], lateness_ms=lateness_ms[:steps], missed_ticks=missed,
            safety_counts={k: self.safety.counts[k] for k in REASONS},
            first_command_s=None if first_command_ns is None else (first_command_ns - self.started_ns) * 1e-9,
            distances=distances[:steps][valid], commands_sent=sent,
            camera=None if camera is None else camera.summary())
