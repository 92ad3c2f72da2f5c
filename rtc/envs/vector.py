"""A native vector env: N arms on N vessels, stepped in one C call per step.

``gymnasium.make_vec("rtc/ArmOnVessel-v0", num_envs=N, vectorization_mode="vector_entry_point")``
gives an :class:`ArmOnVesselVectorEnv`. Each sub-environment is an
:class:`~rtc.envs.arm_on_vessel.ArmOnVesselEnv` (same options, same observations, the same
floats: a test compares it with N single envs bit for bit). One call of ``rtc_vec_step``
(``rtc/_batch.c``) does a whole step: it checks and maps the actions, saturates them, steps every
arm (split across threads: the call releases the GIL, and each arm has its own ``MjData``),
checks rates and MuJoCo's clock, and writes observations, rewards, flags and the autoreset
bookkeeping into arrays held here. Python finishes only the sub-envs the call hands back: an
autoreset, a step at a chunk edge of the signal tables or at a refused table entry, a divergence.

Options the C step does not cover (``action_mode="residual"``: a Python baseline per step;
joint sensors; ``info="full"``), or no compiled step, make every sub-env step through
:meth:`ArmOnVesselEnv.step` one after the other, with the same results and semantics.

Semantics are Gymnasium's (1.x): autoreset ``NEXT_STEP`` (the step after an episode ends
resets that sub-env and returns its first observation with reward 0 and both flags False),
``truncated`` after ``max_episode_steps`` steps of an episode, ``terminated`` when a
sub-env's state diverges (``info["divergence"]`` says why), per-env seeds ``seed + i``.
Info is ``{"t": times [s]}`` (with Gymnasium's ``"_t"`` mask) plus ``"divergence"``; with
``info="full"`` every key of the single env's full info, batched the same way. The arrays
returned are new on every step (the caller may keep them).
"""

from __future__ import annotations

import ctypes
import importlib.util
import os
from functools import lru_cache, partial
from typing import Any

import numpy as np
import numpy.typing as npt
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from rtc.envs.arm_on_vessel import ArmOnVesselEnv
from rtc.errors import Diverged, ScenarioError
from rtc.plant import kernel
from rtc.plant.kernel import Status
from rtc.simulation.stepping import CHUNK_STEPS
from rtc.validation import positive_int

__all__ = ["ArmOnVesselVectorEnv", "make_vector", "default_threads", "pool_stats", "SPIN_POLLS"]

_NO_BAD = np.iinfo(np.int64).max // 2
_LONG = np.dtype(ctypes.c_long)
_F64 = np.dtype(np.float64)
_MAX_WORKERS = 63  # RTC_MAX_WORKERS of rtc/_batch.c
#: Polls (about 40 ns each) a worker thread spins waiting for the next step before it sleeps:
#: about 0.2 ms, many steps' worth of a policy's Python, and little burnt when none comes.
SPIN_POLLS = 5000


def default_threads(num_envs: int) -> int:
    """Threads of the batch step by default: one per core, at most one per arm.

    With ``adaptive_threads`` (the default) the step itself then chooses, by timing, between
    the caller's thread alone and the pool, so more threads never cost more than a few per cent.
    On the 2-core machine idle the pool won at every N (1.87x one env's steps/s at N = 2,
    2.6x at N = 16 to 64); under a load average of 4.5-5.6 one thread won at every N, its worker
    waiting for a core (README, "Speed and memory").
    """
    return max(1, min(_cores(), num_envs))


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


class _Vec(ctypes.Structure):
    """Mirror of ``rtc_vec`` in rtc/_batch.c (field order and types must match)."""

    _fields_ = [("n", ctypes.c_long), ("mode", ctypes.c_int), ("obs_size", ctypes.c_int),
                ("scale", ctypes.c_double * 2), ("lo", ctypes.c_double * 2), ("hi", ctypes.c_double * 2),
                ("dt", ctypes.c_double), ("nk", ctypes.c_long), ("max_steps", ctypes.c_long),
                *((name, ctypes.c_void_p) for name in (
                    "cores", "act", "tau", "k", "k0", "bad_row", "steps", "pending", "python", "term",
                    "trunc", "status", "obs", "reward", "t", "idx")),
                ("threads", ctypes.c_int), ("adaptive", ctypes.c_int), ("use_pool", ctypes.c_int),
                ("warm", ctypes.c_int), ("exploring", ctypes.c_int), ("every", ctypes.c_int), ("periods", ctypes.c_long), ("start_ns", ctypes.c_long),
                ("count", ctypes.c_long), ("est", ctypes.c_double * 2), ("sum", ctypes.c_double)]


