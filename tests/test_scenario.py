"""Scenario files: every shipped one runs; every invalid key or value names the file, the key, the reason."""

import ast
import dataclasses
import re
import subprocess
import sys
import tomllib
import warnings
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from rtc.simulation import scenario
from rtc.errors import ScenarioError
from rtc.control.synthesis import DiscretizationWarning

SHIPPED = sorted(p.stem for p in Path(str(resources.files("rtc.scenarios"))).glob("*.toml"))
SRC = "bad.toml"


#: A sampled design that strays from its poles (DiscretizationWarning), but is not unstable.
STRAYS = r"sampled closed loop .* strays from the design(?!.*UNSTABLE)"


def _closed_loop(sc, **kw):
    with warnings.catch_warnings():  # design warnings (pole deviation) are not under test here
        warnings.filterwarnings("ignore", category=DiscretizationWarning, message=STRAYS)
        return scenario.closed_loop(sc, **kw)


def test_the_paper_and_beyond_scenarios_are_shipped():
    expected = {"fig4", "fig5", "fig6"} | {f"table1_{role}_{sig}_{kind}" for role in ("reference", "disturbance")
                                           for sig in ("step", "ramp", "sine") for kind in ("pid", "imp")}
    assert expected <= set(SHIPPED)
    assert {"sea_state_4_imp", "sea_state_5_pid"} <= set(SHIPPED)


@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_scenario_loads_and_runs(name):
    sc = scenario.load(scenario.shipped(name))
    assert sc.name == name and sc.source.endswith(f"{name}.toml")
    assert sc.duration > 0 and 0 < sc.steady_fraction < 1
    log = _closed_loop(sc, duration=0.05).run()
    assert len(log) == 6  # t = 0, 0.01, ..., 0.05 at the default 100 Hz log rate
    np.testing.assert_allclose(log.t, np.arange(6) * 0.01, atol=1e-12)
    assert np.all(np.isfinite(log.q)) and np.all(np.isfinite(log.tau))


def test_shipped_unknown_name_lists_the_available_ones():
    with pytest.raises(ScenarioError, match=r"no shipped scenario 'nope'; available: .*fig4, fig5, fig6") as info:
        scenario.shipped("nope")
    for name in SHIPPED:
        assert name in str(info.value)


def _bad(data, key, reason):
    """from_dict(data) raises a ScenarioError that starts with 'bad.toml: KEY: ' and names the reason."""
    with pytest.raises(ScenarioError, match=rf"^{re.escape(SRC)}: {re.escape(key)}: .*{reason}"):
        scenario.from_dict(data, source=SRC)


