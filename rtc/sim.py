"""The closed loop: a controller acting on the MuJoCo arm on its moving vessel.

One physics step is one ``mj_step`` (RK4 by default); the control period is a
whole number of physics steps. Per control step the loop reads the measured arm
state, asks the controller for joint torques, subtracts the joint-torque
disturbance of the paper's Eq. 3 (``ctrl = tau - tau_dist``) and steps the
physics, while the base servos follow the sea motion (:mod:`rtc.base`).

Signals are sampled in chunks ahead of the loop (references at the control
instants; disturbances and base controls at mid-step), so per-step Python work
is a few array reads and writes and memory grows with the log only.

A linear controller with unbalance compensation (or none) runs on a fused path:
its discrete state-space update, the error, the disturbance and the base
controls are one matrix-vector product per step. Any other controller with an
``update(t, q, qd, r, rd, rdd)`` method runs on the generic path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Protocol

import mujoco
import numpy as np
import numpy.typing as npt

from rtc import kernel
from rtc.base import BaseSampler, servo_gains, set_base_state
from rtc.errors import DivergenceError, ScenarioError
from rtc.model import ARM_JOINTS, BASE_DOFS, ArmModel
from rtc.validation import finite_array, finite_float

#: Steps sampled ahead per chunk of the signal tables.
CHUNK_STEPS = 2000
#: Joint rate [rad/s] beyond which the run is declared divergent.
DEFAULT_RATE_LIMIT = 1e3


class JointSignalSource(Protocol):
    """Signals for (theta, psi): ``evaluate(t)`` -> (value, d1, d2), each shape (n, 2)."""

    def evaluate(self, t: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...


class Controller(Protocol):
    """A per-sample controller: joint torques [N m], shape (2,), from the measured state."""

    def reset(self) -> None: ...

    def update(self, t: float, q: np.ndarray, qd: np.ndarray, r: np.ndarray,
               rd: np.ndarray | None = None, rdd: np.ndarray | None = None) -> np.ndarray: ...


class _Zero:
    def evaluate(self, t):
        z = np.zeros((np.size(t), 2))
        return z, z, z


class _StillSea:
    def evaluate(self, t):
        z = np.zeros((np.size(t), 4))
        return z, z, z


@dataclass
class Log:
    """Arrays recorded at the log rate; row i is the state at ``t[i]`` [s].

    Attributes:
        t: times, shape (n,) [s].
        q, qd: arm angles [rad] and rates [rad/s], (n, 2) in (theta, psi) order.
        r: references [rad], (n, 2).
        tau: controller torques [N m], (n, 2) (compensation included).
        tau_dist: joint-torque disturbances [N m], (n, 2) (Eq. 3; the plant sees tau - tau_dist).
        base: vessel motion (heave [m], roll, pitch, yaw [rad]), (n, 4).
        base_ref: the prescribed vessel motion, (n, 4).
        meta: what produced the run (scenario, model parameters, rates).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    r: np.ndarray
    tau: np.ndarray
    tau_dist: np.ndarray
    base: np.ndarray
    base_ref: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def e(self) -> np.ndarray:
        """Tracking errors r - q [rad], (n, 2)."""
        return self.r - self.q

    def __len__(self) -> int:
        return len(self.t)

    def truncated(self, n: int) -> Log:
        """The first ``n`` rows."""
        return Log(*(getattr(self, k)[:n] for k in _COLUMNS), meta=dict(self.meta))

    def columns(self) -> dict[str, np.ndarray]:
        """Flat named columns, e.g. ``q_theta``, ``base_heave`` (for CSV)."""
        cols = {"t": self.t}
        for key in ("q", "qd", "r", "e", "tau", "tau_dist"):
            arr = getattr(self, key)
            for j, name in enumerate(ARM_JOINTS):
                cols[f"{key}_{name}"] = arr[:, j]
        for key in ("base", "base_ref"):
            arr = getattr(self, key)
            for j, name in enumerate(BASE_DOFS):
                cols[f"{key}_{name}"] = arr[:, j]
        return cols


