"""The scenario schema as data: one :class:`Key` per key (table, name, type, unit, default, allowed
values, meaning), and the helpers that read a table by it."""

from __future__ import annotations

import copy
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from rtc import resources as _resources
from rtc.control import adaptive as _adaptive
from rtc.control.synthesis.patterns import PATTERNS
from rtc.control.synthesis.sea_modes import MAX_SEA_MODES, MIN_MODE_FREQUENCY, MIN_MODE_SEPARATION
from rtc.conventions import ARM_JOINTS, COMPENSATIONS, GENERATORS
from rtc.errors import ScenarioError
from rtc.plant.model import PARAMETERS
from rtc.sea import mru as _mru
from rtc.validation import finite_float, one_of, table

JOINT_TABLE = "controller.JOINT"
"""Schema table of the joint design keys: in ``[controller]`` they set both joints, in
``[controller.theta]`` / ``[controller.psi]`` they override it for one joint."""


@dataclass(frozen=True)
class Key:
    """One key of the scenario schema.

    Attributes:
        table: dotted table name (``""``: top level; :data:`JOINT_TABLE`: the joint design keys).
        name: the key.
        type: its TOML type, in words.
        meaning: what it does, one line.
        unit: its unit (``""``: none).
        default: the value taken when the key is absent, as written in TOML (``None``:
            no value; then ``default_doc`` says what absence means).
        default_doc: the default in words, where ``default`` alone does not say it.
        required: the key must be given.
        choices: the allowed values, when they are a fixed set (validated so).
        allowed: the allowed values in words, otherwise.
        positive: a number that must be > 0 (validated so).
    """

    table: str
    name: str
    type: str
    meaning: str
    unit: str = ""
    default: Any = None
    default_doc: str = ""
    required: bool = False
    choices: tuple[Any, ...] = ()
    allowed: str = ""
    positive: bool = False

    @property
    def path(self) -> str:
        """The dotted key (``simulation.control_period``)."""
        return f"{self.table}.{self.name}" if self.table else self.name

    def allowed_doc(self) -> str:
        """The allowed values in words (for the reference)."""
        if self.allowed:
            return self.allowed
        if self.choices:
            return ", ".join(f"`{_toml(c)}`" for c in self.choices)
        return "> 0" if self.positive else ""


def _friction_law_keys() -> tuple[Key, ...]:
    """``[friction] law`` and its laws' parameters, from the laws rtc/_friction.h declares
    (rtc.plant.friction.laws): a new law brings its keys, ranges and presets with it."""
    from rtc.plant.friction import PUMA560, laws

    table = laws()
    out = [Key("friction", "law", "string", "the friction law: the stick's bounds as a function of the joint "
               "rate (rtc/_friction.h; the laws and their sources are listed below)", default=PUMA560.law,
               choices=tuple(table))]
    uses: dict[str, list] = {}
    for lw in table.values():
        for q in lw.parameters:
            uses.setdefault(q.key, []).append((lw.name, q))
    for key, rows in uses.items():
        q = rows[0][1]
        names = ", ".join(f"`{n}`" for n, _ in rows)
        presets = {r.preset for _, r in rows}
        allowed = {r.allowed for _, r in rows}
        out.append(Key(
            "friction", key, "number or pair", f"{q.meaning} (law {names})", unit=q.unit,
            default=[q.preset, q.preset] if len(presets) == 1 else None,
            default_doc="" if len(presets) == 1 else "; ".join(f"{n}: `{r.preset:g}`" for n, r in rows),
            allowed=allowed.pop() if len(allowed) == 1 else "; ".join(f"{n}: {r.allowed}" for n, r in rows)))
    return tuple(out)


_GENERATOR_DOC = ", ".join(f'"{g}"' for g in GENERATORS) + ', "sine:W" (W > 0 [rad/s])'

