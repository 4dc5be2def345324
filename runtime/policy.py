"""Policy: a verified bundle run with onnxruntime + numpy, one control tick at a time (DESIGN §2, §5).

    policy = Policy.from_bundle("models/pick_place_gcbc")
    policy.set_goal(goal_image)                     # z_goal; for per-goal variants also theta, once
    out = policy.step(image, joint_pos_rad, gripper) # -> PolicyOutput(joint_targets_rad, gripper, goal_distance)

Per step: encode the frame (z_t; z_(t-1) is cached), embed the normalised proprioception, the action chunk from
one graph (GCBC's MLP; the full variant's hypernetwork and the target MLP it generates) or from the target MLP in
numpy with the theta computed at set_goal (G-variant, HyperZero; and full bundles of the earlier format, whose
hypernetwork graph gives theta every step), blended by temporal ensembling, de-normalisation. Every array the step touches is allocated here,
once; onnxruntime writes into them through IO bindings.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import onnxruntime as ort

from hypergoal.manifest import BundleError, Manifest, check_arm_fits, check_arm_info, read_manifest
from hypergoal.robot import RobotDescription
from hypergoal.runtime.sessions import DEFAULT_THREADS, open_graph
from hypergoal.runtime.target_mlp import TargetMLP


class GoalImageError(BundleError):
    """The goal (or camera) image does not fit the bundle (exit code 1)."""


@dataclass
class PolicyOutput:
    """One tick's result: joint targets (J,) [rad], gripper opening [0, 1], latent distance to the goal. The arrays
    are the policy's own buffers, overwritten by the next step."""

    joint_targets_rad: np.ndarray
    gripper: float
    goal_distance: float


class _Graph:
    """One session with preallocated, bound inputs and outputs (batch 1)."""

    def __init__(self, session: ort.InferenceSession, inputs: dict[str, np.ndarray], outputs: dict[str, np.ndarray]):
        self.session = session
        self.inputs, self.outputs = inputs, outputs
        self.binding = session.io_binding()
        for name, array in inputs.items():
            self.binding.bind_ortvalue_input(name, ort.OrtValue.ortvalue_from_numpy(array))
        for name, array in outputs.items():
            self.binding.bind_ortvalue_output(name, ort.OrtValue.ortvalue_from_numpy(array))

    def run(self) -> None:
        self.session.run_with_iobinding(self.binding)


