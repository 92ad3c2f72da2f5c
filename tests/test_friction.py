"""Coulomb + viscous friction with the discrete stick (rtc.plant.friction) against an exact solution.

The reference: the waist joint alone (shoulder hanging at rest at psi* = pi/2 - phi, where
G2 = 0, and held by its own stiction; still base), J theta'' = tau - b theta' - F_c, with the
torque held per 1 ms period as the loop holds it. Per period the slip motion has a closed form
(an exponential approach to (tau -+ F_c)/b), so stick and slip events are solved exactly.
"""

import math
from pathlib import Path

import numpy as np
import pytest

from rtc.plant import dynamics
from rtc.simulation import signals
from rtc.studies.check import friction_error, stick_slip_reference
from dataclasses import replace

from scipy.integrate import solve_ivp

from rtc.plant.friction import PUMA560, FrictionSpec
from rtc.plant.model import ArmModel
from rtc.simulation.stepping import StepCore
from rtc.sea.waves import StillSea


_exact = stick_slip_reference
COULOMB = replace(PUMA560, law="coulomb", parameters=())  # what the closed-form reference solves


def _rtc(taus, friction):
    arm = ArmModel(damping=friction.viscous)
    c = arm.constants
    psi_star = math.pi / 2 - c.phi
    d = arm.make_data()
    core = StepCore(arm, d, references=signals.JointSignals(), disturbances=signals.JointSignals(),
                    base=StillSea(), substeps=1, friction=friction)
    core.reset(np.array([0.0, psi_star]), np.zeros(2))
    xs, vs, psis = [0.0], [0.0], [psi_star]
    for tau in taus:
        core.apply((tau, 0.0), core.table_row(core.k))
        xs.append(d.qpos[arm.arm_qpos[0]])
        vs.append(d.qvel[arm.arm_dof[0]])
        psis.append(d.qpos[arm.arm_qpos[1]])
    return np.array(xs), np.array(vs), np.array(psis), dynamics.m11(c, psi_star)


def test_stick_slip_matches_the_exact_solution():
    dt, n = 1e-3, 6000
    t = np.arange(n) * dt
    taus = 40.0 * np.sin(2.0 * t)  # breaks away at 24.7 / -27.2 N m, sticks near reversals
    x, v, psi, J = _rtc(taus, COULOMB)
    xe, ve = _exact(taus, dt, J, COULOMB.viscous[0], COULOMB.coulomb_pos[0], COULOMB.coulomb_neg[0])
    stuck = np.abs(ve) == 0.0
    assert 0.2 < stuck.mean() < 0.8  # both regimes are exercised
    assert np.abs(xe).max() > 1.5  # a 1.9 rad swing
    assert np.abs(x - xe).max() < 3e-6  # measured 7.8e-7 rad
    assert np.abs(v[stuck]).max() < 5e-4  # a sticking joint is at rest (measured 1.1e-4 rad/s)
    assert np.abs(psi - psi[0]).max() < 2e-6  # the shoulder stays held by stiction (measured 3.3e-7 rad)


@pytest.mark.parametrize("bad, match", [
    (dict(viscous=(-1.0, 0.0), coulomb_pos=(0, 0), coulomb_neg=(0, 0)), "viscous must be >= 0"),
    (dict(viscous=(0, 0), coulomb_pos=(1.0, float("nan")), coulomb_neg=(0, 0)), "finite"),
    (dict(viscous=(0, 0), coulomb_pos=(0, 0), coulomb_neg=(0, -2.0)), "coulomb_neg must be >= 0"),
])
def test_bad_friction(bad, match):
    with pytest.raises(ValueError, match=match):
        FrictionSpec(**bad)


def test_puma_values_are_the_toolbox_motor_values_referred_to_the_joints():
    """G^2 B and |G| Tc of Corke's mdl_puma560 (joint 1: G = 62.6111, B = 1.48e-3, Tc = 0.395/0.435;
    joint 2: G = 107.815, B = 0.817e-3, Tc = 0.126/0.071)."""
    np.testing.assert_allclose(PUMA560.viscous, (62.6111 ** 2 * 1.48e-3, 107.815 ** 2 * 0.817e-3))
    np.testing.assert_allclose(PUMA560.coulomb_pos, (62.6111 * 0.395, 107.815 * 0.126))
    np.testing.assert_allclose(PUMA560.coulomb_neg, (62.6111 * 0.435, 107.815 * 0.071))


