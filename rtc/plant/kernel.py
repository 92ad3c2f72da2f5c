"""A compiled inner loop for the fused closed-loop path (``rtc/_loop.c``).

The per-step work of a linear controller with unbalance compensation is a few
dozen flops, but each numpy call from Python costs 0.2-0.4 us, which adds up to
a third of an RK4 ``mj_step``. The compiled loop runs a whole chunk of steps,
controller update and ``mj_step`` alike, without returning to the interpreter:
``mj_step`` is called through the C library that the mujoco package loaded,
with the model and data pointers its bindings expose.

The same library runs the closed loop of a :class:`rtc.control.controllers.ServoController`
with the joint sensors, motors and friction (:class:`ServoKernel`) and the generic loop's
per-period bookkeeping (:class:`LoopRun`, ``rtc_run_period``, which the generic loop calls once a period).

:class:`ServoUpdate` is ServoController.update's own entry point: a Python call of
``update`` runs the same C function (``rtc_servo_update``) as the "servo" loop.

The library is built by ``pip install`` (a C compiler is needed); it is required: there is no
Python copy of the loop, the step or the controller's update to fall back on.
"""

from __future__ import annotations

import ctypes
import enum
import glob
import importlib.util
import os
from functools import lru_cache

import mujoco
import numpy as np

_D = ctypes.POINTER(ctypes.c_double)
_I, _L = ctypes.c_int, ctypes.c_long
_STEP = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)
#: Room for base joints in ``rtc_core`` (rtc/_core.h): the 6-DOF base.
MAX_BASE = 6


class Status(enum.IntEnum):
    """The statuses of every compiled step and loop: ``enum rtc_status`` in rtc/_core.h, checked
    against the C's own names when the library loads (:func:`_library`)."""

    NOT_STEPPED = -1  #: the vector env left this env to Python (a chunk edge, a refused table entry)
    OK = 0
    REFUSED = 1  #: a torque not finite or not below the control limit: nothing applied
    BAD_RATE = 2  #: a joint rate non-finite or beyond the rate limit after the step
    TABLES_END = 3  #: the next reference row is outside the chunk's tables
    TABLE_REFUSED = 4  #: the servo loop reached the period of a refused table entry
    CLOCK = 5  #: MuJoCo's clock is not the loop's at a log row


def _check_statuses(lib: ctypes.CDLL) -> None:
    """Raise ImportError when :class:`Status` is not the C's ``enum rtc_status``."""
    name = lib.rtc_status_name
    name.restype, name.argtypes = ctypes.c_char_p, [_I]
    for st in Status:
        got = name(int(st)).decode()
        if got != st.name:
            raise ImportError(f"rtc/_core.h's status {int(st)} is {got!r}, rtc.plant.kernel.Status says {st.name!r}: "
                              "rebuild rtc (pip install -e .)")
    if name(max(Status) + 1).decode():
        raise ImportError(f"rtc/_core.h has a status {max(Status) + 1} that rtc.plant.kernel.Status lacks")


def check_layout(lib: ctypes.CDLL, mirror: type[ctypes.Structure], c_name: str) -> None:
    """Raise ImportError unless ``mirror`` has the C structure ``c_name``'s layout, field for field.

    The library's ``rtc_layout`` (rtc/_core.h) gives each field's offset and the structure's size
    as the C compiler laid them out; every field of ``mirror`` must sit at the same offset and
    the sizes must agree, so a field added, dropped, moved or retyped on one side only fails here.
    """
    layout = lib.rtc_layout
    layout.restype, layout.argtypes = ctypes.c_long, [ctypes.c_char_p, ctypes.c_char_p]
    problems = []
    for name, *_ in mirror._fields_:
        c_off, py_off = layout(c_name.encode(), name.encode()), getattr(mirror, name).offset
        if c_off != py_off:
            problems.append(f"{name} at {py_off}, " + (f"C has it at {c_off}" if c_off >= 0 else "C has no row for it"))
    c_size = layout(c_name.encode(), None)
    if c_size != ctypes.sizeof(mirror):
        problems.append(f"size {ctypes.sizeof(mirror)}, C's {c_size}")
    if problems:
        raise ImportError(f"{mirror.__qualname__} does not mirror {c_name}: {'; '.join(problems)} "
                          "(change both, add the field's RTC_ROW in the C, rebuild with pip install -e .)")


@lru_cache(maxsize=1)
def _library():
    """(fused-chunk C function, mj_step pointer), or None where either is unavailable."""
    spec = importlib.util.find_spec("rtc._loop")
    mujoco_libs = sorted(glob.glob(os.path.join(os.path.dirname(mujoco.__file__), "libmujoco.so*")))
    if spec is None or spec.origin is None or not mujoco_libs:
        return None
    try:
        lib = ctypes.CDLL(spec.origin)
        step = ctypes.cast(ctypes.CDLL(mujoco_libs[0]).mj_step, _STEP)
    except OSError:
        return None
    _check_statuses(lib)
    for mirror, c_name in ((_Plant, "rtc_plant"), (_Core, "rtc_core"), (_Run, "rtc_run"), (_Servo, "rtc_servo")):
        check_layout(lib, mirror, c_name)
    check_layout(lib, _Fused, "rtc_fused")
    check_layout(lib, _ServoCall, "rtc_servo_call")
    fn = lib.rtc_fused_chunk
    fn.restype = _I
    fn.argtypes = [ctypes.POINTER(_Fused)]
    return fn, step


