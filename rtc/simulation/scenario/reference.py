"""The reference of every key, ``docs/scenarios.md`` (:func:`reference_markdown`), rendered from the
schema."""

from __future__ import annotations

import argparse
import dataclasses
import inspect
import re
import sys
from collections.abc import Mapping, Sequence
from typing import Any

from rtc.conventions import ARM_JOINTS, BASE_DOFS
from rtc.errors import ModelError
from rtc.plant.model import PARAMETERS
from rtc.sea import sea_table, spreading, vessels, waves
from rtc.simulation import signals
from rtc.simulation.scenario.schema import JOINT_TABLE, SCHEMA, Key, _toml

EXAMPLE = '''\
name = "example"
description = "internal-model controller; step on theta, ramp disturbance on psi"
duration = 60.0                        # [s]

[model]                                # overrides of the shipped model
link2_mass = 17.4                      # [kg]

[simulation]
control_period = 0.001                 # [s]
initial = { psi = 0.1 }                # [rad]; the rest of the state starts at 0

[controller]
type = "imp"
compensation = "unbalance"
poles = -1.0                           # [1/s], both joints
internal_model = ["ramp", "sine"]
[controller.psi]                       # psi only
w0 = 2.0                               # [rad/s]

[reference]                            # [rad]
theta = { type = "step", amplitude = 0.5 }
[disturbance]                          # [N m]
psi = { type = "ramp", slope = 0.1 }
[sea]
type = "regular"
roll = { amplitude = 0.1, w = 0.6 }    # [rad], [rad/s]

[metrics]
steady_fraction = 0.2
'''
"""A scenario using most tables (tested to load)."""

_TABLE_DOC = {
    "": "Keys outside any table.",
    "simulation": "How the closed loop is sampled, where it starts, when it has diverged.",
    "simulation.initial": "The initial state, an inline table: `initial = { theta = 0.1, psi_dot = 0.0 }`.",
    "controller": "The controller, its compensation and its design. The joint design keys "
                  "(`poles` ... `derivative_filter`) set both joints here; `[controller.theta]` "
                  "and `[controller.psi]` override them for one joint.",
    JOINT_TABLE: "Per-joint overrides of the joint design keys of `[controller]` (same types, "
                 "units and allowed values); a key left out takes `[controller]`'s value.",
    "metrics": "How the run is scored.",
    "controller.adaptive": "The adaptive internal model (rtc.control.adaptive), read where a joint has `w0 = "
                           "\"adaptive\"`: the Hsu-Ortega-Damm adaptive notch filter estimates the roll's "
                           "frequency from the [mru]'s measured roll (MRU 5 defaults when `[mru]` is left "
                           "out); every `min_update_s` the internal model is re-solved at the estimate, "
                           "clamped to `band` and rate-limited by `max_rate`, with a bumpless transfer of "
                           "the controller state.",
    "mru": "The motion reference unit (rtc.sea.mru), read by `controller.base_feedforward = \"mru\"` and by "
           "a `w0 = \"adaptive\"` internal model's estimator (the roll): the "
           "measured vessel motion is the true one plus white noise and a constant bias, delayed by "
           "`latency` control periods. A figure is one number for all four DOFs or a list "
           "[heave, roll, pitch, yaw]; the defaults are the Kongsberg Seatex MRU 5 class (cited in "
           "rtc/sea/mru.py); zeros and `latency = 0` give an ideal MRU.",
    "sensors": "The joint sensors the controller reads (rtc.plant.sensors): quantised encoders, noise, latency "
               "and the rate estimate. Left out: exact angles and rates, or the PUMA 560's with `realistic = "
               "true`. A pair is (theta, psi); one number sets both.",
    "motors": "The motors between the command and the joints (rtc.plant.motors): torque limit, current-loop "
              "lag, rotor inertia. Left out: instant, unlimited torque, or the PUMA 560's with `realistic`.",
    "friction": "Joint friction (rtc.plant.friction): viscous plus the discrete stick whose bounds the law "
                "gives (the laws are listed below), and what the controller does about it. Left out: the "
                "model's damping only, or the PUMA 560's friction with `realistic`.",
    "compliance": "Joint compliance (rtc.plant.compliance): each joint a two-mass drive, the motor, friction "
                  "and encoder on the rotor. Needs the motors' rotor inertia. Left out: rigid joints, or "
                  "the assumed PUMA 560 values with `realistic`.",
}

