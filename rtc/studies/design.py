r"""The loop-shape report of a scenario's controller, and the sea's equivalent disturbance spectrum.

Per joint the loop is the sampled one the simulation runs: a discrete controller (period
``T``) on the ZOH-sampled design plant ``1/(J s^2)`` (``J = 1`` with computed torque),
broken at the plant input,

.. math::  L(z) = C(z) P_y(z) + K_v P_v(z),\qquad
           P_y = \frac{T^2 (z + 1)}{2 J (z - 1)^2},\quad P_v = \frac{T}{J (z - 1)}

(``K_v``: the PID's gain on the measured rate, 0 for the internal-model servo), with
``S = 1/(1 + L)``, ``T = 1 - S`` and the noise-to-torque gain ``C_n S``: the torque [N m]
per rad of angle-measurement noise, where ``C_n = C`` for the internal-model servo and
``C_n = C + K_v (1 - z^-1)/T`` for the PID (its rate taken as the backward difference of
the angle), times ``J_true`` with computed torque (``tau = M v``). Frequencies in rad/s,
``z = e^{j w T}``.

The sea disturbs the arm through the base; :func:`disturbance_spectrum` takes the
equivalent joint-torque disturbance ``tau_eq`` of :mod:`rtc.plant.equivalent` (the Eq. 3 torque
the motion really produces, the arm held at q = 0) and its power per frequency bin. The
predicted steady error is then ``e = P_true S tau_eq`` (``P_true = 1/(J_true s^2)``
sampled, ``J_true = M11(0)`` or ``eta``): ``rms = sqrt(sum_k |P_true S|^2 P_k)`` over the
bins, linear in the disturbance, so it holds while the arm stays near q = 0
(tests/test_design.py states the agreement with a simulation).

:func:`sea_modes` picks an internal model's sine modes from the same spectrum
(:func:`rtc.control.synthesis.select_modes`).

**Gain-reduction margin and friction limit cycles** (:mod:`rtc.control.synthesis.describing`): per
joint, beside python-control's margins, the stable gain interval of ``L`` found from its real-axis
crossings and the closed loop's eigenvalues: ``gain_reduction_margin`` (the factor by which the loop
gain may drop before the loop goes unstable, ``inf``/null: unbounded), its dB and frequency, and
``gain_increase_margin`` (the classical upward one, a check on python-control's). Then
``limit_cycle``: the describing-function predictions (Armstrong-Hélouvry, Dupont & Canudas de Wit,
Automatica 30(7), 1994, Sec. 4; Olsson & Åström, IEEE TCST 9(4), 2001) of the joint's static
friction as a torque dead zone, its Coulomb friction, and the encoder's quantiser, with the plant's
friction levels and encoder step: each a list of cycles (frequency, joint-angle amplitude [rad] and
in encoder counts), empty where none is predicted (``"none predicted"`` in ``limit_cycle_summary``).
The loop analysed is the controller's own; with a ``[friction] observer`` each joint's
``with_observer`` gives the gain interval of the loop with the observer in it (:func:`observer_loop`)
and the Coulomb and stiction predictions on that loop (``G = P/(1 + L_dob)``; Coulomb cycles below
half an encoder count are dropped). Measured against the simulation (tests/test_describing.py,
docs/realistic.md): the Coulomb prediction gives the hunting cycles' frequency and amplitude (the
IMP at -16: 2.1 Hz, 353 counts predicted, 2.13 Hz, 328 counts measured; with the observer 2.57 Hz,
93 counts against 2.47 Hz, 90 counts); the stiction dead zone predicts a cycle for every loop with
a finite gain-reduction margin, the PID's included, which does not hunt: read it as a bound.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from rtc.conventions import ARM_JOINTS
from rtc.plant.equivalent import SPECTRUM_DT, disturbance_spectrum

__all__ = ["DESIGN_FILES", "design_report", "limit_cycle_report", "observer_loop", "loop_responses", "write_design"]

#: The files ``rtc design`` writes.
DESIGN_FILES = ("design.json", "loop_shape.png")


# --- the sampled loop ------------------------------------------------------------------------

def _controller_response(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: float, z: np.ndarray) -> np.ndarray:
    """``D + C (zI - A)^-1 B`` at each z (a solve per point: accurate near the unit-circle modes)."""
    n = len(B)
    eye = np.eye(n)
    out = np.empty(z.shape, dtype=complex)
    for i, zi in enumerate(z):
        try:
            out[i] = D + C @ np.linalg.solve(zi * eye - A, B)
        except np.linalg.LinAlgError:  # z on an internal-model pole: the gain is infinite (S = 0)
            out[i] = complex(math.inf, 0.0)
    return out


def _joint_block(servo, joint: int):
    """The joint's sampled controller: (T [s], (A, B, C, D) of its block of the linear core, the
    velocity gain kv)."""
    lin = servo.linear
    sl = lin.blocks[joint]
    abcd = (lin.A[sl, sl], lin.B[sl, joint], lin.C[joint, sl], float(lin.D[joint, joint]))
    return servo.dt, abcd, float(servo.velocity_gain[joint])


def loop_responses(servo, joint: int, w: np.ndarray, *, j_true: float) -> dict[str, np.ndarray]:
    """The joint's sampled loop at frequencies ``w`` [rad/s] (module docs): complex arrays
    ``L``, ``S``, ``T``, ``CS`` (noise -> torque [N m/rad]) and ``H`` (disturbance torque ->
    error [rad/(N m)])."""
    T, (A, B, C, D), kv = _joint_block(servo, joint)
    J = 1.0 if servo.compensation == "computed_torque" else j_true
    z = np.exp(1j * np.asarray(w, dtype=float) * T)
    Cz = _controller_response(A, B, C, D, z)
    py = T * T * (z + 1) / (2 * J * (z - 1) ** 2)
    pv = T / (J * (z - 1))
    with np.errstate(invalid="ignore"):
        L = Cz * py + kv * pv
        S = np.where(np.isfinite(Cz), 1.0 / (1.0 + L), 0.0)
        cn = Cz + kv * (1 - 1 / z) / T
        scale = j_true if servo.compensation == "computed_torque" else 1.0
        p_true = T * T * (z + 1) / (2 * j_true * (z - 1) ** 2)
        cs = np.where(np.isfinite(Cz), scale * cn * S, scale / py)  # on a mode: C S -> 1/P
    return {"L": L, "S": S, "T": 1.0 - S, "CS": cs, "H": p_true * S}


def _error_filter(servo, joint: int, j_true: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The closed loop from the joint's disturbance torque [N m] to its error [rad], sampled:
    ``(A, B, C)`` of ``x+ = A x + B d``, ``e = C x`` (plant [y, y'] then controller states)."""
    T, (Ac, Bc, Cc, Dc), kv = _joint_block(servo, joint)
    J = 1.0 if servo.compensation == "computed_torque" else j_true
    Ap = np.array([[1.0, T], [0.0, 1.0]])
    Bp = np.array([T * T / (2 * J), T / J])
    n = len(Bc)
    A = np.zeros((2 + n, 2 + n))
    # u = Cc xc - Dc y - kv y'; the plant sees u - d J / j_true (the disturbance acts on the true inertia)
    A[:2, :2] = Ap - np.outer(Bp, [Dc, kv])
    A[:2, 2:] = np.outer(Bp, Cc)
    A[2:, :2] = -np.outer(Bc, [1.0, 0.0])
    A[2:, 2:] = Ac
    B = np.concatenate([-Bp * (J / j_true), np.zeros(n)])
    C = np.zeros(2 + n)
    C[0] = -1.0  # e = r - y with r = 0
    return A, B, C


