"""Sweeps: grid expansion and validation, schedulers agree bit for bit, divergence recorded, results files."""

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import pytest

from rtc import reproduce, scenario, sweep
from rtc.errors import ScenarioError

pytest.importorskip("dask")

SEA = "sea_state_5_imp"
SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "sweep_poles.py"


def _numbers(results):
    """Results without the wall time, as exact text (repr-exact floats; NaN compares equal)."""
    return json.dumps([{k: v for k, v in r.items() if k != "wall_time"} for r in results], sort_keys=True)


# --- grid ------------------------------------------------------------------------------------

def test_points_are_the_cartesian_product_last_key_fastest():
    pts = sweep.points({"controller.poles": [-1, -2], "sea.seed": range(3)})
    assert pts == [{"controller.poles": p, "sea.seed": s} for p in (-1, -2) for s in (0, 1, 2)]
    explicit = [{"duration": 2.0}, {"duration": 1.0, "sea.seed": 7}]
    assert sweep.points(explicit) == explicit
    assert sweep.points({}) == [{}]


def test_expand_sets_dotted_keys_on_copies_of_the_file():
    grid = {"controller.poles": [-1.0, -2.0, -4.0], "sea.sea_state": [4, 5], "sea.seed": range(2),
            "model.link2_mass": [25.0], "duration": [60.0]}
    tables = sweep.expand(SEA, grid)
    assert len(tables) == 12
    got = [(t["controller"]["poles"], t["sea"]["sea_state"], t["sea"]["seed"]) for t in tables]
    assert got == [(p, c, s) for p in (-1.0, -2.0, -4.0) for c in (4, 5) for s in (0, 1)]
    sc = scenario.from_dict(tables[-1])
    assert sc.controller.theta.poles == sc.controller.psi.poles == (-4.0,)
    assert sc.model == {"link2_mass": 25.0} and sc.duration == 60.0
    assert sc.sea_spec["heading_deg"] == 45.0  # untouched keys stay
    assert tables[0]["sea"] is not tables[1]["sea"]  # each point has its own copy


@pytest.mark.parametrize("grid, match", [
    ({"controller.poles": []}, r"'controller.poles' has no values"),
    ({"controller.poles": -1.0}, r"'controller.poles' must be a list of values, got -1.0 \(float\)"),
    ({"sea.type": "still"}, r"'sea.type' must be a list of values"),
    ({"controller.polse": [-1.0]}, r"override controller.polse=-1.0: .*controller.polse: unknown key"),
    ({"durration": [1.0]}, r"override durration=1.0: .*durration: unknown key"),
    ({"sea.sead": [1], "sea.seed": [2]}, r"override sea.sead=1: .*unknown key\(s\) \['sead'\]"),
    ({"duration.x": [1.0]}, r"override 'duration.x': 'duration' is a value \(300.0\), not a table"),
    ({"controller.poles": [-1.0, 1.0]}, r"override controller.poles=1.0: .*left half-plane"),
    ({"controller..poles": [-1.0]}, r"key 'controller..poles' must be a dotted key"),
    ([], r"the list of points is empty"),
    ([{"duration": 1.0}, 5], r"point 1 must be a table"),
])
def test_bad_grids_raise_scenario_errors_naming_the_key(grid, match):
    with pytest.raises(ScenarioError, match=match):
        sweep.expand(SEA, grid)


def test_a_scenario_base_round_trips_through_its_table():
    for path in sorted(scenario.shipped(SEA).parent.glob("*.toml")):
        sc = scenario.load(path)
        back = scenario.from_dict(sweep.scenario_dict(sc), source=sc.source)
        assert dataclasses.replace(back, sea=None) == dataclasses.replace(sc, sea=None), path.name
    # a shared override reaches both joints of a Scenario whose joints agree
    (table,) = sweep.expand(reproduce.load("fig5"), {"controller.poles": [-3.0]})
    c = scenario.from_dict(table).controller
    assert c.theta.poles == c.psi.poles == (-3.0,)


# --- running ---------------------------------------------------------------------------------

def test_synchronous_sweep_equals_running_each_scenario_directly():
    poles = [-1.0, -2.0, -3.0]
    results = sweep.run_sweep(SEA, {"controller.poles": poles, "duration": [1.0]}, scheduler="synchronous")
    assert [r["index"] for r in results] == [0, 1, 2]
    assert [r["overrides"] for r in results] == [{"controller.poles": p, "duration": 1.0} for p in poles]
    for r, p in zip(results, poles):
        sc = reproduce.load(SEA, reproduce.Settings(duration=1.0, pole=p))
        direct = sweep.default_metrics(reproduce.run(sc), sc)
        assert r["diverged"] is None and r["wall_time"] > 0
        assert json.dumps(r["metrics"]) == json.dumps(direct)
    assert results[0]["metrics"] != results[1]["metrics"]


GRID = [{"sea.seed": 1, "duration": 1.0}, {"sea.seed": 2, "controller.poles": -2.0, "duration": 1.0},
        {"sea.seed": 3, "duration": 1.0, "simulation.rate_limit": 0.05}]


