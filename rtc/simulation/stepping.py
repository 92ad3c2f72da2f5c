"""The closed-loop step that every path shares: :class:`rtc.simulation.closed_loop.ClosedLoop` and the Gymnasium env.

The step runs in C (``rtc_core_step`` of rtc/_core.h, mirrored by
:class:`rtc.plant.kernel.CompiledStep`): its one runtime implementation, a required build.
One control period is ``substeps`` physics steps (``mj_step``, RK4 by default). In every
physics step the arm's motors get ``ctrl = tau - tau_dist`` (the controller's torque minus
the paper's Eq. 3 joint-torque disturbance, sampled at mid-step) and the vessel's base servos
their controls (:mod:`rtc.plant.base`, sampled at mid-step through :class:`rtc.plant.base.BaseSampler`).
:class:`StepCore` owns that order, the signal tables (sampled a chunk of ``CHUNK_STEPS``
control steps ahead, so memory does not grow with the run) and the checks that a run is
still what it claims to be:

* a controller torque that is not finite or beyond MuJoCo's control limit
  (:data:`CONTROL_LIMIT`; MuJoCo would zero every control and warn), checked before it is
  applied; the same for the disturbance and base-control tables, checked when a chunk is
  sampled;
* a state that is not finite or whose rate exceeds ``rate_limit``, checked cheaply after each
  step (the loop) or each log row (the fast paths);
* MuJoCo's own warnings (bad control, bad acceleration, velocity or position, after which it
  resets the state), read after every chunk and whenever the cheap check fails; a reset is
  also caught at once by the simulated clock jumping back.

Any of these raises :class:`Diverged`, which names the time [s], the joint and the cause.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from rtc.conventions import ARM_JOINTS, BaseProfile, JointSignalSource
from rtc.errors import Diverged, ModelError  # noqa: F401  (Diverged: raised here)
from rtc.plant import kernel
from rtc.plant.base import BaseSampler, base_controls, check_profile, servo_gains, set_base_state
from rtc.plant.friction import FrictionSpec, laws
from rtc.plant.kernel import Status
from rtc.plant.model import ArmModel
from rtc.plant.motors import MotorSpec, lag_factors

__all__ = ["CHUNK_STEPS", "DEFAULT_RATE_LIMIT", "CONTROL_LIMIT", "Diverged", "SignalTables", "StepCore"]

#: Control steps sampled ahead per chunk of the signal tables.
CHUNK_STEPS = 2000
#: Joint rate [rad/s] beyond which a run is declared divergent.
DEFAULT_RATE_LIMIT = 1e3
#: MuJoCo's mjMAXVAL: a control above it in magnitude (or NaN) makes MuJoCo zero every control.
CONTROL_LIMIT = 1e10

_STATE_WARNINGS = (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQVEL,
                   mujoco.mjtWarning.mjWARN_BADQPOS)
_ALL_WARNINGS = (mujoco.mjtWarning.mjWARN_BADCTRL, *_STATE_WARNINGS)

#: Statuses as plain ints for the per-period comparisons (an enum member lookup costs more).
_REFUSED = int(Status.REFUSED)

@dataclass
class SignalTables:
    """One chunk of sampled signals, for control steps ``k0 <= k < k1``.

    Attributes:
        tc: control instants [s], shape (nk,).
        refs: references at the control instants, (nk, 6): r, rd, rdd (rad, /s, /s^2).
        dist: Eq. 3 disturbances at the physics mid-steps, (nk * substeps, 2) [N m].
        ubase: base servo controls at the physics mid-steps, (nk * substeps, nb): one column per
            base joint, ``arm.base_dofs`` order (4 on the paper's base, 6 on the 6-DOF one).
        bad: the first physics step (index into ``dist``) whose disturbance or base control
            is not finite or beyond :data:`CONTROL_LIMIT`, with its cause; None when all are fine.
    """

    k0: int
    k1: int
    tc: np.ndarray
    refs: np.ndarray
    dist: np.ndarray
    ubase: np.ndarray
    bad: tuple[int, str, str] | None


class StepCore:
    """The arm on its vessel, stepped one control period at a time.

    Args:
        arm: the model with the vessel base (``ArmModel(fixed_base=False)``).
        data: its MjData (stepped in place).
        references: reference angles for (theta, psi) [rad] (``evaluate(t) -> (r, rd, rdd)``).
        disturbances: Eq. 3 joint-torque disturbances [N m], same form.
        base: vessel motion profile (:class:`rtc.conventions.BaseProfile`), one column per base
            joint of ``arm`` (``arm.base_dofs``: 4, or 6 with the mount point's 6-DOF base).
        substeps: physics steps per control period.
        rate_limit: joint rate [rad/s] beyond which the run diverged.
        obs: a (17,) buffer the compiled step it fills after each period with the
            env's observation and reward (see rtc/_loop.c).
        clock: the compiled step checks MuJoCo's clock after every period (:meth:`apply` returns
            CLOCK where it is not ``k`` control periods: MuJoCo reset the state).
    """

    def __init__(self, arm: ArmModel, data: mujoco.MjData, *, references: JointSignalSource,
                 disturbances: JointSignalSource, base: BaseProfile, substeps: int,
                 rate_limit: float = DEFAULT_RATE_LIMIT, obs: np.ndarray | None = None, motors: MotorSpec | None = None,
                 friction: FrictionSpec | None = None, clock: bool = False) -> None:
        self.arm, self.model, self.data = arm, arm.model, data
        self.references, self.disturbances, self.base = references, disturbances, base
        self.substeps, self.dt = int(substeps), arm.timestep
        self.control_dt = self.substeps * self.dt
        self.rate_limit = float(rate_limit)
        kp, kd = servo_gains(arm)
        check_profile(arm, base)
        self.sampler = BaseSampler(base, self.dt, kp, kd)
        self._ia, self._ib = arm.arm_actuators, arm.base_actuators
        self._aq0, self._aq1 = (int(i) for i in arm.arm_qpos)
        self._av0, self._av1 = (int(i) for i in arm.arm_dof)
        self.k = 0
        self.tables: SignalTables | None = None
        self.motors, self.friction = motors, friction
        if friction is not None and tuple(arm.constants.damping) != tuple(friction.viscous):
            raise ModelError(f"friction.viscous={list(friction.viscous)} N m s/rad is the model's joint "
                             f"damping: make the model with ArmModel(damping={list(friction.viscous)}) "
                             f"(it has {list(arm.constants.damping)})")
        self._plant = _plant_fields(arm, motors, friction) if (motors or friction) else None
        if not kernel.core_available():
            raise ModelError("rtc's compiled core (rtc._loop, built from rtc/_core.h and rtc/_loop.c) is not "
                             "installed: reinstall rtc with a C compiler (pip install -e .)")
        #: The one runtime implementation of the step (rtc/_core.h's rtc_core_step).
        self.compiled = kernel.CompiledStep(
            self.model, data, arm_qpos=arm.arm_qpos, arm_dof=arm.arm_dof, base_qpos=arm.base_qpos,
            base_dof=arm.base_dof, arm_actuators=arm.arm_actuators, base_actuators=arm.base_actuators,
            substeps=self.substeps, rate_limit=self.rate_limit, ctrl_limit=CONTROL_LIMIT, obs=obs,
            plant=self._plant, measured_qpos=arm.sensor_qpos, measured_dof=arm.sensor_dof,
            clock_period=self.control_dt if clock else None)

    # -- episode --------------------------------------------------------------------------
    def reset(self, q0: np.ndarray, qd0: np.ndarray) -> None:
        """Reset the data, place the base on its profile at t = 0 and the arm at (q0, qd0).

        The base servos get their control at t = 0 before ``mj_forward``, so the accelerations
        it leaves (the friction's first free-acceleration estimate) are the plant's: with zero
        base controls the servos' fight against gravity gave a heave acceleration of -2655 m/s^2
        and arm accelerations of 458 / 4979 rad/s^2, and the first stick step kicked the joints by
        2.5e-5 / 7.8e-6 rad in sea state 5, where stiction then froze them (tests/test_startup.py).
        """
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        set_base_state(self.arm, d, self.base, 0.0)
        self.arm.set_arm_state(d, q0, qd0)
        s = self.sampler
        d.ctrl[self._ib] = base_controls(s.profile, np.array([-0.5 * self.dt]), self.dt, s.kp, s.kd)[0]
        if self.arm.compliant:  # each link hangs on its gear (else it starts in free fall)
            self.arm.settle_drives(d)
        mujoco.mj_forward(m, d)
        self.k = 0
        self.tables = None
        if self._plant is not None:  # the motors start at zero torque, friction unstarted
            pl = self.compiled.plant
            for key in ("tau_m", "applied", "fric", "v_prev", "ctrl_prev", "anchor"):
                getattr(pl, key)[:] = [0.0, 0.0]
            pl.held[:] = [0, 0]
            pl.started = 0

    @property
    def applied(self) -> tuple[float, float]:
        """The motor torque [N m] applied over the last physics step (with motors; else NaN)."""
        if self.motors is None:
            return (math.nan, math.nan)
        return tuple(self.compiled.plant.applied)

    # -- tables ---------------------------------------------------------------------------
    def load(self, k0: int, k1: int) -> SignalTables:
        """Sample the signals for control steps [k0, k1) (references at the control instants,
        disturbances and base controls at mid-step) and make them the current tables."""
        sub, dt = self.substeps, self.dt
        tc = np.arange(k0, k1) * self.control_dt
        r, rd, rdd = self.references.evaluate(tc)
        ts = np.arange(k0 * sub, k1 * sub) * dt
        dist = np.ascontiguousarray(self.disturbances.evaluate(ts + 0.5 * dt)[0], dtype=float)
        ubase = self.sampler.controls(k0 * sub, k1 * sub)
        refs = np.column_stack([r, rd, rdd])
        self.tables = SignalTables(k0, k1, tc, refs, dist, ubase, _first_bad(dist, ubase, self.arm.base_dofs))
        self.compiled.set_tables(dist, ubase, refs, k0)
        return self.tables

    def table_row(self, k: int) -> int:
        """Row of control step ``k`` in the current tables, loading its chunk if needed."""
        t = self.tables
        if t is None or not t.k0 <= k < t.k1:
            k0 = k - k % CHUNK_STEPS
            t = self.load(k0, k0 + CHUNK_STEPS)
        return k - t.k0

    # -- one control period ---------------------------------------------------------------
    def apply(self, tau: np.ndarray, row: int) -> int:
        """Hold ``tau`` [N m], shape (2,), for one control period: table row ``row``.

        Returns:
            :class:`rtc.plant.kernel.Status`: OK, or BAD_RATE when a joint rate is then non-finite or
            beyond ``rate_limit`` (call :meth:`check`), or (with ``clock``) CLOCK when MuJoCo's clock is
            not the period's (call :meth:`check`), or (compiled with ``obs``) TABLES_END when
            the next reference row is beyond the tables (the caller fills the reference part of ``obs``).

        Raises:
            Diverged: ``tau`` (or this period's disturbance or base control) is not finite
                or beyond :data:`CONTROL_LIMIT`, before anything is applied.
        """
        t0, t1 = tau[0], tau[1]
        tab, sub = self.tables, self.substeps
        if tab.bad is not None and tab.bad[0] < (row + 1) * sub:
            self._check_table(t0, t1, row)
        status = self.compiled.apply(t0, t1, row)
        if status == _REFUSED:
            self._bad_torque(t0, t1)
        self.k += 1
        return status

    def _check_table(self, t0: float, t1: float, row: int) -> None:
        """This period meets a refused table entry: the torque is checked first, then it raises."""
        if not (-CONTROL_LIMIT < t0 < CONTROL_LIMIT and -CONTROL_LIMIT < t1 < CONTROL_LIMIT):
            self._bad_torque(t0, t1)
        tab, sub = self.tables, self.substeps
        j, joint, cause = tab.bad
        if j < row * sub:
            raise Diverged(self.k * self.control_dt, joint, cause)  # an earlier step of the table
        raise Diverged((tab.k0 * sub + j) * self.dt, joint, cause)

    def _bad_torque(self, t0: float, t1: float) -> None:
        for name, v in zip(ARM_JOINTS, (t0, t1)):
            if not -CONTROL_LIMIT < v < CONTROL_LIMIT:
                what = "a non-finite" if not math.isfinite(v) else f"a {v:.3g} N m"
                raise Diverged(self.k * self.control_dt, name,
                               f"{what} controller torque (beyond MuJoCo's control limit "
                               f"{CONTROL_LIMIT:g} N m, where it would zero every control)")

    # -- checks ---------------------------------------------------------------------------
    def state_ok(self) -> bool:
        """The cheap check: finite rates within ``rate_limit`` and a clock MuJoCo did not reset."""
        d, lim = self.data, self.rate_limit
        qv = d.qvel
        a, b = qv[self._av0], qv[self._av1]
        return -lim < a < lim and -lim < b < lim and abs(d.time - self.k * self.control_dt) < 0.5 * self.dt

    def check(self, *, previous: tuple[float, float] | None = None) -> None:
        """The full check of the current state and MuJoCo's warnings; raises :class:`Diverged`.

        Args:
            previous: the joint rates [rad/s] of the last good state, to blame the joint
                whose rate grew fastest when both are bad.
        """
        d, t = self.data, self.k * self.control_dt
        w = d.warning
        for kind in _ALL_WARNINGS:
            if w[kind].number:
                raise Diverged(t, self._warning_joint(kind, int(w[kind].lastinfo)), _WARNING_CAUSE[kind])
        if abs(d.time - t) >= 0.5 * self.dt:
            raise Diverged(t, None, f"MuJoCo reset the state (its clock reads {d.time:.4g} s)")
        q = (d.qpos[self._aq0], d.qpos[self._aq1])
        qd = (d.qvel[self._av0], d.qvel[self._av1])
        bad = [not (math.isfinite(a) and math.isfinite(b) and abs(b) < self.rate_limit)
               for a, b in zip(q, qd)]
        if not any(bad):
            return
        if all(bad) and previous is not None:  # both blew up: blame the one that led
            j = int(np.argmax(np.abs(previous)))
        else:
            j = bad.index(True)
        if math.isfinite(q[j]) and math.isfinite(qd[j]):
            cause = f"rate {qd[j]:.3g} rad/s beyond rate_limit={self.rate_limit:g} rad/s"
        else:
            cause = "a non-finite state"
        raise Diverged(t, ARM_JOINTS[j], cause)

    def _warning_joint(self, kind: mujoco.mjtWarning, info: int) -> str | None:
        """The joint a MuJoCo warning's ``lastinfo`` points at (a dof, or an actuator for BADCTRL)."""
        m = self.model
        try:
            if kind == mujoco.mjtWarning.mjWARN_BADCTRL:
                return m.joint(int(m.actuator_trnid[info, 0])).name
            if kind == mujoco.mjtWarning.mjWARN_BADQPOS:
                return m.joint(int(np.searchsorted(m.jnt_qposadr, info, side="right") - 1)).name
            return m.joint(int(m.dof_jntid[info])).name
        except (IndexError, KeyError):
            return None


_WARNING_CAUSE = {
    mujoco.mjtWarning.mjWARN_BADCTRL: "a control MuJoCo refused (NaN or beyond 1e10; it zeroed every "
                                      "control: mjWARN_BADCTRL)",
    mujoco.mjtWarning.mjWARN_BADQACC: "a bad acceleration (MuJoCo mjWARN_BADQACC; it reset the state)",
    mujoco.mjtWarning.mjWARN_BADQVEL: "a bad velocity (MuJoCo mjWARN_BADQVEL; it reset the state)",
    mujoco.mjtWarning.mjWARN_BADQPOS: "a bad position (MuJoCo mjWARN_BADQPOS; it reset the state)",
}


def _plant_fields(arm: ArmModel, motors: MotorSpec | None, friction: FrictionSpec | None) -> dict:
    """The ``rtc_plant`` fields (rtc/_core.h) of these motors and friction."""
    c = arm.constants
    out = {"motor_on": int(motors is not None), "friction_on": int(friction is not None and friction.has_coulomb),
           "zeta": c.zeta, "gamma": c.gamma, "p": c.p, "eta": c.eta, "dt": arm.timestep}
    if arm.compliant:  # gear/motor friction on the rotors, with their inertia (rtc/_core.h's rtc_friction)
        out.update(compliant=1, rq=[int(i) for i in arm.rotor_qpos], rv=[int(i) for i in arm.rotor_dof],
                   rinertia=list(arm.rotor_inertia))
    if motors is not None:
        out["lim"] = motors.torque_limit
        out["decay"], out["mean"] = lag_factors(motors.time_constant, arm.timestep)
    if friction is not None:
        out["fpos"], out["fneg"] = friction.coulomb_pos, friction.coulomb_neg
        out["law"] = laws()[friction.law].index  # the law's bounds (rtc/_friction.h) and its parameters
        out["lawp"] = friction.law_parameters()
    return out


def _first_bad(dist: np.ndarray, ubase: np.ndarray, base_dofs: tuple[str, ...]) -> tuple[int, str, str] | None:
    """(physics step, joint, cause) of the first disturbance or base control MuJoCo would refuse."""
    ok_d = np.abs(dist) < CONTROL_LIMIT  # False for NaN too
    ok_u = np.abs(ubase) < CONTROL_LIMIT
    if ok_d.all() and ok_u.all():
        return None
    rows = np.flatnonzero(~(ok_d.all(axis=1) & ok_u.all(axis=1)))
    j = int(rows[0])
    if not ok_d[j].all():
        c = int(np.argmin(ok_d[j]))
        return j, ARM_JOINTS[c], (f"a disturbance torque of {dist[j, c]:.3g} N m (beyond MuJoCo's "
                                  f"control limit {CONTROL_LIMIT:g}, where it would zero every control)")
    c = int(np.argmin(ok_u[j]))
    return j, base_dofs[c], (f"a base servo control of {ubase[j, c]:.3g} (beyond MuJoCo's control "
                             f"limit {CONTROL_LIMIT:g}): the sea motion is not physical")


def zero_signals():
    """The signals that are zero everywhere (references or disturbances left out)."""
    from rtc.simulation.signals import JointSignals

    return JointSignals()


def still_sea():
    """The vessel at rest (a base profile left out)."""
    from rtc.sea.waves import StillSea

    return StillSea()