# Signal keys of rtc.simulation.signals.from_dict: (type, unit as a reference, unit as a disturbance, meaning)
_SIGNAL_KEYS = {
    "type": ("string", "", "", "the signal's form"),
    "value": ("number", "rad", "N m", "the constant value"),
    "amplitude": ("number", "rad", "N m", "step height or sine amplitude"),
    "slope": ("number", "rad/s", "N m/s", "slope of the ramp"),
    "w": ("number", "rad/s", "rad/s", "frequency of the sine"),
    "phase": ("number", "rad", "rad", "phase of the sine"),
    "t0": ("number", "s", "s", "switch-on time: the signal is 0 before it"),
    "terms": ("list of signal tables", "", "", "the signals summed"),
}
_SIGNAL_FORMS = {
    "zero": "0 for all t.",
    "constant": "`value` for all t.",
    "step": "`amplitude` for t >= t0, 0 before.",
    "ramp": "`slope (t - t0)` for t >= t0, 0 before.",
    "sine": "`amplitude sin(w t + phase)`; with `t0`: `amplitude sin(w (t - t0) + phase)` for "
            "t >= t0, 0 before.",
    "sum": "The sum of `terms`, e.g. `{ type = \"sum\", terms = [{ type = \"step\", amplitude = 1.0 }, "
           "{ type = \"sine\", amplitude = 0.1, w = 2.0 }] }`.",
}
_SEA_FORMS = {
    "still": "The vessel does not move.",
    "regular": "One sine per DOF, `q = amplitude sin(w t + phase)`; a DOF left out stays at 0, "
               "e.g. `roll = { amplitude = 0.1745, w = 0.6 }`.",
    "multisine": "A sum of sines per DOF, each DOF a list of sine tables, e.g. "
                 "`roll = [{ amplitude = 0.1, w = 0.6 }, { amplitude = 0.02, w = 1.3 }]`.",
    "irregular": "An irregular sea (JONSWAP or Pierson-Moskowitz spectrum, random phases), "
                 "long-crested or with `spreading` short-crested, seen through the RAOs of "
                 "`vessel` at `speed_mps`; give `sea_state`, or `hs` and `tp`; and `heading` or "
                 "`heading_deg`.",
}
_DOF_UNIT = {"heave": "m", "roll": "rad", "pitch": "rad", "yaw": "rad"}
# Keys of an irregular sea (rtc.sea.waves): (type, unit, allowed, meaning); defaults are read from
# IrregularSea.from_spectrum where it has them, the allowed spectra and sea states from rtc.sea.waves.
_IRREGULAR_DOC = {
    "type": ("string", "", '`"irregular"`', "the form"),
    "seed": ("integer", "", ">= 0", "seeds numpy.random.default_rng: the same seed, the same sea"),
    "spectrum": ("string", "", None, "the wave spectrum"),
    "sea_state": ("integer", "", None, "WMO sea-state code: its Hs and Tp (instead of `hs`, `tp`)"),
    "hs": ("number", "m", "> 0", "significant wave height"),
    "tp": ("number", "s", "> 0", "peak (modal) period"),
    "heading": ("number", "rad", "finite", "direction the waves come from, relative to the bow: "
                "0 head seas, pi/2 beam seas"),
    "heading_deg": ("number", "deg", "finite", "the same in degrees (instead of `heading`)"),
    "n_components": ("integer", "", ">= 1", "number of harmonics sampled from the spectrum"),
    "w_range": ("list of 2 numbers", "rad/s", "0 < w_min < w_max", "frequency band sampled"),
    "gamma": ("number", "", ">= 1", "JONSWAP peak enhancement (ignored for Pierson-Moskowitz); left "
              "out, DNV-RP-C205 §3.5.5.5's rule of Tp/sqrt(Hs) (rtc.sea.waves.dnv_gamma; a drifting sea: 3.3)"),
    "jitter": ("boolean", "", "true, false", "draw each frequency inside its bin (the record "
               "does not repeat); false: bin centres"),
    "raos": ("table", "", "", "the vessel's response amplitude operators (below)"),
    "vessel": ("string", "", None, "the vessel whose RAOs move the base: `parametric` (with "
               "`raos` below) or a ShipX table from Fossen's MSS (rtc.sea.vessels)"),
    "speed_mps": ("number", "m/s", "inside the vessel's table", "forward speed: the waves are met at "
                  "the encounter frequency w + w^2 U cos(heading) / g"),
    "spreading": ("table", "", "", "directional spreading: a short-crested sea (below)"),
    "tp_drift": ("list of 2 numbers", "s", "> 0 each", "a drifting sea (rtc.sea.drift): the peak period moves "
                 "from the first to the second value over `drift_duration` (a smooth step; instead of "
                 "`tp`; with `hs` or `sea_state` for Hs; the parametric vessel, long-crested, only)"),
    "drift_duration": ("number", "s", "> 0", "with `tp_drift`: the time over which the peak period moves"),
    "base": ("string", "", '`"6dof"`, `"4dof"`', "the base the vessel drives: `\"6dof\"` all six DOFs of the "
             "deck at the mount (surge and sway with the mount's lever arm; a ShipX vessel only), `\"4dof\"` "
             "the paper's simplification (heave, roll, pitch, yaw; surge and sway dropped; docs/vessels.md)"),
    "mount": ("list of 3 numbers", "m", "inside the vessel's hull (rtc.sea.vessels hull_box)",
              "the arm's mount point (x forward, y to starboard, z down from the vessel's motion "
              "reference point; a ShipX vessel only): the arm stands there on the 6-DOF base "
              "(surge and sway added)"),
}
_IRREGULAR_DEFAULTS_DOC = {"seed": "**required**", "w_range": "(0.5 wp, 4 wp), wp = 2 pi / tp",
                           "raos": "the default vessel (below)", "type": "**required**",
                           "vessel": '`"parametric"`', "speed_mps": "`0.0`",
                           "spreading": "none (long-crested)",
                           "mount": "none: a ShipX vessel's arm at (0, 0, -mount_height), on the reference "
                                    "point's vertical (the 4-DOF base's place)",
                           "base": '`"6dof"` for a ShipX vessel, `"4dof"` for the parametric one',
                           "gamma": "DNV's rule: 5 (Tp/sqrt(Hs) <= 3.6), exp(5.75 - 1.15 Tp/sqrt(Hs)), "
                                    "1 (>= 5)",
                           "tp_drift": "none: a stationary sea", "drift_duration": "`600.0`"}