SCHEMA: tuple[Key, ...] = (
    # top level
    Key("", "name", "string", "the run's name: it names the output files",
        default="scenario", default_doc="the file name without `.toml` (other characters become `_`)",
        allowed="1-100 letters, digits, `.`, `_`, `-`; not starting with `.`"),
    Key("", "description", "string", "free text for the run's metadata and plot titles", default="",
        allowed=f"at most {_resources.MAX_DESCRIPTION} characters (rtc.resources.MAX_DESCRIPTION)"),
    Key("", "duration", "number", "simulated time (>= simulation.log_period; simulate, sweep and "
        "operability also need a steady window, duration x metrics.steady_fraction, of >= 10 log samples "
        "and >= the sea's peak period)", unit="s", required=True, positive=True),
    Key("", "model", "table", "overrides of the arm model's parameters", default={},
        default_doc="the shipped model"),
    Key("", "simulation", "table", "sampling periods, initial state, divergence limit", default={}),
    Key("", "controller", "table", "the controller and its per-joint design", default={}),
    Key("", "reference", "table", "reference commands per joint [rad]", default={},
        default_doc="zero"),
    Key("", "disturbance", "table", "joint-torque disturbances per joint [N m] (paper Eq. 3)",
        default={}, default_doc="zero"),
    Key("", "sea", "table", "the vessel's motion", default={"type": "still"}),
    Key("", "metrics", "table", "how the run is scored", default={}),
    Key("", "realistic", "boolean", "turn on the PUMA 560 sensors, motors and friction (rtc.plant.realism)",
        default=False, choices=(True, False)),
    Key("", "sensors", "table", "joint sensors the controller reads (keys below; rtc.plant.sensors)",
        default=None, default_doc="exact angles and rates (PUMA 560 encoders with `realistic`)"),
    Key("", "motors", "table", "torque limit and current-loop lag (keys below; rtc.plant.motors)",
        default=None, default_doc="instant, unlimited torque (PUMA 560 motors with `realistic`)"),
    Key("", "friction", "table", "Coulomb and viscous joint friction (keys below; rtc.plant.friction)",
        default=None, default_doc="the model's damping only (PUMA 560 friction with `realistic`)"),
    Key("", "compliance", "table", "joint compliance: each joint a two-mass drive, the motor, friction and "
        "encoder on the rotor (keys below; rtc.plant.compliance)", default=None,
        default_doc="rigid joints (the PUMA 560 values, assumed, with `realistic`)"),
    Key("", "mru", "table", "the motion reference unit through which `controller.base_feedforward`, "
        "an adaptive internal model's estimator and the pointing task see the vessel (keys below; rtc.sea.mru)",
        default=None,
        default_doc="the Kongsberg Seatex MRU 5 class (rtc.sea.mru.MRU5) when `base_feedforward = \"mru\"`, "
                    "a `w0 = \"adaptive\"` or `task = \"world_pointing\"`"),
    Key("", "task", "string", "what the arm does: track the joint references (`joints`), or hold link 2's "
        "direction fixed in the world (`world_pointing`: joint references from the inverse kinematics of "
        "the MRU-measured hull attitude, rtc.control.pointing; metrics.json gets a `world_pointing` block)",
        default="joints", choices=("joints", "world_pointing")),
    # [simulation]
    Key("simulation", "control_period", "number", "controller sampling period; a whole multiple "
        "of the model's `timestep`", unit="s", default=0.001, positive=True),
    Key("simulation", "log_period", "number", "log sampling period; a whole multiple of "
        "`control_period`", unit="s", default=0.01, positive=True),
    Key("simulation", "initial", "inline table", "the initial state (keys below); a key left "
        "out is 0", default={}),
    Key("simulation", "rate_limit", "number", "a joint rate beyond it ends the run as divergent",
        unit="rad/s", default=1000.0, positive=True),
    # simulation.initial, in the order of Scenario.initial
    Key("simulation.initial", "theta", "number", "waist angle theta at t = 0", unit="rad",
        default=0.0),
    Key("simulation.initial", "psi", "number", "shoulder angle psi at t = 0 (0: link 2 "
        "horizontal; positive down)", unit="rad", default=0.0),
    Key("simulation.initial", "theta_dot", "number", "waist rate at t = 0", unit="rad/s",
        default=0.0),
    Key("simulation.initial", "psi_dot", "number", "shoulder rate at t = 0", unit="rad/s",
        default=0.0),
    # [controller]
    Key("controller", "type", "string", "internal-model servo (`imp`, paper Sec. III-C), PID "
        "(`pid`), or no feedback (`none`: 0 N m plus the compensation; with compensation = \"none\" the "
        "unpowered arm, with \"unbalance\" the gravity hold only)", default="imp", choices=("imp", "pid", "none")),
    Key("controller", "compensation", "string", "nonlinear compensation added to the linear "
        "controller", default="unbalance", choices=COMPENSATIONS),
    Key("controller", "psi_star", "number", "operating point psi* of the linear design, "
        "J1 = M11(psi*)", unit="rad", default=0.0),
    Key("controller", "base_feedforward", "string", "torque feedforward that cancels the base's effect "
        "on the arm (rtc.control.feedforward): `\"mru\"` computes it online by inverse dynamics from the [mru]'s "
        "measured vessel motion and the measured arm state, added to the controller's torque",
        default="none", choices=("none", "mru")),
    Key("controller", "error_deadband", "number", "half-width of a dead zone on the error the controller "
        "sees (rtc.control.deadband: the friction literature's integrator deadband against stick-slip hunting; "
        "a disturbance observer still sees the measured angle); 0: off", unit="rad", default=0.0,
        allowed=">= 0"),
    Key("controller", "theta", "table", "joint design overrides for theta (keys below)",
        default={}),
    Key("controller", "psi", "table", "joint design overrides for psi (keys below)", default={}),
    Key("controller", "adaptive", "table", 'the adaptation of a `w0 = "adaptive"` internal model '
        "(keys below; rtc.control.adaptive)", default=None, default_doc='none; its defaults with `w0 = "adaptive"`'),
    # [controller.adaptive]: the adaptive internal model (rtc.control.adaptive)
    Key("controller.adaptive", "estimator", "string", "the frequency estimator: the adaptive notch filter "
        "of Hsu, Ortega & Damm (1999)", default=_adaptive.AdaptiveSpec.estimator, choices=_adaptive.ESTIMATORS),
    Key("controller.adaptive", "signal", "string", "what the estimator reads: the [mru]'s measured roll",
        default=_adaptive.AdaptiveSpec.signal, choices=_adaptive.SIGNALS),
    Key("controller.adaptive", "band", "list of 2 numbers", "the design frequency stays in [w_lo, w_hi]; an "
        "estimate outside is clamped and counted; a band that excludes the sea's dominant roll frequency "
        "over the run is an error", unit="rad/s", default=list(_adaptive.AdaptiveSpec.band),
        allowed="0 < w_lo < w_hi"),
    Key("controller.adaptive", "min_update_s", "number", "period of the design updates (the internal model "
        "is re-solved at most this often)", unit="s", default=_adaptive.AdaptiveSpec.min_update_s,
        allowed="> 0, a whole number of control periods"),
    Key("controller.adaptive", "max_rate", "number", "rate limit of the design frequency", unit="rad/s^2",
        default=_adaptive.AdaptiveSpec.max_rate, positive=True),
    Key("controller.adaptive", "initial", 'number or "dominant"', "the first design frequency (and the "
        "estimator's start); \"dominant\": the sea's dominant roll frequency at t = 0", unit="rad/s",
        default=_adaptive.AdaptiveSpec.initial, allowed='inside `band`, or "dominant"'),
    Key("controller.adaptive", "gain", "number", "adaptation gain gamma (normalised: the estimate's time "
        "constant near convergence is 1/(2 gamma))", unit="1/s", default=_adaptive.AdaptiveSpec.gain,
        positive=True),
    Key("controller.adaptive", "damping", "number", "damping ratio zeta of the estimator's band-pass",
        default=_adaptive.AdaptiveSpec.damping, positive=True),
    Key("controller.adaptive", "power_window", "number", "time constant of the signal power that "
        "normalises the gain", unit="s", default=_adaptive.AdaptiveSpec.power_window, positive=True),
    Key("controller.adaptive", "deadband", "number", "relative move of the design frequency below which "
        "the design is not re-solved", default=_adaptive.AdaptiveSpec.deadband, allowed=">= 0"),
    # joint design: in [controller] for both joints, in [controller.theta|psi] for one
    Key(JOINT_TABLE, "poles", "number, list of numbers or inline table", "closed-loop poles; one "
        "value: all poles there (pid: three, an ideal PID); pid with a list of four: a filtered PID; "
        "a table: a pattern at a bandwidth [rad/s] for however many poles the design places "
        "(rtc.control.synthesis.patterns; pid: three)",
        unit="1/s", default=-1.0,
        allowed='each < 0; or `{ pattern = "butterworth", bandwidth = 8.0 }` with pattern one of '
                + ", ".join(f'"{p}"' for p in PATTERNS) + ' ("repeated": all at -bandwidth), bandwidth > 0; '
                'imp only: `{ pattern = "separated", bandwidth = 40.0, model_bandwidth = 1.0, model_damping = 0.7 }` '
                "(stabilising poles at -bandwidth, one at -model_bandwidth per integrator of the internal model, "
                "each sine's pair at its frequency with damping model_damping in (0, 1]: a downward gain margin "
                "like the PID's; rtc.control.synthesis.patterns)"),
    Key(JOINT_TABLE, "w0", 'number, "dominant" or "adaptive"', 'frequency of the internal model\'s "sine"; '
        '"dominant": the [sea]\'s dominant roll frequency; "adaptive": it follows an online estimate '
        "(`[controller.adaptive]`, rtc.control.adaptive)", unit="rad/s", default=1.0,
        allowed='> 0, "dominant" or "adaptive"'),
    Key(JOINT_TABLE, "internal_model", "string, list of strings or inline table", "generators of "
        'the internal model (imp); "sine" is at w0. A table gives sine modes: `modes = "sea"` with '
        "`count` picks the frequencies holding the most power of the equivalent disturbance the "
        "[sea] puts on this joint (rtc.plant.equivalent.sea_modes), `modes = [w1, ...]` lists them [rad/s]; "
        "`generators` (default `[\"ramp\"]`) adds the step/ramp part",
        default=["ramp", "sine"],
        allowed=_GENERATOR_DOC + f'; or `{{ modes = "sea", count = 3 }}` (count 1..{MAX_SEA_MODES}) or '
                f"`{{ modes = [0.6, 1.2] }}` (1..{MAX_SEA_MODES} frequencies >= {MIN_MODE_FREQUENCY:g} "
                f"rad/s, below Nyquist, at least {MIN_MODE_SEPARATION:g} apart relative), with optional "
                '`generators = ["ramp"]` (no "sine")'),
    Key(JOINT_TABLE, "gains", "list of 3 numbers", "PID gains [Kp, Ki, Kd] instead of poles (pid)",
        unit="N m/rad, N m/(rad s), N m s/rad", default_doc="none: designed from `poles`",
        allowed="finite"),
    Key(JOINT_TABLE, "derivative_filter", "number", "with `gains`: time constant of the PID's "
        "derivative filter (pid)", unit="s", default_doc="none: derivative on the measured rate",
        positive=True),
    # [sensors], [motors], [friction]: a table given turns that part on (rtc.plant.realism)
    Key("sensors", "enabled", "boolean", "turn the sensors on or off", default=True, choices=(True, False)),
    Key("sensors", "counts_per_rev", 'pair of numbers, or "none"', "encoder counts per joint revolution",
        default=[62611.1, 107815.0], allowed='> 0; "none": no quantisation'),
    Key("sensors", "noise_rad", "number or pair", "standard deviation of additive angle noise", unit="rad",
        default=[0.0, 0.0], allowed=">= 0"),
    Key("sensors", "latency", "integer", "delay of every sample", unit="control periods", default=0,
        allowed=f"whole number >= 0, at most {_resources.MAX_LATENCY_S:g} s of control periods "
                "(rtc.resources.MAX_LATENCY_S)"),
    Key("sensors", "rate", "string", "how the controller's joint rate is estimated from the angles",
        default="filtered", choices=("difference", "filtered", "observer")),
    Key("sensors", "rate_bandwidth", "number", "bandwidth of the rate filter or observer", unit="rad/s",
        default=200.0, positive=True),
    Key("sensors", "seed", "integer", "seed of the noise generator (and of a random count_offset)", default=0,
        allowed=">= 0"),
    Key("sensors", "count_offset", 'pair of numbers, or "random"', "the encoders' count phase: edges at "
        "(k - o) res (rtc.plant.sensors)", unit="counts", default="random", allowed='[0, 1) each; "random": drawn from seed'),
    Key("motors", "enabled", "boolean", "turn the motors on or off", default=True, choices=(True, False)),
    Key("motors", "torque_limit", "number or pair", "saturation of the motor torque", unit="N m",
        default=[97.6, 186.4], positive=True),
    Key("motors", "time_constant", "number", "current-loop time constant (0: instant)", unit="s",
        default=0.001, allowed=">= 0"),
    Key("motors", "rotor_inertia", "number or pair", "the rotors' inertia at the joints, G^2 Jm (the model's "
        "joint armature; PUMA 560: Corke & Armstrong-Hélouvry 1994)", unit="kg m^2",
        default=[0.784, 2.3248], allowed=">= 0"),
    Key("motors", "antiwindup", "boolean", "the controller conditions its state on the saturated "
        "command", default=True, choices=(True, False)),
    Key("friction", "enabled", "boolean", "turn the friction on or off", default=True, choices=(True, False)),
    Key("friction", "viscous", "number or pair", "viscous friction (the model's joint damping)",
        unit="N m s/rad", default=[5.8019, 9.4969], allowed=">= 0"),
    Key("friction", "coulomb_pos", "number or pair", "Coulomb friction opposing positive motion",
        unit="N m", default=[24.7314, 13.5847], allowed=">= 0"),
    Key("friction", "coulomb_neg", "number or pair", "Coulomb friction opposing negative motion",
        unit="N m", default=[27.2358, 7.6549], allowed=">= 0"),
    *_friction_law_keys(),
    Key("friction", "compensation", "string", "friction the controller adds to its command, from "
        "the measured or the reference rate", default="none", choices=("none", "measured", "reference")),
    Key("friction", "observer", "string", "a disturbance observer on the controller's torque: estimates the "
        "friction and every other torque the nominal joint J s^2 + b s does not explain (rtc.control.observer)",
        default="none", choices=("none", "dob")),
    Key("friction", "observer_bandwidth", "number", "the observer's Q-filter frequency (2nd order)", unit="Hz",
        default=30.0, positive=True, allowed="> 0, below the Nyquist frequency"),
    Key("friction", "observer_model_scale", "number", "factor on the observer's nominal J and b (its model "
        "error; 1: the plant's values)", default=1.0, positive=True),
    Key("compliance", "enabled", "boolean", "turn the joint compliance on or off", default=True,
        choices=(True, False)),
    Key("compliance", "stiffness", "number or pair", "gear/shaft stiffness k between rotor and link (assumed: "
        "a 20 Hz locked-rotor resonance at psi = 0, rtc.plant.compliance)", unit="N m/rad",
        default=[15000.0, 10000.0], positive=True),
    Key("compliance", "damping", "number or pair", "gear/shaft damping c (assumed: damping ratio 0.05 of "
        "the free mode)", unit="N m s/rad", default=[8.0, 7.0], allowed=">= 0"),
    Key("compliance", "deflection_compensation", "boolean", "shift the controller's reference by the gears' "
        "gravity deflection K^-1 g(r) (De Luca, Siciliano & Zollo 2005), where the controller models gravity "
        "(compensation unbalance or computed_torque)", default=True, choices=(True, False)),
    # [mru]: read by the base feedforward (rtc.sea.mru); per DOF (heave, roll, pitch, yaw)
    *(Key("mru", name, "number or list of 4", meaning, unit=unit, default=list(getattr(_mru.MRU5, name)),
          allowed=allowed) for name, unit, allowed, meaning in (
        ("noise", "m, rad", ">= 0", "standard deviation of the white position noise (heave, roll, pitch, yaw)"),
        ("rate_noise", "m/s, rad/s", ">= 0", "standard deviation of the white rate noise"),
        ("acc_noise", "m/s^2, rad/s^2", ">= 0", "standard deviation of the white acceleration noise"),
        ("bias", "m, rad", "finite", "constant position bias"),
        ("rate_bias", "m/s, rad/s", "finite", "constant rate bias"),
        ("acc_bias", "m/s^2, rad/s^2", "finite", "constant acceleration bias"))),
    Key("mru", "latency", "integer", "delay of every output", unit="control periods",
        default=_mru.MRU5.latency,
        allowed=f"whole number >= 0, at most {_resources.MAX_LATENCY_S:g} s of control periods "
                "(rtc.resources.MAX_LATENCY_S)"),
    Key("mru", "seed", "integer", "seed of the noise generator", default=_mru.MRU5.seed, allowed=">= 0"),
    # [metrics]
    Key("metrics", "steady_fraction", "number", "final fraction of the run taken as steady state",
        default=0.2, positive=True, allowed="> 0 and < 1"),
)
"""Every key a scenario's own tables accept; ``[model]``, ``[reference]``, ``[disturbance]``
and ``[sea]`` are read by rtc.plant.model, rtc.simulation.signals and rtc.sea.waves (see :func:`reference_markdown`)."""