class _Fused(ctypes.Structure):
    """Mirror of ``rtc_fused`` in rtc/_loop.c (the fused loop's arguments)."""

    _fields_ = [("step", _STEP), ("m", ctypes.c_void_p), ("d", ctypes.c_void_p), ("s", _D),
                ("rows", _I), ("cols", _I), ("z", _D), ("out", _D), ("ff", _D), ("dist", _D),
                ("qpos", _D), ("qvel", _D), ("ctrl", _D), ("n", _I), ("iq", _I), ("aq0", _I), ("aq1", _I),
                ("av0", _I), ("av1", _I), ("base_qpos", _I * 4), ("kappa", ctypes.c_double),
                ("phi", ctypes.c_double), ("half_dt", ctypes.c_double), ("mode", _I), ("ct", _D),
                ("every", _L), ("step0", _L), ("nk", _L), ("lim", ctypes.c_double), ("ctrl_lim", ctypes.c_double),
                ("log_q", _D), ("log_qd", _D), ("log_base", _D), ("log_tau", _D), ("log_dist", _D),
                ("log_i", _L), ("done", _L)]


def available() -> bool:
    """True when the compiled loop was built and MuJoCo's C library was found."""
    return _library() is not None


def _ptr(a: np.ndarray):
    if a.dtype != np.float64 or not a.flags.c_contiguous:
        raise ValueError("the compiled loop needs C-contiguous float64 arrays")
    return a.ctypes.data_as(_D)


def run_chunk(m: mujoco.MjModel, d: mujoco.MjData, s: np.ndarray, z: np.ndarray, out: np.ndarray,
              ff: np.ndarray, dist: np.ndarray, *, n: int, iq: int, arm_qpos, arm_dof, base_qpos,
              kappa: float, phi: float, half_dt: float, every: int, step0: int, nk: int, lim: float,
              ctrl_lim: float, raw, log_i: int, ct: np.ndarray | None = None) -> tuple[int, int, int]:
    """Run ``nk`` fused control steps; returns (next log row, :class:`Status`, steps completed).

    Status: OK; BAD_RATE a logged rate non-finite or beyond ``lim``; REFUSED a control not below
    ``ctrl_lim`` in magnitude (not applied). ``raw`` is the :class:`rtc.simulation.closed_loop` raw log
    (arrays q, qd, base, tau, dist). ``ct``: computed torque instead of the unbalance term
    (rtc/_loop.c's mode 2), 11 float64 updated in place: the constants zeta, gamma, p, eta,
    kappa, phi, b1, b2, then the last rates qd_prev (2) and a started flag (0: none yet).
    """
    fn, step = _library()
    mode = 0 if ct is None else 2
    if ct is None:
        ct = np.zeros(11)
    if ct.shape != (11,):
        raise ValueError("ct must be 11 float64: zeta, gamma, p, eta, kappa, phi, b1, b2, qd_prev, started")
    f = _Fused(step=step, m=m._address, d=d._address, s=_ptr(s), rows=s.shape[0], cols=s.shape[1],
               z=_ptr(z), out=_ptr(out), ff=_ptr(ff), dist=_ptr(dist),
               qpos=_ptr(d.qpos), qvel=_ptr(d.qvel), ctrl=_ptr(d.ctrl), n=n, iq=iq,
               aq0=int(arm_qpos[0]), aq1=int(arm_qpos[1]), av0=int(arm_dof[0]), av1=int(arm_dof[1]),
               base_qpos=(_I * 4)(*(int(i) for i in base_qpos)), kappa=kappa, phi=phi, half_dt=half_dt,
               mode=mode, ct=_ptr(ct), every=every, step0=step0, nk=nk, lim=lim, ctrl_lim=ctrl_lim,
               log_q=_ptr(raw.q), log_qd=_ptr(raw.qd), log_base=_ptr(raw.base), log_tau=_ptr(raw.tau),
               log_dist=_ptr(raw.dist), log_i=log_i, done=0)
    status = fn(ctypes.byref(f))
    return int(f.log_i), Status(status), int(f.done)


