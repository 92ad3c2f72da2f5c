"""Sweeps: grid expansion and validation, schedulers agree bit for bit, divergence and failures recorded,
points recorded as they finish and resumed, workers that die or are interrupted, efficiency."""

import dataclasses
import json
import re
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from rtc.studies import reproduce, sweep
from rtc.simulation import scenario
from rtc.errors import ScenarioError
from sweep_helpers import HOLD_ENV, KILL_ENV, TRACE_ENV, completions, traced_metrics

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


@pytest.mark.slow
def test_processes_and_threads_give_bit_identical_results_also_when_a_worker_dies(tmp_path, monkeypatch):
    trace = tmp_path / "trace"
    trace.mkdir()
    monkeypatch.setenv(TRACE_ENV, str(tmp_path))
    sync = sweep.run_sweep(SEA, GRID, scheduler="synchronous", metrics=traced_metrics)
    assert sync[2]["diverged"] and sync[0]["diverged"] is None and sync[1]["metrics"]
    threads = sweep.run_sweep(SEA, GRID, scheduler="threads", workers=2, metrics=traced_metrics)
    # the worker process running seed 2 dies mid-point (SIGKILL, once): the point runs again
    monkeypatch.setenv(TRACE_ENV, str(trace))
    monkeypatch.setenv(KILL_ENV, "2")
    procs = sweep.run_sweep(SEA, GRID, scheduler="processes", workers=2, metrics=traced_metrics)
    assert (trace / "killed").exists()
    assert completions(trace) == {1: 1, 2: 1}  # (seed 3 diverges: no metrics) nothing ran twice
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
    with pytest.raises(ScenarioError, match="workers must be an integer >= 1, got 0"):
        sweep.run_sweep(SEA, {"duration": [1.0]}, workers=0)
    with pytest.raises(ScenarioError, match="retries must be an integer >= 0, got -1"):
        sweep.run_sweep(SEA, {"duration": [1.0]}, retries=-1)
    with pytest.raises(ScenarioError, match=r"n_workers must be an integer >= 1, got 2.0 \(float\)"):
        sweep.LocalSweepCluster(n_workers=2.0)


def _listening(port: int) -> set[str]:
    """The addresses this process listens on at ``port``."""
    import psutil
    return {c.laddr.ip for c in psutil.Process().net_connections(kind="inet")
            if c.status == psutil.CONN_LISTEN and c.laddr.port == port}


@pytest.mark.slow
def test_local_sweep_cluster_closes_and_its_client_gives_the_same_numbers():
    pytest.importorskip("distributed")
    grid = GRID[:2]  # 2 workers, 2 points: stays fast
    with sweep.LocalSweepCluster(n_workers=2, dashboard=True) as c:
        cluster, client = c.cluster, c.client
        assert len(client.nthreads()) == 2 and set(client.nthreads().values()) == {1}
        # the dashboard and the scheduler listen on this machine only
        assert c.dashboard_link.startswith("http://127.0.0.1:")
        port = int(c.dashboard_link.split(":")[2].split("/")[0])
        assert _listening(port) == {"127.0.0.1"}
        assert _listening(int(cluster.scheduler_address.rsplit(":", 1)[1])) == {"127.0.0.1"}
        on_cluster = sweep.run_sweep(SEA, grid, client=client)
    assert c.client is None and c.cluster is None
    assert client.status == "closed" and cluster.status.name == "closed"
    assert _numbers(on_cluster) == _numbers(sweep.run_sweep(SEA, grid, scheduler="synchronous"))


# --- recording, resuming, failing, dying ----------------------------------------------------

CALLS = []


def counted_metrics(log, sc):
    """default_metrics, counting each completed point (in this process: the synchronous scheduler)."""
    CALLS.append(sc.duration)
    return sweep.default_metrics(log, sc)


STILL = {"sea": {"type": "still"}}  # w0 = "dominant" has no frequency to take: the design fails