def _code(value: Any) -> str:
    return f"`{_toml(value)}`"


def _md_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    def line(cells: Sequence[str]) -> str:
        return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"
    return [line(header), "|" + "|".join("---" for _ in header) + "|", *(line(r) for r in rows), ""]


_HEADER = ("key", "type", "unit", "default", "allowed", "meaning")


def _key_row(k: Key) -> list[str]:
    if k.required:
        default = "**required**"
    elif k.default_doc:
        default = k.default_doc
    else:
        default = "none" if k.default is None else _code(k.default)
    return [f"`{k.name}`", k.type, k.unit, default, k.allowed_doc(), k.meaning]


def _heading(table_name: str) -> str:
    if table_name == "":
        return "## Top level"
    if table_name == JOINT_TABLE:
        return "## " + ", ".join(f"`[controller.{j}]`" for j in ARM_JOINTS)
    return f"## `[{table_name}]`"


def _schema_section(table_name: str) -> list[str]:
    rows = [_key_row(k) for k in SCHEMA if k.table == table_name]
    if table_name == "controller":
        rows += [_key_row(k) for k in SCHEMA if k.table == JOINT_TABLE]
    if table_name == JOINT_TABLE:
        rows = [[f"`{k.name}`", k.type, k.unit, "`[controller]`'s", k.allowed_doc(), k.meaning]
                for k in SCHEMA if k.table == JOINT_TABLE]
    return [_heading(table_name), "", _TABLE_DOC[table_name], "", *_md_table(_HEADER, rows)]