def predicted_error(servo, joint: int, tau: np.ndarray, *, j_true: float) -> np.ndarray:
    """The error [rad] the sampled linear loop leaves for the disturbance torque samples ``tau``
    [N m] (one per control period, from rest): the disturbance through the discrete loop."""
    A, B, C = _error_filter(servo, joint, j_true)
    x = np.zeros(len(B))
    out = np.empty(len(tau))
    At = np.ascontiguousarray(A)
    for k, d in enumerate(np.asarray(tau, dtype=float)):
        out[k] = C @ x
        x = At @ x + B * d
    return out


def _loop_ss(servo, joint: int, j_design: float):
    """``L`` as a discrete python-control StateSpace (plant input to plant input, negative feedback)."""
    import control

    T, (A, B, C, D), kv = _joint_block(servo, joint)
    plant = control.ss([[1.0, T], [0.0, 1.0]], [[T * T / (2 * j_design)], [T / j_design]], np.eye(2),
                       np.zeros((2, 1)), T)
    k = control.ss(A, np.column_stack([B, np.zeros(len(B))]), C[None, :], [[D, kv]], T)
    return control.series(plant, k)


def _two_mass_loop_ss(servo, joint: int, *, k: float, c: float, j_rotor: float, j_link: float, scale: float):
    """``L`` on the two-mass drive (:mod:`rtc.plant.compliance`), as :func:`_loop_ss` on the rigid plant:
    the controller's torque (times ``scale``: ``J_true`` with computed torque, else 1) on the rotor,
    J_r q_r'' = u - k (q_r - q_l) - c (q_r' - q_l'), J_l q_l'' = k (q_r - q_l) + c (q_r' - q_l'),
    the controller reading the rotor's angle and rate (the motor-side encoder), ZOH-sampled at T."""
    import control

    T, (A, B, C, D), kv = _joint_block(servo, joint)
    a = np.array([[0.0, 1.0, 0.0, 0.0],
                  [-k / j_rotor, -c / j_rotor, k / j_rotor, c / j_rotor],
                  [0.0, 0.0, 0.0, 1.0],
                  [k / j_link, c / j_link, -k / j_link, -c / j_link]])
    b = np.array([[0.0], [scale / j_rotor], [0.0], [0.0]])
    plant = control.sample_system(control.ss(a, b, np.eye(4)[:2], np.zeros((2, 1))), T, method="zoh")
    ctl = control.ss(A, np.column_stack([B, np.zeros(len(B))]), C[None, :], [[D, kv]], T)
    return control.series(plant, ctl)


