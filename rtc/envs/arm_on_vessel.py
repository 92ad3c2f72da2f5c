"""A Gymnasium environment of the arm on its vessel, for plugging in your own controller.

The environment only assembles the pieces kept apart elsewhere: the MuJoCo model
(:mod:`rtc.plant.model`), the base servos that drive the vessel along the sea's motion
(:mod:`rtc.plant.base`), the references and Eq. 3 joint-torque disturbances
(:mod:`rtc.simulation.signals`) and the sea (:mod:`rtc.sea.waves`). Its step order is that of
:class:`rtc.simulation.closed_loop.ClosedLoop`, so a controller run through :func:`rollout` gives the
closed loop's trajectory.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import gymnasium
import mujoco
import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from rtc.envs.reward import TaskReward
from rtc.envs.world_pointing import PointingReferences
from rtc.errors import ModelError, ScenarioError, SignalError
from rtc.outputs import render as _render
from rtc.plant import realism as realism_
from rtc.plant.dynamics import unbalance_hold
from rtc.plant.compliance import ComplianceSpec
from rtc.plant.friction import FrictionSpec
from rtc.plant.model import ArmModel
from rtc.plant.motors import MotorSpec
from rtc.plant.sensors import JointSensors, SensorSpec
from rtc.plant.tooltip import TOOL_TIP_SITE, tool_tip_position  # the tool tip's one home (re-exported)
from rtc.sea import sea_table, waves
from rtc.simulation.closed_loop import Log
from rtc.simulation.signals import JointSignals
from rtc.simulation.stepping import DEFAULT_RATE_LIMIT, Diverged, StepCore
from rtc.validation import finite_array, finite_float

__all__ = ["ArmOnVesselEnv", "ControllerPolicy", "Rollout", "rollout", "OBSERVATION_LAYOUT", "OBS",
           "RESET_OPTIONS", "DEFAULT_TORQUE_LIMIT", "DEFAULT_FRAME_SKIP", "DEFAULT_RANDOMIZE_SCALE",
           "DEFAULT_RENDER_WIDTH", "DEFAULT_RENDER_HEIGHT", "INFO_MODES", "ACTION_MODES",
           "TOOL_TIP_SITE", "tool_tip_position"]

#: Motor torque bound [N m] of the action space (both joints).
DEFAULT_TORQUE_LIMIT = 100.0
#: Physics steps per control period (with the model's 1 ms timestep: a 1 ms period).
DEFAULT_FRAME_SKIP = 1
#: Half-width of the uniform initial-state perturbation of ``randomize_initial=True``
#: [rad for angles, rad/s for rates].
DEFAULT_RANDOMIZE_SCALE = 0.05
#: Size [pixels] of the frames :meth:`ArmOnVesselEnv.render` returns.
DEFAULT_RENDER_WIDTH = 640
DEFAULT_RENDER_HEIGHT = 480

#: The observation vector, in order: (name, length, meaning and units).
OBSERVATION_LAYOUT: tuple[tuple[str, int, str], ...] = (
    ("q", 2, "arm angles theta, psi [rad]"),
    ("qd", 2, "arm rates theta_dot, psi_dot [rad/s]"),
    ("r", 2, "reference angles r_theta, r_psi [rad]"),
    ("rd", 2, "reference rates [rad/s]"),
    ("base_q", 4, "vessel heave [m] (positive down), roll, pitch, yaw [rad]"),
    ("base_qd", 4, "vessel heave rate [m/s], roll, pitch, yaw rates [rad/s]"),
)


def _slices(layout: tuple[tuple[str, int, str], ...]) -> dict[str, slice]:
    out, i = {}, 0
    for name, n, _ in layout:
        out[name] = slice(i, i + n)
        i += n
    return out


#: Slices of the observation vector by name, e.g. ``obs[OBS["q"]]``.
OBS: dict[str, slice] = _slices(OBSERVATION_LAYOUT)
_OBS_SIZE = sum(n for _, n, _ in OBSERVATION_LAYOUT)

#: What ``info`` holds: ``"lean"`` (default): the time ``t`` [s] (and ``divergence`` when the
#: episode terminates); ``"full"``: also the reference accelerations, the unbalance torques,
#: the applied torque, the disturbance and the prescribed vessel motion (new arrays each step;
#: they cost about a quarter of a physics step, so they are asked for).
INFO_MODES = ("lean", "full")
_ZERO2 = np.zeros(2)

#: What an action means: ``"torque"``: motor torques [N m] in ``[-torque_limit, torque_limit]``;
#: ``"normalized"``: in [-1, 1], times ``torque_limit`` [N m]; ``"residual"``: torques [N m]
#: added to those of a baseline controller (``baseline``) before the torque limit clips the sum.
ACTION_MODES = ("torque", "normalized", "residual")

#: Keys that :meth:`ArmOnVesselEnv.reset` accepts in ``options`` (for that episode only).
RESET_OPTIONS = ("references", "disturbances", "sea", "q0", "qd0", "randomize_initial")


# --------------------------------------------------------------------------- option checks

def _joint_signals(name: str, value: Any) -> Any:
    if value is None:
        return JointSignals()
    if isinstance(value, Mapping):
        try:
            return JointSignals.from_dict(value)
        except SignalError as e:
            raise SignalError(f"{name}: {e}") from None
    if not callable(getattr(value, "evaluate", None)):
        raise ScenarioError(f"{name} must be an rtc.simulation.signals.JointSignals, its dict form "
                            f"({{'theta': {{...}}, 'psi': {{...}}}}) or an object with evaluate(t), "
                            f"got {value!r}")
    return value


def _needs_seed(spec: Any) -> bool:
    return isinstance(spec, Mapping) and spec.get("type") == "irregular" and "seed" not in spec


def _sea(value: Any) -> Any:
    """A base profile, or an irregular-sea dict without seed (seeded from np_random at reset)."""
    if value is None:
        return waves.StillSea()
    if isinstance(value, Mapping):
        sea = sea_table.from_dict({**value, "seed": 0} if _needs_seed(value) else value, where="sea")
        if getattr(sea, "drives_six_dof", False):  # the env's arm stands on the paper's 4-DOF base
            raise ScenarioError(f"sea: vessel {value.get('vessel')!r} drives the 6-DOF base, which the env does "
                                "not run yet: give base = \"4dof\" (the paper's simplification) in the sea")
        return dict(value) if _needs_seed(value) else sea  # an unseeded sea is seeded at reset
    if not callable(getattr(value, "evaluate", None)):
        raise ScenarioError(f"sea must be an rtc.sea.waves profile, its dict form (e.g. "
                            f"{{'type': 'regular', 'roll': {{'amplitude': 0.1, 'w': 0.6}}}}) or an "
                            f"object with evaluate(t) -> (q, qd, qdd) of shape (n, 4), got {value!r}")
    if getattr(value, "drives_six_dof", False):
        raise ScenarioError("sea: this vessel sea drives the 6-DOF base, which the env does not run yet: "
                            "build it with four_dof=True (the paper's 4-DOF simplification)")
    return value


def _pointing_target(value: Any) -> np.ndarray | None:
    if value is None:
        return None
    u = finite_array("pointing_target", value, shape=(3,), error=ScenarioError)
    if not np.linalg.norm(u) > 0:
        raise ScenarioError(f"pointing_target must be a non-zero world direction (x, y, z), got {value!r}")
    return u / np.linalg.norm(u)


def _pair(name: str, value: Any) -> np.ndarray:
    return finite_array(name, value, shape=(2,), error=ScenarioError).copy()


def _randomize(value: Any) -> float:
    if value is None or value is False:
        return 0.0
    if value is True:
        return DEFAULT_RANDOMIZE_SCALE
    return finite_float("randomize_initial", value, error=ScenarioError, nonnegative=True)


def _arm(model_params: Any) -> ArmModel:
    if model_params is None:
        return ArmModel()
    if not isinstance(model_params, Mapping):
        raise ScenarioError(f"model_params must be a dict of rtc.plant.model.PARAMETERS overrides, "
                            f"got {model_params!r}")
    try:
        return ArmModel(**model_params)
    except ModelError as e:
        raise ModelError(f"model_params: {e}") from None


def _realism(realistic: Any, sensors: Any, motors: Any, friction: Any, compliance: Any = None) -> realism_.Realism:
    """The env's realistic plant from its options: spec objects, scenario-table dicts, or True
    (``compliance``: the two-mass drives, :class:`rtc.plant.compliance.ComplianceSpec`; on under
    ``realistic``, ``{"enabled": False}`` rigid)."""
    specs = {"sensors": (sensors, SensorSpec), "motors": (motors, MotorSpec), "friction": (friction, FrictionSpec),
             "compliance": (compliance, ComplianceSpec)}
    tables = {k: ({} if v is True else dict(v) if isinstance(v, Mapping) else None)
              for k, (v, kind) in specs.items()}
    for k, (v, kind) in specs.items():
        if v is not None and v is not True and not isinstance(v, (Mapping, kind)):
            raise ScenarioError(f"{k} must be an rtc.{k}.{kind.__name__}, a dict of its [{k}] keys, "
                                f"True (PUMA 560 defaults) or None, got {v!r}")
    r = realism_.from_tables("env", realistic, tables)
    given = {k: v for k, (v, kind) in specs.items() if isinstance(v, kind)}
    return dataclasses.replace(r, **given) if given else r


# --------------------------------------------------------------------------- the environment

class ArmOnVesselEnv(gymnasium.Env):
    r"""Joint-torque control of the 2-DOF arm with an unbalanced link 2 on a moving vessel.

    The plant is the MuJoCo model of :class:`rtc.plant.model.ArmModel` (Güler & Özgüler,
    Eq. 1). Each :meth:`step` holds the action for ``frame_skip`` physics steps
    (the control period ``dt = frame_skip * timestep``, 1 ms by default). In every
    physics step the motors apply ``tau - tau_dist`` (Eq. 3: the joint-torque
    disturbance, sampled at mid-step, is subtracted), while the vessel's base
    servos follow the sea's motion (controls sampled at mid-step, see
    :mod:`rtc.plant.base`); the arm's state is never written. The environment is raw:
    no gravity compensation is added (use ``info["gravity_torque"]``).

    Action (``Box``, shape (2,), float64), by ``action_mode`` (:data:`ACTION_MODES`):
    ``"torque"`` (default): motor torques ``[tau1, tau2]`` [N m] at the waist
    ``theta`` and shoulder ``psi``, bounded by ``torque_limit`` (default
    ``DEFAULT_TORQUE_LIMIT = 100`` N m); ``"normalized"``: ``[-1, 1]`` per joint,
    multiplied by ``torque_limit``; ``"residual"``: torques [N m] (same box as
    ``"torque"``) added to the torque of the ``baseline`` controller, which sees the
    observation the action answers. The applied torque is clipped to
    ``[-torque_limit, torque_limit]`` (motor saturation), actions outside the box
    with it; a non-finite action raises ScenarioError.

    Observation (``Box``, shape (16,), float64, unbounded), the state at the start
    of the next control period and the reference at that instant
    (:data:`OBSERVATION_LAYOUT`, slices in :data:`OBS`):

    ====== ========== =====================================================
    index  name       meaning [unit]
    ====== ========== =====================================================
    0, 1   q          theta, psi [rad] (psi = 0: link 2 horizontal, + down)
    2, 3   qd         theta_dot, psi_dot [rad/s]
    4, 5   r          references r_theta, r_psi [rad]
    6, 7   rd         reference rates [rad/s]
    8-11   base_q     vessel heave [m] (positive down), roll, pitch, yaw [rad]
    12-15  base_qd    heave rate [m/s]; roll, pitch, yaw rates [rad/s]
    ====== ========== =====================================================

    Reward: ``-(e_theta^2 + e_psi^2)`` [rad^2], with ``e = r - q`` after the step;
    minus ``divergence_penalty`` [rad^2] on the step that terminates. With ``task_reward``
    (the benchmark tasks, :mod:`rtc.envs.reward`): the bounded reward in ``[0, dt]`` [s] of
    the true (not sensed) error and the clipped torque, 0 on a terminating step, and
    ``terminated`` also when a joint leaves the working range (``info["out_of_range"]``
    says which).

    Termination: ``terminated`` when the state diverges: a non-finite angle or
    rate, a rate beyond ``rate_limit`` (default ``rtc.simulation.closed_loop.DEFAULT_RATE_LIMIT``)
    or a MuJoCo bad-state warning; ``info["divergence"]`` then says why, and
    ``step()`` raises ScenarioError until ``reset()``. ``truncated`` comes from the
    ``max_episode_steps`` of the registration (``gymnasium.make("rtc/ArmOnVessel-v0")``;
    the task ids also refuse ``step()`` after truncation; see :mod:`rtc.envs`).

    Info, ``info="lean"`` (default): ``t`` time of the observation [s] (and
    ``divergence``). ``info="full"`` adds (new arrays every call): ``joint_error``
    ``e = r - q`` of the observation (2,) [rad]; ``tool_tip_error`` the tool tip's
    position at the reference minus its position at ``q`` (3,) [m], in the deck frame
    (:func:`tool_tip_position`; link 2's end point, the model's ``tool_tip`` site);
    ``tool_tip_distance`` its length [m]; ``reference_acc`` reference accelerations
    (2,) [rad/s^2]; ``gravity_torque`` ``G(q) = [0, G2(psi)]``, ``G2 = -kappa cos(psi + phi)`` (2,) [N m], the torque
    that holds the arm still against its unbalance: add it to the action to
    compensate; ``gravity_torque_hold``, the same at the angle predicted for the
    middle of the coming control period, ``psi + psi_dot dt / 2``: the held torque
    that best cancels G2 over the period (the unbalance compensation of
    :class:`rtc.control.controllers.ServoController`);
    ``tau`` the torque applied over the last period (2,) [N m] and ``tau_dist``
    the disturbance of its last physics step (2,) [N m] (zero after reset);
    ``base_ref`` the prescribed vessel motion (4,) [m, rad].

    Args (keyword-only; the signal and initial-state ones can be overridden per
    episode through ``reset(options=...)``, see :data:`RESET_OPTIONS`):
        references: reference angles [rad]: :class:`rtc.simulation.signals.JointSignals`, its
            dict form, or any object with ``evaluate(t) -> (value, d1, d2)`` each
            (n, 2); zero when None.
        disturbances: Eq. 3 joint-torque disturbances [N m], same forms; zero when None.
        sea: vessel motion: an :mod:`rtc.sea.waves` profile or its dict form
            (:func:`rtc.sea.sea_table.from_dict`); an ``"irregular"`` dict without ``seed``
            draws its seed from ``self.np_random`` at each reset. Still when None.
        model_params: :data:`rtc.plant.model.PARAMETERS` overrides (e.g. ``{"link2_mass": 20.0}``).
        q0, qd0: initial arm angles [rad] and rates [rad/s].
        torque_limit: action bound [N m], a number or a pair (tau1, tau2).
        frame_skip: physics steps per control period (default ``DEFAULT_FRAME_SKIP = 1``).
        rate_limit: joint rate [rad/s] beyond which the episode terminates.
        render_mode: ``None`` or ``"rgb_array"``.
        width, height: frame size [pixels] of :meth:`render` (default
            ``DEFAULT_RENDER_WIDTH`` x ``DEFAULT_RENDER_HEIGHT`` = 640 x 480).
        camera: model camera of :meth:`render` (``"overview"`` or ``"side"``).
        info: ``"lean"`` or ``"full"`` (:data:`INFO_MODES`).
        action_mode: ``"torque"``, ``"normalized"`` or ``"residual"`` (see Action).
        baseline: with ``"residual"``: a baseline name of :data:`rtc.envs.baselines.BASELINES`
            (default: the task's best, ``"pid"`` off a task, :func:`rtc.envs.baselines.default_baseline`;
            designed for the constructor's ``sea``, see
            :func:`rtc.envs.baselines.baseline_controller`) or a controller object
            (``update(t, q, qd, r, rd, rdd) -> tau`` [N m], ``reset()``), reset with
            each episode.
        divergence_penalty: reward [rad^2] subtracted on the step that terminates
            (default 0), so that diverging never pays. Not with ``task_reward``.
        realistic, sensors, motors, friction, compliance: the realistic plant
            (:mod:`rtc.plant.realism`): ``realistic=True`` turns on the PUMA 560 defaults; each part
            is a spec object, a dict of its scenario table's keys (``{"enabled": False}``: off) or
            True. With ``compliance`` (on under ``realistic``) the joints are two-mass drives: the
            sensors read the motor rotors, the observation's true-state angles stay the links'.
        task_reward: None (the squared error above), an :class:`rtc.envs.reward.TaskReward`
            or its dict form: the benchmark's bounded reward and working-range termination.
        task: the benchmark task id this env is (set by its registration): ``residual``'s
            default baseline is then that task's best classical baseline.
        randomize_initial: every episode's default for the reset option of that name (None:
            no perturbation).
        pointing_target: a world direction (3,) (x forward, y to port, z up): the references are
            then the joint angles that point link 2 along it on the **true** hull attitude of
            the episode's sea (the sea's prescribed motion, which the base servos follow within
            1e-7 rad; no MRU) (:class:`rtc.envs.world_pointing.PointingReferences`; the pointing
            tasks). Not with ``references``.

    Raises:
        ScenarioError, SignalError, ModelError (all ``ValueError``): a bad option,
        named in the message.

    Plugging in a controller of :mod:`rtc.control.controllers` (``update(t, q, qd, r, rd,
    rdd) -> tau``) with the unbalance compensation done through the action::

        import gymnasium, rtc.envs
        from rtc.control.controllers import imp_servo
        from rtc.envs import ControllerPolicy, rollout

        env = gymnasium.make("rtc/ArmOnVessel-v0", references={"psi": {"type": "step",
                             "amplitude": 0.2}})
        ctrl = imp_servo(env.unwrapped.arm.constants, w0=1.0, compensation=None)
        run = rollout(env, ControllerPolicy(ctrl, gravity_compensation=True), steps=5000)
        log = run.to_log()        # an rtc.simulation.closed_loop.Log: rtc.outputs.render.render_video(arm, log, ...)

    or by hand: ``obs, info = env.reset(seed=0)``, then per step
    ``tau = ctrl.update(info["t"], obs[OBS["q"]], obs[OBS["qd"]], obs[OBS["r"]],
    obs[OBS["rd"]], info["reference_acc"]) + info["gravity_torque_hold"]`` and
    ``obs, reward, terminated, truncated, info = env.step(tau)``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 1000.0}

    def __init__(self, *, references: Any = None, disturbances: Any = None, sea: Any = None,
                 model_params: Mapping[str, Any] | None = None, q0: npt.ArrayLike = (0.0, 0.0),
                 qd0: npt.ArrayLike = (0.0, 0.0), torque_limit: float | npt.ArrayLike = DEFAULT_TORQUE_LIMIT,
                 frame_skip: int = DEFAULT_FRAME_SKIP, rate_limit: float = DEFAULT_RATE_LIMIT,
                 render_mode: str | None = None, width: int = DEFAULT_RENDER_WIDTH,
                 height: int = DEFAULT_RENDER_HEIGHT, camera: str | int = _render.DEFAULT_CAMERA,
                 info: str = "lean", action_mode: str = "torque", baseline: Any = None,
                 divergence_penalty: float = 0.0, realistic: bool = False, sensors: Any = None,
                 motors: Any = None, friction: Any = None, compliance: Any = None, task_reward: Any = None,
                 task: str | None = None, randomize_initial: Any = None,
                 pointing_target: npt.ArrayLike | None = None) -> None:
        self.task_reward = TaskReward.from_value(task_reward)
        self.pointing_target = _pointing_target(pointing_target)
        if self.pointing_target is not None and references is not None:
            raise ScenarioError("pointing_target makes the references (the inverse kinematics of the hull "
                                "attitude): give references or pointing_target, not both")
        if task is not None and not isinstance(task, str):
            raise ScenarioError(f"task must be a benchmark task id (rtc.envs.TASKS) or None, got {task!r}")
        self.task = task
        self.realism = _realism(realistic, sensors, motors, friction, compliance)
        if self.realism.on:  # friction's viscous part is the joint damping, the motors' rotor its armature
            model_params = realism_.model_overrides("model_params", self.realism, dict(model_params or {}))
            model_params.update(realism_.drive_overrides(self.realism))  # the two-mass drives (compliance)
        self.arm = _arm(model_params)
        self.model, self.data = self.arm.model, self.arm.make_data()
        if isinstance(frame_skip, bool) or not isinstance(frame_skip, (int, np.integer)) \
                or frame_skip < 1:
            raise ScenarioError(f"frame_skip must be an integer >= 1 (physics steps of "
                                f"{self.arm.timestep} s per control period), got {frame_skip!r}")
        self.frame_skip = int(frame_skip)
        self.dt = self.frame_skip * self.arm.timestep
        self._half_dt = 0.5 * self.dt
        limit = finite_array("torque_limit", torque_limit, error=ScenarioError)
        if limit.shape not in ((), (2,)) or not np.all(limit > 0):
            raise ScenarioError(f"torque_limit must be a positive number or pair (tau1, tau2) "
                                f"[N m], got {torque_limit!r}")
        self.torque_limit = np.broadcast_to(limit, (2,)).copy()
        self.rate_limit = finite_float("rate_limit", rate_limit, error=ScenarioError, positive=True)
        self._defaults = {
            "references": _joint_signals("references", references),
            "disturbances": _joint_signals("disturbances", disturbances),
            "sea": _sea(sea), "q0": _pair("q0", q0), "qd0": _pair("qd0", qd0),
            "randomize_initial": _randomize(randomize_initial),
        }
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ScenarioError(f"render_mode must be None or one of "
                                f"{self.metadata['render_modes']}, got {render_mode!r}")
        self.render_mode = render_mode
        self.width, self.height = _render.check_frame_size(self.model, width, height)
        self.camera = _render.camera_id(self.model, camera)  # the GL context is made at render()
        self.metadata = {**type(self).metadata, "render_fps": 1.0 / self.dt}
        if action_mode not in ACTION_MODES:
            raise ScenarioError(f"action_mode must be one of {list(ACTION_MODES)}, got {action_mode!r}")
        if baseline is not None and action_mode != "residual":
            raise ScenarioError(f"baseline is the controller of action_mode='residual', got it with "
                                f"action_mode={action_mode!r}")
        self.action_mode = action_mode
        self.divergence_penalty = finite_float("divergence_penalty", divergence_penalty,
                                               error=ScenarioError, nonnegative=True)
        if self.task_reward is not None and self.divergence_penalty:
            raise ScenarioError(f"divergence_penalty={self.divergence_penalty:g} goes with the squared-error "
                                f"reward; task_reward's returns are >= 0 and a termination forfeits the rest")
        self.baseline = self._baseline(baseline) if action_mode == "residual" else None
        bound = np.ones(2) if action_mode == "normalized" else self.torque_limit
        self.action_space = spaces.Box(-bound, bound, dtype=np.float64)
        self._scale0, self._scale1 = (float(x) for x in self.torque_limit)
        self._map = action_mode != "torque"  # "torque" pays one test of this flag per step
        self._last: np.ndarray | None = None  # residual: the observation the action answers
        try:
            tip = self.model.site(TOOL_TIP_SITE)
        except KeyError:
            raise ModelError(f"the model has no site {TOOL_TIP_SITE!r} (link 2's end point, for the "
                             f"tool-tip error); add one to link 2") from None
        self.tool_tip_length = float(np.linalg.norm(tip.pos))  # [m] from the shoulder (on the link axis)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(_OBS_SIZE,), dtype=np.float64)
        self._renderer: _render.Renderer | None = None
        self._sensors: JointSensors | None = None
        self._core: StepCore | None = None
        self._base_ref: tuple[int, np.ndarray] | None = None  # (chunk start, sea at its instants)
        self._kappa, self._phi = self.arm.constants.kappa, self.arm.constants.phi
        if info not in INFO_MODES:
            raise ScenarioError(f"info must be one of {list(INFO_MODES)}, got {info!r}")
        self.info_mode = info
        self._full = info == "full"
        self._buf = np.zeros(_OBS_SIZE + 1)  # the compiled step writes obs and reward here
        self._lo, self._hi = (float(-x) for x in self.torque_limit), (float(x) for x in self.torque_limit)
        self._lo0, self._lo1 = self._lo
        self._hi0, self._hi1 = self._hi

    # -- episode --------------------------------------------------------------------------
    def _episode(self, options: Mapping[str, Any] | None) -> dict[str, Any]:
        if options is None:
            options = {}
        if not isinstance(options, Mapping):
            raise ScenarioError(f"options must be a dict with keys among {list(RESET_OPTIONS)}, "
                                f"got {options!r}")
        unknown = [k for k in options if k not in RESET_OPTIONS]
        if unknown:
            hint = (" (model_params is a constructor argument: gymnasium.make(id, model_params=...))"
                    if "model_params" in unknown else "")
            raise ScenarioError(f"unknown reset option(s) {unknown}; valid options are "
                                f"{list(RESET_OPTIONS)}{hint}")
        checks: dict[str, Callable[[Any], Any]] = {
            "references": lambda v: _joint_signals("references", v),
            "disturbances": lambda v: _joint_signals("disturbances", v),
            "sea": _sea, "q0": lambda v: _pair("q0", v), "qd0": lambda v: _pair("qd0", v),
            "randomize_initial": _randomize,
        }
        return {**self._defaults, **{k: checks[k](v) for k, v in options.items()}}

    def reset(self, *, seed: int | None = None,
              options: Mapping[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode; returns ``(observation, info)``.

        Args:
            seed: seeds ``self.np_random``, the only source of randomness.
            options: per-episode overrides, keys among :data:`RESET_OPTIONS`:
                ``references``, ``disturbances``, ``sea``, ``q0``, ``qd0`` (as the
                constructor's) and ``randomize_initial``: ``True`` (scale
                ``DEFAULT_RANDOMIZE_SCALE``) or a scale s >= 0, adding U(-s, s) to
                each of q0 [rad] and qd0 [rad/s].

        Draws from ``self.np_random``, in this order: the seed of an unseeded
        irregular sea (one integer), then the initial-state perturbation (q0 then
        qd0, two values each), each only when asked for.
        """
        super().reset(seed=seed)
        ep = self._episode(options)
        sea = ep["sea"]
        if isinstance(sea, Mapping):
            sea = sea_table.from_dict({**sea, "seed": int(self.np_random.integers(0, 2**31 - 1))},
                                      where="sea")
        q0, qd0, s = ep["q0"], ep["qd0"], ep["randomize_initial"]
        if s > 0:
            q0 = q0 + self.np_random.uniform(-s, s, size=2)
            qd0 = qd0 + self.np_random.uniform(-s, s, size=2)
        if self.pointing_target is not None:  # link 2 along a world direction: r(t) from the true attitude
            if "references" in (options or {}):
                raise ScenarioError("reset option references: this env's references come from pointing_target")
            ep["references"] = PointingReferences(sea, self.pointing_target)
        self.references, self.disturbances, self.sea = ep["references"], ep["disturbances"], sea
        for name, v in zip(("theta_dot", "psi_dot"), qd0):
            if not abs(v) < self.rate_limit:
                raise ScenarioError(f"initial {name}={float(v):g} rad/s is beyond rate_limit={self.rate_limit:g} rad/s")
        self._core = StepCore(self.arm, self.data, references=ep["references"],
                              disturbances=ep["disturbances"], base=sea, substeps=self.frame_skip,
                              rate_limit=self.rate_limit, obs=self._buf, motors=self.realism.motors,
                              friction=self.realism.friction, clock=True)
        self._core.reset(q0, qd0)
        spec = self.realism.sensors
        if spec is not None:  # noise seeded from np_random (drawn last) when there is noise
            if any(spec.noise_rad):
                spec = dataclasses.replace(spec, seed=int(self.np_random.integers(0, 2**31 - 1)))
            a, d = self.arm, self.data  # the encoders: on the rotors with a two-mass drive (settled at reset)
            q_s, qd_s = (q0, qd0) if not a.compliant else (d.qpos[a.sensor_qpos].copy(), d.qvel[a.sensor_dof].copy())
            self._sensors = JointSensors(spec, self.dt, q_s, qd_s)
        self._base_ref = None
        self._ended = False
        self._qd_before = (float(qd0[0]), float(qd0[1]))
        obs = self._sense(self._python_obs(self._core.table_row(0)))
        if self.baseline is not None:
            self._last = obs.copy()
            reset_baseline = getattr(self.baseline, "reset", None)
            if reset_baseline is not None:
                reset_baseline()
        return obs, self._info((0.0, 0.0), np.zeros(2), 0, obs)

    def step(self, action: npt.ArrayLike) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Apply motor torques ``action`` [N m] for one control period (the step of
        :class:`rtc.simulation.stepping.StepCore`, shared with :class:`rtc.simulation.closed_loop.ClosedLoop`)."""
        core = self._core
        if core is None:
            raise ScenarioError("call reset() before step()")
        if self._ended:
            raise ScenarioError("the episode has terminated (the state diverged or a joint left the "
                                "working range): call reset() before step()")
        try:
            if isinstance(action, np.ndarray):
                if action.shape != (2,):
                    raise ValueError
                a0, a1 = action.tolist()  # Python numbers: 0.1 us, where iterating the array takes 0.8
            else:
                a0, a1 = action
            a0, a1 = float(a0), float(a1)
        except (TypeError, ValueError):
            raise ScenarioError(f"action must be two finite torques [tau1, tau2] [N m], got {action!r}") from None
        if not (math.isfinite(a0) and math.isfinite(a1)):
            raise ScenarioError(f"action must be two finite torques [tau1, tau2] [N m], got {action!r}")
        if self._map:  # "normalized", "residual": the action as a torque [N m]
            a0, a1 = self._torque(a0, a1)
        # saturation (comparisons: builtin min/max cost 0.5 us of a 15 us step)
        lo0, lo1, hi0, hi1 = self._lo0, self._lo1, self._hi0, self._hi1
        if a0 > hi0:
            a0 = hi0
        elif a0 < lo0:
            a0 = lo0
        if a1 > hi1:
            a1 = hi1
        elif a1 < lo1:
            a1 = lo1
        tau = (a0, a1)
        tab = core.tables
        row = core.k - tab.k0
        if row >= tab.k1 - tab.k0:
            row = core.table_row(core.k)
            tab = core.tables
        why = None
        try:
            status = core.apply(tau, row)
            if status == 2 or status == 5:  # BAD_RATE, CLOCK (rtc/_core.h): the full check says which
                core.check(previous=self._qd_before)
        except Diverged as exc:
            why, status = exc.message, -1
        if status == 0 and core.compiled is not None:
            buf = self._buf
            obs = buf[:_OBS_SIZE].copy()
            reward = buf.item(_OBS_SIZE)  # Python floats: item() is cheaper than indexing or tolist()
            self._qd_before = (obs.item(2), obs.item(3))
        else:  # the next reference row is in the next chunk, or the Python step, or diverged
            obs = self._python_obs(core.table_row(core.k))
            e0, e1 = obs[4] - obs[0], obs[5] - obs[1]
            reward = -(e0 * e0 + e1 * e1)
            self._qd_before = (obs[2], obs[3])
        out = None
        if self.task_reward is not None:  # the bounded reward of the true state
            reward, out = self._task_outcome(obs, tau)
            if why is not None:
                reward = 0.0
            elif out:
                out = self._out_of_range_message(obs)
        if self._sensors is not None:  # the observation is what the sensors give (reward: true)
            obs = self._sense(obs)
        if self._full:
            dist = tab.dist[(row + 1) * self.frame_skip - 1] if why is None else _ZERO2
            info = self._info(tau, dist, core.k, obs)
        else:
            info = {"t": core.k * self.dt}
        if why is not None:
            info["divergence"] = why
            self._ended = True
            reward -= self.divergence_penalty
        elif out:
            info["out_of_range"] = out
            self._ended = True
        if self.baseline is not None:
            self._last = obs.copy()
        return obs, reward, why is not None or bool(out), False, info

    def _task_outcome(self, obs: np.ndarray, tau: Any) -> tuple[float, bool]:
        """``task_reward``'s (reward [s], out of range) for the true observation ``obs`` after a step
        that applied ``tau`` [N m] (one row of what the vector env computes for all at once)."""
        reward, out = self.task_reward(obs[0:2], obs[4:6], np.asarray(tau, dtype=np.float64),
                                       self.torque_limit, self.dt)
        return float(reward), bool(out)

    def _out_of_range_message(self, obs: np.ndarray) -> str:
        lim, c = self.task_reward.working_range_rad, self.task_reward.working_center_rad
        off = [f"{n}={float(v):.6g} rad" for n, v, m in zip(("theta", "psi"), obs[0:2], c) if not abs(v - m) <= lim]
        centre = "|q|" if c == (0.0, 0.0) else f"|q - ({c[0]:.6g}, {c[1]:.6g})|"
        return f"{', '.join(off)} left the working range {centre} <= {lim:g} rad"

    def _torque(self, a0: float, a1: float) -> tuple[float, float]:
        """The torques [N m] an action of ``"normalized"`` or ``"residual"`` mode asks for."""
        if self.baseline is None:  # normalized
            return a0 * self._scale0, a1 * self._scale1
        core, o = self._core, self._last
        rdd = core.tables.refs[core.table_row(core.k), 4:6]
        tau = self.baseline.update(core.k * self.dt, o[0:2], o[2:4], o[4:6], o[6:8], rdd)
        return float(tau[0]) + a0, float(tau[1]) + a1

    def _baseline(self, baseline: Any) -> Any:
        """The residual mode's controller: a baseline name designed for the default sea, or as given."""
        if baseline is None or isinstance(baseline, str):
            from rtc.envs.baselines import baseline_controller  # imports control (the design) when asked
            from rtc.envs.baselines import default_baseline

            sea = self._defaults["sea"]
            if isinstance(sea, Mapping):  # an unseeded irregular sea: its spectrum is what counts
                sea = sea_table.from_dict({**sea, "seed": 0}, where="sea")
            if baseline is None:
                baseline = default_baseline(self.task)
            return baseline_controller(baseline, self.arm, sea, dt=self.dt, task=self.task)
        if not callable(getattr(baseline, "update", None)):
            raise ScenarioError(f"baseline must be a baseline name or a controller with update(t, q, qd, "
                                f"r, rd, rdd) -> tau, got {baseline!r}")
        return baseline

    def _sense(self, obs: np.ndarray) -> np.ndarray:
        """``obs`` with the true angles and rates replaced by the joint sensors' outputs."""
        if self._sensors is not None:
            a, d = self.arm, self.data
            if a.compliant:  # the encoders read the rotors (the motor shafts), not the links
                q_m, qd_m = self._sensors.measure(d.qpos[a.sensor_qpos], d.qvel[a.sensor_dof])
            else:
                q_m, qd_m = self._sensors.measure(obs[0:2], obs[2:4])
            obs[0:2], obs[2:4] = q_m, qd_m
        return obs

    def _python_obs(self, i: int) -> np.ndarray:
        """The observation built in Python (at reset, chunk edges and without the compiled step)."""
        arm, d, ref = self.arm, self.data, self._core.tables.refs[i]
        return np.concatenate([d.qpos[arm.arm_qpos], d.qvel[arm.arm_dof], ref[0:4], d.qpos[arm.base_qpos],
                               d.qvel[arm.base_dof]])

    def _info(self, tau: tuple[float, float], dist: np.ndarray, k: int, obs: np.ndarray) -> dict[str, Any]:
        """The step's info: ``{"t"}``, or every key of the class docstring with ``info="full"``."""
        if not self._full:
            return {"t": k * self.dt}
        arm, d, core = self.arm, self.data, self._core
        i = core.table_row(k)
        tab = core.tables
        if self._base_ref is None or self._base_ref[0] != tab.k0:
            self._base_ref = (tab.k0, self.sea.evaluate(tab.tc)[0])
        psi, psid = d.qpos[arm.arm_qpos[1]], d.qvel[arm.arm_dof[1]]
        kappa, phi = self._kappa, self._phi
        q, r = obs[0:2], obs[4:6]
        tip = tool_tip_position(np.stack([r, q]), self.tool_tip_length)
        tip_error = tip[0] - tip[1]
        return {"t": k * self.dt, "joint_error": r - q, "tool_tip_error": tip_error,
                "tool_tip_distance": float(math.sqrt(tip_error @ tip_error)),
                "reference_acc": tab.refs[i, 4:6].copy(),
                "gravity_torque": np.array([0.0, unbalance_hold(kappa, phi, psi, 0.0, 0.0)]),
                "gravity_torque_hold": np.array([0.0, unbalance_hold(kappa, phi, psi, psid, self._half_dt)]),
                "tau": np.array(tau), "tau_dist": np.array(dist), "base_ref": self._base_ref[1][i].copy()}

    # -- rendering ------------------------------------------------------------------------
    def render(self) -> np.ndarray | None:
        """The current pose as an RGB image (height, width, 3), uint8, in ``"rgb_array"`` mode."""
        if self.render_mode is None:
            gymnasium.logger.warn("render() called without a render_mode; make the environment "
                                  "with render_mode='rgb_array'")
            return None
        if self._renderer is None:
            self._renderer = _render.Renderer(self.arm, width=self.width, height=self.height,
                                              camera=self.camera)
        arm, d = self.arm, self.data
        return self._renderer.frame(d.qpos[arm.arm_qpos], d.qpos[arm.base_qpos])

    def close(self) -> None:
        """Free the renderer; safe to call twice."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


# --------------------------------------------------------------------------- plugging in controllers

class ControllerPolicy:
    """An rtc controller (``update(t, q, qd, r, rd, rdd) -> tau``, ``reset()``) as a policy.

    ``policy(observation, info) -> action`` calls the controller with the observed
    state and reference at the start of the control period; with
    ``gravity_compensation`` it adds ``info["gravity_torque_hold"]``, which is what
    ``compensation="unbalance"`` of :class:`rtc.control.controllers.ServoController` adds
    (so ``imp_servo(c, ..., compensation=None)`` with ``gravity_compensation=True``
    runs the same loop as ``imp_servo(c, ...)`` without).
    """

    def __init__(self, controller: Any, *, gravity_compensation: bool = False) -> None:
        if not callable(getattr(controller, "update", None)):
            raise ScenarioError(f"controller must have update(t, q, qd, r, rd, rdd), got {controller!r}")
        self.controller = controller
        self.gravity_compensation = bool(gravity_compensation)

    def reset(self) -> None:
        """Reset the controller's state (called by :func:`rollout` after ``env.reset``)."""
        reset = getattr(self.controller, "reset", None)
        if reset is not None:
            reset()

    def __call__(self, observation: np.ndarray, info: Mapping[str, Any]) -> np.ndarray:
        o = observation
        tau = np.array(self.controller.update(info["t"], o[OBS["q"]], o[OBS["qd"]], o[OBS["r"]],
                                              o[OBS["rd"]], info.get("reference_acc")), dtype=np.float64)
        if self.gravity_compensation:
            if "gravity_torque_hold" not in info:
                raise ScenarioError("gravity_compensation=True reads info['gravity_torque_hold']: make "
                                    "the env with info='full'")
            tau += info["gravity_torque_hold"]
        return tau


@dataclass
class Rollout:
    """What :func:`rollout` recorded; row i of ``observations``/``t`` is the state after i steps.

    Attributes:
        t: observation times, shape (n + 1,) [s].
        observations: shape (n + 1, 16) (layout: :data:`OBSERVATION_LAYOUT`).
        actions: the policy's actions, (n, 2) [N m] (before clipping).
        rewards: (n,) [rad^2].
        infos: the n + 1 info dicts.
        terminated, truncated: how the episode ended (both False: ``steps`` ran out).
        dt: control period [s].
    """

    t: np.ndarray
    observations: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    infos: list[dict[str, Any]] = field(repr=False)
    terminated: bool
    truncated: bool
    dt: float

    def to_log(self) -> Log:
        """The run as an :class:`rtc.simulation.closed_loop.Log` (for :mod:`rtc.outputs.metrics`, :mod:`rtc.outputs.io`, :mod:`rtc.outputs.render`);
        needs the env's ``info="full"``."""
        o, infos = self.observations, self.infos
        if infos and "tau" not in infos[0]:
            raise ScenarioError("Rollout.to_log needs the torques and vessel motion of info='full': "
                                "make the env with info='full'")
        return Log(t=self.t.copy(), q=o[:, OBS["q"]].copy(), qd=o[:, OBS["qd"]].copy(),
                   r=o[:, OBS["r"]].copy(), tau=np.array([i["tau"] for i in infos]),
                   tau_dist=np.array([i["tau_dist"] for i in infos]),
                   base=o[:, OBS["base_q"]].copy(), base_ref=np.array([i["base_ref"] for i in infos]),
                   meta={"source": "rtc.envs.ArmOnVessel", "control_period": self.dt,
                         "log_period": self.dt, "terminated": self.terminated,
                         "truncated": self.truncated})


def rollout(env: gymnasium.Env, policy: Callable[[np.ndarray, Mapping[str, Any]], npt.ArrayLike], *,
            steps: int, seed: int | None = None, options: Mapping[str, Any] | None = None) -> Rollout:
    """Run ``policy(observation, info) -> action`` for at most ``steps`` control periods.

    Resets ``env`` (with ``seed`` and ``options``), then calls ``policy.reset()`` if
    the policy has one, and stops early when the episode terminates or is
    truncated. Wrap an observation-only policy ``pi`` as ``lambda obs, info: pi(obs)``.
    """
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 0:
        raise ScenarioError(f"steps must be an integer >= 0, got {steps!r}")
    obs, info = env.reset(seed=seed, options=options)
    reset = getattr(policy, "reset", None)
    if reset is not None:
        reset()
    observations, infos, actions, rewards = [obs], [info], [], []
    terminated = truncated = False
    for _ in range(int(steps)):
        action = np.array(policy(obs, info), dtype=np.float64)
        obs, reward, terminated, truncated, info = env.step(action)
        observations.append(obs)
        infos.append(info)
        actions.append(action)
        rewards.append(reward)
        if terminated or truncated:
            break
    return Rollout(t=np.array([i["t"] for i in infos]), observations=np.array(observations),
                   actions=np.array(actions).reshape(-1, 2), rewards=np.array(rewards),
                   infos=infos, terminated=bool(terminated), truncated=bool(truncated),
                   dt=float(getattr(env.unwrapped, "dt", math.nan)))