def test_check_model_reports_the_friction_error():
    e = friction_error()
    assert e["angle"] < 3e-6 and 0.2 < e["stuck_fraction"] < 0.8 and e["swing"] > 1.5


def test_a_stuck_joint_does_not_creep_under_rk4_on_a_heaving_sea():
    # Sea state 5 moves the base while the controller holds only the unbalance: the equivalent
    # joint torques stay below the PUMA's Coulomb friction, so both joints must stay where the
    # stick caught them. A torque held over an RK4 step cancels the mean free acceleration, not
    # its change within the step: without the anchor the shoulder crept 9.2e-4 rad in 20 s.
    import mujoco

    from rtc.sea import sea_table
    from rtc.simulation.closed_loop import ClosedLoop

    arm = ArmModel(damping=PUMA560.viscous)
    c = arm.constants

    class HoldUnbalance:
        def reset(self):
            pass

        def update(self, t, q, qd, r, rd, rdd):
            return np.array([0.0, dynamics.unbalance_hold(c.kappa, c.phi, q[1], qd[1], 5e-4)])

    sea = sea_table.from_dict({"type": "irregular", "spectrum": "jonswap", "sea_state": 5, "heading_deg": 45.0,
                               "seed": 1})
    log = ClosedLoop(arm, HoldUnbalance(), base=sea, duration=20.0, friction=PUMA560, log_period=1e-3).run()
    assert math.isclose(arm.timestep, 1e-3) and arm.model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    held = log.q[np.searchsorted(log.t, 1.0):]
    wander = held.max(axis=0) - held.min(axis=0)
    assert (wander < 2e-6).all(), wander  # measured 6.6e-8, 8.1e-7 rad


def _stribeck_reference(taus, dt, J, b, fc, fs, vs, shape=lambda r: math.exp(-r * r)):
    """Event-driven J v' = tau - b v - s F(|v|), F = F_c + (F_s - F_c) shape(v/v_s) (scipy solve_ivp,
    rtol 1e-10; shape: exp(-r^2), the survey's exponential curve, unless given), tau held per period;
    stuck while the torque stays within the static bounds."""
    x = v = 0.0
    s = 0.0  # 0: stuck, else the slip direction
    xs, vss = [0.0], [0.0]
    F = [lambda w, k=k: fc[k] + (fs[k] - fc[k]) * shape(w / vs) for k in (0, 1)]  # 0: +, 1: -
    for tau in taus:
        t, h = 0.0, dt
        while t < h:
            if s == 0.0:
                if -fs[1] <= tau <= fs[0]:
                    break
                s = 1.0 if tau > fs[0] else -1.0
            k = 0 if s > 0 else 1

            def rhs(_, y, k=k, s=s):
                return [y[1], (tau - b * y[1] - s * F[k](abs(y[1]))) / J]

            def stop(_, y):
                return y[1]
            stop.terminal, stop.direction = True, -s
            sol = solve_ivp(rhs, (t, h), [x, v], events=stop, rtol=1e-10, atol=1e-13, max_step=dt / 4)
            x, v = sol.y[0, -1], sol.y[1, -1]
            if sol.status == 1:  # the rate reached zero: stick or reverse
                t, v, s = sol.t_events[0][0], 0.0, 0.0
                x = sol.y_events[0][0][0]
            else:
                t = h
        xs.append(x)
        vss.append(v)
    return np.array(xs), np.array(vss)