def _compliance_report(servo, joint: int, arm, grid: np.ndarray, j_true: float) -> dict[str, Any]:
    """The drive's resonances and the loop's margins on the two-mass plant (ArmModel.compliant)."""
    import control

    from rtc.plant.compliance import resonances
    from rtc.plant.model import DRIVE_TENDONS

    m = arm.model
    t = m.tendon(DRIVE_TENDONS[joint]).id
    k, c = float(m.tendon_stiffness[t]), float(m.tendon_damping[t])
    j_rotor = float(arm.rotor_inertia[joint])
    j_link = float(j_true) - j_rotor  # the design's J = J_link + G^2 Jm, at psi = 0
    locked, free = resonances(k, j_rotor, j_link)
    scale = j_true if servo.compensation == "computed_torque" else 1.0
    L = _two_mass_loop_ss(servo, joint, k=k, c=c, j_rotor=j_rotor, j_link=j_link, scale=scale)
    T = servo.dt
    grid = grid[::4]  # 1000 points: 1.3 % apart, a tenth of the drive mode's half-power band at damping ratio 0.05
    Lw = np.asarray(L(np.exp(1j * grid * T))).reshape(-1)
    cl = control.feedback(L, 1)
    stable = bool(np.all(np.abs(cl.poles()) < 1.0))
    return {"stiffness": k, "damping": c, "rotor_inertia": j_rotor, "link_inertia": j_link,
            "locked_rotor_resonance": locked, "locked_rotor_resonance_hz": locked / (2 * math.pi),
            "free_resonance": free, "free_resonance_hz": free / (2 * math.pi),
            "damping_ratio": c / (2.0 * math.sqrt(k * j_rotor * j_link / (j_rotor + j_link))),
            "stable": stable, **_margins(L, Lw, grid)}


