"""The model check: MuJoCo against the analytical model of the paper's Eq. 1-4.

Each check runs MuJoCo and an independent reference (the closed forms in
:mod:`rtc.plant.dynamics`, scipy's ``solve_ivp``, energy, finite differences) and
returns the largest discrepancy it saw. :func:`check_model` runs them all on
several parameter sets and says whether every bound holds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np
import scipy.integrate

from rtc.plant import dynamics
from rtc.plant.model import ArmModel

#: Parameter sets the check covers besides the default PUMA 560 one.
PARAMETER_SETS: dict[str, dict[str, Any]] = {
    "puma560": {},
    "phi30": {"unbalance_angle": math.radians(30.0)},
    "heavy_link2": {"link2_mass": 45.0, "com_radius": 0.15, "link2_inertia": (0.4, 1.6, 1.5)},
    "armature_damped": {"armature": (0.2, 0.3), "damping": (0.5, 0.8), "unbalance_angle": -0.4,
                        "link1_inertia": 1.2},
}

#: Bounds the check enforces (issue 2).
BOUNDS = {
    "mass_matrix": 1e-9,      # relative
    "bias": 1e-9,             # relative
    "trajectory": 1e-6,       # rad
    "energy": 1e-8,           # relative to the peak kinetic energy
    "linearization": 1e-6,    # relative, (A, B) of Eq. 4 against finite differences
}
#: Bound on the stick-slip friction model's error against the exact solution [rad] (issue 13).
FRICTION_BOUND = 1e-5

#: Initial arm states (theta, psi, theta_dot, psi_dot) [rad, rad/s] for free-motion runs.
FREE_MOTION_STATES = np.array([
    [0.0, 0.0, 0.0, 0.0],
    [0.3, -0.6, 1.5, 0.0],
    [-1.0, 1.2, -0.8, 2.0],
    [2.0, -1.4, 3.0, -1.0],
])

#: The mount point [m] (ship axes: x forward, y to starboard, z down) of the 6-DOF-base check:
#: off the reference point on every axis. (The servoed hull yields |reaction| / (A kp) to the
#: arm's reactions, which grow with the lever arm: at (20, 5, -6) m it tilts 3e-10 rad, and the
#: free swing, sensitive to its start, departs from DOP853 by 6e-6 rad in 5 s; here 5.6e-7.)
SIX_DOF_MOUNT = (5.0, 2.0, -3.0)

#: Operating points (theta*, psi*) [rad] for the linearisation check.
OPERATING_POINTS = ((0.0, 0.0), (0.5, 0.3), (-1.0, 1.2), (2.0, -0.7))


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


def _random_states(rng: np.random.Generator, n: int) -> np.ndarray:
    """n states (theta, psi, theta_dot, psi_dot), angles over a full turn, rates up to 5 rad/s."""
    return np.column_stack([rng.uniform(-math.pi, math.pi, (n, 2)), rng.uniform(-5.0, 5.0, (n, 2))])


def mass_and_bias_errors(arm: ArmModel, *, n_states: int = 1000, seed: int = 0) -> tuple[float, float]:
    """Largest relative errors of MuJoCo's arm mass matrix and bias forces against Eq. 1.

    The vessel stands still and upright; MuJoCo's bias ``qfrc_bias`` (Coriolis,
    centrifugal, gravity) plus its passive damping is compared with N + G + b qd.
    Relative to the largest magnitude of the analytical quantity over all states.
    """
    m, d, c = arm.model, arm.make_data(), arm.constants
    full = np.zeros((m.nv, m.nv))
    ia, ja = np.ix_(arm.arm_dof, arm.arm_dof)
    states = _random_states(np.random.default_rng(seed), n_states)
    mass_mj, mass_an, bias_mj, bias_an = [], [], [], []
    for x in states:
        mujoco.mj_resetData(m, d)
        arm.set_arm_state(d, x[:2], x[2:])
        mujoco.mj_forward(m, d)
        mujoco.mj_fullM(m, d, full)
        mass_mj.append(full[ia, ja].copy())
        mass_an.append(dynamics.mass_matrix(c, x[:2]))
        bias_mj.append(d.qfrc_bias[arm.arm_dof] - d.qfrc_passive[arm.arm_dof])
        bias_an.append(dynamics.bias(c, x[:2], x[2:]))
    return _rel(np.array(mass_mj), np.array(mass_an)), _rel(np.array(bias_mj), np.array(bias_an))


def simulate_free_motion(arm: ArmModel, x0: np.ndarray, duration: float) -> tuple[np.ndarray, np.ndarray]:
    """Unactuated arm motion from x0 = (theta, psi, theta_dot, psi_dot) with MuJoCo.

    On the vessel model the base servos hold a still sea. Returns (t, q) with q
    of shape (n, 2) [rad], sampled every physics step.
    """
    m, d = arm.model, arm.make_data()
    arm.set_arm_state(d, x0[:2], x0[2:])
    n = int(round(duration / arm.timestep))
    t, q = np.empty(n + 1), np.empty((n + 1, 2))
    t[0], q[0] = 0.0, x0[:2]
    base_drift = 0.0
    for k in range(1, n + 1):
        mujoco.mj_step(m, d)
        t[k], q[k] = d.time, d.qpos[arm.arm_qpos]
        if arm.base_qpos.size:
            base_drift = max(base_drift, float(np.max(np.abs(d.qpos[arm.base_qpos]))))
    simulate_free_motion.last_base_drift = base_drift
    return t, q


def reference_free_motion(c: dynamics.ArmConstants, x0: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The same motion from scipy's DOP853 on Eq. 1 (rtol = atol = 1e-12); returns q (n, 2)."""
    x0p = np.array([x0[0], x0[2], x0[1], x0[3]])  # paper order (theta, theta_dot, psi, psi_dot)
    sol = scipy.integrate.solve_ivp(lambda _t, x: dynamics.state_derivative(c, x, (0.0, 0.0)),
                                    (t[0], t[-1]), x0p, method="DOP853", t_eval=t,
                                    rtol=1e-12, atol=1e-12)
    return sol.y[[0, 2]].T