@pytest.mark.parametrize("data, key, reason", [
    # unknown keys, at every level
    ({"duration": 1.0, "foo": 1}, "foo", "unknown key; valid keys: compliance, controller, description, disturbance"),
    ({"duration": 1.0, "controller": {"foo": 1}}, "controller.foo", "unknown key"),
    ({"duration": 1.0, "controller": {"psi": {"foo": 1}}}, "controller.psi.foo", "unknown key"),
    ({"duration": 1.0, "simulation": {"initial": {"phi": 0.1}}}, "simulation.initial.phi",
     "unknown key; valid keys: psi, psi_dot, theta, theta_dot"),
    ({"duration": 1.0, "simulation": {"dt": 0.001}}, "simulation.dt", "unknown key"),
    ({"duration": 1.0, "metrics": {"window": 0.2}}, "metrics.window", "unknown key"),
    ({"duration": 1.0, "model": {"mass": 1.0}}, "model.mass", "unknown key; valid keys: .*link2_mass"),
    # wrong types
    ({"duration": "5"}, "duration", r"must be a real number, got '5' \(str\)"),
    ({"duration": True}, "duration", r"must be a real number, got True \(bool\)"),
    ({"duration": 1.0, "controller": {"poles": "x"}}, "controller.poles[0]", "must be a real number, got 'x'"),
    ({"duration": 1.0, "controller": {"gains": [1.0, 2.0]}}, "controller.gains", r"must be \[Kp, Ki, Kd\]"),
    ({"duration": 1.0, "controller": {"theta": 5}}, "controller.theta", "must be a table"),
    ({"duration": 1.0, "simulation": {"initial": {"theta": "a"}}}, "simulation.initial.theta",
     "must be a real number"),
    ({"duration": 1.0, "name": 5}, "name", "must be a non-empty string"),
    # missing or out of range
    ({}, "duration", "is required"),
    ({"duration": -1.0}, "duration", r"must be > 0, got -1.0"),
    ({"duration": 0}, "duration", r"must be > 0"),
    ({"duration": float("inf")}, "duration", "must be finite"),
    ({"duration": 1.0, "controller": {"poles": 0.0}}, "controller.poles",
     r"open left half-plane \(< 0\), got 0.0"),
    ({"duration": 1.0, "controller": {"poles": [-1.0, 2.0]}}, "controller.poles", "got 2.0"),
    ({"duration": 1.0, "controller": {"psi": {"poles": []}}}, "controller.psi.poles", "must not be empty"),
    ({"duration": 1.0, "metrics": {"steady_fraction": 1.0}}, "metrics.steady_fraction", "must be < 1, got 1.0"),
    ({"duration": 1.0, "metrics": {"steady_fraction": 0.0}}, "metrics.steady_fraction", "must be > 0"),
    ({"duration": 1.0, "controller": {"w0": 0.0}}, "controller.w0", "must be > 0, got 0.0"),
    ({"duration": 1.0, "controller": {"theta": {"w0": -1.0}}}, "controller.theta.w0", "must be > 0"),
    ({"duration": 1.0, "controller": {"w0": "fast"}}, "controller.w0",
     r'must be a frequency > 0 \[rad/s\] or "dominant", got .fast.'),
    ({"duration": 1.0, "controller": {"w0": [1.0]}}, "controller.w0", r"must be a real number, got \[1.0\]"),
    ({"duration": 1.0, "simulation": {"rate_limit": -1.0}}, "simulation.rate_limit", "must be > 0"),
    ({"duration": 1.0, "simulation": {"control_period": 0.0}}, "simulation.control_period", "must be > 0"),
    # unknown names
    ({"duration": 1.0, "controller": {"type": "lqr"}}, "controller.type",
     r"must be one of \['imp', 'pid', 'none'\], got 'lqr'"),
    ({"duration": 1.0, "controller": {"compensation": "magic"}}, "controller.compensation",
     "must be one of .*'unbalance'.*got 'magic'"),
    ({"duration": 1.0, "controller": {"internal_model": ["ramp", "cubic"]}}, "controller.internal_model",
     "generator 'cubic' is unknown; valid: 'step', 'ramp', 'parabola', 'sine' or 'sine:W'"),
    ({"duration": 1.0, "controller": {"internal_model": ["step:2"]}}, "controller.internal_model",
     "generator 'step:2': only 'sine' takes a frequency"),
    ({"duration": 1.0, "controller": {"psi": {"internal_model": ["sine:abc"]}}},
     "controller.psi.internal_model", "generator 'sine:abc': W must be a frequency > 0 in rad/s"),
    ({"duration": 1.0, "controller": {"internal_model": ["ramp", "sine:-1"]}}, "controller.internal_model",
     "generator 'sine:-1': W must be a frequency > 0"),
    ({"duration": 1.0, "controller": {"internal_model": 5}}, "controller.internal_model",
     "must be a list of names"),
    # signals, sea, model parameters (the reason comes from rtc.simulation.signals / rtc.sea.waves / rtc.plant.model)
    ({"duration": 1.0, "reference": {"theta": {"type": "saw"}}}, "reference",
     "theta: type must be one of .*'step'.*got 'saw'"),
    ({"duration": 1.0, "disturbance": {"psi": {"type": "step", "amplitude": 1.0, "foo": 2}}}, "disturbance",
     r"psi \(step\): unknown key\(s\) \['foo'\]"),
    ({"duration": 1.0, "reference": {"phi": {"type": "step", "amplitude": 1.0}}}, "reference",
     r"unknown key\(s\) \['phi'\]"),
    ({"duration": 1.0, "sea": {"type": "irregular", "spectrum": "jonswap", "sea_state": 9, "seed": 1}},
     "sea", r"sea_state must be one of \[3, 4, 5, 6\], got 9"),
    ({"duration": 1.0, "sea": {"type": "stormy"}}, "sea", "type must be one of .*got 'stormy'"),
    ({"duration": 1.0, "model": {"link2_mass": -1}}, "model", r"link2_mass must be > 0, got -1"),
])
def test_validation_errors_name_the_file_the_key_and_the_reason(data, key, reason):
    _bad(data, key, reason)