def _margins(L, Lw: np.ndarray, w: np.ndarray) -> dict[str, float]:
    """Classical margins from ``L`` sampled on the grid ``w`` (python-control's FRD method: the
    polynomial one is inaccurate with the unit-circle poles here), and the balanced disk margin."""
    import control

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        gm, pm, _sm, wpc, wgc, _ = control.stability_margins(control.frd(Lw, w), method="frd")
        dm, dgm, dpm = control.disk_margins(L, w)
    db = (lambda x: 20 * math.log10(x) if x > 0 and math.isfinite(x) else (math.inf if x == math.inf else math.nan))
    return {"gain_margin": float(gm), "gain_margin_db": db(float(gm)), "phase_margin_deg": float(pm),
            "phase_crossover": float(wpc), "gain_crossover": float(wgc),
            "disk_margin": float(dm), "disk_gain_margin": float(dgm), "disk_gain_margin_db": db(float(dgm)),
            "disk_phase_margin_deg": float(dpm)}


def _servo_of(controller):
    """The linear servo inside the wrappers (pointing, observer, base feedforward)."""
    c = controller
    while not hasattr(c, "linear") and hasattr(c, "inner"):
        c = c.inner
    return c


def observer_loop(servo, joint: int, *, inertia: float, viscous: float, bandwidth_hz: float,
                  zeta: float = 1.0 / math.sqrt(2.0)) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    r"""``(A, B, C, D)`` of the joint's loop with the disturbance observer (:mod:`rtc.control.observer`),
    broken at the plant input, negative feedback, sampled: the plant ``1/(J s^2 + b s)`` (ZOH, states
    angle and rate; ``J = inertia`` [kg m^2], ``b = viscous`` [N m s/rad], also the observer's nominal
    model), the controller on the angle (and the PID's gain on the rate), and the observer's
    ``d_hat = Q u - Q (J s^2 + b s) q`` added to its torque, with its filters as the runtime keeps them
    (:class:`rtc.control.observer.DisturbanceObserver`: ``Q s^2 q`` from the filter state and this sample,
    ``Q u`` from the torques up to the previous one). Saturation and the gravity hold's model torque are
    left out (linear). Where the nominal model is the plant, this is ``(L + Q)/(1 - Q)`` up to sampling:
    the observer turns the stuck joint's loop into a double integrator on the controller's torque."""
    import control

    from rtc.control.observer import q_filter

    T, (Ac, Bc, Cc, Dc), kv = _joint_block(servo, joint)
    J, b = float(inertia), float(viscous)
    w = 2.0 * math.pi * float(bandwidth_hz)
    Ad, Bd = q_filter(w, T, zeta)
    nc = len(Bc)
    # u = Cc xc - Dc y - kv y' + d_hat, d_hat = su0 - J (w^2 (y - sq0) - 2 zeta w sq1) - b sq1
    Cx = np.concatenate([Cc, [J * w * w, 2.0 * zeta * w * J - b], [1.0, 0.0]])
    Dx = np.array([-Dc - J * w * w, -kv])
    n = nc + 4
    AX = np.zeros((n, n))
    BX = np.zeros((n, 2))
    AX[:nc, :nc] = Ac
    BX[:nc, 0] = -Bc
    AX[nc:nc + 2, nc:nc + 2] = Ad
    BX[nc:nc + 2, 0] = Bd
    AX[nc + 2:, nc + 2:] = Ad
    AX[nc + 2:, :] += np.outer(Bd, Cx)
    BX[nc + 2:, :] += np.outer(Bd, Dx)
    P = control.c2d(control.ss([[0.0, 1.0], [0.0, -b / J]], [[0.0], [1.0 / J]], np.eye(2), np.zeros((2, 1))), T)
    A = np.zeros((2 + n, 2 + n))
    A[:2, :2] = P.A
    A[2:, :2] = BX
    A[2:, 2:] = AX
    B = np.concatenate([np.asarray(P.B)[:, 0], np.zeros(n)])
    C = -np.concatenate([Dx, Cx])
    return A, B, C, 0.0


