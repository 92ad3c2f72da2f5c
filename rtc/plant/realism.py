"""A scenario's realistic plant: ``[sensors]``, ``[motors]``, ``[friction]``, ``[compliance]`` and ``realistic = true``.

The paper's plant has exact sensors, instant unlimited torque and no friction; every shipped
paper scenario keeps it (none of these keys: results unchanged). In a scenario:

* ``realistic = true`` turns on all three with their PUMA 560 defaults (:data:`rtc.plant.sensors.PUMA560`,
  :data:`rtc.plant.motors.PUMA560`, :data:`rtc.plant.friction.PUMA560`, cited there);
* a ``[sensors]``, ``[motors]`` or ``[friction]`` table turns that part on, its keys overriding
  the PUMA 560 defaults; ``enabled = false`` turns it off (also under ``realistic``).

With motors, the controller saturates its command at the motors' limit with anti-windup
(``[motors] antiwindup``, default true); ``[friction] compensation`` adds the friction the
joints will feel to the command (``"none"`` default, ``"measured"`` or ``"reference"`` rate).
The friction's viscous part is the model's joint damping (``[model] damping`` may not differ), the
motors' rotor inertia (``[motors] rotor_inertia``, PUMA 560: G^2 Jm) its joint armature (``[model] armature``
may not differ): the plant and the controller's design both include it.

``[compliance]`` (on under ``realistic``, :data:`rtc.plant.compliance.PUMA560`) makes each joint a
two-mass drive (:mod:`rtc.plant.compliance`): the rotor inertia moves from the link joint onto a rotor
hinge coupled to the link by the gear's stiffness and damping (the model's ``drive_stiffness`` and
``drive_damping``), the motor, the friction and the encoder act on the rotor. It needs a rotor
inertia > 0 (``[motors] rotor_inertia`` or ``[model] armature``): under ``realistic`` with the motors
off or without rotors, and no ``[compliance]`` table, the joints stay rigid.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

from rtc.errors import ScenarioError
from rtc.plant import compliance as _compliance, friction as _friction, motors as _motors, sensors as _sensors

__all__ = ["Realism", "FRICTION_COMPENSATIONS", "OBSERVERS", "from_tables", "TABLE_KEYS", "drive_overrides"]

#: How the controller compensates friction (``[friction] compensation``).
FRICTION_COMPENSATIONS = ("none", "measured", "reference")
#: Disturbance observers on the controller's torque (``[friction] observer``, rtc.control.observer).
OBSERVERS = ("none", "dob")

#: The keys of each table (for the schema and its reference).
TABLE_KEYS = {
    "sensors": ("enabled", "counts_per_rev", "noise_rad", "latency", "rate", "rate_bandwidth", "seed",
                "count_offset"),
    "motors": ("enabled", "torque_limit", "time_constant", "rotor_inertia", "antiwindup"),
    "friction": ("enabled", "viscous", "coulomb_pos", "coulomb_neg", "law",
                 *dict.fromkeys(q.key for lw in _friction.laws().values() for q in lw.parameters),
                 "compensation", "observer", "observer_bandwidth", "observer_model_scale"),
    "compliance": ("enabled", "stiffness", "damping", "deflection_compensation"),
}


@dataclass(frozen=True)
class Realism:
    """What of the realistic plant a scenario turns on (None: that part is ideal)."""

    realistic: bool = False
    sensors: _sensors.SensorSpec | None = None
    motors: _motors.MotorSpec | None = None
    friction: _friction.FrictionSpec | None = None
    #: the two-mass drives (rtc.plant.compliance), None: rigid joints
    compliance: _compliance.ComplianceSpec | None = None
    antiwindup: bool = True
    friction_compensation: str = "none"
    #: the disturbance observer (rtc.control.observer): "none" or "dob", its Q-filter frequency [Hz], model factor
    observer: str = "none"
    observer_bandwidth: float = 30.0
    observer_model_scale: float = 1.0
    #: the controller's reference shifted by the gears' gravity deflection (``[compliance]
    #: deflection_compensation``; ServoController.set_deflection_compensation), where it models gravity
    deflection_compensation: bool = True

    @property
    def on(self) -> bool:
        return (self.sensors is not None or self.motors is not None or self.friction is not None
                or self.compliance is not None)

    def to_dict(self) -> dict[str, Any]:
        """The scenario keys of this realism (the inverse of :func:`from_tables`)."""
        out: dict[str, Any] = {"realistic": self.realistic}
        s, m, f = self.sensors, self.motors, self.friction
        off = {"enabled": False}
        out["sensors"] = off if s is None else {
            "enabled": True, "counts_per_rev": "none" if s.counts_per_rev is None else list(s.counts_per_rev),
            "noise_rad": list(s.noise_rad), "latency": s.latency, "rate": s.rate,
            "rate_bandwidth": s.rate_bandwidth, "seed": s.seed,
            "count_offset": s.count_offset if isinstance(s.count_offset, str) else list(s.count_offset)}
        out["motors"] = off if m is None else {
            "enabled": True, "torque_limit": list(m.torque_limit), "time_constant": m.time_constant,
            "rotor_inertia": list(m.rotor_inertia), "antiwindup": self.antiwindup}
        out["friction"] = off if f is None else {
            "enabled": True, "viscous": list(f.viscous), "coulomb_pos": list(f.coulomb_pos),
            "coulomb_neg": list(f.coulomb_neg), "law": f.law, **{k: list(v) for k, v in f.parameters},
            "compensation": self.friction_compensation,
            "observer": self.observer, "observer_bandwidth": self.observer_bandwidth,
            "observer_model_scale": self.observer_model_scale}
        c = self.compliance
        out["compliance"] = off if c is None else {
            "enabled": True, "stiffness": list(c.stiffness), "damping": list(c.damping),
            "deflection_compensation": self.deflection_compensation}
        if not self.realistic:  # a part that is off needs no table (and a sweep may turn realistic on)
            out = {k: v for k, v in out.items() if v is not off}
        return out


def _pair(where: str, value: Any) -> tuple[float, float]:
    if isinstance(value, bool):
        raise ScenarioError(f"{where} must be a number or a pair [theta, psi], got {value!r}")
    if isinstance(value, (int, float)):
        return (float(value), float(value))
    if isinstance(value, (list, tuple)) and len(value) == 2 and not any(isinstance(v, bool) for v in value):
        return tuple(value)
    raise ScenarioError(f"{where} must be a number or a pair [theta, psi], got {value!r}")


def _bool(where: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise ScenarioError(f"{where} must be true or false, got {value!r}")
    return value


def _check_keys(source: str, name: str, spec: Any) -> dict[str, Any]:
    from rtc.validation import table

    return dict(table(name, spec, TABLE_KEYS[name], error=ScenarioError, where=source))


def from_tables(source: str, realistic: Any, tables: dict[str, Any]) -> Realism:
    """The :class:`Realism` of a scenario's ``realistic`` key and its three tables.

    Args:
        source: the scenario's file name, for messages.
        realistic: the top-level ``realistic`` value (bool).
        tables: ``{"sensors": ..., "motors": ..., "friction": ..., "compliance": ...}``, each the given
            table or None (a name left out: None).

    Raises:
        ScenarioError: a bad key or value, named with the file and the key.
    """
    realistic = _bool(f"{source}: realistic", realistic)
    out: dict[str, Any] = {"realistic": realistic}

    def table_on(name: str) -> dict[str, Any] | None:
        """The part's keys (``enabled`` taken out) when it is on, else None."""
        spec = tables.get(name)
        if spec is None and not realistic:
            return None
        t = _check_keys(source, name, spec if spec is not None else {})
        return t if _bool(f"{source}: {name}.enabled", t.pop("enabled", True)) else None

    try:
        if (t := table_on("sensors")) is not None:
            if "counts_per_rev" in t:
                c = t["counts_per_rev"]
                t["counts_per_rev"] = None if c == "none" else _pair("sensors.counts_per_rev", c)
            if "noise_rad" in t:
                t["noise_rad"] = _pair("sensors.noise_rad", t["noise_rad"])
            if "count_offset" in t and t["count_offset"] != "random":
                t["count_offset"] = _pair("sensors.count_offset", t["count_offset"])
            out["sensors"] = replace(_sensors.PUMA560, **t)
        if (t := table_on("motors")) is not None:
            out["antiwindup"] = _bool(f"{source}: motors.antiwindup", t.pop("antiwindup", True))
            for k in ("torque_limit", "rotor_inertia"):
                if k in t:
                    t[k] = _pair(f"motors.{k}", t[k])
            out["motors"] = replace(_motors.PUMA560, **t)
        if (t := table_on("friction")) is not None:
            comp = t.pop("compensation", "none")
            if comp not in FRICTION_COMPENSATIONS:
                raise ScenarioError(f"friction.compensation must be one of {list(FRICTION_COMPENSATIONS)}, "
                                    f"got {comp!r}")
            out["friction_compensation"] = comp
            obs = t.pop("observer", "none")
            if obs not in OBSERVERS:
                raise ScenarioError(f"friction.observer must be one of {list(OBSERVERS)}, got {obs!r}")
            out["observer"] = obs
            for k in ("observer_bandwidth", "observer_model_scale"):
                if k in t:
                    v = t.pop(k)
                    if isinstance(v, bool) or not isinstance(v, (int, float)) or not (v > 0 and v < float("inf")):
                        raise ScenarioError(f"friction.{k} must be a number > 0, got {v!r}")
                    out[k] = float(v)
            preset = _friction.PUMA560
            law = t.pop("law", preset.law)
            levels = {k: _pair(f"friction.{k}", t.pop(k)) if k in t else getattr(preset, k)
                      for k in ("viscous", "coulomb_pos", "coulomb_neg")}
            # what is left is the law's parameters (FrictionSpec names a key of another law)
            out["friction"] = _friction.FrictionSpec(
                **levels, law=law, parameters={k: _pair(f"friction.{k}", v) for k, v in t.items()})
        if tables.get("compliance") is None and ("motors" not in out or min(out["motors"].rotor_inertia) <= 0):
            pass  # the preset's compliance needs the motors' rotors: without them the joints stay rigid
        elif (t := table_on("compliance")) is not None:
            if "deflection_compensation" in t:
                out["deflection_compensation"] = _bool("compliance.deflection_compensation",
                                                       t.pop("deflection_compensation"))
            for k in ("stiffness", "damping"):
                if k in t:
                    t[k] = _pair(f"compliance.{k}", t[k])
            out["compliance"] = replace(_compliance.PUMA560, **t)
    except ScenarioError as e:
        msg = str(e)
        raise ScenarioError(msg if msg.startswith(source) else f"{source}: {msg}") from None
    return Realism(**out)


