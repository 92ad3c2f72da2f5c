"""Metrics for the sweep tests that leave a trace of every completed point (and can kill their worker).

Workers import this module by name, so it holds nothing but what they need.
"""

import os
import signal
import time
import uuid
from pathlib import Path

from rtc.studies import sweep

#: folder where each completed point leaves a file ``done-SEED-PID-UUID``
TRACE_ENV = "RTC_TEST_SWEEP_TRACE"
#: the sea seed whose point kills its worker process (SIGKILL), once per trace folder
KILL_ENV = "RTC_TEST_SWEEP_KILL"
#: a file: while it exists, a point that ends after the kill and two completed seeds waits before
#: answering (the sweep is then certainly still running when the test interrupts it, however fast
#: the points are)
HOLD_ENV = "RTC_TEST_SWEEP_HOLD"


def traced_metrics(log, sc):
    """:func:`rtc.studies.sweep.default_metrics`, plus a trace file once the point has completed."""
    trace = Path(os.environ[TRACE_ENV])
    seed = sc.sea_spec.get("seed")
    kill = os.environ.get(KILL_ENV)
    if kill is not None and seed == int(kill):
        try:
            os.close(os.open(trace / "killed", os.O_CREAT | os.O_EXCL | os.O_WRONLY))
        except FileExistsError:
            pass
        else:  # the worker dies mid-point: after simulating, before answering
            os.kill(os.getpid(), signal.SIGKILL)
    hold = os.environ.get(HOLD_ENV)
    if hold is not None and (trace / "killed").exists() and len(completions(trace)) >= 2:
        while Path(hold).exists():
            time.sleep(0.05)
    metrics = sweep.default_metrics(log, sc)
    (trace / f"done-{seed}-{os.getpid()}-{uuid.uuid4().hex}").touch()
    return metrics


def completions(trace: Path) -> dict[int, int]:
    """How often each seed's point ran to completion, from the trace files."""
    counts: dict[int, int] = {}
    for p in trace.glob("done-*"):
        seed = int(p.name.split("-")[1])
        counts[seed] = counts.get(seed, 0) + 1
    return counts