def test_static_friction_and_the_stribeck_curve_match_an_event_driven_solution():
    """Breakaway at F_s = 1.3 F_c, the Stribeck dip, re-sticking: rtc's discrete stick against scipy."""
    dt, n = 1e-3, 4000
    taus = 40.0 * np.sin(2.0 * np.arange(n) * dt)  # beyond the static 32.2 / 35.4 N m both ways
    x, v, psi, J = _rtc(taus, PUMA560)
    f = PUMA560
    ratio, vs = f.parameter("static_ratio")[0], f.parameter("stribeck_velocity")[0]
    xe, ve = _stribeck_reference(taus, dt, J, f.viscous[0], (f.coulomb_pos[0], f.coulomb_neg[0]),
                                 (ratio * f.coulomb_pos[0], ratio * f.coulomb_neg[0]), vs)
    stuck = ve == 0.0
    assert 0.2 < stuck.mean() < 0.8 and np.abs(xe).max() > 1.0
    # breakaway happens where the static level says, not at Coulomb: against the Coulomb-only run
    xc, *_ = _rtc(taus, COULOMB)
    first = lambda a: int(np.argmax(np.abs(a) > 1e-6))  # noqa: E731
    assert first(xe) > first(xc) + 50 and abs(first(x) - first(xe)) <= 2
    err = np.abs(x - xe).max()
    assert err < 1e-3 * np.abs(xe).max(), err  # measured 3.2e-4 rad on a 1.43 rad swing (2.0e-3 w/o the corrector)
    assert np.abs(v[stuck]).max() < 2e-3  # measured 4.4e-4 rad/s


# --- the laws of rtc/_friction.h as Python, the scenario and its reference see them -------------

def test_stribeck_bounds_are_the_survey_curve():
    """FrictionSpec.bounds (the compiled step's own function) against Armstrong-Hélouvry et al.'s
    Eq. 2 with exponent 2, written here: F_c + (F_s - F_c) exp(-(v/v_s)^2) per direction."""
    f = FrictionSpec(viscous=(1.0, 2.0), coulomb_pos=(10.0, 4.0), coulomb_neg=(12.0, 3.0), law="stribeck",
                     parameters={"static_ratio": (1.5, 2.0), "stribeck_velocity": (0.02, 0.05)})
    for v in (0.0, 0.01, -0.03, 0.1, 1.0):
        pos, neg = f.bounds(v)
        for j, (fs, vs) in enumerate(((1.5, 0.02), (2.0, 0.05))):
            e = math.exp(-(v / vs) ** 2)
            assert pos[j] == pytest.approx(f.coulomb_pos[j] * (1 + (fs - 1) * e), rel=1e-14)
            assert neg[j] == pytest.approx(f.coulomb_neg[j] * (1 + (fs - 1) * e), rel=1e-14)
    c = FrictionSpec(viscous=(0, 0), coulomb_pos=(10.0, 4.0), coulomb_neg=(12.0, 3.0), law="coulomb")
    assert c.bounds(0.0) == c.bounds(5.0) == ((10.0, 4.0), (12.0, 3.0))


@pytest.mark.parametrize("kwargs, match", [
    (dict(law="dahl"), r"friction.law must be one of \['coulomb', 'stribeck'"),
    (dict(law="coulomb", parameters={"static_ratio": 1.2}), "static_ratio is not a parameter of law 'coulomb'"),
    (dict(parameters={"static_ratio": 0.5}), r"friction.static_ratio must be >= 1 .*\[0.5, 0.5\]"),
    (dict(parameters={"stribeck_velocity": (0.01, 0.0)}), r"friction.stribeck_velocity must be > 0"),
    (dict(parameters={"stribeck_velocity": (0.01, float("inf"))}), "finite"),
])
def test_bad_law_or_law_parameter(kwargs, match):
    from rtc.errors import ScenarioError

    with pytest.raises(ScenarioError, match=match):
        FrictionSpec(viscous=(0, 0), coulomb_pos=(1, 1), coulomb_neg=(1, 1), **kwargs)