def test_control_period_must_be_a_multiple_of_the_timestep():
    sc = scenario.from_dict({"duration": 1.0, "simulation": {"control_period": 0.0015}}, source=SRC)
    with pytest.raises(ScenarioError, match=rf"^{SRC}: simulation: control_period=0.0015 s must be a whole "
                                            r"multiple of the physics timestep 0.001 s \(e.g. 0.002\)"):
        _closed_loop(sc)


def test_dominant_w0_needs_an_irregular_sea():
    sc = scenario.from_dict({"duration": 1.0, "controller": {"psi": {"w0": "dominant"}}}, source=SRC)
    assert sc.controller.psi.w0 == "dominant" and sc.controller.theta.w0 == 1.0
    with pytest.raises(ScenarioError, match=rf'^{SRC}: controller: w0 = "dominant": a still sea has no '
                                            "dominant frequency"):
        _closed_loop(sc)
    with pytest.raises(ScenarioError, match="needs the \\[sea\\]'s dominant roll frequency"):
        scenario.generators(sc.controller.psi)
    assert scenario.generators(sc.controller.psi, dominant=0.7) == ["ramp", ("sine", 0.7)]


def test_dominant_w0_takes_the_seas_roll_frequency():
    sc = scenario.load(scenario.shipped("sea_state_5_imp"))
    w = float(sc.sea.dominant_frequency("roll"))
    assert sc.controller.theta.w0 == sc.controller.psi.w0 == "dominant" and 0.1 < w < 3.0
    c = _closed_loop(sc, duration=0.05).controller
    z = np.exp(1j * w * sc.control_period)
    for block in c.linear.blocks:
        eig = np.linalg.eigvals(c.linear.A[block, block])
        assert np.min(np.abs(eig - z)) < 1e-9 and np.min(np.abs(eig - z.conjugate())) < 1e-9


def test_unstabilising_pid_gains_are_a_scenario_error():
    sc = scenario.from_dict({"duration": 1.0, "controller": {"type": "pid", "gains": [-50.0, 1.0, 1.0]}},
                            source=SRC)
    with pytest.raises(ScenarioError, match=rf"^{SRC}: controller: PID gains Kp=-50.*cannot stabilise"):
        _closed_loop(sc)


def test_load_errors_name_the_file(tmp_path):
    missing = tmp_path / "nope.toml"
    with pytest.raises(ScenarioError, match=rf"^{re.escape(str(missing))}: scenario file does not exist"):
        scenario.load(missing)
    broken = tmp_path / "broken.toml"
    broken.write_text('duration = 5\n[controller\ntype = "imp"\n')
    with pytest.raises(ScenarioError, match=rf"^{re.escape(str(broken))}: not valid TOML: .*line 2"):
        scenario.load(broken)
    bad = tmp_path / "bad_key.toml"
    bad.write_text("duration = 5.0\n[controller]\nfoo = 1\n")
    with pytest.raises(ScenarioError, match=rf"^{re.escape(str(bad))}: controller.foo: unknown key"):
        scenario.load(bad)