_KEYS: dict[tuple[str, str], Key] = {(k.table, k.name): k for k in SCHEMA}


def keys(table_name: str) -> tuple[str, ...]:
    """The keys a scenario table accepts, e.g. ``keys("simulation")``.

    ``""`` is the top level; ``"controller"`` includes the joint design keys;
    ``"controller.theta"`` / ``"controller.psi"`` are those keys; ``"model"`` is
    :data:`rtc.plant.model.PARAMETERS`; ``"reference"`` / ``"disturbance"`` the joints.

    Raises:
        ScenarioError: no such table.
    """
    if table_name == "model":
        return tuple(PARAMETERS)
    if table_name in ("reference", "disturbance"):
        return ARM_JOINTS
    if table_name in tuple(f"controller.{j}" for j in ARM_JOINTS):
        table_name = JOINT_TABLE
    names = [k.name for k in SCHEMA if k.table == table_name]
    if table_name == "controller":
        names += keys(JOINT_TABLE)
    if not names:
        raise ScenarioError(f"no scenario table {table_name!r}")
    return tuple(names)


def _default(table_name: str, name: str) -> Any:
    return copy.deepcopy(_KEYS[(table_name, name)].default)


def _as_tuple(value: Any) -> tuple:
    return tuple(value) if isinstance(value, (list, tuple)) else (value,)