def _observer_report(sc, servo, joint: int, *, j_true: float, grid: np.ndarray) -> dict[str, Any] | None:
    """The gain interval of the loop with the scenario's observer (None without one)."""
    from rtc.control.synthesis import describing as dfm

    r = sc.realism
    if r.observer != "dob":
        return None
    b = float(r.friction.viscous[joint]) if r.friction is not None else 0.0
    A, B, C, D = observer_loop(servo, joint, inertia=r.observer_model_scale * j_true,
                               viscous=r.observer_model_scale * b, bandwidth_hz=r.observer_bandwidth)
    T = servo.dt
    gi = dfm.gain_interval(A, B, C, D, grid, dt=T)
    out_y = np.array([1.0, 0.0])

    def plant(w: float) -> complex:  # the sampled plant (the loop's first two states), torque to angle
        return dfm.ss_response(A[:2, :2], B[:2], out_y, 0.0, w, T)

    def G(w: float) -> complex:  # torque disturbance to angle with the observer in the loop
        return plant(w) / (1.0 + dfm.ss_response(A, B, C, D, w, T))

    levels = _friction_levels(sc, joint)
    step = levels.get("encoder_step")
    cycles: dict[str, list] = {}
    if "coulomb" in levels:
        cycles["coulomb"] = [c for c in dfm.coulomb_cycles(G, levels["coulomb"], grid)
                             if not step or c["amplitude"] >= 0.5 * step]  # below half a count: not seen
    if "static" in levels:
        cycles["stiction"] = dfm.stiction_cycles(gi, levels["static"], lambda w: abs(plant(w)))
    for v in cycles.values():
        for c in v:
            if step:
                c["amplitude_counts"] = c["amplitude"] / step
    summary = {k: ("none predicted" if not v else "; ".join(
        f"{c['frequency_hz']:.3g} Hz, amplitude {c['amplitude']:.3g} rad"
        + (f" ({c['amplitude_counts']:.3g} counts)" if "amplitude_counts" in c else "") for c in v))
        for k, v in cycles.items()}
    return {"bandwidth_hz": r.observer_bandwidth, "stable": gi.stable, "limit_cycle": cycles,
            "limit_cycle_summary": summary,
            "gain_reduction_margin": gi.reduction_margin, "gain_reduction_margin_db": gi.reduction_margin_db,
            "gain_reduction_frequency_hz": gi.w_min / (2 * math.pi),
            "gain_increase_margin_db": 20 * math.log10(gi.k_max) if gi.k_max > 0 else math.nan,
            "what": "the loop broken at the plant input with the disturbance observer in it (observer_loop)"}


def _friction_levels(sc, joint: int) -> dict[str, float] | None:
    """The joint's Coulomb level (mean of the two directions) and static level [N m], and the encoder
    step [rad] (None where the plant has none)."""
    f = sc.realism.friction
    s = sc.realism.sensors
    out: dict[str, float] = {}
    if f is not None:
        out["coulomb"] = 0.5 * (float(f.coulomb_pos[joint]) + float(f.coulomb_neg[joint]))
        pos, neg = f.bounds(0.0)  # the law's breakaway levels
        out["static"] = 0.5 * (pos[joint] + neg[joint])
    if s is not None and s.counts_per_rev is not None:
        out["encoder_step"] = 2.0 * math.pi / float(s.counts_per_rev[joint])
    return out