def trajectory_error(arm: ArmModel, *, duration: float = 5.0,
                     states: np.ndarray = FREE_MOTION_STATES) -> float:
    """Largest |q_mujoco - q_scipy| [rad] over the free-motion runs."""
    worst = 0.0
    for x0 in states:
        t, q = simulate_free_motion(arm, x0, duration)
        worst = max(worst, float(np.max(np.abs(q - reference_free_motion(arm.constants, x0, t)))))
    return worst


def energy_drift(arm: ArmModel, *, duration: float = 10.0,
                 x0: np.ndarray = FREE_MOTION_STATES[2]) -> float:
    """max |E(t) - E(0)| / max KE over an undamped free motion, from MuJoCo's own energy.

    Needs a fixed-base, undamped model (the base servos and friction do work).
    """
    if not arm.fixed_base or any(arm.constants.damping):
        raise ValueError("energy_drift needs ArmModel(fixed_base=True) with damping (0, 0)")
    m, d = arm.model, arm.make_data()
    m.opt.enableflags |= int(mujoco.mjtEnableBit.mjENBL_ENERGY)
    arm.set_arm_state(d, x0[:2], x0[2:])
    mujoco.mj_forward(m, d)
    n = int(round(duration / arm.timestep))
    e = np.empty(n + 1)
    ke = np.empty(n + 1)
    e[0], ke[0] = d.energy.sum(), d.energy[1]
    for k in range(1, n + 1):
        mujoco.mj_step(m, d)
        mujoco.mj_energyPos(m, d)
        mujoco.mj_energyVel(m, d)
        e[k], ke[k] = d.energy.sum(), d.energy[1]
    m.opt.enableflags &= ~int(mujoco.mjtEnableBit.mjENBL_ENERGY)
    return float(np.max(np.abs(e - e[0])) / np.max(ke))