_COLUMNS = ("t", "q", "qd", "r", "tau", "tau_dist", "base", "base_ref")


def steps_per_period(period: float, timestep: float, *, name: str = "control_period",
                     unit: str = "the physics timestep") -> int:
    """The whole number of ``timestep`` s in ``period`` [s], or a ScenarioError.

    Args:
        name: the period's name in messages.  unit: what ``timestep`` is, for messages.
    """
    period = finite_float(name, period, error=ScenarioError, positive=True)
    k = round(period / timestep)
    if k < 1 or abs(k * timestep - period) > 1e-9 * period:
        raise ScenarioError(f"{name}={period!r} s must be a whole multiple of {unit} "
                            f"{timestep!r} s (e.g. {max(k, 1) * timestep:g})")
    return int(k)


def _fused_core(controller: Any):
    """(A, B, C, D, Kv, compensate) when ``controller`` can run on the fused path, else None.

    The fused path covers a linear core ``v = C x + D e`` (plus an optional
    velocity term ``Kv (rd - qd)``) with unbalance compensation or none.
    """
    linear = getattr(controller, "linear", None)
    mode = getattr(controller, "compensation", "unknown")
    if linear is None or mode not in (None, "none", "unbalance"):
        return None
    if not (hasattr(linear, "state") and hasattr(linear, "reset")):
        return None  # the fused loop reads the state and writes it back
    try:
        a, b, c, d = (np.asarray(getattr(linear, k), dtype=float) for k in ("A", "B", "C", "D"))
        kv = np.asarray(getattr(controller, "velocity_gain", (0.0, 0.0)), dtype=float).reshape(2)
    except (AttributeError, ValueError):
        return None
    return a, b, c, d, kv, mode == "unbalance"


