"""rtc sweep: a grid from the command line, validated like a scenario file."""

import json

from rtc.cli import main


def test_sweep_writes_results(tmp_path, capsys):
    code = main(["sweep", "fig5", "--set", "controller.poles=-2,-3", "--set", "duration=0.5",
                 "--scheduler", "synchronous", "--out", str(tmp_path)])
    assert code == 0
    results = json.loads((tmp_path / "sweep.json").read_text())
    assert [r["overrides"] for r in results] == [{"controller.poles": -2, "duration": 0.5},
                                                 {"controller.poles": -3, "duration": 0.5}]
    assert all(r["diverged"] is None for r in results)
    # faster poles reject the step disturbance faster
    rms = [r["metrics"]["summary"]["joints"]["theta"]["steady_state_rms"] for r in results]
    assert rms[1] < rms[0]
    assert (tmp_path / "sweep.md").read_text().count("\n") >= 4
    assert "2 points, 0 diverged" in capsys.readouterr().out


def test_sweep_bad_input_exits_2(tmp_path, capsys):
    assert main(["sweep", "fig5", "--set", "controller.polse=-1", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "controller.polse: unknown key" in err and err.count("\n") == 1
    assert main(["sweep", "fig5", "--set", "controller.poles", "--out", str(tmp_path)]) == 2
    assert "--set expects KEY=V1,V2" in capsys.readouterr().err
    assert main(["sweep", "fig5", "--workers", "0", "--out", str(tmp_path)]) == 2
    assert "--workers must be >= 1" in capsys.readouterr().err
