"""The command line: output formats, exit codes, one-line errors."""

import json
import subprocess
import sys

import pytest

from rtc.cli import main


def test_check_model_json(capsys):
    assert main(["check-model", "--json", "--states", "1000"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["passed"] is True
    assert out["max_mass_matrix_error"] <= 1e-9 and out["max_bias_error"] <= 1e-9
    assert out["max_trajectory_error"] <= 1e-6
    assert out["constants"]["kappa"] == pytest.approx(11.652, rel=1e-4)


@pytest.mark.parametrize("argv, message", [
    (["check-model", "--param", "foo=1"], "unknown model parameter 'foo'"),
    (["check-model", "--param", "link2_mass=-1"], "link2_mass must be > 0, got -1.0"),
    (["check-model", "--param", "link2_mass"], "--param expects NAME=VALUE"),
    (["check-model", "--model", "/no/such/model.xml"], "does not exist"),
    (["check-model", "--states", "0"], "--states must be >= 1"),
])
def test_bad_input_exits_2_with_one_line(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err


def test_console_script_exit_code():
    proc = subprocess.run([sys.executable, "-m", "rtc.cli", "check-model", "--param", "link2_mass=nan"],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip() == "rtc check-model: error: link2_mass must be finite, got nan"