class Policy:
    """A bundle ready to act. Not thread-safe: one control loop owns it."""

    def __init__(self, manifest: Manifest, threads: int = DEFAULT_THREADS):
        self.manifest = manifest
        m = manifest.doc
        self.variant = manifest.variant
        self.conditioning = manifest.conditioning
        z_dim, e_dim, s_dim = manifest.latent_dim, m.proprio.embed_dim, m.proprio.dim
        self.chunk, self.action_dim = manifest.chunk, manifest.action_dim
        self.image_shape = manifest.image_shape
        self.joints = len(m.robot.joint_names)
        self.proprio_mean, self.proprio_std = manifest.vector("proprio", "mean"), manifest.vector("proprio", "std")
        self.action_mean, self.action_std = manifest.vector("action", "mean"), manifest.vector("action", "std")
        self.ensemble_decay = m.action.ensemble_decay

        f32 = lambda *shape: np.zeros(shape, np.float32)  # noqa: E731
        self._image = np.zeros((1, *self.image_shape), np.uint8)
        # the target MLP's input [z_(t-1), z_t, P(s_(t-1)), P(s_t)] is one buffer; the graphs write into its parts
        self._x = f32(2 * z_dim + 2 * e_dim)
        z, e = z_dim, e_dim
        self._z_prev, self._z = self._x[:z].reshape(1, z), self._x[z:2 * z].reshape(1, z)
        self._p_prev, self._p = self._x[2 * z:2 * z + e].reshape(1, e), self._x[2 * z + e:].reshape(1, e)
        self._z_goal, self._s_norm = f32(1, z_dim), f32(1, s_dim)
        self._z_diff = f32(z_dim)
        self._encoder = _Graph(open_graph(manifest, "encoder", threads, batch=1),
                               {"image": self._image}, {"latent": self._z})
        self._proprio = _Graph(open_graph(manifest, "proprio", threads, batch=1),
                               {"proprio_norm": self._s_norm}, {"proprio_embed": self._p})
        out_dim = self.chunk * self.action_dim
        self._theta = None  # theta (1, P) where a graph gives it and the target MLP runs here, in numpy
        if "policy" in m.graphs:  # one graph gives the action chunk: gcbc's MLP, or the full variant's hypernetwork
            self._action_norm = f32(1, out_dim)  # with the target MLP it generates
            self._head = _Graph(open_graph(manifest, "policy", threads, batch=1),
                                {"latent_prev": self._z_prev, "latent_current": self._z, "latent_goal": self._z_goal,
                                 "proprio_embed_prev": self._p_prev, "proprio_embed": self._p},
                                {"action_norm": self._action_norm})
        else:
            layout = manifest.theta_layout
            if layout.dims[-1] != out_dim:
                raise BundleError(f"the manifest's theta layout ends in {layout.dims[-1]} outputs, not chunk x action "
                                  f"= {out_dim}; re-export the bundle.")
            self._theta = f32(1, layout.size)
            self._mlp = TargetMLP(layout)
            if self.conditioning == "per_step":
                self._head = _Graph(open_graph(manifest, "hypernet", threads, batch=1),
                                    {"latent_current": self._z, "latent_goal": self._z_goal}, {"theta": self._theta})
            else:
                self._head = _Graph(open_graph(manifest, "hypernet_goal", threads, batch=1),
                                    {"latent_goal": self._z_goal}, {"theta": self._theta})
        # temporal ensembling: predictions made at the last `chunk` ticks, row r = tick (tick mod chunk); the
        # prediction made `age` ticks ago weighs exp(-decay * age), normalised over the predictions there are
        k = self.chunk
        self._pending = f32(k, k, self.action_dim)
        weights = np.exp(-self.ensemble_decay * np.arange(k, dtype=np.float64))
        self._blend_weights = [(weights[:n] / weights[:n].sum()).astype(np.float32) for n in range(1, k + 1)]
        self._ages = np.arange(k)
        self._rows = [(t - self._ages) % k for t in range(k)]  # tick mod k -> the row predicted `age` ticks ago
        self._blend, self._action = f32(self.action_dim), f32(self.action_dim)
        self.theta_computations = 0  # how many times theta was computed (the G-variant: once per goal)
        self._goal_set = False
        self.reset()

    @classmethod
    def from_bundle(cls, folder: Path | str, threads: int = DEFAULT_THREADS, *,
                    trusted_key: Path | str | None = None) -> Policy:
        """Verify the bundle (every file's sha256, manifest included; with ``trusted_key``, a PEM Ed25519 public
        key, also its signature), validate the manifest, then open the sessions (``threads`` intra-op threads)."""
        return cls(read_manifest(folder, trusted_key=trusted_key), threads)

    def check_arm(self, robot: RobotDescription) -> None:
        """Refuse an arm whose joints or joint limits are not the ones this bundle was exported for."""
        check_arm_fits(self.manifest.doc, robot.joint_names, robot.joint_lower_rad, robot.joint_upper_rad,
                       f"the {robot.name} arm's robot description")

    def check_arm_info(self, info: dict | None, rate_hz: float) -> None:
        """Refuse an arm whose ``ctl/info`` (read at connect; None for an arm that has none) reports other joints or
        joint limits than the bundle's, or a control rate below ``rate_hz``, the rate this run commands at."""
        if info is not None:
            check_arm_info(self.manifest.doc, info, rate_hz)

    def check_image(self, image: np.ndarray, what: str) -> None:
        if not (isinstance(image, np.ndarray) and image.dtype == np.uint8 and image.shape == self.image_shape):
            shape = getattr(image, "shape", None)
            raise GoalImageError(f"the {what} is {shape} {getattr(image, 'dtype', type(image).__name__)}, but the "
                                 f"bundle expects {self.image_shape} uint8 RGB from the arm's camera; make it with "
                                 f"the same camera (it is rejected, not resized, so the framing cannot silently "
                                 f"change).")

    def encode(self, image: np.ndarray) -> np.ndarray:
        """z (1, Z) of one (H, W, 3) uint8 frame, in the policy's own buffer."""
        np.copyto(self._image[0], image)
        self._encoder.run()
        return self._z

    def set_goal(self, image: np.ndarray) -> None:
        """Encode the goal image; per-goal variants compute theta here, once. Resets the episode state."""
        self.check_image(image, "goal image")
        np.copyto(self._z_goal, self.encode(image))
        if self.conditioning == "per_goal":
            self._head.run()
            self._mlp.pack(self._theta[0])  # the weights stay until the next goal: one product a layer per step
            self.theta_computations += 1
        self._goal_set = True
        self.reset()

    def reset(self) -> None:
        """Forget the previous frame and pending action chunks (a new episode with the same goal)."""
        self._tick = 0
        self._has_prev = False

    def step(self, image: np.ndarray, joint_pos_rad: np.ndarray, gripper: float) -> PolicyOutput:
        """One tick from the newest frame (H, W, 3) uint8, joint positions (J,) [rad] and gripper opening."""
        if not self._goal_set:
            raise RuntimeError("Policy.set_goal(image) must be called before step().")
        self.check_image(image, "camera frame")
        self.encode(image)
        s = self._s_norm[0]
        s[: self.joints] = joint_pos_rad
        s[self.joints] = gripper
        s -= self.proprio_mean
        s /= self.proprio_std
        self._proprio.run()
        if not self._has_prev:  # first tick: the context frame t-1 is the current one
            np.copyto(self._z_prev, self._z)
            np.copyto(self._p_prev, self._p)
        if self._theta is None:
            self._head.run()
            chunk = self._action_norm[0]
        else:
            if self.conditioning == "per_step":
                self._head.run()
                chunk = self._mlp(self._theta[0], self._x)
            else:
                chunk = self._mlp.packed(self._x)
        if self.conditioning == "per_step":
            self.theta_computations += 1
        action = self._ensemble(chunk.reshape(self.chunk, self.action_dim))
        np.subtract(self._z[0], self._z_goal[0], out=self._z_diff)
        distance = float(np.dot(self._z_diff, self._z_diff)) ** 0.5
        np.copyto(self._z_prev, self._z)
        np.copyto(self._p_prev, self._p)
        self._has_prev = True
        return PolicyOutput(action[: self.joints], float(action[self.joints]), distance)

    def _ensemble(self, chunk: np.ndarray) -> np.ndarray:
        """Blend this tick's chunk (k, A) with the still-pending predictions of the last k-1 ticks, de-normalise."""
        k, t = self.chunk, self._tick
        np.copyto(self._pending[t % k], chunk)
        n = min(t + 1, k)  # the chunks predicted 0 .. n-1 ticks ago, each its entry for this tick
        np.dot(self._blend_weights[n - 1], self._pending[self._rows[t % k][:n], self._ages[:n]], out=self._blend)
        self._tick += 1
        np.multiply(self._blend, self.action_std, out=self._action)
        self._action += self.action_mean
        return self._action