@lru_cache(maxsize=1)
def _library() -> Any:
    """rtc/_batch.c with ``rtc_vec_step`` and ``rtc_pool_start`` bound, or None where not built."""
    if not kernel.core_available():
        return None
    spec = importlib.util.find_spec("rtc._batch")
    if spec is None or spec.origin is None:
        return None
    try:
        lib = ctypes.CDLL(spec.origin)
        lib.rtc_vec_step.restype = ctypes.c_int
        lib.rtc_vec_step.argtypes = [ctypes.POINTER(_Vec)]
        lib.rtc_pool_start.restype = ctypes.c_int
        lib.rtc_pool_start.argtypes = [ctypes.c_int, ctypes.c_long]
        lib.rtc_pool_stats.restype = None
        lib.rtc_pool_stats.argtypes = [ctypes.POINTER(ctypes.c_long)]
    except (OSError, AttributeError):
        return None
    for mirror, c_name in ((kernel._Plant, "rtc_plant"), (kernel._Core, "rtc_core"), (_Vec, "rtc_vec")):
        kernel.check_layout(lib, mirror, c_name)
    return lib


def pool_stats() -> dict[str, int]:
    """Counters of the process's thread pool since it started: ``jobs`` (pooled steps),
    ``caller_arms`` and ``worker_arms`` (arms stepped by the calling thread and by the workers;
    a worker without a core leaves its arms to the caller). Zeros without the compiled step."""
    lib = _library()
    out = (ctypes.c_long * 3)()
    if lib is not None:
        lib.rtc_pool_stats(out)
    return dict(zip(("jobs", "caller_arms", "worker_arms"), (int(x) for x in out)))