def test_defaults_and_name_from_the_file(tmp_path):
    path = tmp_path / "my_run.toml"
    path.write_text("duration = 2.5\n")
    sc = scenario.load(path)
    assert sc.name == "my_run" and sc.source == str(path) and sc.duration == 2.5
    assert (sc.control_period, sc.log_period, sc.rate_limit, sc.steady_fraction) == (0.001, 0.01, 1000.0, 0.2)
    assert sc.initial == (0.0, 0.0, 0.0, 0.0)
    c = sc.controller
    assert (c.type, c.compensation, c.psi_star) == ("imp", "unbalance", 0.0)
    assert c.theta == c.psi == scenario.JointDesign()
    assert c.theta.poles == (-1.0,) and c.theta.w0 == 1.0 and c.theta.internal_model == ("ramp", "sine")


def test_values_reach_the_scenario():
    sc = scenario.from_dict({
        "name": "x", "duration": 3, "model": {"link2_mass": 20.0},
        "simulation": {"control_period": 0.002, "log_period": 0.02, "rate_limit": 50.0,
                       "initial": {"psi": 0.3, "theta_dot": -0.1}},
        "controller": {"type": "pid", "poles": [-2.0, -3.0, -4.0], "psi": {"gains": [10.0, 2.0, 5.0]}},
        "reference": {"theta": {"type": "step", "amplitude": 0.5}},
        "metrics": {"steady_fraction": 0.5},
    }, source=SRC)
    assert sc.duration == 3.0 and isinstance(sc.duration, float)
    assert sc.model == {"link2_mass": 20.0}
    assert (sc.control_period, sc.log_period, sc.rate_limit, sc.steady_fraction) == (0.002, 0.02, 50.0, 0.5)
    assert sc.initial == (0.0, 0.3, -0.1, 0.0)
    assert sc.controller.theta.poles == (-2.0, -3.0, -4.0) and sc.controller.theta.gains is None
    assert sc.controller.psi.gains == (10.0, 2.0, 5.0) and sc.controller.psi.poles == (-2.0, -3.0, -4.0)
    r, _, _ = sc.reference.evaluate(np.array([1.0]))
    np.testing.assert_allclose(r, [[0.5, 0.0]])
    loop = _closed_loop(sc)
    assert loop.substeps == 2 and loop.log_every == 10 and loop.rate_limit == 50.0
    np.testing.assert_allclose(loop.q0, [0.0, 0.3])
    np.testing.assert_allclose(loop.qd0, [-0.1, 0.0])
    assert loop.arm.parameters()["link2_mass"] == 20.0


def test_with_duration():
    sc = scenario.load(scenario.shipped("fig5"))
    short = sc.with_duration(2.0)
    assert short.duration == 2.0 and sc.duration == 60.0
    assert short.controller == sc.controller and short.source == sc.source
    with pytest.raises(ScenarioError, match=r"fig5.toml: duration: must be > 0, got -1.0"):
        sc.with_duration(-1.0)
    with pytest.raises(ScenarioError, match=r"fig5.toml: duration: must be a real number"):
        sc.with_duration("2")
    assert _closed_loop(short).duration == 2.0
    assert _closed_loop(sc, duration=0.5).duration == 0.5


def test_per_joint_overrides_reach_the_built_controller():
    sc = scenario.from_dict({"duration": 1.0, "controller": {"w0": 1.0, "poles": -2.0,
                                                             "psi": {"w0": 2.0, "poles": -3.0}}}, source=SRC)
    th, ps = sc.controller.theta, sc.controller.psi
    assert (th.w0, th.poles) == (1.0, (-2.0,)) and (ps.w0, ps.poles) == (2.0, (-3.0,))
    assert scenario.generators(th) == ["ramp", ("sine", 1.0)]
    assert scenario.generators(ps) == ["ramp", ("sine", 2.0)]
    c = _closed_loop(sc).controller
    dt = sc.control_period
    blocks = c.linear.blocks
    for block, w in zip(blocks, (1.0, 2.0)):
        eig = np.linalg.eigvals(c.linear.A[block, block])
        # the internal model s^2 (s^2 + w^2), sampled: z = 1 (twice) and z = e^{+-j w dt}
        for z in (np.exp(1j * w * dt), np.exp(-1j * w * dt)):
            assert np.min(np.abs(eig - z)) < 1e-9
        assert np.sum(np.abs(eig - 1.0) < 1e-6) == 2
    other = np.linalg.eigvals(c.linear.A[blocks[0], blocks[0]])
    assert np.min(np.abs(other - np.exp(2j * dt))) > 1e-4  # theta keeps w0 = 1
    # closed-loop poles at the per-joint design, e^{p dt} with p = -2 (theta), -3 (psi)
    for report, p in zip(c.reports, (-2.0, -3.0)):
        np.testing.assert_allclose(np.abs(report["poles"]), np.exp(p * dt), rtol=1e-4)
        assert report["stable"]


