"""Driving the vessel base along a prescribed motion profile.

Each base joint (``heave``, ``roll``, ``pitch``, ``yaw``) carries a very large
armature ``A`` and an affine servo actuator whose force is

    f = A (u - kp q - kd qdot),

computed by MuJoCo itself at every integrator stage. With the control
``u = qdd_ref + kp q_ref + kd qd_ref`` the base obeys
``e'' + kd e' + kp e = (reaction of the arm and hull) / A``, so the prescribed
motion is followed to about ``|reaction| / (A kp)`` while the arm feels the
true base kinematics. Nothing of the arm's state is ever written.

The reference is sampled at the middle of each physics step, which cancels the
first-order error of holding ``u`` constant across the step.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np
import numpy.typing as npt

from rtc.errors import ModelError
from rtc.model import ArmModel
from rtc.validation import finite_float



class BaseProfile(Protocol):
    """Anything that gives base motion (q, qd, qdd), each shape (n, 4), in BASE_DOFS order."""

    def evaluate(self, t: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...


def servo_gains(arm: ArmModel) -> tuple[float, float]:
    """The base servo's (kp, kd) [1/s^2, 1/s], read from the model's actuators.

    Raises:
        ModelError: if the base actuators disagree or are not of the form A (u - kp q - kd qdot).
    """
    m = arm.model
    gains = set()
    for act, dof in zip(arm.base_actuators, arm.base_dof):
        a = float(m.actuator_gainprm[act, 0])
        if not a > 0 or a != float(m.dof_armature[dof]):
            raise ModelError(f"base servo {m.actuator(act).name!r} must have gainprm[0] equal to "
                             f"its joint's armature ({float(m.dof_armature[dof])}), got {a}")
        gains.add((-float(m.actuator_biasprm[act, 1]) / a, -float(m.actuator_biasprm[act, 2]) / a))
    if len(gains) != 1:
        raise ModelError(f"the base servos must share one (kp, kd), got {sorted(gains)}")
    return gains.pop()


def configure_base_servo(arm: ArmModel, *, bandwidth: float) -> tuple[float, float]:
    """Retune the base actuators to a critically damped servo of ``bandwidth`` [rad/s].

    The gain uses each joint's own armature, so the model file stays the one source.

    Returns:
        (kp, kd) [1/s^2, 1/s].
    """
    w = finite_float("bandwidth", bandwidth, error=ModelError, positive=True)
    dt = arm.timestep
    if w * dt > 0.5:
        raise ModelError(f"bandwidth={w} rad/s is too stiff for timestep={dt} s; "
                         f"use bandwidth <= {0.5 / dt:g} rad/s")
    kp, kd = w * w, 2.0 * w
    m = arm.model
    for act, dof in zip(arm.base_actuators, arm.base_dof):
        a = float(m.dof_armature[dof])
        if not a > 0:
            raise ModelError(f"base joint dof {dof} needs a large positive armature, got {a}")
        m.actuator_gainprm[act, 0] = a
        m.actuator_biasprm[act, :3] = (0.0, -a * kp, -a * kd)
    return kp, kd


def base_controls(profile: BaseProfile, t: np.ndarray, dt: float, kp: float, kd: float,
                  out: np.ndarray | None = None) -> np.ndarray:
    """Servo controls u for the physics steps starting at times ``t`` [s], shape (n, 4).

    u = qdd_ref + kp q_ref + kd qd_ref, sampled at ``t + dt/2``.
    """
    q, qd, qdd = profile.evaluate(np.asarray(t, dtype=float) + 0.5 * dt)
    if out is None:
        out = np.empty_like(q)
    np.multiply(q, kp, out=out)
    out += kd * qd
    out += qdd
    return out


def set_base_state(arm: ArmModel, data, profile: BaseProfile, t: float = 0.0) -> None:
    """Place the base on the profile at time ``t`` (initial condition only)."""
    q, qd, _ = profile.evaluate(np.array([t]))
    data.qpos[arm.base_qpos] = q[0]
    data.qvel[arm.base_dof] = qd[0]


def servo_error_bound(arm: ArmModel, kp: float, reaction: float) -> float:
    """Rough steady tracking error |reaction| / (A kp) [m or rad] for a reaction force [N or N m]."""
    a = float(np.min(arm.model.dof_armature[arm.base_dof]))
    return abs(reaction) / (a * kp) if a > 0 and kp > 0 else math.inf
