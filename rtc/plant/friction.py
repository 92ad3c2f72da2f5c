"""Joint friction (the paper's Eq. 1 term tau_f): viscous plus Coulomb, with an exact stick.

Per joint, ``tau_f = -b qdot - F_c(qdot)`` where ``b`` [N m s/rad] is viscous and the Coulomb
part has magnitude ``coulomb_pos`` while the joint turns positively, ``coulomb_neg`` while it
turns negatively (the PUMA 560's are asymmetric), and at rest holds the joint as long as the
other torques need no more than those.

How it is integrated (RK4 at 1 ms, see ``docs/architecture.md``):

* the viscous part is MuJoCo's joint damping, evaluated at every RK4 stage (exact);
* the Coulomb part is a torque held over each physics step, chosen implicitly (the discrete
  stick of Kikuuwe et al., 2005): the torque ``tau_stop = -J (qdot/dt + a_free)`` that would
  bring the joint to rest at the end of the step, clipped to the Coulomb bounds. ``J`` is the
  joint's inertia (M11(psi) or eta, plus armature: M12 = 0 for this arm) and ``a_free`` its
  acceleration without this friction, estimated from the previous step's acceleration. While
  slipping the bound is applied (Coulomb friction is constant then: exact); while sticking the
  joint stops within a step instead of chattering, and no smoothing velocity is needed.

**Friction laws.** The bounds follow a law (``law``), declared once with its parameters, presets,
valid ranges and source in ``rtc/_friction.h``, the compiled step's own file; :func:`laws` reads
them from the library, and :class:`FrictionSpec`, the scenario's ``[friction]`` keys and their
reference (``docs/scenarios.md``) are built from what it reads. ``"coulomb"`` keeps the bounds
constant; ``"stribeck"`` (the preset) joins a static level above Coulomb to it along the Stribeck
curve (Armstrong-Hélouvry, Dupont & Canudas de Wit, "A survey of models, analysis tools and
compensation methods for the control of machines with friction", Automatica 30(7), 1994, Eq. 2
with exponent 2)::

    F(v) = F_c + (F_s - F_c) exp(-(v / v_s)^2),    F_s = static_ratio F_c.

A rate-dependent law is evaluated per direction at the joint rate at the start of the step and,
while the joint slips, once more at the mid-step rate that first torque predicts (a
predictor-corrector: 3.2e-4 rad against 2.0e-3 rad from the start rate alone, on a 1.4 rad swing,
tests/test_friction.py): a joint at rest breaks away only beyond F_s, then the friction falls
towards F_c as it speeds up (the Stribeck dip), and it sticks again as it slows. The viscous part
stays MuJoCo's damping. The PUMA 560 presets static_ratio 1.3 and v_s = 0.01 rad/s are
**assumptions** — no PUMA 560 measurement of either is cited here (Armstrong-Hélouvry measured a
static level above Coulomb on the PUMA, "Control of machines with friction", 1991, but its joint
1/2 numbers were not available to this project); 1.3 is the ratio at which an audit found today's
PIDs begin to hunt, and 0.01 rad/s is within the 1e-3 .. 1e-1 rad/s range of Stribeck velocities in
the survey above. ``law = "coulomb"`` (or ``static_ratio = 1``) gives pure Coulomb.

Its error against an exact event-driven stick-slip solution (scipy ``solve_ivp`` with stick
and slip events) is measured in ``tests/test_friction.py`` and ``rtc check-model``.

Defaults (:data:`PUMA560`): Corke & Armstrong-Hélouvry, "A search for consensus among model
parameters reported for the PUMA 560 robot", ICRA 1994, as tabulated in Corke's Robotics
Toolbox (``mdl_puma560``): motor-side viscous B and Coulomb Tc with gear ratio G, referred to
the joint as ``G^2 B`` and ``|G| Tc``: waist 5.80 N m s/rad, +24.7/-27.2 N m; shoulder
9.50 N m s/rad, +13.6/-7.65 N m.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from rtc.errors import ScenarioError
from rtc.validation import finite_array

__all__ = ["FrictionSpec", "FrictionLaw", "LawParameter", "laws", "law", "PUMA560"]

# Corke's Robotics Toolbox, mdl_puma560 (Corke & Armstrong-Hélouvry 1994): joints 1 and 2.
_GEAR = (62.6111, 107.815)
_B_MOTOR = (1.48e-3, 0.817e-3)                 # N m s/rad at the motor
_TC_MOTOR = ((0.395, 0.435), (0.126, 0.071))    # N m at the motor, (positive, |negative|) motion


@dataclass(frozen=True)
class LawParameter:
    """One parameter of a friction law (a row of rtc/_friction.h).

    Attributes:
        key: its ``[friction]`` key and :class:`FrictionSpec` name.
        unit: its unit ("" when none).
        meaning: what it is, one line.
        preset: the value on both joints where it is not given.
        low, high, low_open: the valid range, ``low < x`` (``low_open``) or ``low <= x``, and ``x <= high``.
    """

    key: str
    unit: str
    meaning: str
    preset: float
    low: float
    high: float
    low_open: bool

    @property
    def allowed(self) -> str:
        """The valid range in words (``"> 0"``, ``">= 1"``, ``">= 0 and <= 2"``)."""
        lo = f"{'>' if self.low_open else '>='} {self.low:g}"
        return lo if math.isinf(self.high) else f"{lo} and <= {self.high:g}"

    def check(self, where: str, value: Any) -> tuple[float, float]:
        """``value`` (a pair (theta, psi)) as floats, or ScenarioError naming ``where`` and the range."""
        a = finite_array(where, value, shape=(2,), error=ScenarioError)
        ok = (a > self.low) if self.low_open else (a >= self.low)
        if not np.all(ok & (a <= self.high)):
            raise ScenarioError(f"{where} must be {self.allowed} (theta, psi), got {a.tolist()}")
        return float(a[0]), float(a[1])


@dataclass(frozen=True)
class FrictionLaw:
    """A friction law of rtc/_friction.h: the bounds of the stick as a function of the joint rate.

    Attributes:
        index: its id in the C (``enum rtc_friction_law_id``).
        name: its ``[friction] law`` name.
        meaning: the curve, in words.
        source: where the curve and its presets come from.
        rate_dependent: the bounds depend on the rate (evaluated again at the mid-step rate while slipping).
        parameters: its parameters, in the C's order.
    """

    index: int
    name: str
    meaning: str
    source: str
    rate_dependent: bool
    parameters: tuple[LawParameter, ...]


@lru_cache(maxsize=1)
def laws() -> dict[str, FrictionLaw]:
    """The friction laws by name, as rtc/_friction.h declares them (read from the compiled library)."""
    from rtc.plant import kernel

    return {row["name"]: FrictionLaw(index=i, name=row["name"], meaning=row["meaning"], source=row["source"],
                                     rate_dependent=row["rate_dependent"],
                                     parameters=tuple(LawParameter(**q) for q in row["parameters"]))
            for i, row in enumerate(kernel.friction_laws())}


def law(name: Any) -> FrictionLaw:
    """The law called ``name``, or ScenarioError listing the laws."""
    table = laws()
    if not isinstance(name, str) or name not in table:
        raise ScenarioError(f"friction.law must be one of {list(table)}, got {name!r}")
    return table[name]


def _pair(value: Any) -> Any:
    """A number as the pair (value, value); anything else as given (checked by the caller)."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return (value, value)
    return value