def test_extra_internal_model_generator_at_its_own_frequency():
    sc = scenario.from_dict({"duration": 1.0, "controller": {
        "theta": {"internal_model": ["ramp", "sine", "sine:3.0"]}}}, source=SRC)
    assert scenario.generators(sc.controller.theta) == ["ramp", ("sine", 1.0), ("sine", 3.0)]
    c = _closed_loop(sc).controller
    eig = np.linalg.eigvals(c.linear.A[c.linear.blocks[0], c.linear.blocks[0]])
    assert np.min(np.abs(eig - np.exp(3j * sc.control_period))) < 1e-9


def test_pid_poles_are_repeated_three_times():
    sc = scenario.from_dict({"duration": 1.0, "controller": {"type": "pid", "poles": -2.0}}, source=SRC)
    c = _closed_loop(sc).controller
    for report in c.reports:
        assert len(report["poles"]) == 3
        np.testing.assert_allclose(np.abs(report["poles"]), np.exp(-2.0 * sc.control_period), rtol=1e-3)


def test_pid_derivative_filter_reaches_the_controller():
    """gains alone: ideal PID (an integrator per joint, derivative on the rate); with a
    derivative filter, one more state per joint; four poles likewise give a filtered PID."""
    def states(controller):
        sc = scenario.from_dict({"duration": 1.0, "controller": controller})
        loop = _closed_loop(sc)
        return loop.controller.linear.n_states, list(loop.controller.velocity_gain)

    assert states({"type": "pid", "gains": [3.0, 1.0, 2.0]}) == (2, [2.0, 2.0])
    assert states({"type": "pid", "gains": [3.0, 1.0, 2.0], "derivative_filter": 0.01}) == (4, [0.0, 0.0])
    assert states({"type": "pid", "poles": [-1.0, -1.0, -1.0, -20.0]})[0] == 4


def test_parabola_generator_gives_a_triple_integrator():
    sc = scenario.from_dict({"duration": 1.0, "controller": {"theta": {"internal_model": ["parabola"]}}})
    assert scenario.generators(sc.controller.theta) == ["parabola"]
    c = _closed_loop(sc).controller
    eig = np.linalg.eigvals(c.linear.A[c.linear.blocks[0], c.linear.blocks[0]])
    assert np.sum(np.abs(eig - 1.0) < 1e-4) == 3  # 1/s^3 sampled: z = 1 three times


# --- Scenario.to_dict: the inverse of from_dict ----------------------------------------------

def _same_scenario(a, b):
    """a == b but for source; seas (numpy arrays inside) compared by form and samples, bit for bit."""
    assert dataclasses.replace(a, source="", sea=None) == dataclasses.replace(b, source="", sea=None)
    assert type(a.sea) is type(b.sea) and a.sea.to_dict() == b.sea.to_dict()
    t = np.linspace(0.0, 50.0, 201)
    for x, y in zip(a.sea.evaluate(t), b.sea.evaluate(t)):
        np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize("name", SHIPPED)
def test_to_dict_round_trips_every_shipped_scenario(name):
    sc = scenario.load(scenario.shipped(name))
    table = sc.to_dict()
    back = scenario.from_dict(table, source="elsewhere.toml")
    assert back.source == "elsewhere.toml"
    _same_scenario(back, sc)
    assert back.to_dict() == table
    # every key of the scenario's own tables written out (the realistic plant's tables and the MRU
    # only when they are on: the paper's scenarios have none); the file's values kept
    # the pointing scenarios are realistic
    parts = set() if sc.realism.realistic else {"sensors", "motors", "friction", "compliance"}
    assert set(table) == set(scenario.keys("")) - parts - ({"mru"} if sc.mru is None else set())
    assert set(table["simulation"]) == set(scenario.keys("simulation"))
    raw = scenario.read_toml(scenario.shipped(name))
    assert table["duration"] == raw["duration"] and table.get("sea") == raw.get("sea", {"type": "still"})