def test_a_point_that_fails_is_recorded_with_its_error_and_the_sweep_goes_on():
    grid = [{"duration": 1.0}, {**STILL, "duration": 1.0}, {"duration": 0.5}]
    ok, bad, ok2 = sweep.run_sweep(SEA, grid, scheduler="synchronous")
    assert ok["error"] is None and ok2["error"] is None and ok["metrics"] and ok2["metrics"]
    assert bad["metrics"] is None and bad["diverged"] is None and bad["error_type"] == "ScenarioError"
    # the message names the point, its overrides and what was wrong
    assert re.search(r"sweep point 1: sea=\{'type': 'still'\}, duration=1.0\): controller: "
                     r'w0 = "dominant": a still sea has no dominant frequency', bad["error"]), bad["error"]
    json.dumps(bad, allow_nan=False)
    assert sweep.to_table([ok, bad, ok2]).splitlines()[3].split(" | ")[-2].startswith("failed: ")
    with pytest.raises(ScenarioError, match='controller: w0 = "dominant"'):  # run_point itself raises
        sweep.run_point(sweep.expand(SEA, [grid[1]])[0])


def test_points_are_recorded_as_they_finish_and_a_rerun_resumes(tmp_path):
    grid = [{"duration": 0.3}, {"duration": 0.2}, {**STILL, "duration": 0.2}]
    CALLS.clear()
    first = sweep.run_sweep(SEA, grid, scheduler="synchronous", metrics=counted_metrics, out=tmp_path)
    assert sorted(CALLS) == [0.2, 0.3]  # the failed point never reached its metrics
    files = {p.name: json.loads(p.read_text()) for p in (tmp_path / sweep.POINTS_DIR).iterdir()}
    keys = [sweep.point_key(t, counted_metrics) for t in sweep.expand(SEA, grid)]
    assert sorted(files) == sorted(f"{k}.json" for k in keys)  # one file per point, no temporary left
    assert [files[f"{k}.json"] for k in keys] == first  # the results are what was recorded
    assert [r["key"] for r in first] == keys and first[2]["error"]

    CALLS.clear()  # a re-run reuses the finished points (their wall times too) and retries the failed one
    again, reused = sweep.run_sweep_counted(SEA, grid, scheduler="synchronous", metrics=counted_metrics,
                                            out=tmp_path)
    assert CALLS == [] and reused == 2 and again[:2] == first[:2]
    assert again[2]["error"] == first[2]["error"]

    CALLS.clear()  # a grid with one new point runs just that one
    more = sweep.run_sweep(SEA, [*grid[:2], {"duration": 0.4}], scheduler="synchronous",
                           metrics=counted_metrics, out=tmp_path)
    assert CALLS == [0.4] and more[:2] == first[:2]

    CALLS.clear()  # force reruns everything; other metrics are other points
    forced = sweep.run_sweep(SEA, grid[:2], scheduler="synchronous", metrics=counted_metrics,
                             out=tmp_path, force=True)
    assert sorted(CALLS) == [0.2, 0.3] and forced[0]["wall_time"] != first[0]["wall_time"]
    assert _numbers(forced) == _numbers(first[:2])
    assert sweep.run_sweep_counted(SEA, grid[:2], scheduler="synchronous", out=tmp_path)[1] == 0


def test_an_unreadable_or_foreign_record_is_run_again(tmp_path):
    grid = [{"duration": 0.2}]
    (first,) = sweep.run_sweep(SEA, grid, scheduler="synchronous", out=tmp_path)
    path = tmp_path / sweep.POINTS_DIR / f"{first['key']}.json"
    for text in ("{not json", json.dumps({**first, "key": "0" * 16})):
        path.write_text(text)
        (r,), reused = sweep.run_sweep_counted(SEA, grid, scheduler="synchronous", out=tmp_path)
        assert reused == 0 and _numbers([r]) == _numbers([first])
        assert json.loads(path.read_text())["key"] == first["key"]


def test_points_run_longest_first_and_equal_points_once():
    CALLS.clear()
    grid = [{"duration": 0.2}, {"duration": 0.4}, {"duration": 0.3}, {"duration": 0.4}]
    results = sweep.run_sweep(SEA, grid, scheduler="synchronous", metrics=counted_metrics)
    assert CALLS == [0.4, 0.3, 0.2]
    assert [r["index"] for r in results] == [0, 1, 2, 3]
    assert [r["overrides"] for r in results] == grid
    assert _numbers([results[1]]) == _numbers([{**results[3], "index": 1}])