class _Plant(ctypes.Structure):
    """Mirror of ``rtc_plant`` in rtc/_core.h (motors and friction)."""

    _fields_ = [("motor_on", _I), ("lim", ctypes.c_double * 2), ("decay", ctypes.c_double),
                ("mean", ctypes.c_double), ("tau_m", ctypes.c_double * 2), ("applied", ctypes.c_double * 2),
                ("friction_on", _I), ("fpos", ctypes.c_double * 2), ("fneg", ctypes.c_double * 2),
                ("qfrc", _D), ("fric", ctypes.c_double * 2), ("v_prev", ctypes.c_double * 2),
                ("ctrl_prev", ctypes.c_double * 2), ("started", _I),
                ("zeta", ctypes.c_double), ("gamma", ctypes.c_double), ("p", ctypes.c_double),
                ("eta", ctypes.c_double), ("dt", ctypes.c_double), ("qacc", _D),
                ("held", _I * 2), ("anchor", ctypes.c_double * 2),
                ("law", _I), ("lawp", _D),
                ("compliant", _I), ("rq", _I * 2), ("rv", _I * 2), ("rinertia", ctypes.c_double * 2)]


class _LawParam(ctypes.Structure):
    """Mirror of ``rtc_friction_param`` in rtc/_friction.h."""

    _fields_ = [("key", ctypes.c_char_p), ("unit", ctypes.c_char_p), ("meaning", ctypes.c_char_p),
                ("preset", ctypes.c_double), ("low", ctypes.c_double), ("high", ctypes.c_double),
                ("low_open", _I)]


def _law_mirror(room: int) -> type[ctypes.Structure]:
    """Mirror of ``rtc_friction_law`` in rtc/_friction.h, with room for ``room`` parameters
    (``RTC_FRICTION_PARAMS``, which the library exports)."""

    class _Law(ctypes.Structure):
        _fields_ = [("name", ctypes.c_char_p), ("meaning", ctypes.c_char_p), ("source", ctypes.c_char_p),
                    ("rate_dependent", _I), ("n", _I), ("p", _LawParam * room)]

    return _Law


def friction_laws() -> list[dict]:
    """The friction laws of rtc/_friction.h, in their C order (the index is the law's id).

    Each: ``name``, ``meaning``, ``source`` (str), ``rate_dependent`` (bool) and ``parameters``, a list
    of dicts ``key``, ``unit``, ``meaning`` (str), ``preset``, ``low``, ``high`` (float), ``low_open`` (bool).
    """
    info = _friction_functions()[0]
    out, i = [], 0
    while law := info(i):
        law = law.contents
        out.append({"name": law.name.decode(), "meaning": law.meaning.decode(), "source": law.source.decode(),
                    "rate_dependent": bool(law.rate_dependent),
                    "parameters": [{"key": q.key.decode(), "unit": q.unit.decode(), "meaning": q.meaning.decode(),
                                    "preset": q.preset, "low": q.low, "high": q.high, "low_open": bool(q.low_open)}
                                   for q in law.p[:law.n]]})
        i += 1
    return out


def friction_bounds(law: int, params: np.ndarray, coulomb_pos: float, coulomb_neg: float,
                    rate: float) -> tuple[float, float]:
    """The bounds [N m] of friction law ``law`` (its index in :func:`friction_laws`) with its
    ``params`` (one joint's, float64) at joint rate ``rate`` [rad/s]: (against positive motion,
    against negative motion). The compiled step's own function (rtc/_friction.h)."""
    fn = _friction_functions()[1]
    p = np.ascontiguousarray(params, dtype=np.float64)
    out = np.empty(2)
    fn(int(law), _ptr(p) if p.size else ctypes.cast(None, _D), float(coulomb_pos), float(coulomb_neg),
       float(rate), _ptr(out))
    return float(out[0]), float(out[1])


@lru_cache(maxsize=1)
def _friction_functions():
    """(rtc_friction_law_info, rtc_friction_bound) of rtc._loop, the law mirror checked against the C."""
    if _library() is None:
        raise ImportError("rtc's compiled library (rtc._loop) is missing: reinstall rtc (pip install -e .)")
    so = ctypes.CDLL(importlib.util.find_spec("rtc._loop").origin)
    room = so.rtc_friction_params
    room.restype, room.argtypes = _I, []
    law = _law_mirror(room())
    check_layout(so, _LawParam, "rtc_friction_param")
    check_layout(so, law, "rtc_friction_law")
    info, bound = so.rtc_friction_law_info, so.rtc_friction_bound
    info.restype, info.argtypes = ctypes.POINTER(law), [_I]
    bound.restype = None
    bound.argtypes = [_I, _D, ctypes.c_double, ctypes.c_double, ctypes.c_double, _D]
    return info, bound