def test_processes_and_threads_give_bit_identical_results():
    sync = sweep.run_sweep(SEA, GRID, scheduler="synchronous")
    assert sync[2]["diverged"] and sync[0]["diverged"] is None
    procs = sweep.run_sweep(SEA, GRID, scheduler="processes", workers=2)
    threads = sweep.run_sweep(SEA, GRID, scheduler="threads", workers=2)
    assert _numbers(procs) == _numbers(sync) == _numbers(threads)


def test_a_diverging_point_is_recorded_not_raised():
    kick = {"disturbance.theta": {"type": "step", "amplitude": 1e4}, "simulation.rate_limit": 1.0}
    ok, bad = sweep.run_sweep("fig5", [{"duration": 1.0}, {**kick, "duration": 1.0}], scheduler="synchronous")
    assert ok["diverged"] is None and ok["metrics"]["summary"]["joints"]["theta"]["peak_error"] > 0
    assert bad["metrics"] is None and bad["joint"] == "theta" and 0 < bad["time"] < 1.0
    assert bad["diverged"].startswith("simulation diverged at t=") and "rate_limit=1" in bad["diverged"]
    json.dumps(bad, allow_nan=False)  # JSON-able as it stands
    assert "diverged at t=" in sweep.to_table([ok, bad]).splitlines()[-1]


def test_bad_scheduler_or_worker_count():
    with pytest.raises(ScenarioError, match=r"scheduler must be one of \['processes', 'threads', 'synchronous'\]"):
        sweep.run_sweep(SEA, {"duration": [1.0]}, scheduler="cluster")
    with pytest.raises(ScenarioError, match="workers must be a whole number >= 1, got 0"):
        sweep.run_sweep(SEA, {"duration": [1.0]}, workers=0)


def test_local_sweep_cluster_closes_and_its_client_gives_the_same_numbers():
    pytest.importorskip("distributed")
    grid = GRID[:2]  # 2 workers, 2 points: stays fast
    with sweep.LocalSweepCluster(n_workers=2) as c:
        cluster, client = c.cluster, c.client
        assert len(client.scheduler_info()["workers"]) == 2
        on_cluster = sweep.run_sweep(SEA, grid, client=client)
    assert c.client is None and c.cluster is None
    assert client.status == "closed" and cluster.status.name == "closed"
    assert _numbers(on_cluster) == _numbers(sweep.run_sweep(SEA, grid, scheduler="synchronous"))


# --- results ---------------------------------------------------------------------------------

def test_write_results_is_atomic(tmp_path):
    results = sweep.run_sweep(SEA, GRID[:1], scheduler="synchronous")
    path = sweep.write_results(tmp_path / "out" / "sweep.json", results)
    assert json.loads(path.read_text()) == json.loads(json.dumps(results).replace("NaN", "null"))
    before = path.read_text()
    with pytest.raises(TypeError):
        sweep.write_results(path, [{"not json": object()}])
    assert path.read_text() == before  # the old file is intact...
    assert [p.name for p in path.parent.iterdir()] == ["sweep.json"]  # ...and no temporary left


def test_to_table_rows_and_columns():
    results = sweep.run_sweep(SEA, {"controller.poles": [-1.0, -2.0], "duration": [1.0]},
                              scheduler="synchronous")
    lines = sweep.to_table(results).splitlines()
    assert len(lines) == 4 and lines[0].startswith("| # | controller.poles | duration | RMS θ [rad]")
    assert lines[2].startswith("| 0 | -1.0 | 1.0 | ") and lines[3].endswith(" |")
    rms = results[1]["metrics"]["summary"]["joints"]["theta"]["steady_state_rms"]
    assert f"{rms:.3g}" in lines[3] or f"{rms:.2e}" in lines[3]


@pytest.mark.parametrize("args, match", [(["--workers", "0"], "--workers must be >= 1"),
                                         (["--duration", "-1"], "duration: must be > 0"),
                                         (["--poles", "1.0"], "left half-plane")])
def test_script_bad_input_exits_2_with_one_line(args, match, tmp_path):
    p = subprocess.run([sys.executable, str(SCRIPT), *args, "--out", str(tmp_path / "x.json")],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and match in p.stderr and len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert not (tmp_path / "x.json").exists()


def test_a_point_whose_controller_cannot_be_designed_raises_naming_the_point():
    # w0 = "dominant" needs an irregular sea: valid as a table, refused when the controller is built
    with pytest.raises(ScenarioError, match=r"sweep point 1: sea=\{'type': 'still'\}, duration=1.0\): "
                                            r'controller: w0 = "dominant"'):
        sweep.run_sweep(SEA, [{"duration": 1.0}, {"sea": {"type": "still"}, "duration": 1.0}],
                        scheduler="synchronous")


def test_progress_bar_leaves_the_numbers_alone(capsys):
    grid = {"controller.poles": [-1.0, -2.0], "duration": [1.0]}
    quiet = sweep.run_sweep(SEA, grid, scheduler="synchronous")
    shown = sweep.run_sweep(SEA, grid, scheduler="synchronous", progress=True)
    assert _numbers(shown) == _numbers(quiet)
    assert "2/2" in capsys.readouterr().err