def oscillation_summary(arm: ArmModel, *, duration: float = 10.0) -> dict[str, float]:
    """Release the arm horizontal (psi = 0) at rest: it swings about psi_eq = pi/2 - phi.

    Returns the number of crossings of psi_eq, the swing amplitude at start and end
    [rad] and the measured period [s]; the unbalance alone makes it oscillate (Sec. II-A).
    """
    t, q = simulate_free_motion(arm, np.zeros(4), duration)
    dev = q[:, 1] - (0.5 * math.pi - arm.constants.phi)
    crossings = np.flatnonzero(np.signbit(dev[1:]) != np.signbit(dev[:-1]))
    half = len(t) // 2
    period = float(2.0 * np.mean(np.diff(t[crossings]))) if len(crossings) > 2 else math.nan
    return {"crossings": int(len(crossings)), "amplitude_first_half": float(np.ptp(dev[:half]) / 2),
            "amplitude_second_half": float(np.ptp(dev[half:]) / 2), "period": period}


def _accelerations(arm: ArmModel, data: mujoco.MjData, x: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """MuJoCo's paper-order state derivative (theta_dot, theta_dd, psi_dot, psi_dd) at x."""
    arm.set_arm_state(data, x[[0, 2]], x[[1, 3]])
    data.ctrl[arm.arm_actuators] = tau
    mujoco.mj_forward(arm.model, data)
    qdd = data.qacc[arm.arm_dof]
    return np.array([x[1], qdd[0], x[3], qdd[1]])


def linearization_error(arm: ArmModel, *, points=OPERATING_POINTS, eps: float = 1e-6) -> float:
    """Largest relative error of a finite-difference linearisation of MuJoCo against Eq. 4.

    At each (theta*, psi*) with tau* applied, central differences (step ``eps``) of
    MuJoCo's forward dynamics (``mj_forward``'s ``qacc``) in the paper's state
    (theta, theta_dot, psi, psi_dot) and input (tau1, tau2) give (A, B), compared
    with :func:`rtc.plant.dynamics.linearize`. (``mjd_transitionFD`` does not support the
    RK4 integrator the model uses.) Relative to the largest entry of each matrix.
    """
    m, d, c = arm.model, arm.make_data(), arm.constants
    worst = 0.0
    for theta, psi in points:
        x0 = np.array([theta, 0.0, psi, 0.0])
        tau0 = dynamics.equilibrium_torque(c, psi)
        a_fd, b_fd = np.zeros((4, 4)), np.zeros((4, 2))
        for i in range(4):
            dx = np.zeros(4)
            dx[i] = eps
            a_fd[:, i] = (_accelerations(arm, d, x0 + dx, tau0) - _accelerations(arm, d, x0 - dx, tau0)) / (2 * eps)
        for i in range(2):
            du = np.zeros(2)
            du[i] = eps
            b_fd[:, i] = (_accelerations(arm, d, x0, tau0 + du) - _accelerations(arm, d, x0, tau0 - du)) / (2 * eps)
        a, b = dynamics.linearize(c, theta, psi)
        worst = max(worst, _rel(a_fd, a), _rel(b_fd, b))
    return worst


def stick_slip_reference(taus: np.ndarray, dt: float, J: float, b: float, pos: float,
                         neg: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact (x, v) at t_k of ``J v' = tau - b v - F_c(v)`` with ``tau`` held on each [t_k, t_k + dt).

    Stick holds while ``-neg <= tau <= pos``; per period the slip motion is the closed form
    ``v = v_inf + (v0 - v_inf) e^(-b t / J)``, ``v_inf = (tau -+ F_c) / b``, so the stick and
    slip events are solved exactly (needs b > 0). Arrays of shape (len(taus) + 1,).
    """
    x = v = 0.0
    xs, vs = [0.0], [0.0]
    k = b / J
    for tau in taus:
        h = dt
        while h > 0.0:
            if v == 0.0:
                if -neg <= tau <= pos:
                    break  # stuck for the rest of the period
                s = 1.0 if tau > pos else -1.0
            else:
                s = math.copysign(1.0, v)
            vinf = (tau - s * (pos if s > 0 else neg)) / b
            t_zero = math.log((v - vinf) / (-vinf)) / k if v != 0.0 and vinf * s < 0 else math.inf
            t = min(h, t_zero)
            e = math.exp(-k * t)
            x += vinf * t + (v - vinf) * (1.0 - e) / k
            v = 0.0 if t == t_zero else vinf + (v - vinf) * e
            h -= t
        xs.append(x)
        vs.append(v)
    return np.array(xs), np.array(vs)


def friction_error(overrides: dict[str, Any] | None = None, *, duration: float = 6.0,
                   path=None) -> dict[str, float]:
    """The friction model (rtc.plant.friction, PUMA 560 values) on the waist against the exact solution.

    The shoulder hangs at rest (psi* = pi/2 - phi, G2 = 0, held by its stiction) on a still
    vessel, so the waist is ``J theta'' = tau - b theta' - F_c``; tau = 40 sin(2 t) N m held per
    1 ms breaks away and sticks near every reversal. Returns the largest angle error [rad], the
    largest rate while the exact solution sticks [rad/s] and the fraction of time stuck.
    """
    from dataclasses import replace

    from rtc.plant.friction import PUMA560
    from rtc.sea.waves import StillSea
    from rtc.simulation import signals
    from rtc.simulation.stepping import StepCore

    PUMA560 = replace(PUMA560, law="coulomb", parameters=())  # the Coulomb model the closed form solves

    arm = ArmModel(path, **{**(overrides or {}), "damping": PUMA560.viscous})
    c = arm.constants
    psi_star = math.pi / 2 - c.phi
    dt = arm.timestep
    taus = 40.0 * np.sin(2.0 * np.arange(round(duration / dt)) * dt)
    d = arm.make_data()
    core = StepCore(arm, d, references=signals.JointSignals(), disturbances=signals.JointSignals(),
                    base=StillSea(), substeps=1, friction=PUMA560)
    core.reset(np.array([0.0, psi_star]), np.zeros(2))
    xs, vs = [0.0], [0.0]
    for tau in taus:
        core.apply((tau, 0.0), core.table_row(core.k))
        xs.append(float(d.qpos[arm.arm_qpos[0]]))
        vs.append(float(d.qvel[arm.arm_dof[0]]))
    xe, ve = stick_slip_reference(taus, dt, dynamics.m11(c, psi_star), PUMA560.viscous[0],
                                  PUMA560.coulomb_pos[0], PUMA560.coulomb_neg[0])
    stuck = ve == 0.0
    return {"angle": float(np.max(np.abs(np.array(xs) - xe))),
            "rate_while_stuck": float(np.max(np.abs(np.array(vs)[stuck]))) if stuck.any() else 0.0,
            "stuck_fraction": float(stuck.mean()), "swing": float(np.max(np.abs(xe)))}


@dataclass
class CheckReport:
    """Results of :func:`check_model`; ``passed`` is True when every error is inside BOUNDS."""

    constants: dict[str, float]
    errors: dict[str, dict[str, float]] = field(default_factory=dict)
    oscillation: dict[str, float] = field(default_factory=dict)
    base_drift_still_sea: float = 0.0
    friction: dict[str, float] = field(default_factory=dict)
    six_dof: dict[str, float] = field(default_factory=dict)

    def maximum(self, key: str) -> float:
        return max(e[key] for e in self.errors.values())

    @property
    def passed(self) -> bool:
        ok = all(self.maximum(k) <= b for k, b in BOUNDS.items())
        osc = self.oscillation
        fr = self.friction.get("angle", 0.0) <= FRICTION_BOUND
        six = all(self.six_dof.get(k, 0.0) <= BOUNDS[k] for k in ("mass_matrix", "bias", "trajectory")) \
            and self.six_dof.get("base_drift_still_sea", 0.0) <= 1e-9
        return ok and fr and six and osc.get("crossings", 0) >= 4 and self.base_drift_still_sea <= 1e-9

    def as_dict(self) -> dict[str, Any]:
        return {
            "constants": self.constants,
            "max_mass_matrix_error": self.maximum("mass_matrix"),
            "max_bias_error": self.maximum("bias"),
            "max_trajectory_error": self.maximum("trajectory"),
            "max_energy_error": self.maximum("energy"),
            "max_linearization_error": self.maximum("linearization"),
            "base_drift_still_sea": self.base_drift_still_sea,
            "bounds": BOUNDS,
            "oscillation": self.oscillation,
            "friction": {**self.friction, "bound": FRICTION_BOUND},
            "six_dof_base": self.six_dof,
            "parameter_sets": self.errors,
            "passed": self.passed,
        }


def check_model(*, path=None, overrides: dict[str, Any] | None = None, n_states: int = 1000,
                duration: float = 5.0, energy_duration: float = 10.0,
                parameter_sets: dict[str, dict[str, Any]] | None = None) -> CheckReport:
    """Run every check on the given model and on the other parameter sets.

    Args:
        path: MJCF file (the shipped one when None).
        overrides: parameters for the main set (see :data:`rtc.plant.model.PARAMETERS`).
        n_states: random states for the mass-matrix and bias comparison (per set).
        duration: free-motion duration [s] for the trajectory comparison.
        energy_duration: duration [s] of the energy-conservation run.
        parameter_sets: the further sets; :data:`PARAMETER_SETS` when None.
    """
    overrides = dict(overrides or {})
    sets = {"given": overrides}
    for name, extra in (PARAMETER_SETS if parameter_sets is None else parameter_sets).items():
        if name != "puma560" or overrides:
            sets[name] = {**overrides, **extra}
    main = ArmModel(path, **overrides)
    report = CheckReport(constants=main.constants.as_dict())
    for name, params in sets.items():
        vessel = main if name == "given" else ArmModel(path, **params)
        fixed = ArmModel(path, fixed_base=True, **params)
        undamped = fixed if not any(fixed.constants.damping) else \
            ArmModel(path, fixed_base=True, **{**params, "damping": (0.0, 0.0)})
        mass_err, bias_err = mass_and_bias_errors(vessel, n_states=n_states)
        traj = max(trajectory_error(fixed, duration=duration), trajectory_error(vessel, duration=duration))
        if name == "given":
            report.base_drift_still_sea = simulate_free_motion.last_base_drift
        report.errors[name] = {
            "mass_matrix": mass_err, "bias": bias_err, "trajectory": traj,
            "energy": energy_drift(undamped, duration=energy_duration),
            "linearization": linearization_error(fixed),
        }
    report.oscillation = oscillation_summary(ArmModel(path, fixed_base=True,
                                                      **{**overrides, "damping": (0.0, 0.0)}))
    report.friction = friction_error(overrides, path=path)
    report.six_dof = six_dof_errors(path=path, overrides=overrides, n_states=n_states, duration=duration)
    return report


def six_dof_errors(*, path=None, overrides: dict[str, Any] | None = None, n_states: int = 1000,
                   duration: float = 5.0, mount=SIX_DOF_MOUNT) -> dict[str, float]:
    """The 6-DOF base (``ArmModel(mount=...)``): the arm's mass matrix and bias forces against
    Eq. 1 (relative), free motion against DOP853 [rad] on the still 6-DOF vessel, and the six
    base joints' largest drift there [m, rad]."""
    arm = ArmModel(path, mount=mount, **(overrides or {}))
    mass_err, bias_err = mass_and_bias_errors(arm, n_states=n_states)
    traj = trajectory_error(arm, duration=duration)
    return {"mass_matrix": mass_err, "bias": bias_err, "trajectory": traj,
            "base_drift_still_sea": simulate_free_motion.last_base_drift,
            "mount": [float(v) for v in arm.mount]}