class _Core(ctypes.Structure):
    """Mirror of ``rtc_core`` in rtc/_core.h (field order and types must match). ``nb``: the base
    joints (4 or 6); ``bq``, ``bv``, ``ib`` have room for 6 and hold ``nb``."""

    _fields_ = [("step", _STEP), ("m", ctypes.c_void_p), ("d", ctypes.c_void_p),
                ("qpos", _D), ("qvel", _D), ("ctrl", _D),
                ("dist", _D), ("ubase", _D), ("refs", _D),
                ("rows", _L), ("substeps", _L),
                ("aq", _I * 2), ("av", _I * 2), ("nb", _I), ("bq", _I * MAX_BASE), ("bv", _I * MAX_BASE),
                ("ia", _I * 2), ("ib", _I * MAX_BASE), ("rate_limit", ctypes.c_double),
                ("ctrl_limit", ctypes.c_double),
                ("obs", _D), ("plant", ctypes.POINTER(_Plant)), ("mq", _I * 2), ("mv", _I * 2),
                ("time", _D), ("period", ctypes.c_double), ("k0", _L)]


@lru_cache(maxsize=1)
def _core_apply():
    lib = _library()
    if lib is None:
        return None
    spec = importlib.util.find_spec("rtc._loop")
    fn = ctypes.CDLL(spec.origin).rtc_core_apply
    fn.restype = _I
    fn.argtypes = [ctypes.POINTER(_Core), ctypes.c_double, ctypes.c_double, _L]
    return fn


class CompiledStep:
    """The compiled twin of :meth:`rtc.simulation.stepping.StepCore.apply`: one control period in C.

    ``apply(tau0, tau1, row)`` returns the C status (:class:`Status`: OK, REFUSED, BAD_RATE,
    TABLES_END, and CLOCK where ``clock_period`` [s] is given: MuJoCo's clock is not the period's). The tables are re-pointed with
    :meth:`set_tables` whenever a chunk is loaded; the arrays must stay alive meanwhile
    (this object keeps references to them). ``measured_qpos``, ``measured_dof``: the joints the
    controller reads in the compiled loops (rtc/_loop.c), the link joints when None; with a two-mass
    drive the rotors' hinges (:attr:`rtc.plant.model.ArmModel.sensor_qpos`: the encoders are on the
    motor shafts).
    """

    def __init__(self, m: mujoco.MjModel, d: mujoco.MjData, *, arm_qpos, arm_dof, base_qpos, base_dof,
                 arm_actuators, base_actuators, substeps: int, rate_limit: float, ctrl_limit: float,
                 obs: np.ndarray | None = None, plant: dict | None = None, measured_qpos=None,
                 measured_dof=None, clock_period: float | None = None) -> None:
        self._keep = [m, d, d.qpos, d.qvel, d.ctrl, obs]
        c = _Core()
        c.step = _library()[1]
        c.m, c.d = m._address, d._address
        c.qpos, c.qvel, c.ctrl = _ptr(d.qpos), _ptr(d.qvel), _ptr(d.ctrl)
        c.substeps = int(substeps)
        c.aq[:] = [int(i) for i in arm_qpos]
        c.av[:] = [int(i) for i in arm_dof]
        # what the controller measures: the link joints, or the rotors' hinges of a two-mass drive
        c.mq[:] = [int(i) for i in (arm_qpos if measured_qpos is None else measured_qpos)]
        c.mv[:] = [int(i) for i in (arm_dof if measured_dof is None else measured_dof)]
        nb = len(base_qpos)
        if not (nb in (4, MAX_BASE) and len(base_dof) == nb and len(base_actuators) == nb):
            raise ValueError(f"the compiled step takes 4 or {MAX_BASE} base joints, got {nb} "
                             f"(qpos), {len(base_dof)} (dof), {len(base_actuators)} (actuators)")
        c.nb = nb
        c.bq[:nb] = [int(i) for i in base_qpos]
        c.bv[:nb] = [int(i) for i in base_dof]
        c.ia[:] = [int(i) for i in arm_actuators]
        c.ib[:nb] = [int(i) for i in base_actuators]
        c.rate_limit, c.ctrl_limit = float(rate_limit), float(ctrl_limit)
        if obs is not None and obs.size < 9 + 2 * nb:
            raise ValueError(f"obs must hold 9 + 2 nb = {9 + 2 * nb} doubles, got {obs.size}")
        c.obs = _ptr(obs) if obs is not None else ctypes.cast(None, _D)
        c.time = ctypes.cast(None, _D)
        if clock_period is not None:  # the step checks MuJoCo's clock (RTC_CLOCK)
            addr = time_address(d)
            if addr is None:
                raise RuntimeError(f"rtc's compiled step cannot find mjData.time in MuJoCo {mujoco.__version__}'s "
                                   "layout (rtc.plant.kernel.time_address)")
            c.time, c.period = ctypes.cast(addr, _D), float(clock_period)
        self.plant = None
        if plant is not None:  # keys: the rtc_plant fields to set (see rtc.simulation.stepping.StepCore)
            pl = _Plant()
            for key, value in plant.items():
                if isinstance(value, np.ndarray):  # a pointer field (lawp): the array is kept alive here
                    value = np.ascontiguousarray(value, dtype=np.float64)
                    self._keep.append(value)
                    setattr(pl, key, _ptr(value))
                elif isinstance(value, (tuple, list)):
                    getattr(pl, key)[:] = list(value)
                else:
                    setattr(pl, key, value)
            pl.qfrc = _ptr(d.qfrc_applied)
            pl.qacc = _ptr(d.qacc)
            self._keep += [d.qfrc_applied, d.qacc]
            self.plant = pl
            c.plant = ctypes.pointer(pl)
        else:
            c.plant = ctypes.cast(None, ctypes.POINTER(_Plant))
        self._c = c
        self._cref = ctypes.byref(c)
        self._fn = _core_apply()
        self._tables: tuple = ()

    def set_tables(self, dist: np.ndarray, ubase: np.ndarray, refs: np.ndarray, k0: int = 0) -> None:
        """Point at a chunk's tables: dist (rows * substeps, 2), ubase (.., nb), refs (rows, 6); row 0
        is control period ``k0`` (for the clock check)."""
        dist, ubase, refs = (np.ascontiguousarray(a, dtype=np.float64) for a in (dist, ubase, refs))
        if ubase.ndim != 2 or ubase.shape[1] != self._c.nb or ubase.shape[0] != dist.shape[0]:
            raise ValueError(f"ubase must have shape ({dist.shape[0]}, {self._c.nb}), got {ubase.shape}")
        self._tables = (dist, ubase, refs)
        c = self._c
        c.dist, c.ubase, c.refs = _ptr(dist), _ptr(ubase), _ptr(refs)
        c.rows = refs.shape[0]
        c.k0 = int(k0)

    def apply(self, tau0: float, tau1: float, row: int) -> int:
        return self._fn(self._cref, tau0, tau1, row)