def _model_section() -> list[str]:
    from rtc.plant.model import ArmModel

    shipped_values = ArmModel().parameters()

    def accepts(name: str, value: Any) -> bool:
        try:
            PARAMETERS[name].check(name, value)
        except ModelError:
            return False
        return True

    rows = []
    for name, p in PARAMETERS.items():
        if name not in shipped_values:  # the two-mass drive's: the shipped model is rigid
            match = re.fullmatch(r"(.*?)\s*\[([^\]]+)\]\s*(\(.*\))?", p.doc)
            meaning, unit = (match.group(1) + (" " + match.group(3) if match.group(3) else ""), match.group(2))
            allowed = "> 0 each" if not accepts(name, [0.0, 0.0]) else ">= 0 each"
            rows.append([f"`{name}`", "number or list of 2 numbers", unit, "none: rigid joints", allowed, meaning])
            continue
        default = shipped_values[name]
        match = re.fullmatch(r"(.*?)\s*\[([^\]]+)\]", p.doc)
        meaning, unit = (match.group(1), match.group(2)) if match else (p.doc, "")
        if isinstance(default, list):
            n = len(default)
            kind = (f"number or list of {n} numbers" if accepts(name, 1.0) else f"list of {n} numbers")
            probe = lambda x, n=n: [x] * n  # noqa: E731
        else:
            kind, probe = "number", (lambda x: x)
        allowed = ("> 0" if not accepts(name, probe(0.0)) else
                   ">= 0" if not accepts(name, probe(-1.0)) else "finite")
        if isinstance(default, list):
            allowed += " each"
            if len(default) == 3 and not accepts(name, [1.0, 1.0, 3.0]):
                allowed += "; each at most the sum of the other two"
        rows.append([f"`{name}`", kind, unit, _code(default), allowed, meaning])
    return ["## `[model]`", "",
            "Overrides of the shipped MJCF model's parameters (`rtc.plant.model.PARAMETERS`); the "
            "defaults are the shipped model's values. A pair is (theta, psi); one number sets both.",
            "", *_md_table(_HEADER, rows)]


def _friction_laws_section() -> list[str]:
    from rtc.plant.friction import laws

    rows = [[f"`{lw.name}`", lw.meaning, ", ".join(f"`{q.key}`" for q in lw.parameters) or "none", lw.source]
            for lw in laws().values()]
    return ["### Friction laws", "",
            "`[friction] law` picks the stick's bounds F(v) against each direction of motion, from the Coulomb "
            "levels and the law's parameters (declared with their presets and ranges in `rtc/_friction.h`; "
            "a key of another law than the one picked is an error).", "",
            *_md_table(("law", "curve", "parameters", "source"), rows)]


def _described(docs: Mapping[str, Any], key: str, where: str) -> Any:
    """``docs[key]``; a key a validator accepts but the reference does not describe is an error."""
    if key not in docs:
        raise KeyError(f"{key!r} is accepted by rtc.simulation.signals / rtc.sea.waves but not described: "
                       f"add it to rtc.simulation.scenario.{where}")
    return docs[key]


def _fields(cls: type) -> dict[str, Any]:
    """Dataclass field name -> default (``dataclasses.MISSING`` when required)."""
    return {f.name: f.default for f in dataclasses.fields(cls) if f.init}