def apply_to_controller(realism: Realism, controller: Any) -> None:
    """Give the controller the motors' saturation (with anti-windup), the friction compensation and,
    on compliant drives, the gears' gravity-deflection compensation (a controller with a gravity model:
    compensation "unbalance" or "computed_torque"; one without has nothing to shift)."""
    if realism.motors is not None and hasattr(controller, "set_torque_limit"):
        controller.set_torque_limit(realism.motors.torque_limit, antiwindup=realism.antiwindup)
    if realism.friction is not None and realism.friction_compensation != "none":
        controller.set_friction_compensation(realism.friction, rate=realism.friction_compensation)
    if (realism.compliance is not None and realism.deflection_compensation
            and getattr(controller, "compensation", "none") != "none"
            and hasattr(controller, "set_deflection_compensation")):
        controller.set_deflection_compensation(realism.compliance.stiffness)


def drive_overrides(realism: Realism) -> dict[str, Any]:
    """The :class:`rtc.plant.model.ArmModel` parameters of the two-mass drives (``drive_stiffness``,
    ``drive_damping``), {} without compliance. Added when the arm is built, not kept in the scenario's
    ``[model]`` (so ``[compliance] enabled = false`` over a realistic scenario's tables makes it rigid)."""
    c = realism.compliance
    return {} if c is None else {"drive_stiffness": c.stiffness, "drive_damping": c.damping}


