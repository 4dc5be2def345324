"""The arm side's own limits (docs/protocol.md §3): targets outside the joint range are clipped and counted, the
applied targets are rate-limited in velocity, acceleration and jerk, the arm never goes beyond the published range
(±1e30 rad over Zenoh, ±2147 rad, the most a CAN frame carries, over CAN), and it holds once commands stop while it
moves. The bridge runs as its own process; the test is a client of its transport, as the runtime is."""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import pytest

from hypergoal.robot import load_robot
from hypergoal.sim_bridge.arm_limits import MissedCommandStop, MotionLimiter
from tests.bridge_fixtures import TRANSPORTS, BridgeProcess, ready_arm, wait_for, wait_states, write_arm_config

PANDA = load_robot("panda")
HOME = np.asarray(PANDA.home_rad)
PERIOD_S = 0.05
#: the largest target per transport: float32 over Zenoh, int32 microradians over CAN
HUGE_RAD = {"zenoh": 1e30, "can": 2147.0}


def _differences(applied: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Velocity, acceleration and jerk (finite differences over PERIOD_S) of a target sequence (T, J)."""
    vel = np.diff(applied, axis=0) / PERIOD_S
    acc = np.diff(vel, axis=0) / PERIOD_S
    return vel, acc, np.diff(acc, axis=0) / PERIOD_S


def test_the_applied_targets_stay_in_range_and_within_every_rate_limit():
    limiter = MotionLimiter(PANDA, PERIOD_S)
    limiter.reset(HOME)
    rng = np.random.default_rng(0)
    commands = [HOME + rng.uniform(-4, 4, 7) for _ in range(150)] + [np.full(7, 1e30)] * 100 + [np.full(7, -2147.0)] * 100
    applied = np.array([HOME] + [limiter.limit(c) for c in commands])
    margin = PANDA.arm_target_margin_rad
    assert np.all(applied >= PANDA.joint_lower_rad + margin - 1e-12)
    assert np.all(applied <= PANDA.joint_upper_rad - margin + 1e-12)
    vel, acc, _ = _differences(applied)
    assert np.all(np.abs(vel) <= PANDA.joint_velocity_max_rad_s + 1e-9)
    assert np.all(np.abs(acc) <= PANDA.joint_acceleration_max_rad_s2 + 1e-6)
    # it got where it was sent: every joint at its limit
    np.testing.assert_allclose(applied[-1], PANDA.joint_lower_rad + margin, atol=1e-9)
    np.testing.assert_allclose(applied[250], PANDA.joint_upper_rad - margin, atol=1e-9)
    assert limiter.counts["position"] >= 200 and limiter.counts["velocity"] > 0
    assert limiter.counts["acceleration"] > 0 and limiter.counts["braking"] > 0
    assert min(limiter.stats()["position_per_joint"]) >= 200  # every joint was out of range in the last 200


def test_a_joint_brakes_to_rest_at_its_limit_instead_of_overshooting():
    limiter = MotionLimiter(PANDA, PERIOD_S)
    start = HOME.copy()
    start[0] = 2.0
    limiter.reset(start)
    applied = np.array([limiter.limit(np.r_[1e30, start[1:]]) for _ in range(40)])
    top = PANDA.joint_upper_rad[0] - PANDA.arm_target_margin_rad
    assert applied[:, 0].max() <= top
    assert applied[-1, 0] == pytest.approx(top, abs=1e-9) and not limiter.moving
    vel, acc, _ = _differences(np.vstack([start, applied]))
    assert vel[:, 0].max() == pytest.approx(PANDA.joint_velocity_max_rad_s[0])  # it went at full speed, then
    assert acc[:, 0].min() >= -PANDA.joint_acceleration_max_rad_s2[0] - 1e-6  # braked within its limit


def test_the_jerk_limit_binds_where_it_is_small_enough_to_matter():
    # at 20 Hz Franka's jerk limits allow any change of acceleration within the acceleration limits (7500 rad/s^3
    # x 0.05 s = 375 rad/s^2 a period); a slow-jerk arm shows the limiter ramps the acceleration up at that rate
    slow = dataclasses.replace(PANDA, joint_jerk_max_rad_s3=np.full(7, 50.0))
    limiter = MotionLimiter(slow, PERIOD_S)
    limiter.reset(HOME)
    applied = np.array([HOME] * 3 + [limiter.limit(HOME + 1.0) for _ in range(3)])
    _, acc, jerk = _differences(applied)
    np.testing.assert_allclose(jerk, 50.0)  # 0 -> 2.5 -> 5 rad/s^2 on every joint: the jerk limit, exactly
    np.testing.assert_allclose(acc[-1], 50.0 * 3 * PERIOD_S)
    assert limiter.counts["jerk"] == 3


def test_a_non_finite_command_is_counted_and_stops_the_motion():
    limiter = MotionLimiter(PANDA, PERIOD_S)
    limiter.reset(HOME)
    moving = [limiter.limit(HOME + 0.5) for _ in range(4)]
    stopped = limiter.limit(np.full(7, np.nan))
    assert limiter.counts["non_finite"] == 1 and np.all(np.isfinite(stopped))
    assert np.abs(stopped - moving[-1]).max() < np.abs(moving[-1] - moving[-2]).max()  # decelerating, not going on


def test_missed_command_periods_hold_only_while_moving():
    stop = MissedCommandStop(3)
    here = HOME.copy()
    assert stop.check(100, True, here) is None  # a new command
    assert stop.check(100, True, here) is None and stop.check(100, True, here) is None  # two periods missed
    held = stop.check(100, True, here + 0.1)  # the third: hold where the arm is
    np.testing.assert_allclose(held, here + 0.1)
    assert stop.check(100, False, here) is held and stop.holds == 1  # and keep holding there
    assert stop.check(200, True, here) is None  # until a new command arrives
    for _ in range(10):  # an arm at rest is left to the command watchdog
        assert stop.check(200, False, here) is None
    assert stop.holds == 1


# -- over a real bridge process -------------------------------------------------------------------------------------
@pytest.fixture(scope="module", params=TRANSPORTS)
def bridge(request, tmp_path_factory):
    config = write_arm_config(tmp_path_factory.mktemp(f"limits_{request.param}"), request.param,
                              f"limits_{request.param}")
    proc = BridgeProcess(config, request.param).start()
    yield proc
    proc.stop()


@pytest.fixture
def arm(bridge):
    yield from ready_arm(bridge)


def _drive(arm, target: np.ndarray, ticks: int) -> np.ndarray:
    """Send ``target`` at twice the control rate until ``ticks`` new states arrived; the measured positions and
    the state's sequence number, (N, J + 1)."""
    seen, last_seq = [], arm.read_state().seq
    while len(seen) < ticks:
        arm.send(target, 1.0)
        time.sleep(PERIOD_S / 2)
        state = arm.read_state()
        if state.seq != last_seq:
            seen.append(np.r_[state.joint_pos_rad, state.seq])
            last_seq = state.seq
    return np.array(seen)


def test_info_publishes_the_arm_side_limits(arm):
    limits = arm.control("info")["limits"]
    assert limits["joint_acceleration_max_rad_s2"] == PANDA.joint_acceleration_max_rad_s2.tolist()
    assert limits["joint_jerk_max_rad_s3"] == PANDA.joint_jerk_max_rad_s3.tolist()
    assert limits["joint_velocity_max_rad_s"] == PANDA.joint_velocity_max_rad_s.tolist()
    assert limits["joint_lower_rad"] == PANDA.joint_lower_rad.tolist()
    assert limits["joint_upper_rad"] == PANDA.joint_upper_rad.tolist()
    assert limits["target_margin_rad"] == PANDA.arm_target_margin_rad == 0.005
    assert limits["missed_command_periods_max"] == PANDA.missed_command_periods_max == 3
    assert limits["period_s"] == pytest.approx(PERIOD_S)


def test_huge_targets_are_clipped_counted_and_never_overshoot_the_limits(arm, bridge):
    huge = HUGE_RAD[bridge.transport]
    info = arm.control("info")["limits"]
    lower, upper = np.array(info["joint_lower_rad"]), np.array(info["joint_upper_rad"])
    before = arm.control("stats")["limits"]
    up = _drive(arm, np.full(7, huge), 80)  # every joint at once, each as far as it goes (or until it collides)
    down = _drive(arm, np.full(7, -huge), 60)
    # joint 3 went to 2.941 rad (limit 2.8973) before the clip; now it stops at its limit
    assert up[-1, 2] == pytest.approx(upper[2], abs=0.01) and down[-1, 2] < up[-1, 2] - 1.0
    measured, seq = np.vstack([up, down])[:, :7], np.vstack([up, down])[:, 7]
    # a joint pressed onto its stop by the arm's own links yields up to 0.6 mrad (MuJoCo's soft joint limit)
    assert np.all(measured <= upper + 1e-3) and np.all(measured >= lower - 1e-3), \
        f"beyond the limits by {max((measured - upper).max(), (lower - measured).max()):.4f} rad"
    per_tick = (np.abs(np.diff(measured, axis=0)) / (np.diff(seq) % 65536)[:, None]).max(axis=0)
    assert np.all(per_tick <= PANDA.joint_velocity_max_rad_s * PERIOD_S + 1e-3)
    after = arm.control("stats")["limits"]
    assert after["position"] - before["position"] >= 140 - 2  # every tick followed an out-of-range target
    assert np.all(np.subtract(after["position_per_joint"], before["position_per_joint"]) >= 140 - 2)
    assert after["velocity"] > before["velocity"]


def test_the_arm_holds_when_commands_stop_while_it_moves(arm):
    before = arm.control("stats")
    target = HOME.copy()
    target[0] = 2.5
    _drive(arm, target, 4)  # far from the target: still moving when the commands stop
    wait_for(lambda: arm.holding, "the arm to hold")
    wait_states(arm, 2)
    held = arm.read_state().joint_pos_rad[0]
    wait_states(arm, 6)
    assert arm.read_state().joint_pos_rad[0] == pytest.approx(held, abs=0.005)
    assert held < 1.5  # it stopped well short of the target
    after = arm.control("stats")
    assert after["limits"]["missed_command_holds"] == before["limits"]["missed_command_holds"] + 1
