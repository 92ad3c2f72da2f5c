"""A compiled inner loop for the fused closed-loop path (optional; numba).

The per-step work of a linear controller with unbalance compensation is a few
dozen flops, but each numpy call from Python costs about 0.2-0.4 us, which adds
up to a third of an RK4 ``mj_step``. With numba installed, the fused loop runs
compiled: the controller update and ``mj_step`` itself (called through MuJoCo's
C library with the model and data pointers the bindings expose) never return to
the interpreter inside a chunk. Without numba the numpy loop in
:mod:`rtc.sim` runs instead; the two agree to rounding (tested).
"""

from __future__ import annotations

import ctypes
import glob
import math
import os
from functools import lru_cache

import mujoco
import numpy as np

try:  # numba is a declared dependency, but rtc still runs (slower) without it
    import numba
except ImportError:  # pragma: no cover - exercised only where numba is missing
    numba = None


@lru_cache(maxsize=1)
def _c_mj_step():
    """``mj_step`` from the MuJoCo C library that the Python bindings ship, or None."""
    libs = sorted(glob.glob(os.path.join(os.path.dirname(mujoco.__file__), "libmujoco.so*")))
    if not libs:
        return None
    fn = ctypes.CDLL(libs[0]).mj_step
    fn.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
    fn.restype = None
    return fn


def available() -> bool:
    """True when the compiled loop can run here (numba importable, MuJoCo's C library found)."""
    return numba is not None and _c_mj_step() is not None


def _chunk(mptr, dptr, s, z, ff, dist, qpos, qvel, ctrl, n, iq, aq0, aq1, av0, av1, kappa, phi,
           half_dt, every, step0, nk, lim, log_qpos, log_qvel, log_ctrl, log_dist, log_i):
    """Run ``nk`` control steps; returns (next log row, status: 0 ok, 1 rate or non-finite)."""
    rows, cols = s.shape
    out = np.empty(rows)
    c_step = _STEP
    for k in range(nk):
        z[iq] = qpos[aq0]
        z[iq + 1] = qpos[aq1]
        z[iq + 2] = qvel[av0]
        z[iq + 3] = qvel[av1]
        for c in range(10):
            z[iq + 4 + c] = ff[k, c]
        for r in range(rows):
            acc = 0.0
            for c in range(cols):
                acc += s[r, c] * z[c]
            out[r] = acc
        for c in range(6):
            ctrl[c] = out[n + c]
        ctrl[1] -= kappa * math.cos(z[iq + 1] + half_dt * z[iq + 3] + phi)
        for c in range(n):
            z[c] = out[c]
        c_step(mptr, dptr)
        if (step0 + k + 1) % every == 0:
            log_qpos[log_i, :] = qpos
            log_qvel[log_i, :] = qvel
            log_ctrl[log_i, :] = ctrl
            log_dist[log_i, 0] = dist[k, 0]
            log_dist[log_i, 1] = dist[k, 1]
            log_i += 1
            if not (-lim < qvel[av0] < lim and -lim < qvel[av1] < lim):
                return log_i, 1
    return log_i, 0


_STEP = None
_compiled = None


def compiled_chunk():
    """The numba-compiled :func:`_chunk` (compiled once per process, about a second)."""
    global _STEP, _compiled
    if _compiled is None:
        if not available():
            raise RuntimeError("the compiled loop needs numba and MuJoCo's C library")
        _STEP = _c_mj_step()
        # Not cached on disk: the ctypes function it calls lives at a per-process address.
        _compiled = numba.njit(nogil=True)(_chunk)
    return _compiled