def limit_cycle_report(servo, joint: int, *, j_true: float, levels: Mapping[str, float],
                       grid: np.ndarray | None = None) -> dict[str, Any]:
    """The gain interval and the describing-function limit cycles of ``servo``'s joint loop
    (module docs; :mod:`rtc.control.synthesis.describing`). ``levels``: ``coulomb`` and ``static``
    [N m], ``encoder_step`` [rad], each optional. Frequencies in rad/s (``*_hz`` in Hz), amplitudes
    of the joint angle in rad."""
    from rtc.control.synthesis import describing as dfm

    T = servo.dt
    grid = _grid(T) if grid is None else grid
    J = 1.0 if servo.compensation == "computed_torque" else j_true
    L = _loop_ss(servo, joint, J)
    gi = dfm.gain_interval(L.A, L.B[:, 0], L.C[0], float(L.D[0, 0]), grid, dt=T)
    out: dict[str, Any] = {
        "gain_reduction_margin": gi.reduction_margin, "gain_reduction_margin_db": gi.reduction_margin_db,
        "gain_reduction_frequency": gi.w_min, "gain_reduction_frequency_hz": gi.w_min / (2 * math.pi),
        "gain_increase_margin": gi.k_max,
        "gain_increase_margin_db": 20 * math.log10(gi.k_max) if gi.k_max > 0 else math.nan,
        "gain_increase_frequency": gi.w_max,
    }
    step = levels.get("encoder_step")

    def counts(cycles: list[dict]) -> list[dict]:
        for c in cycles:
            if step:
                c["amplitude_counts"] = c["amplitude"] / step
        return cycles

    def py_abs(w: float) -> float:  # |P_true| at w: the sampled double integrator, torque to angle
        z = np.exp(1j * w * T)
        return float(abs(T * T * (z + 1) / (2 * j_true * (z - 1) ** 2)))

    def G(w: float) -> complex:  # torque disturbance to angle, P_true S
        r = loop_responses(servo, joint, np.array([w]), j_true=j_true)
        return complex(r["H"][0])

    cycles: dict[str, Any] = {}
    if "static" in levels:
        cycles["stiction"] = counts(dfm.stiction_cycles(gi, levels["static"], py_abs))
    if "coulomb" in levels:
        h = loop_responses(servo, joint, grid, j_true=j_true)["H"]
        cycles["coulomb"] = counts(dfm.coulomb_cycles(G, levels["coulomb"], grid, values=h))
    if step:
        cycles["quantiser"] = dfm.quantiser_cycles(gi, step)
    out["limit_cycle"] = cycles
    out["limit_cycle_summary"] = {k: ("none predicted" if not v else
                                      f"{v[0]['frequency_hz']:.3g} Hz, amplitude {v[0]['amplitude']:.3g} rad"
                                      + (f" ({v[0]['amplitude_counts']:.3g} counts)" if "amplitude_counts" in v[0]
                                         else ""))
                                  for k, v in cycles.items()}
    out["friction_levels"] = dict(levels)
    return out


def _grid(T: float) -> np.ndarray:
    return np.logspace(-2, math.log10(0.999 * math.pi / T), 4000)