def core_available() -> bool:
    """True when the compiled step of :class:`CompiledStep` can be used."""
    return _core_apply() is not None


# --------------------------------------------------------------------------- the closed loop in C
#
# rtc/_loop.c's rtc_run (the generic loop's per-period bookkeeping) and rtc_servo (the sensors and
# ServoController.update), for rtc.simulation.closed_loop; the linear core goes through the very BLAS function
# numpy's dot calls, and rtc_servo_update is also what ServoController.update runs (ServoUpdate below).

class _Run(ctypes.Structure):
    """Mirror of ``rtc_run`` in rtc/_loop.c."""

    _fields_ = [("core", ctypes.POINTER(_Core)), ("time", _D), ("control_dt", ctypes.c_double),
                ("half_step", ctypes.c_double), ("every", _L), ("k0", _L), ("row", _L), ("log_i", _L),
                ("log_q", _D), ("log_qd", _D), ("log_base", _D), ("log_tau", _D), ("log_dist", _D),
                ("log_applied", _D), ("q_next", _D), ("qd_next", _D)]


_GEMV = ctypes.CFUNCTYPE(None, _I, _I, _L, _L, ctypes.c_double, _D, _L, _D, _L, ctypes.c_double, _D, _L)
_D2 = ctypes.c_double * 2


class _Servo(ctypes.Structure):
    """Mirror of ``rtc_servo`` in rtc/_loop.c."""

    _fields_ = [("sensors_on", _I), ("quantise", _I), ("noisy", _I), ("rate_kind", _I), ("started", _I),
                ("res", _D2), ("off", _D2), ("T", ctypes.c_double), ("a", ctypes.c_double), ("alpha", ctypes.c_double),
                ("beta", ctypes.c_double), ("noise", _D), ("noise_i", _L), ("ring_n", _L), ("ring_pos", _L),
                ("ring", _D), ("prev", _D2), ("v", _D2), ("qhat", _D2),
                ("gemv", _GEMV), ("m", _L), ("M", _D), ("z", _D), ("y", _D), ("e", _D), ("tau", _D),
                ("mode", _I), ("has_kv", _I), ("feedforward", _I), ("ct_started", _I), ("has_ff", _I),
                ("fc_on", _I), ("fc_ref", _I), ("limit_on", _I),
                ("kv", _D2), ("kappa", ctypes.c_double), ("phi", ctypes.c_double), ("half_dt", ctypes.c_double),
                ("zeta", ctypes.c_double), ("gamma", ctypes.c_double), ("p", ctypes.c_double),
                ("eta", ctypes.c_double), ("b", _D2), ("qd_prev", _D2), ("ff", _D2),
                ("fc_b", _D2), ("fc_pos", _D2), ("fc_neg", _D2), ("fc_band", ctypes.c_double),
                ("limit", _D2), ("aw", _D), ("defl_on", _I), ("defl_k", _D2)]


@lru_cache(maxsize=1)
def _loop_functions():
    """(rtc_run_period, rtc_servo_chunk) of rtc/_loop.c, or None where it was not built."""
    if _library() is None:
        return None
    lib = ctypes.CDLL(importlib.util.find_spec("rtc._loop").origin)
    try:
        period, chunk = lib.rtc_run_period, lib.rtc_servo_chunk
    except AttributeError:  # an older build
        return None
    period.restype, chunk.restype = _I, _I
    period.argtypes = [ctypes.POINTER(_Run), ctypes.c_double, ctypes.c_double]
    chunk.argtypes = [ctypes.POINTER(_Run), ctypes.POINTER(_Servo), _L, _L, _L, ctypes.POINTER(_L)]
    return period, chunk