@pytest.mark.slow
def test_a_worker_that_keeps_dying_fails_its_point_after_the_retries(tmp_path, monkeypatch):
    trace = tmp_path / "trace"
    trace.mkdir()
    monkeypatch.setenv(TRACE_ENV, str(trace))
    monkeypatch.setenv(KILL_ENV, "1")
    (r,) = sweep.run_sweep(SEA, [{"sea.seed": 1, "duration": 0.2}], scheduler="processes", workers=1,
                           metrics=traced_metrics, retries=0)
    assert r["metrics"] is None and r["error_type"] == "RuntimeError"
    assert "the worker process running this point died (1 attempts)" in r["error"]
    assert "sweep point 0: sea.seed=1, duration=0.2" in r["error"] and completions(trace) == {}


def _alive(procs) -> list:
    import psutil
    out = []
    for p in procs:
        try:
            if p.is_running() and p.status() != psutil.STATUS_ZOMBIE:
                out.append(p)
        except psutil.NoSuchProcess:
            pass
    return out


def wait_gone(procs, timeout: float = 15.0) -> list:
    """The processes still alive (not zombies) after up to ``timeout`` [s]."""
    deadline = time.monotonic() + timeout
    while (alive := _alive(procs)) and time.monotonic() < deadline:
        time.sleep(0.1)
    return alive