def design_report(sc, *, spectrum: tuple[np.ndarray, np.ndarray] | None = None) -> dict[str, Any]:
    """The loop-shape report of a scenario (JSON-able; see the module docs).

    Per joint: the design (plant inertia, pole choice, internal-model frequencies), the
    realised closed-loop poles in z and their continuous equivalents ``log(z)/T`` [1/s],
    gain and phase margins, the disk margin (python-control ``disk_margins``, balanced),
    ``Ms = max |S|`` and its frequency, ``max |T|``, ``max |C S|``, ``|S|`` at each
    internal-model frequency (python-control's closed loop), and the predicted steady RMS
    error [rad] from the sea's equivalent disturbance over the scenario's steady window.

    With joint compliance (``[compliance]``, :mod:`rtc.plant.compliance`) each joint also gets
    ``two_mass``: the gear's stiffness and damping, the rotor and link inertias at psi = 0 (the
    design's J is their sum), the drive's locked-rotor and free resonances [rad/s and Hz], and the
    stability, margins and disk margin of the same controller on the two-mass plant (torque on the
    rotor, the rotor's angle and rate measured), ZOH-sampled: what bandwidth the compliance allows.
    """
    import control

    from rtc.plant.dynamics import joint_inertias
    from rtc.simulation import scenario as scn

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        loop = scn.closed_loop(sc)
    servo = _servo_of(loop.controller)
    arm = scn.arm_model(sc)  # the 6-DOF base where the sea drives it
    T = servo.dt
    j_true = joint_inertias(arm.constants, 0.0)
    moving = not _still(sc.sea)
    record = None
    if moving:
        from rtc.plant import equivalent

        t0 = (1.0 - sc.steady_fraction) * sc.duration
        if spectrum is None:
            spectrum = disturbance_spectrum(arm, scn.base_motion(sc, arm), t0=t0, duration=sc.steady_fraction * sc.duration,
                                            dt=min(SPECTRUM_DT, 0.01))
        t = T * np.arange(int(round(sc.duration / T)))
        record = (t, equivalent.equivalent_disturbance(arm, scn.base_motion(sc, arm), t + 0.5 * T))  # mid-period
    grid = _grid(T)
    joints: dict[str, Any] = {}
    for j, name in enumerate(ARM_JOINTS):
        design = getattr(sc.controller, name)
        r = loop_responses(servo, j, grid, j_true=j_true[j])
        mag_s = np.abs(r["S"])
        k = int(np.argmax(mag_s))
        J = 1.0 if servo.compensation == "computed_torque" else j_true[j]
        L = _loop_ss(servo, j, J)
        rep = servo.reports[j]
        z = np.asarray(rep["poles"], dtype=complex)
        s_eq = np.log(z) / T
        modes = _im_frequencies(servo, j)
        Sys = control.feedback(control.ss([], [], [], [[1.0]], T), L)
        at_modes = [float(abs(Sys(np.exp(1j * w * T)))) for w in modes]
        row: dict[str, Any] = {
            "plant_inertia": J, "true_inertia": float(j_true[j]), "velocity_gain": float(servo.velocity_gain[j]),
            "poles_spec": scn.plain(design.poles if isinstance(design.poles, Mapping) else list(design.poles)),
            "internal_model_frequencies": modes,
            "closed_loop_poles_z": [[float(x.real), float(x.imag)] for x in z],
            "closed_loop_poles_s": [[float(x.real), float(x.imag)] for x in s_eq],
            "slowest_pole_s": float(np.max(s_eq.real)),
            "pole_deviation": float(rep["max_deviation"]), "stable": bool(rep["stable"]),
            **_margins(L, r["L"], grid),
            "Ms": float(mag_s[k]), "Ms_frequency": float(grid[k]),
            "max_T": float(np.max(np.abs(r["T"]))),
            "max_CS": float(np.max(np.abs(r["CS"]))),
            "max_CS_frequency": float(grid[int(np.argmax(np.abs(r["CS"])))]),
            "sensitivity_at_modes": at_modes,
            **limit_cycle_report(servo, j, j_true=float(j_true[j]), levels=_friction_levels(sc, j), grid=grid),
        }
        obs = _observer_report(sc, servo, j, j_true=float(j_true[j]), grid=grid)
        if obs is not None:
            row["with_observer"] = obs
        if arm.compliant:  # what the gears' compliance leaves of the margins (motor-side encoder)
            row["two_mass"] = _compliance_report(servo, j, arm, grid, float(j_true[j]))
        if spectrum is not None:
            w, power = spectrum
            keep = (w > 0) & (w < math.pi / T)
            h = loop_responses(servo, j, w[keep], j_true=j_true[j])["H"]
            # w = 0 is left out: every loop here has an integrator, so H(z = 1) = 0
            row["predicted_steady_rms_spectrum"] = float(math.sqrt(np.sum(np.abs(h) ** 2 * power[keep, j])))
            row["disturbance_rms"] = float(math.sqrt(np.sum(power[:, j])))
        if record is not None:
            t, tau = record
            e = predicted_error(servo, j, tau[:, j], j_true=j_true[j])
            steady = t >= (1.0 - sc.steady_fraction) * sc.duration - 1e-9
            row["predicted_steady_rms"] = float(np.sqrt(np.mean(e[steady] ** 2)))
        joints[name] = row
    out = {"scenario": sc.name, "description": sc.description, "source": sc.source,
           "controller": {"type": sc.controller.type, "compensation": sc.controller.compensation},
           "dt": T, "joints": joints, "warnings": [str(c.message) for c in caught],
           "observer": {"type": sc.realism.observer, "bandwidth_hz": sc.realism.observer_bandwidth,
                        "where": "each joint's with_observer (the margins above are the controller's own loop)"}}
    if spectrum is not None:
        out["spectrum"] = {"t0": (1.0 - sc.steady_fraction) * sc.duration,
                           "duration": sc.steady_fraction * sc.duration,
                           "window": "hann", "what": "equivalent joint-torque disturbance of the [sea] (rtc.plant.equivalent)"}
    return out


def _still(sea) -> bool:
    from rtc.sea.waves import StillSea

    return isinstance(sea, StillSea)