def test_every_law_is_in_the_schema_the_reference_and_a_scenario():
    """A law declared in rtc/_friction.h reaches the scenario keys, the docs and a run with nothing
    else changed: each law with its presets loads, round-trips and runs; a key of another law is refused."""
    from rtc.errors import ScenarioError
    from rtc.plant.friction import laws
    from rtc.simulation import scenario

    docs = (Path(__file__).resolve().parents[1] / "docs" / "scenarios.md").read_text(encoding="utf-8")
    table = docs[docs.index("### Friction laws"):]
    keys = set(scenario.keys("friction"))
    every_key = {q.key for lw in laws().values() for q in lw.parameters}
    assert {"coulomb", "stribeck"} <= set(laws())
    for lw in laws().values():
        assert f"| `{lw.name}` |" in table and lw.source and lw.meaning
        assert {q.key for q in lw.parameters} <= keys
        for q in lw.parameters:  # the preset is valid and the range is enforced
            assert q.check("p", (q.preset, q.preset)) == (q.preset, q.preset)
        sc = scenario.from_dict({"duration": 0.05, "realistic": True, "friction": {"law": lw.name}}, source="t.toml")
        assert sc.realism.friction.law == lw.name
        assert scenario.from_dict(sc.to_dict(), source="t.toml").realism == sc.realism
        log = scenario.closed_loop(sc).run()
        assert np.isfinite(log.q).all()
        if other := sorted(every_key - {q.key for q in lw.parameters}):
            with pytest.raises(ScenarioError, match=f"t.toml: friction.{other[0]} is not a parameter of law"):
                scenario.from_dict({"duration": 1.0, "friction": {"law": lw.name, other[0]: 1.0}}, source="t.toml")


def test_the_lorentzian_law_matches_an_event_driven_solution():
    """Hess & Soom's F_c + (F_s - F_c) / (1 + (v/v_s)^2), written here, against rtc's law of that name
    (v_s = 0.1 rad/s, inside the survey's range, so the curve's shape matters): the reference also tells
    it from the exponential curve with the same F_s and v_s."""
    dt, n, ratio, vs = 1e-3, 4000, 1.3, 0.1
    taus = 40.0 * np.sin(2.0 * np.arange(n) * dt)
    f = replace(PUMA560, law="lorentzian", parameters={"static_ratio": ratio, "stribeck_velocity": vs})
    x, v, psi, J = _rtc(taus, f)
    fc = (f.coulomb_pos[0], f.coulomb_neg[0])
    xe, ve = _stribeck_reference(taus, dt, J, f.viscous[0], fc, (ratio * fc[0], ratio * fc[1]), vs,
                                 shape=lambda r: 1.0 / (1.0 + r * r))
    stuck = ve == 0.0
    assert 0.2 < stuck.mean() < 0.8 and np.abs(xe).max() > 1.0
    err = np.abs(x - xe).max()
    assert err < 1e-4, err  # measured 1.8e-5 rad on a 1.39 rad swing
    xs, *_ = _rtc(taus, replace(f, law="stribeck"))
    assert np.abs(xs - xe).max() > 100 * err  # measured 1.1e-2 rad: the laws differ, the reference sees it
    assert np.abs(v[stuck]).max() < 2e-3  # measured 2.0e-4 rad/s


def test_laws_sharing_a_key_mean_the_same_quantity():
    """The schema shows a key two laws share once: its unit and meaning must be the same in each."""
    from rtc.plant.friction import laws

    seen = {}
    for lw in laws().values():
        for q in lw.parameters:
            unit, meaning = seen.setdefault(q.key, (q.unit, q.meaning))
            assert (q.unit, q.meaning) == (unit, meaning), (lw.name, q.key)


def test_a_law_parameter_checks_both_ends_of_its_range():
    from rtc.errors import ScenarioError
    from rtc.plant.friction import LawParameter

    q = LawParameter(key="exponent", unit="", meaning="m", preset=1.0, low=0.0, high=2.0, low_open=True)
    assert q.allowed == "> 0 and <= 2" and q.check("friction.exponent", (2.0, 0.5)) == (2.0, 0.5)
    for bad in ((0.0, 1.0), (1.0, 2.5)):
        with pytest.raises(ScenarioError, match=r"friction.exponent must be > 0 and <= 2 \(theta, psi\)"):
            q.check("friction.exponent", bad)