def test_to_dict_keeps_per_joint_designs_apart():
    sc = scenario.from_dict({"duration": 2.0, "model": {"armature": 0.1, "link2_inertia": [0.1, 0.5, 0.5]},
                             "simulation": {"initial": {"psi": 0.2}},
                             "controller": {"type": "pid", "poles": -2.0,
                                            "psi": {"gains": [10.0, 1.0, 3.0], "derivative_filter": 0.02}},
                             "disturbance": {"psi": {"type": "sum", "terms": [
                                 {"type": "step", "amplitude": 1.0}, {"type": "sine", "amplitude": 0.5, "w": 2.0}]}}})
    table = sc.to_dict()
    assert table["controller"]["poles"] == [-2.0] and "gains" not in table["controller"]
    assert table["controller"]["psi"] == {"gains": [10.0, 1.0, 3.0], "derivative_filter": 0.02}
    assert table["model"] == {"armature": [0.1, 0.1], "link2_inertia": [0.1, 0.5, 0.5]}
    assert table["simulation"]["initial"] == {"theta": 0.0, "psi": 0.2, "theta_dot": 0.0, "psi_dot": 0.0}
    back = scenario.from_dict(table)
    _same_scenario(back, sc)
    assert back.to_dict() == table


# --- the schema and its reference, docs/scenarios.md -----------------------------------------

DOCS = Path(__file__).resolve().parents[1] / "docs" / "scenarios.md"


def test_docs_scenarios_md_is_the_generated_reference():
    regenerate = [sys.executable, "-m", "rtc.simulation.scenario", "--markdown"]
    text = subprocess.run(regenerate, capture_output=True, text=True, check=True, timeout=60).stdout
    assert text == scenario.reference_markdown()
    assert DOCS.read_text(encoding="utf-8") == text, \
        "docs/scenarios.md is stale: python -m rtc.simulation.scenario --markdown > docs/scenarios.md"


def _documented() -> dict[str, set[str]]:
    """Heading of docs/scenarios.md -> the keys (first column) of the table under it."""
    out: dict[str, set[str]] = {}
    heading = None
    for line in DOCS.read_text(encoding="utf-8").splitlines():
        if line.startswith("#"):
            heading = line.lstrip("#").strip()
            out[heading] = set()
        elif line.startswith("| `") and heading is not None:
            out[heading].add(line.split("`")[1])
    return out


def _refusal(data) -> str:
    with pytest.raises(ScenarioError) as info:
        scenario.from_dict({"duration": 1.0, **data}, source=SRC)
    return str(info.value)


def _accepted_keys(data) -> set[str]:
    """The keys the validator lists as valid when ``data`` holds the unknown key 'zzz'."""
    message = _refusal(data)
    assert "zzz" in message and "did you mean" not in message, message
    listed = re.search(r"valid keys are (\[[^\]]*\])", message)
    if listed:  # rtc.validation.check_table (signals, waves)
        return set(ast.literal_eval(listed.group(1)))
    return set(re.search(r"valid keys: ([\w, ]+)$", message).group(1).split(", "))


def _types(data) -> list[str]:
    return ast.literal_eval(re.search(r"type must be one of (\[[^\]]*\])", _refusal(data)).group(1))