def _blas_candidates() -> list[str]:
    """Paths of the OpenBLAS libraries this process (numpy) has loaded, then numpy's bundled ones."""
    found: list[str] = []
    try:
        with open("/proc/self/maps", encoding="utf-8", errors="replace") as f:
            for line in f:
                path = line.rsplit(None, 1)[-1] if "/" in line else ""
                if "blas" in os.path.basename(path).lower() and path not in found:
                    found.append(path)
    except OSError:
        pass
    libs = os.path.join(os.path.dirname(os.path.dirname(np.__file__)), "numpy.libs")
    found += [p for p in sorted(glob.glob(os.path.join(libs, "*blas*"))) if p not in found]
    return found


@lru_cache(maxsize=1)
def _numpy_gemv():
    """numpy's own BLAS dgemv (ILP64 CBLAS, as numpy >= 2 wheels bundle it), or None."""
    for path in _blas_candidates():
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for name in ("scipy_cblas_dgemv64_", "cblas_dgemv64_"):
            fn = getattr(lib, name, None)
            if fn is not None:
                return ctypes.cast(fn, _GEMV)
    return None


@lru_cache(maxsize=64)
def _gemv_matches_numpy(m: int) -> bool:
    """True when the bound dgemv gives np.dot's floats for (m, m) @ (m,) (random trials)."""
    gemv = _numpy_gemv()
    if gemv is None:
        return False
    rng = np.random.default_rng(m)
    a = rng.standard_normal((m, m))
    for _ in range(40):
        x = rng.standard_normal(m) * 10.0 ** rng.integers(-8, 8, m)
        want, got = np.empty(m), np.empty(m)
        np.dot(a, x, out=want)
        gemv(101, 111, m, m, 1.0, _ptr(a), m, _ptr(x), 1, 0.0, _ptr(got), 1)
        if not np.array_equal(want, got):
            return False
    return True


def time_address(d: mujoco.MjData) -> int | None:
    """The address of ``d.time`` (mjData's time precedes energy[2]), checked by writing to it; None
    where that layout does not hold."""
    addr = d.energy.ctypes.data - ctypes.sizeof(ctypes.c_double)
    if not d._address <= addr < d.energy.ctypes.data:
        return None
    keep = d.time
    try:
        for probe in (1.25, -3.5e7):
            d.time = probe
            if ctypes.c_double.from_address(addr).value != probe:
                return None
    finally:
        d.time = keep
    return addr


@lru_cache(maxsize=1)
def _time_layout_ok() -> bool:
    """True when :func:`time_address` finds mjData's time in this MuJoCo's layout."""
    m = mujoco.MjModel.from_xml_string("<mujoco/>")
    return time_address(mujoco.MjData(m)) is not None


def loop_available() -> bool:
    """True when rtc/_loop.c has the closed loop's C bookkeeping (rtc_run) and it can read the clock."""
    return _loop_functions() is not None and core_available() and _time_layout_ok()


def servo_available(m: int) -> bool:
    """True when a ServoController with a linear core of m - 2 states can run in C with numpy's floats."""
    return loop_available() and 2 < m <= 64 and _gemv_matches_numpy(m)


class LoopRun:
    """The generic loop's per-period bookkeeping in C (``rtc_run``) for one run.

    Args:
        step: the run's compiled step.  d: its MjData.  raw: the :class:`rtc.simulation.closed_loop` raw log
            (arrays q, qd, base, tau, dist and applied or None), filled from row ``log_i``.
        every: periods per log row.  control_dt, dt: control period and physics step [s].
        time_addr: the address of ``d.time`` (:func:`time_address`).
    """

    def __init__(self, step: CompiledStep, d: mujoco.MjData, raw, *, every: int, control_dt: float,
                 dt: float, time_addr: int) -> None:
        r = _Run()
        r.core = ctypes.pointer(step._c)
        r.time = ctypes.cast(time_addr, _D)
        r.control_dt, r.half_step, r.every = float(control_dt), 0.5 * float(dt), int(every)
        for key in ("q", "qd", "base", "tau", "dist"):
            setattr(r, f"log_{key}", _ptr(getattr(raw, key)))
        r.log_applied = _ptr(raw.applied) if raw.applied is not None else ctypes.cast(None, _D)
        r.q_next = r.qd_next = ctypes.cast(None, _D)
        self._keep = [step, d, raw]
        self._r = r
        self.ref = ctypes.byref(r)
        self.period = _loop_functions()[0]  # period(ref, tau0, tau1) -> status

    def chunk(self, k0: int, log_i: int, q_next: np.ndarray | None = None,
              qd_next: np.ndarray | None = None) -> None:
        """Start a chunk at period k0, the next log row log_i; q_next, qd_next (rows + 1, 2) get
        the arm state after each period."""
        r = self._r
        r.k0, r.row, r.log_i = int(k0), 0, int(log_i)
        if q_next is not None:
            self._next = (q_next, qd_next)
            r.q_next, r.qd_next = _ptr(q_next), _ptr(qd_next)

    @property
    def log_i(self) -> int:
        return int(self._r.log_i)

    @property
    def row(self) -> int:
        return int(self._r.row)


