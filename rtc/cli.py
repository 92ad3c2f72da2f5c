"""The ``rtc`` command line: assembles the library; no logic of its own.

Exit codes: 0 success, 1 a check or run that completed but failed its criteria,
2 bad input (one line on stderr, no traceback).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence

from rtc.errors import RtcError

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2


class CliError(RtcError, ValueError):
    """Bad command-line input."""


def _number_or_list(text: str) -> float | list[float]:
    parts = [p.strip() for p in text.split(",")]
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise CliError(f"expected a number or comma-separated numbers, got {text!r}") from None
    return values[0] if len(values) == 1 else values


def parse_params(items: Sequence[str] | None) -> dict[str, float | list[float]]:
    """Parse ``NAME=VALUE`` pairs (VALUE a number or comma-separated numbers)."""
    params: dict[str, float | list[float]] = {}
    for item in items or ():
        name, sep, value = item.partition("=")
        if not sep or not name:
            raise CliError(f"--param expects NAME=VALUE, got {item!r}")
        try:
            params[name.strip()] = _number_or_list(value)
        except CliError as exc:
            raise CliError(f"--param {name.strip()}: {exc}") from None
    return params


def _cmd_check_model(args: argparse.Namespace) -> int:
    from rtc.check import BOUNDS, check_model

    if args.states < 1:
        raise CliError(f"--states must be >= 1, got {args.states}")
    report = check_model(path=args.model, overrides=parse_params(args.param), n_states=args.states)
    out = report.as_dict()
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print("rtc check-model: MuJoCo against the analytical model (paper Eq. 1-4)")
        print("constants: " + ", ".join(f"{k}={v:.6g}" for k, v in out["constants"].items()))
        for key, label in (("mass_matrix", "mass matrix (rel)"), ("bias", "bias forces (rel)"),
                           ("trajectory", "free motion vs solve_ivp [rad]"),
                           ("energy", "energy drift (rel)"), ("linearization", "linearisation (rel)")):
            v = report.maximum(key)
            print(f"  {label:32s} {v:10.3e}  (bound {BOUNDS[key]:.0e})  {'ok' if v <= BOUNDS[key] else 'FAIL'}")
        print(f"  {'base drift, still sea [m, rad]':32s} {out['base_drift_still_sea']:10.3e}  (bound 1e-09)")
        osc = out["oscillation"]
        print(f"  open-loop swing: {osc['crossings']} crossings of psi_eq in 10 s, period {osc['period']:.3f} s")
        print("passed" if report.passed else "FAILED")
    return EXIT_OK if report.passed else EXIT_FAILED


def build_parser() -> argparse.ArgumentParser:
    from rtc import __version__

    parser = argparse.ArgumentParser(prog="rtc", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"rtc {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("check-model", help="check MuJoCo against the analytical model of Eq. 1-4")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--model", default=None, help="MJCF file (default: the shipped arm_on_vessel.xml)")
    p.add_argument("--param", action="append", metavar="NAME=VALUE",
                   help="override a model parameter, e.g. link2_mass=20 or armature=0.1,0.2")
    p.add_argument("--states", type=int, default=1000, help="random states for the M and bias check")
    p.set_defaults(func=_cmd_check_model)
    return parser



def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``rtc`` console script; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)  # argparse itself exits 2 with a usage line on bad syntax
    try:
        return args.func(args)
    except (RtcError, ValueError, TypeError, FileNotFoundError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        print(f"rtc {args.command}: error: {msg}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"rtc {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