def test_every_key_the_validators_accept_is_documented_and_no_other():
    """Asks the validators themselves (their refusal of an unknown key lists the valid ones),
    so a key added to any table, signal or sea form fails here until the reference has it."""
    docs = _documented()
    z = {"zzz": 1}
    irregular = {"type": "irregular", "seed": 1, "sea_state": 5, "heading": 0.0}
    probes = {
        "Top level": [z],
        "`[simulation]`": [{"simulation": z}],
        "`[simulation.initial]`": [{"simulation": {"initial": z}}],
        "`[controller]`": [{"controller": z}],
        "`[controller.theta]`, `[controller.psi]`": [{"controller": {"theta": z}}, {"controller": {"psi": z}}],
        "`[model]`": [{"model": z}],
        "`[metrics]`": [{"metrics": z}],
        "`[reference]`, `[disturbance]`": [{"reference": z}, {"disturbance": z}],
        "Sea sine table": [{"sea": {"type": "regular", "roll": z}},
                           {"sea": {"type": "multisine", "heave": [z]}}],
        "`[sea.raos]`": [{"sea": {**irregular, "raos": z}}],
        "`[sensors]`": [{"sensors": z}], "`[motors]`": [{"motors": z}], "`[friction]`": [{"friction": z}],
        "`[compliance]`": [{"compliance": z}],
        "`[sea.raos.DOF]` (`heave`, `roll`, `pitch`, `yaw`)": [{"sea": {**irregular, "raos": {"yaw": z}}}],
    }
    signal_types = _types({"reference": {"theta": {"type": "zzz"}}})
    assert {"zero", "step", "ramp", "sine", "sum"} <= set(signal_types)
    for kind in signal_types:
        probes[f'Signal `type = "{kind}"`'] = [{"disturbance": {"psi": {"type": kind, **z}}}]
    sea_types = _types({"sea": {"type": "zzz"}})
    assert {"still", "regular", "irregular"} <= set(sea_types)
    for kind in sea_types:
        probes[f'Sea `type = "{kind}"`'] = [{"sea": {"type": kind, **z}}]
    for heading, datas in probes.items():
        assert heading in docs, f"docs/scenarios.md has no section {heading!r}"
        for data in datas:
            assert _accepted_keys(data) == docs[heading], (heading, data)


def test_schema_is_complete_and_its_example_loads():
    for k in scenario.SCHEMA:
        assert k.type and k.meaning, k
        assert k.required or k.default is not None or k.default_doc, f"{k.path}: no default documented"
    with pytest.raises(ScenarioError, match="no scenario table 'nope'"):
        scenario.keys("nope")
    sc = scenario.from_dict(tomllib.loads(scenario.EXAMPLE))
    assert sc.name == "example" and sc.initial == (0.0, 0.1, 0.0, 0.0) and sc.model == {"link2_mass": 17.4}
    assert (sc.controller.theta.w0, sc.controller.psi.w0) == (1.0, 2.0)
    assert sc.sea.dominant_frequency("roll") == 0.6


@pytest.mark.parametrize("data, key, hint", [
    ({"references": {}}, "references", "reference"),
    ({"disturbances": {}}, "disturbances", "disturbance"),
    ({"controller": {"polse": -1.0}}, "controller.polse", "poles"),
    ({"controller": {"psi": {"internal_modle": ["ramp"]}}}, "controller.psi.internal_modle", "internal_model"),
    ({"simulation": {"control_perod": 0.001}}, "simulation.control_perod", "control_period"),
    ({"model": {"link2_mas": 1.0}}, "model.link2_mas", "link2_mass"),
])
def test_an_unknown_key_suggests_the_closest_valid_one(data, key, hint):
    message = _refusal(data)
    assert re.fullmatch(rf"{re.escape(SRC)}: {re.escape(key)}: unknown key; valid keys: [\w, ]+; "
                        rf"did you mean {re.escape(repr(hint))}\?", message), message


@pytest.mark.parametrize("data, hint", [
    ({"sea": {"type": "irregular", "sead": 1, "sea_state": 5, "heading": 0.0}}, "seed"),
    ({"reference": {"theta": {"type": "step", "amplitud": 0.5}}}, "amplitude"),
    ({"reference": {"thetta": {"type": "step", "amplitude": 0.5}}}, "theta"),
])
def test_signal_and_sea_keys_suggest_the_closest_valid_one(data, hint):
    assert _refusal(data).endswith(f"; did you mean {hint!r}?")