@dataclass(frozen=True)
class FrictionSpec:
    """Joint friction of (theta, psi).

    Attributes:
        viscous: b [N m s/rad], shape (2,), >= 0 (MuJoCo joint damping).
        coulomb_pos, coulomb_neg: Coulomb magnitudes [N m] opposing positive and negative
            motion (and bounding the stick torque in that direction), shape (2,), >= 0.
        law: the friction law's name (:func:`laws`; ``"coulomb"``, ``"stribeck"``, ...).
        parameters: the law's parameters, given as a mapping ``{key: number or (theta, psi)}``
            (a key left out takes the law's preset on both joints); stored as the tuple
            ``((key, (theta, psi)), ...)`` in the law's order, so ``dict(spec.parameters)`` maps them.
    """

    viscous: tuple[float, float]
    coulomb_pos: tuple[float, float]
    coulomb_neg: tuple[float, float]
    law: str = "stribeck"
    parameters: Mapping[str, Any] | tuple = ()

    def __post_init__(self) -> None:
        for name in ("viscous", "coulomb_pos", "coulomb_neg"):
            a = finite_array(f"friction.{name}", getattr(self, name), shape=(2,), error=ScenarioError)
            if np.any(a < 0):
                raise ScenarioError(f"friction.{name} must be >= 0 (theta, psi), got {a.tolist()}")
            object.__setattr__(self, name, (float(a[0]), float(a[1])))
        lw = law(self.law)
        given = dict(self.parameters)
        known = {q.key for q in lw.parameters}
        if unknown := sorted(set(given) - known):
            raise ScenarioError(f"friction.{unknown[0]} is not a parameter of law {lw.name!r} "
                                f"(its parameters: {sorted(known) or 'none'})")
        object.__setattr__(self, "parameters", tuple(
            (q.key, q.check(f"friction.{q.key}", _pair(given.get(q.key, q.preset)))) for q in lw.parameters))

    @property
    def has_coulomb(self) -> bool:
        return any(self.coulomb_pos) or any(self.coulomb_neg)

    def parameter(self, key: str) -> tuple[float, float]:
        """The law's parameter ``key`` on (theta, psi)."""
        return dict(self.parameters)[key]

    def law_parameters(self) -> np.ndarray:
        """The law's parameters as the compiled step reads them: shape (2, n), a row per joint."""
        return np.array([[v[j] for _, v in self.parameters] for j in range(2)], dtype=np.float64).reshape(2, len(self.parameters))

    def bounds(self, rate: float) -> tuple[tuple[float, float], tuple[float, float]]:
        """The friction magnitudes [N m] the stick allows at joint rate ``rate`` [rad/s]:
        ((theta, psi) against positive motion, (theta, psi) against negative motion); at rate 0
        the static (breakaway) levels. Computed by the compiled step's own function."""
        from rtc.plant import kernel

        idx, p = laws()[self.law].index, self.law_parameters()
        b = [kernel.friction_bounds(idx, p[j], self.coulomb_pos[j], self.coulomb_neg[j], rate) for j in range(2)]
        return (b[0][0], b[1][0]), (b[0][1], b[1][1])


#: PUMA 560 friction referred to joints 1 and 2 (see the module docstring for the source), with the
#: Stribeck law at its presets (assumed; rtc/_friction.h).
PUMA560 = FrictionSpec(
    viscous=tuple(g * g * b for g, b in zip(_GEAR, _B_MOTOR)),
    coulomb_pos=tuple(g * tc[0] for g, tc in zip(_GEAR, _TC_MOTOR)),
    coulomb_neg=tuple(g * tc[1] for g, tc in zip(_GEAR, _TC_MOTOR)),
)