def _servo(fields: dict) -> _Servo:
    """An ``rtc_servo`` with ``fields`` set (sequences into its arrays)."""
    s = _Servo()
    for key, value in fields.items():
        if isinstance(value, (tuple, list)):
            getattr(s, key)[:] = [float(v) for v in value]
        else:
            setattr(s, key, value)
    return s


@lru_cache(maxsize=1)
def _sensor_functions():
    """(rtc_sensors_first, rtc_sensors_measure) of rtc/_loop.c."""
    lib = ctypes.CDLL(importlib.util.find_spec("rtc._loop").origin)
    first, measure = lib.rtc_sensors_first, lib.rtc_sensors_measure
    first.restype = measure.restype = None
    first.argtypes = [ctypes.POINTER(_Servo), _D, _D]
    measure.argtypes = [ctypes.POINTER(_Servo), _D, _D, _D]
    return first, measure


@lru_cache(maxsize=1)
def unbalance_function():
    """rtc/_loop.c's ``rtc_unbalance_hold(kappa, phi, psi, psi_dot, half_dt)`` -> float [N m], the
    compiled loops' own unbalance term (rtc.plant.dynamics.unbalance_hold calls it)."""
    fn = ctypes.CDLL(importlib.util.find_spec("rtc._loop").origin).rtc_unbalance_hold
    fn.restype = ctypes.c_double
    fn.argtypes = [ctypes.c_double] * 5
    return fn


class _ServoCall(ctypes.Structure):
    """Mirror of ``rtc_servo_call`` in rtc/_loop.c (ServoController.update's entry point)."""

    _fields_ = [("servo", ctypes.POINTER(_Servo)), ("x", ctypes.c_double * 10), ("has_rd", _I),
                ("has_rdd", _I)]


@lru_cache(maxsize=1)
def _servo_step():
    """rtc/_loop.c's rtc_servo_step (after the layout checks of :func:`_library`)."""
    if _library() is None:
        raise RuntimeError("rtc's compiled loop (rtc._loop) is not installed: reinstall rtc with a C compiler "
                           "(pip install -e .); it is the one implementation of ServoController.update")
    fn = ctypes.CDLL(importlib.util.find_spec("rtc._loop").origin).rtc_servo_step
    # the address of an rtc_servo_call (ServoUpdate.ref): a plain pointer argument is the cheapest
    # ctypes call (0.36 us against 0.56 us with byref, measured), and update is called per period
    fn.restype, fn.argtypes = None, [ctypes.c_void_p]
    return fn


def servo_gemv(m: int):
    """The dgemv a linear core of ``m - 2`` states runs through in C: numpy's own (np.dot's floats)
    where it is bound and gives them, else None (rtc/_loop.c then sums each row itself)."""
    return _numpy_gemv() if _gemv_matches_numpy(m) else None


class ServoUpdate:
    """:meth:`rtc.control.controllers.ServoController.update` in C (``rtc_servo_step``): the
    controller's ``rtc_servo`` (settings and state, on its own float64 buffers, the pattern of
    :class:`SensorKernel`) and the inputs of one call, in one ``rtc_servo_call``.

    Args:
        fields: ``rtc_servo`` values (:meth:`~rtc.control.controllers.ServoController.kernel_fields`).
        buffers: the float64 arrays it reads or writes in place (``M``, ``z``, ``y``, ``e``, ``tau``,
            ``aw``); they must stay alive (this object keeps them).

    The caller writes q, qd, r, rd, rdd into :attr:`x` (10 floats, shared with the C), sets
    ``call.has_rd`` / ``call.has_rdd`` and calls ``step(ref)``.
    """

    def __init__(self, fields: dict, buffers: dict) -> None:
        self.step = _servo_step()
        s = _servo(fields)
        self._keep = dict(buffers)
        for key, arr in buffers.items():
            setattr(s, key, _ptr(arr) if arr is not None else ctypes.cast(None, _D))
        gemv = servo_gemv(int(fields["m"]))
        if gemv is not None:
            s.gemv = gemv
        s.noise = ctypes.cast(None, _D)
        call = _ServoCall()
        call.servo = ctypes.pointer(s)
        self.state, self.call = s, call
        self.x = np.ctypeslib.as_array(call.x)  # a view of call.x
        self.ref = ctypes.addressof(call)  # step(ref): rtc_servo_step(&call)

    def set_buffer(self, key: str, arr: np.ndarray | None) -> None:
        """Point field ``key`` (e.g. ``aw``) at ``arr`` (kept alive here), or NULL."""
        self._keep[key] = arr
        setattr(self.state, key, _ptr(arr) if arr is not None else ctypes.cast(None, _D))