class ClosedLoop:
    """A configured closed-loop run; :meth:`run` simulates and returns a :class:`Log`.

    Args:
        arm: the model (vessel base included).
        controller: per-sample controller (see :class:`Controller`).
        references: reference angles for (theta, psi) [rad]; zero when None.
        disturbances: joint-torque disturbances [N m] of Eq. 3; zero when None.
        base: vessel motion profile; a still sea when None.
        duration: simulated time [s].
        control_period: controller sample time [s], a multiple of the timestep.
        log_period: log sample time [s], a multiple of the control period.
        q0, qd0: initial arm angles [rad] and rates [rad/s].
        rate_limit: joint rate [rad/s] beyond which the run is declared divergent.
        fused: use the fused fast path when the controller allows it.
        kernel: the fused path's inner loop: ``"compiled"`` (rtc/_loop.c), ``"numpy"``,
            or ``"auto"`` (compiled when it was built).
    """

    def __init__(self, arm: ArmModel, controller: Controller, *,
                 references: JointSignalSource | None = None,
                 disturbances: JointSignalSource | None = None,
                 base: Any = None, duration: float, control_period: float | None = None,
                 log_period: float = 0.01, q0: npt.ArrayLike = (0.0, 0.0),
                 qd0: npt.ArrayLike = (0.0, 0.0), rate_limit: float = DEFAULT_RATE_LIMIT,
                 fused: bool = True, kernel: str = "auto") -> None:
        if arm.fixed_base:
            raise ScenarioError("the closed loop needs the vessel model (ArmModel(fixed_base=False))")
        self.arm, self.controller = arm, controller
        self.references = references if references is not None else _Zero()
        self.disturbances = disturbances if disturbances is not None else _Zero()
        self.base = base if base is not None else _StillSea()
        self.duration = finite_float("duration", duration, error=ScenarioError, positive=True)
        dt = arm.timestep
        designed = getattr(controller, "dt", None)
        ctrl_dt = (designed or dt) if control_period is None else control_period
        if designed is not None and control_period is not None and \
                abs(float(designed) - float(control_period)) > 1e-12 * float(designed):
            raise ScenarioError(f"control_period={control_period!r} s differs from the controller's "
                                f"design period dt={designed!r} s; design it for the period it runs at")
        self.substeps = steps_per_period(ctrl_dt, dt)
        self.log_every = steps_per_period(log_period, self.substeps * dt, name="log_period",
                                          unit="the control period")
        self.n_control = int(math.ceil(self.duration / (self.substeps * dt) - 1e-9))
        self.q0 = finite_array("q0", q0, shape=(2,), error=ScenarioError)
        self.qd0 = finite_array("qd0", qd0, shape=(2,), error=ScenarioError)
        self.rate_limit = finite_float("rate_limit", rate_limit, error=ScenarioError, positive=True)
        self.fused = fused and self.substeps == 1 and _fused_core(controller) is not None
        if kernel not in ("auto", "compiled", "numpy"):
            raise ScenarioError(f"kernel must be 'auto', 'compiled' or 'numpy', got {kernel!r}")
        if kernel == "compiled" and not _kernel_available():
            raise ScenarioError("kernel='compiled' needs rtc/_loop.c built (reinstall rtc with a C compiler)")
        self.kernel = ("compiled" if _kernel_available() else "numpy") if kernel == "auto" else kernel
        self.kp, self.kd = servo_gains(arm)
        self.base_sampler = BaseSampler(self.base, dt, self.kp, self.kd)

    # -- tables -----------------------------------------------------------------------
    def _table(self, k0: int, k1: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """For control steps [k0, k1): references (and derivatives) at the control instants,
        and, per physics step, disturbances and base controls at mid-step."""
        dt = self.arm.timestep
        tc = np.arange(k0, k1) * (self.substeps * dt)
        r, rd, rdd = self.references.evaluate(tc)
        ts = np.arange(k0 * self.substeps, k1 * self.substeps) * dt
        dist, _, _ = self.disturbances.evaluate(ts + 0.5 * dt)
        ubase = self.base_sampler.controls(k0 * self.substeps, k1 * self.substeps)
        return np.column_stack([r, rd, rdd]), dist, ubase, tc

    # -- run --------------------------------------------------------------------------
    def run(self, *, progress=None) -> Log:
        """Simulate; raises :class:`~rtc.errors.DivergenceError` (with the log so far) on divergence.

        Args:
            progress: optional callable ``progress(sim_time)`` [s], called once per chunk.
        """
        arm, m = self.arm, self.arm.model
        d = arm.make_data()
        set_base_state(arm, d, self.base, 0.0)
        arm.set_arm_state(d, self.q0, self.qd0)
        mujoco.mj_forward(m, d)
        self.controller.reset()
        n_log = self.n_control // self.log_every + 1
        raw = _RawLog(n_log, arm, self.log_every * self.substeps * arm.timestep)
        raw.record(0, d, np.zeros(2))
        loop = self._run_fused if self.fused else self._run_generic
        try:
            n = loop(d, raw, progress)
        except _Diverged as exc:
            log = self._finish(raw, exc.rows)
            raise DivergenceError(exc.message, time=exc.time, joint=exc.joint, log=log) from None
        return self._finish(raw, n)

    def _finish(self, raw: _RawLog, n: int) -> Log:
        arm = self.arm
        t = raw.t[:n]
        r = np.empty((n, 2))
        base_ref = np.empty((n, 4))
        for a in range(0, n, 20000):  # bounded temporaries, whatever the run's length
            b = min(a + 20000, n)
            r[a:b] = self.references.evaluate(t[a:b])[0]
            base_ref[a:b] = self.base.evaluate(t[a:b])[0]
        return Log(
            t=t, q=raw.q[:n], qd=raw.qd[:n], r=r, tau=raw.tau[:n], tau_dist=raw.dist[:n],
            base=raw.base[:n], base_ref=base_ref,
            meta={"timestep": arm.timestep, "control_period": self.substeps * arm.timestep,
                  "log_period": self.log_every * self.substeps * arm.timestep,
                  "duration": self.duration, "fused": self.fused,
                  "kernel": self.kernel if self.fused else "python", "parameters": arm.parameters()})

    def _check(self, d, raw: _RawLog, i: int) -> None:
        """Raise _Diverged naming the time and joint if row i (or MuJoCo) shows a bad state."""
        q, qd = raw.q[i], raw.qd[i]
        bad = ~np.isfinite(qd) | ~np.isfinite(q) | (np.abs(qd) > self.rate_limit)
        warnings = [w.name for w in (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQVEL,
                                     mujoco.mjtWarning.mjWARN_BADQPOS) if d.warning[w].number]
        if not bad.any() and not warnings:
            return
        if bad.any():
            j = int(np.argmax(bad))
            what = (f"rate {qd[j]:.3g} rad/s beyond rate_limit={self.rate_limit:g} rad/s"
                    if np.isfinite(qd[j]) and np.isfinite(q[j]) else "a non-finite state")
        else:
            j = int(np.argmax(np.abs(qd)))
            what = "a bad acceleration (MuJoCo " + ", ".join(warnings) + ")"
        t = float(raw.t[i])
        raise _Diverged(f"simulation diverged at t={t:.4f} s: joint {ARM_JOINTS[j]!r} has {what}",
                        time=t, joint=ARM_JOINTS[j], rows=i + 1)

    def _log_row(self, d, raw: _RawLog, i: int, dist: np.ndarray) -> int:
        """Record log row i (a cheap rate check, the full one only when it fails); return i + 1."""
        raw.record(i, d, dist)
        lim = self.rate_limit
        qd = raw.qd[i]
        if not (-lim < qd[0] < lim and -lim < qd[1] < lim):
            self._check(d, raw, i)
        return i + 1

    def _run_generic(self, d, raw: _RawLog, progress) -> int:
        arm, m, ctrl = self.arm, self.arm.model, d.ctrl
        ia, ib = arm.arm_actuators, arm.base_actuators
        qpos, qvel, step = d.qpos, d.qvel, mujoco.mj_step
        aq, av = arm.arm_qpos, arm.arm_dof
        sub, every, update = self.substeps, self.log_every, self.controller.update
        i = 1
        for k0 in range(0, self.n_control, CHUNK_STEPS):
            k1 = min(k0 + CHUNK_STEPS, self.n_control)
            refs, dist, ubase, tc = self._table(k0, k1)
            for k in range(k1 - k0):
                r = refs[k]
                tau = update(tc[k], qpos[aq], qvel[av], r[0:2], r[2:4], r[4:6])
                for j in range(k * sub, (k + 1) * sub):
                    ctrl[ia] = tau - dist[j]
                    ctrl[ib] = ubase[j]
                    step(m, d)
                if (k0 + k + 1) % every == 0:
                    i = self._log_row(d, raw, i, dist[j])
            self._check(d, raw, i - 1)
            if progress is not None:
                progress(float(d.time))
        return i

    def _run_fused(self, d, raw: _RawLog, progress) -> int:
        """z = [x (n); q (2); qd (2); r (2); rd (2); -dist (2); u_base (4)] -> [x_next (n); ctrl (6)]."""
        arm, m = self.arm, self.arm.model
        a, b, c, dd, kv, compensate = _fused_core(self.controller)
        n = a.shape[0]
        ia, ib = arm.arm_actuators, arm.base_actuators
        if not (np.array_equal(ia, [0, 1]) and np.array_equal(ib, [2, 3, 4, 5])):
            raise ScenarioError("the fused loop expects actuators tau1, tau2 then the four base servos")
        iq, iqd, ir, ird, iff = n, n + 2, n + 4, n + 6, n + 8
        s = np.zeros((n + 6, n + 14))
        s[:n, :n], s[:n, iq:iq + 2], s[:n, ir:ir + 2] = a, -b, b                         # x_next
        s[n:n + 2, :n], s[n:n + 2, iq:iq + 2], s[n:n + 2, ir:ir + 2] = c, -dd, dd        # C x + D e
        s[n:n + 2, iqd:iqd + 2], s[n:n + 2, ird:ird + 2] = -np.diag(kv), np.diag(kv)    # Kv (rd - qd)
        s[n:n + 6, iff:iff + 6] = np.eye(6)                                              # -dist, base
        za, zb = np.zeros(n + 14), np.zeros(n + 14)
        za[:n] = self.controller.linear.state
        bufs, outs = (za, zb), (zb[:n + 6], za[:n + 6])
        qpos, qvel, ctrl, step, dot, cos = d.qpos, d.qvel, d.ctrl, mujoco.mj_step, np.dot, math.cos
        aq0, aq1 = int(arm.arm_qpos[0]), int(arm.arm_qpos[1])
        av0, av1 = int(arm.arm_dof[0]), int(arm.arm_dof[1])
        kappa = arm.constants.kappa if compensate else 0.0
        phi, every = arm.constants.phi, self.log_every
        half_dt = 0.5 * arm.timestep  # = half the control period (fused only when they are equal)
        lim = self.rate_limit
        ff = np.empty((CHUNK_STEPS, 10))
        compiled = self.kernel == "compiled"
        scratch = np.empty(n + 6)
        i = 1
        for k0 in range(0, self.n_control, CHUNK_STEPS):
            k1 = min(k0 + CHUNK_STEPS, self.n_control)
            refs, dist, ubase, _ = self._table(k0, k1)
            nk = k1 - k0
            ff[:nk, 0:4] = refs[:, 0:4]
            np.negative(dist, out=ff[:nk, 4:6])
            ff[:nk, 6:10] = ubase
            if compiled:
                i, _ = kernel.run_chunk(m, d, s, za, scratch, ff, np.ascontiguousarray(dist), n=n, iq=iq,
                                        arm_qpos=arm.arm_qpos, arm_dof=arm.arm_dof,
                                        base_qpos=arm.base_qpos, kappa=kappa, phi=phi,
                                        half_dt=half_dt, every=every, step0=k0, nk=nk, lim=lim,
                                        raw=raw, log_i=i)
                self._check(d, raw, i - 1)  # a bad rate stopped the chunk at row i - 1: raises
                if progress is not None:
                    progress(float(d.time))
                continue
            for k in range(nk):
                kk = k0 + k
                z, out = bufs[kk & 1], outs[kk & 1]
                z[iq] = qpos[aq0]
                z[iq + 1] = psi = qpos[aq1]
                z[iqd] = qvel[av0]
                z[iqd + 1] = qvel[av1]
                z[ir:] = ff[k]
                dot(s, z, out=out)
                ctrl[:] = out[n:]
                ctrl[1] -= kappa * cos(psi + half_dt * z[iqd + 1] + phi)
                step(m, d)
                if (kk + 1) % every == 0:
                    i = self._log_row(d, raw, i, dist[k])
            self._check(d, raw, i - 1)
            if progress is not None:
                progress(float(d.time))
        final = za if compiled else bufs[self.n_control & 1]
        self.controller.linear.reset(final[:n])
        return i


def _kernel_available() -> bool:
    return kernel.available()


class _Diverged(Exception):
    def __init__(self, message: str, *, time: float, joint: str, rows: int):
        super().__init__(message)
        self.message, self.time, self.joint, self.rows = message, time, joint, rows


class _RawLog:
    """Preallocated log columns, filled during the run; row i is at i * log_dt.

    Only what the :class:`Log` keeps is stored (12 floats a row), so memory is the
    log's own: a 1-hour run at 100 Hz holds about 35 MB here.
    """

    def __init__(self, n: int, arm: ArmModel, log_dt: float):
        self.t = np.arange(n) * log_dt
        self.q = np.full((n, 2), np.nan)
        self.qd = np.full((n, 2), np.nan)
        self.base = np.full((n, 4), np.nan)
        self.tau = np.full((n, 2), np.nan)
        self.dist = np.zeros((n, 2))
        self._aq, self._av, self._bq = arm.arm_qpos, arm.arm_dof, arm.base_qpos
        self._act = arm.arm_actuators

    def record(self, i: int, d, dist) -> None:
        self.q[i] = d.qpos[self._aq]
        self.qd[i] = d.qvel[self._av]
        self.base[i] = d.qpos[self._bq]
        self.dist[i] = dist
        self.tau[i] = d.ctrl[self._act] + dist  # the controller's torque (ctrl = tau - dist)