def _signal_section() -> list[str]:
    out = ["## `[reference]`, `[disturbance]`", "",
           "One signal table per joint (`rtc.simulation.signals.from_dict`); a joint left out is zero, e.g. "
           "`theta = { type = \"step\", amplitude = 0.5 }`. As a reference a signal is in rad; as "
           "a disturbance it is the joint torque tau_dist in N m, which the paper's Eq. 3 subtracts "
           "from the motor torque (a positive disturbance pushes the joint towards negative angles).",
           "", *_md_table(_HEADER, [[f"`{j}`", "signal table", "", "`{ type = \"zero\" }`", "", f"the {j} joint's signal"]
                                    for j in signals.JOINTS])]
    for kind, (required, optional) in signals._FIELDS.items():
        defaults = _fields(signals._CLASSES[kind]) if kind in signals._CLASSES else {}
        rows = []
        for name in ("type", *required, *optional):
            kind_doc, ref_unit, dist_unit, meaning = _described(_SIGNAL_KEYS, name, "_SIGNAL_KEYS")
            unit = ref_unit if ref_unit == dist_unit else f"{ref_unit} (reference), {dist_unit} (disturbance)"
            if name == "type" or name in required:
                default = "**required**"
            else:
                d = defaults.get(name)
                default = "none: always on" if d is None else _code(d)
            allowed = _code(kind) if name == "type" else ("> 0" if name == "w" else "")
            rows.append([f"`{name}`", kind_doc, unit, default, allowed, meaning])
        out += [f"### Signal `type = \"{kind}\"`", "", _described(_SIGNAL_FORMS, kind, "_SIGNAL_FORMS"), "",
                *_md_table(_HEADER, rows)]
    return out


def _sea_section() -> list[str]:
    sine = _fields(waves.DofSine)
    rao = _fields(waves.DofRao)
    out = ["## `[sea]`", "",
           "The vessel's motion (`rtc.sea.sea_table.from_dict`) in Fossen's convention: heave [m] positive "
           "down; roll, pitch, yaw [rad]. `type` picks the form.", ""]
    for kind, text in _SEA_FORMS.items():
        out += [f"### Sea `type = \"{kind}\"`", "", text, ""]
        if kind == "still":
            rows = [["`type`", "string", "", "**required**", _code(kind), "the form"]]
        elif kind in ("regular", "multisine"):
            what = "sine table" if kind == "regular" else "list of sine tables"
            rows = [["`type`", "string", "", "**required**", _code(kind), "the form"]]
            rows += [[f"`{d}`", what, "", "still", "", f"the {d} motion [{_DOF_UNIT[d]}]"] for d in BASE_DOFS]
        else:
            signature = inspect.signature(waves.IrregularSea.from_spectrum).parameters
            rows = []
            for name in ("type", "seed", *sea_table.IRREGULAR_KEYS):
                if name in [r[0].strip("`") for r in rows]:
                    continue
                kind_doc, unit, allowed, meaning = _described(_IRREGULAR_DOC, name, "_IRREGULAR_DOC")
                if name == "spectrum":
                    allowed = ", ".join(_code(s) for s in waves.SPECTRUM_KINDS)
                elif name == "vessel":
                    allowed = ", ".join(_code(n) for n in vessels.names())
                elif name == "sea_state":
                    allowed = "; ".join(f"`{c}`: {s.description}, Hs {s.hs} m, Tp {s.tp} s"
                                        for c, s in waves.SEA_STATES.items())
                if name in _IRREGULAR_DEFAULTS_DOC:
                    default = _IRREGULAR_DEFAULTS_DOC[name]
                elif name in signature and signature[name].default not in (inspect.Parameter.empty, None):
                    default = _code(signature[name].default)
                else:
                    default = "none"
                rows.append([f"`{name}`", kind_doc, unit, default, allowed, meaning])
        out += _md_table(_HEADER, rows)
    units = {"amplitude": "m (heave) or rad", "w": "rad/s", "phase": "rad"}
    meanings = {"amplitude": "amplitude of the sine", "w": "frequency", "phase": "phase"}
    rows = [[f"`{n}`", "number", units[n], "**required**" if d is dataclasses.MISSING else _code(d),
             "> 0" if n == "w" else "", meanings[n]] for n, d in sine.items()]
    out += ["### Sea sine table", "",
            "A DOF of a regular sea (`[sea.roll]`), or one entry of a multisine DOF's list: "
            "`amplitude sin(w t + phase)`.", "", *_md_table(_HEADER, rows)]
    vessel = waves.DEFAULT_RAOS.to_dict()
    rows = [[f"`{d}`", "table", "", _code(vessel[d]), "", f"the {d} RAO (keys below)"] for d in BASE_DOFS]
    rows.append(["`depth`", "number", "m", _code(vessel["depth"]), ">= 0",
                 "depth of the wave-pressure decay e^(-k depth) (about half the draught)"])
    out += ["### `[sea.raos]`", "",
            "The vessel's response amplitude operators (irregular seas): a second-order response per "
            "DOF; a DOF left out keeps its default. Plausible values for a 50-100 m vessel, not a "
            "specific ship.", "", *_md_table(_HEADER, rows)]
    rao_doc = {"period": ("s", "> 0", "natural period"), "damping": ("", "> 0", "damping ratio zeta"),
               "gain": ("", ">= 0", "static gain")}
    rows = [[f"`{n}`", "number", rao_doc[n][0],
             "**required**" if d is dataclasses.MISSING else _code(d), rao_doc[n][1], rao_doc[n][2]]
            for n, d in rao.items()]
    out += ["### `[sea.raos.DOF]` (`heave`, `roll`, `pitch`, `yaw`)", "", *_md_table(_HEADER, rows)]
    rows = [["`type`", "string", "", "**required**", ", ".join(_code(k) for k in spreading.SPREADING_KINDS),
             "D(x) = C(s) cos^(2s)(x/2) about the heading (rtc.sea.spreading)"],
            ["`s`", "number", "", "**required**", ">= 0 (`inf`: long-crested)", "spreading exponent"],
            ["`n_directions`", "integer", "", "`10`", ">= 1", "equal-energy wave directions"]]
    out += ["### `[sea.spreading]`", "",
            "A short-crested irregular sea: each frequency's energy shared equally by `n_directions` "
            "directions.", "", *_md_table(_HEADER, rows)]
    return out