class SensorKernel:
    """The joint sensors in C for a Python controller (:class:`rtc.plant.sensors.JointSensors`): the
    ``rtc_servo`` sensor fields, the delay line and the noise rows, stepped by ``rtc_measure``.

    Args:
        fields: the sensor fields of ``rtc_servo`` (``sensors_on``, ``quantise``, ``noisy``,
            ``rate_kind``, ``res``, ``off``, ``T``, ``a``, ``alpha``, ``beta``, ``v``), the rate
            estimate ``v`` [rad/s] the initial one.
        latency: whole control periods of delay (the ring holds latency + 1 samples).
        noise: a callable ``noise(n) -> (n, 2)`` [rad] giving the stream's next rows.
    """

    ROWS = 4096  # noise rows fetched at a time

    def __init__(self, fields: dict, latency: int, noise) -> None:
        if _library() is None:
            raise RuntimeError("rtc's compiled loop (rtc._loop) is not installed: reinstall rtc with a C compiler")
        s = _servo(fields)
        self._ring = np.zeros((latency + 1, 2))
        s.ring, s.ring_n, s.ring_pos = _ptr(self._ring), latency + 1, 0
        self._noise_fn, self._rows = noise, np.zeros((0, 2))
        s.noise, s.noise_i = ctypes.cast(None, _D), 0
        self._s, self._sref = s, ctypes.byref(s)
        self._first, self._measure = _sensor_functions()
        self._y, self._v = np.zeros(2), np.zeros(2)
        self._py, self._pv = _ptr(self._y), _ptr(self._v)
        self._q = np.zeros(2)
        self._pq = _ptr(self._q)

    @property
    def state(self) -> _Servo:
        return self._s

    @property
    def ring(self) -> np.ndarray:
        """The delay line, oldest sample first, (latency + 1, 2) [rad]."""
        return np.roll(self._ring, -int(self._s.ring_pos), axis=0)

    def _rows_left(self, n: int) -> None:
        """A noise row ready for the next sample (``n`` fetched at a time from the stream)."""
        s = self._s
        if s.noisy and s.noise_i >= len(self._rows):
            self._rows = np.ascontiguousarray(self._noise_fn(n), dtype=float)
            s.noise, s.noise_i = _ptr(self._rows), 0

    def first(self, q0: np.ndarray) -> np.ndarray:
        """The initial sample of ``q0`` [rad] (fills the delay line), (2,); it takes one noise row
        only, so a compiled loop that draws the rest itself continues the same stream."""
        self._rows_left(1)
        self._q[:] = q0
        self._first(self._sref, self._pq, self._py)
        self._ring[:] = self._y
        s = self._s
        s.prev[:], s.qhat[:] = list(self._y), list(self._y)
        return self._y.copy()

    def measure(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """This period's (angles [rad], rates [rad/s]), fresh (2,) arrays."""
        self._rows_left(self.ROWS)
        self._q[0], self._q[1] = q[0], q[1]
        self._measure(self._sref, self._pq, self._py, self._pv)
        return self._y.copy(), self._v.copy()


class ServoKernel:
    """:class:`rtc.control.controllers.ServoController` (and the joint sensors) in C, on the controller's own
    buffers: ``fields`` are the ``rtc_servo`` values (see :func:`rtc.simulation.closed_loop._servo_fields`)."""

    def __init__(self, run: LoopRun, fields: dict, buffers: dict) -> None:
        s = _servo(fields)
        for key, arr in buffers.items():  # float64 arrays the kernel reads or writes in place
            setattr(s, key, _ptr(arr) if arr is not None else ctypes.cast(None, _D))
        s.gemv = _numpy_gemv()
        s.noise = ctypes.cast(None, _D)
        self._keep = [run, buffers]
        self._s, self._run = s, run
        self._sref = ctypes.byref(s)
        self._fn = _loop_functions()[1]
        self._done = _L(0)

    @property
    def state(self) -> _Servo:
        return self._s

    def set_noise(self, noise: np.ndarray | None) -> None:
        """This chunk's noise rows (n, 2) [rad], consumed from the first."""
        self._noise = noise
        self._s.noise = _ptr(noise) if noise is not None else ctypes.cast(None, _D)
        self._s.noise_i = 0

    def run(self, k: int, nk: int, stop: int) -> tuple[int, int]:
        """Periods [k, nk) of the chunk; returns (:class:`Status` value, periods done) (see rtc/_loop.c)."""
        st = self._fn(self._run.ref, self._sref, k, nk, stop, ctypes.byref(self._done))
        return int(st), int(self._done.value)