def _im_frequencies(servo, joint: int) -> list[float]:
    """The sine frequencies [rad/s] of the joint's internal model (eigenvalues of A on the unit circle)."""
    lin = servo.linear
    sl = lin.blocks[joint]
    ev = np.linalg.eigvals(lin.A[sl, sl])
    T = servo.dt
    w = sorted({round(float(abs(np.angle(e))) / T, 9) for e in ev
                if abs(abs(e) - 1.0) < 1e-12 and abs(np.angle(e)) > 1e-9})
    return w


def write_design(sc, out: Path, *, label: str | None = None) -> dict[str, Any]:
    """Write ``design.json`` and ``loop_shape.png`` for scenario ``sc`` into ``out`` (all or nothing)."""
    from rtc.outputs.io import OutputDir, write_json

    report = design_report(sc)
    with OutputDir(out, DESIGN_FILES, label=label) as stage:
        write_json(stage / "design.json", report)
        _plot(sc, report, stage / "loop_shape.png")
    return report


def _plot(sc, report: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rtc.plant.dynamics import joint_inertias
    from rtc.simulation import scenario as scn

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        servo = _servo_of(scn.closed_loop(sc).controller)
    arm = scn.arm_model(sc)  # the 6-DOF base where the sea drives it
    j_true = joint_inertias(arm.constants, 0.0)
    grid = _grid(servo.dt)
    spectrum = None
    if not _still(sc.sea):
        spectrum = disturbance_spectrum(arm, scn.base_motion(sc, arm))
    fig, axes = plt.subplots(2, 1, figsize=(9, 8), sharex=True)
    for j, (ax, name) in enumerate(zip(axes, ARM_JOINTS)):
        r = loop_responses(servo, j, grid, j_true=j_true[j])
        row = report["joints"][name]
        ax.loglog(grid, np.abs(r["S"]), label="|S|")
        tm = report["joints"][name].get("two_mass")
        if tm is not None:  # the same controller on the two-mass drive (rotor measured)
            L2 = _two_mass_loop_ss(servo, j, k=tm["stiffness"], c=tm["damping"], j_rotor=tm["rotor_inertia"],
                                   j_link=tm["link_inertia"],
                                   scale=j_true[j] if servo.compensation == "computed_torque" else 1.0)
            coarse = grid[::4]
            s2 = 1.0 / (1.0 + np.asarray(L2(np.exp(1j * coarse * servo.dt))).reshape(-1))
            ax.loglog(coarse, np.abs(s2), ls="--", color="C0",
                      label=f"|S| two-mass drive ({tm['free_resonance_hz']:.3g} Hz free)")
        ax.loglog(grid, np.abs(r["T"]), label="|T|")
        ax.loglog(grid, np.abs(r["CS"]), label="|C S| [N m/rad]")
        for w in row["internal_model_frequencies"]:
            ax.axvline(w, color="k", ls=":", lw=0.8)
        ax.set_ylabel("gain")
        gr = row["gain_reduction_margin_db"]
        ax.set_title(f"{name}: Ms {row['Ms']:.2f} at {row['Ms_frequency']:.2g} rad/s, disk margin "
                     f"{row['disk_margin']:.2f}, max|CS| {row['max_CS']:.3g}, gain may drop "
                     + ("unboundedly" if not math.isfinite(gr) else f"{gr:.3g} dB")
                     + (f", predicted RMS {row['predicted_steady_rms']:.2e} rad" if "predicted_steady_rms" in row
                        else ""), fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
        if spectrum is not None:
            w, power = spectrum
            keep = w > 0
            bw = w[1] - w[0]
            twin = ax.twinx()
            twin.semilogy(w[keep], np.sqrt(power[keep, j] / bw), color="0.6", lw=0.8,
                          label="sea: equivalent disturbance ASD")
            twin.set_ylabel("N m / sqrt(rad/s)", color="0.4")
            twin.legend(loc="lower right", fontsize=8)
        ax.legend(loc="lower left", fontsize=8)
    axes[-1].set_xlabel("frequency [rad/s] (dotted: internal-model frequencies)")
    fig.suptitle(f"{sc.name}: loop shape per joint", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