def reference_markdown() -> str:
    """The scenario reference, ``docs/scenarios.md``, generated from :data:`SCHEMA` and the
    validators of rtc.plant.model, rtc.simulation.signals and rtc.sea.waves (the shipped model is compiled for
    its default parameter values)."""
    lines = [
        "# Scenario reference", "",
        "<!-- Generated by `python -m rtc.simulation.scenario --markdown > docs/scenarios.md` from the "
        "schema in rtc/simulation/scenario.py; do not edit by hand (a test compares the two). -->", "",
        "A scenario is a TOML file naming everything a closed-loop run needs: model overrides, "
        "sampling, initial state, controller, references, disturbances and the sea "
        "(`rtc simulate FILE.toml`; the shipped ones are in `scenarios/`). Units are SI: m, rad, "
        "s, rad/s, N m. Only `duration` is required; an unknown key is an error naming the file "
        "and the key, with the closest valid key suggested.", "",
        "```toml", *EXAMPLE.rstrip("\n").split("\n"), "```", "",
    ]
    for t in ("", "simulation", "simulation.initial", "controller", JOINT_TABLE, "controller.adaptive"):
        lines += _schema_section(t)
    lines += _model_section()
    lines += _signal_section()
    lines += _sea_section()
    lines += _schema_section("metrics")
    lines += _schema_section("mru")
    for t in ("sensors", "motors", "friction"):
        lines += _schema_section(t)
    lines += _friction_laws_section()
    lines += _schema_section("compliance")
    return "\n".join(lines).rstrip("\n") + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m rtc.simulation.scenario --markdown``: print the scenario reference."""
    parser = argparse.ArgumentParser(prog="python -m rtc.simulation.scenario", description=__doc__.split("\n")[0])
    parser.add_argument("--markdown", action="store_true", help="print docs/scenarios.md")
    args = parser.parse_args(argv)
    if not args.markdown:
        parser.print_help()
        return 2
    sys.stdout.write(reference_markdown())
    return 0