def _err(source: str, key: str, reason: str) -> ScenarioError:
    return ScenarioError(f"{source}: {key}: {reason}")


def _table(source: str, name: str, value: Any) -> Mapping[str, Any]:
    return table(name, value, keys(name), error=ScenarioError, where=source)


def _number(source: str, key: str, value: Any, *, positive: bool = False) -> float:
    return finite_float(key, value, error=ScenarioError, positive=positive, where=source)


def _get(source: str, table_name: str, spec: Mapping[str, Any], name: str) -> Any:
    """``spec[name]``, or the schema's default; ScenarioError if a required key is missing."""
    k = _KEYS[(table_name, name)]
    if name in spec:
        return spec[name]
    if k.required:
        unit = f" [{k.unit}]" if k.unit else ""
        raise _err(source, k.path, f"is required ({k.meaning}{unit})")
    return _default(table_name, name)


def _value(source: str, table_name: str, spec: Mapping[str, Any], name: str) -> Any:
    """A scalar key read and checked as the schema says (choices, number, > 0)."""
    k = _KEYS[(table_name, name)]
    raw = _get(source, table_name, spec, name)
    if k.choices:
        return one_of(k.path, raw, k.choices, error=ScenarioError, where=source)
    if k.type == "number":
        return _number(source, k.path, raw, positive=k.positive)
    return raw


def _num(x: float) -> str:
    r = repr(float(x))
    return r if len(r) <= 10 else f"{x:.6g}"


def _toml(value: Any) -> str:
    """``value`` as TOML writes it (for the reference)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (int, np.integer)):
        return str(value)
    if isinstance(value, (float, np.floating)):
        return _num(value)
    if isinstance(value, Mapping):
        return "{ " + ", ".join(f"{k} = {_toml(v)}" for k, v in value.items()) + " }" if value else "{}"
    if isinstance(value, Sequence):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    raise TypeError(f"no TOML form for {value!r}")