def model_overrides(source: str, realism: Realism, model: dict[str, Any]) -> dict[str, Any]:
    """The model overrides with the friction's viscous part as the joint damping and the motors'
    rotor inertia as the joint armature (so the plant and every design built on the model see both);
    ``[model]``'s drive keys checked against ``[compliance]`` (see :func:`drive_overrides`)."""
    out = dict(model)
    for part, key, field, what in ((realism.friction, "damping", "viscous", "the viscous friction is the joint damping"),
                                   (realism.motors, "armature", "rotor_inertia",
                                    "the rotor inertia is the joint armature"),
                                   (realism.compliance, "drive_stiffness", "stiffness", "the gears' stiffness"),
                                   (realism.compliance, "drive_damping", "damping", "the gears' damping")):
        if part is None:
            continue
        if part is realism.compliance:  # checked only: drive_overrides adds them when the arm is built
            if key in model and [float(v) for v in model[key]] != [float(v) for v in getattr(part, field)]:
                raise ScenarioError(f"{source}: model.{key}={list(model[key])} differs from "
                                    f"compliance.{field}={list(getattr(part, field))}: {what}; give one")
            continue
        value = [float(v) for v in getattr(part, field)]
        name = {"damping": "friction", "armature": "motors"}.get(key, "compliance")
        if key in model and [float(v) for v in model[key]] != value:
            raise ScenarioError(f"{source}: model.{key}={list(model[key])} differs from "
                                f"{name}.{field}={value}: {what}; give one")
        out[key] = tuple(value)
    if realism.compliance is not None and not all(float(a) > 0 for a in out.get("armature", (0.0, 0.0))):
        raise ScenarioError(f"{source}: compliance (a two-mass drive) needs a rotor inertia > 0 on each joint, "
                            f"got armature={list(out.get('armature', (0.0, 0.0)))} kg m^2: turn [motors] on "
                            "(rotor_inertia, PUMA 560 G^2 Jm) or give [model] armature")
    return out