@pytest.mark.slow
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_a_killed_worker_and_an_interrupted_sweep_lose_nothing(tmp_path, monkeypatch, signum):
    """A worker killed mid-point, then the whole sweep interrupted, then resumed: the results of an
    uninterrupted run, every point run to completion exactly once, no process left behind."""
    import psutil

    trace, out = tmp_path / "trace", tmp_path / "sweep"
    trace.mkdir()
    grid = [{"sea.seed": s, "duration": 10.0} for s in range(1, 9)]
    hold = tmp_path / "hold"  # the later points wait on it: the signal meets a running sweep
    hold.touch()
    env = {**os.environ, TRACE_ENV: str(trace), KILL_ENV: "2", HOLD_ENV: str(hold),
           "PYTHONPATH": os.pathsep.join([str(Path(__file__).parent), os.environ.get("PYTHONPATH", "")])}
    # SIGINT as in a terminal: a shell's background job (CI started with `&`) inherits it ignored, and a
    # sweep leaves a signal it finds ignored alone
    code = (f"import signal, sys\nsignal.signal(signal.SIGINT, signal.default_int_handler)\n"
            f"from rtc.studies import sweep\nfrom sweep_helpers import traced_metrics\ntry:\n"
            f"    sweep.run_sweep({SEA!r}, {grid!r}, scheduler='processes', workers=2, "
            f"metrics=traced_metrics, out={str(out)!r})\n"
            f"except KeyboardInterrupt as e:\n    sys.exit(128 + getattr(e, 'signum', 2))\n")
    proc = subprocess.Popen([sys.executable, "-c", code], env=env, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 240
        points = out / sweep.POINTS_DIR  # two points recorded by the sweep, not only run by its workers
        while not ((trace / "killed").exists() and points.is_dir() and len(list(points.glob("*.json"))) >= 2):
            if proc.poll() is not None or time.monotonic() > deadline:  # (stderr: after the process ends)
                proc.kill()
                pytest.fail(f"the sweep ended or stalled before the kill and two recorded points: {proc.communicate()[1]}")
            time.sleep(0.05)
        # two workers and the resource tracker; right after the kill the dead worker can be a zombie
        # whose replacement is not started yet, so wait (briefly) for the live set
        def live():
            out = []
            for c in psutil.Process(proc.pid).children(recursive=True):
                try:
                    if c.status() != psutil.STATUS_ZOMBIE:
                        out.append(c)
                except psutil.NoSuchProcess:
                    pass
            return out

        settle = time.monotonic() + 30
        while True:
            children = live()
            if len(children) >= 3 or time.monotonic() > settle:
                break
            time.sleep(0.05)
        assert len(children) >= 3, children
        proc.send_signal(signum)
        assert proc.wait(60) == 128 + signum, proc.stderr.read()
    finally:
        if proc.poll() is None:
            proc.kill()
    assert wait_gone(children) == []
    recorded = {p.name: p.read_bytes() for p in (out / sweep.POINTS_DIR).iterdir()}
    assert 2 <= len(recorded) < len(grid), "interrupted mid-sweep"

    monkeypatch.setenv(TRACE_ENV, str(trace))  # resume here, with the same metrics
    resumed, reused = sweep.run_sweep_counted(SEA, grid, scheduler="synchronous", metrics=traced_metrics,
                                              out=out)
    assert reused == len(recorded)
    assert all((out / sweep.POINTS_DIR / name).read_bytes() == data for name, data in recorded.items())
    # No recorded point ran again; a point can run twice only if it finished in a worker while the
    # interrupt was arriving, before the parent recorded it (at most one per worker).
    counts = completions(trace)
    assert set(counts) == set(range(1, 9))
    recorded_seeds = {json.loads(b)["overrides"]["sea.seed"] for b in recorded.values()}
    twice = {s for s, c in counts.items() if c > 1}
    assert not twice & recorded_seeds and len(twice) <= 2 and max(counts.values()) <= 2, (counts, recorded_seeds)

    monkeypatch.setenv(TRACE_ENV, str(tmp_path))
    reference = sweep.run_sweep(SEA, grid, scheduler="synchronous", metrics=traced_metrics,
                                out=tmp_path / "reference")
    differ = [(i, {k for k in set(a) | set(b) if k != "wall_time" and json.dumps(a.get(k), sort_keys=True)
                   != json.dumps(b.get(k), sort_keys=True)}, a.get("error"), b.get("error"))
              for i, (a, b) in enumerate(zip(resumed, reference)) if _numbers([a]) != _numbers([b])]
    assert not differ, (differ, recorded_seeds, counts)  # (index, fields, resumed error, reference error)


# --- parallel efficiency ---------------------------------------------------------------------

def test_measure_efficiency_reports_its_figures():
    r = sweep.measure_efficiency(workers=(1,), points=2, duration=0.2, scheduler="synchronous")
    (run,) = r["local"]
    assert r["points"] == 2 and run["workers"] == 1 and run["points"] == 2
    assert 0 < run["busy_s"] <= run["span_s"] <= run["wall_s"]
    assert run["efficiency"] == pytest.approx(run["busy_s"] / run["span_s"])
    assert 0.8 < run["efficiency"] <= 1 and run["efficiency_wall"] <= run["efficiency"]
    assert run["efficiency_vs_1"] == 1.0
    with pytest.raises(ScenarioError, match="points must be an integer >= 1, got 0"):
        sweep.measure_efficiency(points=0)
    with pytest.raises(ScenarioError, match="sweep override sea.seed=1: "):  # fig5 has no irregular sea
        sweep.measure_efficiency(workers=(1,), points=1, base="fig5")
    kick = {"disturbance.theta": {"type": "step", "amplitude": 1e4}, "simulation.rate_limit": 1.0}
    with pytest.raises(ScenarioError, match="point 0 did not run to the end: simulation diverged"):
        sweep.measure_efficiency(workers=(1,), points=1, duration=1.0, scheduler="synchronous",
                                 base=sweep.apply(sweep.base_table(SEA)[0], kick))


@pytest.mark.slow
def test_eight_equal_points_keep_two_workers_busy():
    r = sweep.measure_efficiency(workers=(2,), points=8, duration=20.0)
    (run,) = r["local"]
    assert run["efficiency"] >= 0.9, r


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


@pytest.mark.slow  # end to end (a subprocess, a long run): CI runs it
@pytest.mark.parametrize("args, match", [(["--workers", "0"], "--workers must be >= 1"),
                                         (["--duration", "-1"], "duration: must be > 0"),
                                         (["--poles", "1.0"], "left half-plane")])
def test_script_bad_input_exits_2_with_one_line(args, match, tmp_path):
    p = subprocess.run([sys.executable, str(SCRIPT), *args, "--out", str(tmp_path / "x.json")],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and match in p.stderr and len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert not (tmp_path / "x.json").exists()


def test_progress_bar_leaves_the_numbers_alone(capsys):
    grid = {"controller.poles": [-1.0, -2.0], "duration": [1.0]}
    quiet = sweep.run_sweep(SEA, grid, scheduler="synchronous")
    shown = sweep.run_sweep(SEA, grid, scheduler="synchronous", progress=True)
    assert _numbers(shown) == _numbers(quiet)
    assert "2/2" in capsys.readouterr().err