class ArmOnVesselVectorEnv(VectorEnv):
    """``num_envs`` :class:`~rtc.envs.arm_on_vessel.ArmOnVesselEnv` s stepped as one batch.

    Args:
        num_envs: number of sub-environments.
        max_episode_steps: episode length in control steps (None: no truncation).
        threads: threads of the batch step (default :func:`default_threads`: one per core, at
            most one per arm; 1: the caller's thread only). The workers are a pool shared by the
            process; between steps they spin for :data:`SPIN_POLLS` polls, then sleep.
        adaptive_threads: with ``threads > 1``, choose between the caller's thread alone and
            the pool by timing the steps (256 steps each, the faster wins, the other retried
            for 64 steps every 8 to 128 periods), so that a loaded machine, where a worker waits for a core, is
            not made slower (:attr:`thread_choice`). False: always the pool.
        **kwargs: options of :class:`~rtc.envs.arm_on_vessel.ArmOnVesselEnv` (all alike);
            ``render_mode`` is not supported here.

    Observations (num_envs, 16), actions (num_envs, 2) (as the single env's ``action_mode``:
    torques [N m] clipped to the torque limit by default), rewards (num_envs,) [rad^2], or [s] with
    the single env's ``task_reward`` (the benchmark tasks: computed here for all rows at once, the
    working-range termination with it).
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 1, *, max_episode_steps: int | None = None,
                 threads: int | None = None, adaptive_threads: bool = True, **kwargs: Any) -> None:
        n = positive_int("num_envs", num_envs, error=ScenarioError)
        from rtc import resources

        resources.require(n * resources.ENV_BYTES, f"a vector env of num_envs = {n}",
                          "use fewer sub-environments (or several processes)")
        if kwargs.get("render_mode") is not None:
            raise ScenarioError("the native vector env does not render; use "
                                "gymnasium.make_vec(..., vectorization_mode='sync') to render")
        kwargs.pop("render_mode", None)
        self.max_episode_steps = (None if max_episode_steps is None else
                                  positive_int("max_episode_steps", max_episode_steps, error=ScenarioError))
        self.threads = (default_threads(n) if threads is None
                        else positive_int("threads", threads, error=ScenarioError))
        if not isinstance(adaptive_threads, bool):
            raise ScenarioError(f"adaptive_threads must be True or False, got {adaptive_threads!r}")
        self.adaptive_threads = adaptive_threads
        self.envs = [ArmOnVesselEnv(**kwargs) for _ in range(n)]
        e0 = self.envs[0]
        self.num_envs = n
        self.single_observation_space = e0.observation_space
        self.single_action_space = e0.action_space
        self.observation_space = batch_space(e0.observation_space, n)
        self.action_space = batch_space(e0.action_space, n)
        self.dt = e0.dt
        m = self._obs_size = e0.observation_space.shape[0]
        self._shape = (n, 2)
        self._what = "normalized actions" if e0.action_mode == "normalized" else "torques [N m]"
        self._buf = np.zeros((n, m + 1))  # row i: what sub-env i's compiled step writes (obs, reward)
        for i, env in enumerate(self.envs):
            env._buf = self._buf[i]
        # the state shared with rtc_vec_step (its arrays are written in place, never rebound)
        self._act, self._tau = np.zeros((n, 2)), np.zeros((n, 2))
        self._k, self._k0, self._bad_row, self._steps, self._idx = (np.zeros(n, dtype=_LONG) for _ in range(5))
        self._pending, self._python, self._term, self._trunc = (np.zeros(n, dtype=np.bool_) for _ in range(4))
        self._status = np.zeros(n, dtype=np.intc)
        self._obs, self._rew, self._t = np.zeros((n, m)), np.zeros(n), np.zeros(n)
        self._true = np.ones(n, dtype=np.bool_)
        # the C step covers torque and normalized actions on the compiled step, lean info, no sensors
        self._fast = (_library() is not None and e0.action_mode != "residual"
                      and e0.realism.sensors is None and e0.info_mode == "lean")
        self._task = e0.task_reward  # the benchmark's bounded reward (rtc.envs.reward), or None
        self._vec: _Vec | None = None
        self._call = None
        self._ready = False

    # -- episodes -----------------------------------------------------------------------------
    def reset(self, *, seed: int | list[int | None] | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset every sub-env: ``seed`` an int (env i gets ``seed + i``), a list, or None."""
        n = self.num_envs
        if seed is None or isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            seeds = [None] * n if seed is None else [int(seed) + i for i in range(n)]
        elif isinstance(seed, (list, tuple)) and len(seed) == n:
            seeds = list(seed)
        else:
            raise ScenarioError(f"seed must be None, an int or a list of {n} seeds, got {seed!r}")
        info: dict[str, Any] = {}
        for i, env in enumerate(self.envs):
            self._obs[i], env_info = env.reset(seed=seeds[i], options=options)
            info = self._add_info(info, env_info, i)
        self._steps[:] = 0
        self._pending[:] = False
        self._t[:] = 0.0
        if self._fast and any(env._core.compiled is None for env in self.envs):
            self._fast = False
        if self._fast:
            if self._vec is None:
                self._bind()
            for i in range(n):
                self._track(i)
        self._ready = True
        return self._obs.copy(), info

    def _bind(self) -> None:
        """The rtc_vec of rtc/_batch.c over this env's arrays, and the step call bound to it (once:
        the arrays live as long as the env; resets re-point the cores)."""
        lib, e0, n = _library(), self.envs[0], self.num_envs
        v = _Vec()
        v.n, v.mode, v.obs_size = n, int(e0.action_mode == "normalized"), self._obs_size
        v.scale[:] = [e0._scale0, e0._scale1]
        v.lo[:], v.hi[:] = [e0._lo0, e0._lo1], [e0._hi0, e0._hi1]
        v.dt, v.nk = e0.dt, CHUNK_STEPS
        v.max_steps = 0 if self.max_episode_steps is None else self.max_episode_steps
        self._cores = (ctypes.POINTER(kernel._Core) * n)()
        v.cores = ctypes.addressof(self._cores)
        for name in ("act", "tau", "k", "k0", "bad_row", "steps", "pending", "python", "term", "trunc",
                     "status", "obs", "t", "idx"):
            setattr(v, name, getattr(self, "_" + name).ctypes.data)
        v.reward = self._rew.ctypes.data
        self._vec = v
        if self.threads > 1 and lib.rtc_pool_start(min(self.threads - 1, _MAX_WORKERS), SPIN_POLLS) == -2:
            self.threads = 1  # no threads to be had: step on the caller's
        v.threads, v.adaptive, v.use_pool = self.threads, int(self.adaptive_threads), 1
        self._call = partial(lib.rtc_vec_step, ctypes.byref(v))

    def step(self, actions: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                                    dict[str, Any]]:
        """One control period of every sub-env (the ones that ended are reset instead)."""
        if not self._ready:
            raise ScenarioError("call reset() before step()")
        a = actions
        if type(a) is not np.ndarray or a.dtype != _F64 or a.shape != self._shape:
            try:
                a = np.asarray(actions, dtype=np.float64)
            except (TypeError, ValueError):
                raise ScenarioError(f"actions must be {self._shape} finite {self._what}, got {actions!r}") from None
            if a.shape != self._shape:
                raise ScenarioError(f"actions must be {self._shape} finite {self._what}, got shape {a.shape}")
        np.copyto(self._act, a)
        if not self._fast:
            return self._step_each()
        left = self._call()
        if left >= 0 and self._task is not None:
            self._task_rows()
        if left:
            if left < 0:
                raise ScenarioError(f"actions must be {self._shape} finite {self._what}, got {a.tolist()}")
            divergence = self._finish()
            info: dict[str, Any] = {"t": self._t.copy(), "_t": self._true.copy()}
            if divergence:
                why = np.full(self.num_envs, None, dtype=object)
                for i, msg in divergence.items():
                    why[i] = msg
                info["divergence"], info["_divergence"] = why, self._term.copy()
        else:
            info = {"t": self._t.copy(), "_t": self._true.copy()}
        return self._obs.copy(), self._rew.copy(), self._term.copy(), self._trunc.copy(), info

    def _task_rows(self) -> None:
        """The task reward and working-range termination of the envs the C step stepped (all rows
        at once; :meth:`ArmOnVesselEnv._task_outcome` is one row of it)."""
        s = np.flatnonzero(~self._python)
        if not s.size:
            return
        o, e0 = self._obs[s], self.envs[0]
        rew, out = self._task(o[:, 0:2], o[:, 4:6], self._tau[s], e0.torque_limit, self.dt)
        self._rew[s] = rew
        if out.any():
            for i in s[out]:
                self._term[i], self._trunc[i], self._pending[i] = True, False, True
                self.envs[i]._ended = True

    def _finish(self) -> dict[int, str]:
        """The sub-envs the C step left to Python; returns their divergence messages."""
        divergence: dict[int, str] = {}
        obs, rew, k, status = self._obs, self._rew, self._k, self._status
        for i in np.flatnonzero(self._python):
            env = self.envs[i]
            core = env._core
            if self._pending[i]:  # autoreset: the step after the end resets
                obs[i] = env.reset()[0]
                rew[i], self._t[i], self._steps[i] = 0.0, 0.0, 0
                self._term[i] = self._trunc[i] = self._pending[i] = False
                self._track(i)
                continue
            previous = (obs[i, 2], obs[i, 3])
            why, out = None, False
            if status[i] == Status.NOT_STEPPED:  # not stepped in C (a chunk edge, a refused table entry): the env's step
                core.k = int(k[i])
                env._qd_before = previous
                obs[i], rew[i], terminated, _, info = env.step(self._act[i])
                why, out = info.get("divergence"), "out_of_range" in info
            else:  # stepped in C: the checks of ArmOnVesselEnv.step
                core.k = int(k[i])
                try:
                    if status[i] == Status.REFUSED:  # nothing was applied, the clock did not advance
                        core.k -= 1
                        core._bad_torque(self._tau[i, 0], self._tau[i, 1])
                    elif status[i] == Status.BAD_RATE or status[i] == Status.CLOCK:  # the C step's checks
                        core.check(previous=previous)
                except Diverged as exc:
                    why, env._ended = exc.message, True
                if why is None and status[i] == Status.OK:
                    o = self._buf[i, :self._obs_size].copy()
                    reward = float(self._buf[i, self._obs_size])
                else:
                    o = env._python_obs(core.table_row(core.k))
                    e0, e1 = o[4] - o[0], o[5] - o[1]
                    reward = -(e0 * e0 + e1 * e1)
                if why is not None:
                    reward -= env.divergence_penalty
                if self._task is not None:
                    reward, out = env._task_outcome(o, self._tau[i])
                    if why is not None:
                        reward, out = 0.0, False
                    env._ended = env._ended or out
                obs[i], rew[i] = o, reward
            self._track(i)
            self._t[i] = k[i] * self.dt
            self._term[i] = terminated = why is not None or out
            self._steps[i] += 1
            self._trunc[i] = (self.max_episode_steps is not None and not terminated
                              and self._steps[i] >= self.max_episode_steps)
            self._pending[i] = terminated or self._trunc[i]
            if why is not None:
                divergence[int(i)] = why
        return divergence

    def _step_each(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Every sub-env through its own step (options the C step does not cover, or no C step)."""
        a = self._act
        if not np.isfinite(a).all():
            raise ScenarioError(f"actions must be {self._shape} finite {self._what}, got {a.tolist()}")
        info: dict[str, Any] = {}
        for i, env in enumerate(self.envs):
            if self._pending[i]:
                self._obs[i], env_info = env.reset()
                self._rew[i], self._steps[i] = 0.0, 0
                self._term[i] = self._trunc[i] = self._pending[i] = False
            else:
                self._obs[i], self._rew[i], terminated, _, env_info = env.step(a[i])
                self._steps[i] += 1
                self._term[i] = terminated
                self._trunc[i] = (self.max_episode_steps is not None and not terminated
                                  and self._steps[i] >= self.max_episode_steps)
                self._pending[i] = terminated or self._trunc[i]
            info = self._add_info(info, env_info, i)
        return self._obs.copy(), self._rew.copy(), self._term.copy(), self._trunc.copy(), info

    def _track(self, i: int) -> None:
        """Copy sub-env i's step count and tables into the C step's arrays (after Python touched it)."""
        core = self.envs[i]._core
        tab = core.tables
        self._k[i], self._k0[i] = core.k, tab.k0
        self._bad_row[i] = _NO_BAD if tab.bad is None else tab.bad[0] // core.substeps
        self._cores[i] = ctypes.pointer(core.compiled._c)

    @property
    def thread_choice(self) -> dict[str, Any]:
        """What the adaptive threads chose: ``pool`` (bool: the current choice; ``trying``: it is
        being retried) and the mean time [us] of the C step (physics and the threads' waits) with
        the caller alone and with the pool (None: not timed yet)."""
        v = self._vec
        if v is None or self.threads == 1:
            return {"pool": False, "trying": False, "step_us_alone": None, "step_us_pool": None}
        alone, pool = (float(x) / 1e3 if x > 0 else None for x in v.est)
        return {"pool": bool(v.use_pool), "trying": bool(v.exploring), "step_us_alone": alone,
                "step_us_pool": pool}

    def close(self, **kwargs: Any) -> None:
        for env in self.envs:
            env.close()


def make_vector(num_envs: int = 1, **kwargs: Any) -> ArmOnVesselVectorEnv:
    """The ``vector_entry_point`` of ``rtc/ArmOnVessel-v0`` (:class:`ArmOnVesselVectorEnv`)."""
    return ArmOnVesselVectorEnv(num_envs, **kwargs)
