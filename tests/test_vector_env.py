"""The native vector env: one batch step, N single envs' results bit for bit, Gymnasium semantics."""

import gymnasium
import numpy as np
import pytest

import rtc  # noqa: F401  registers the env
from rtc.envs import ArmOnVesselEnv
from rtc.envs.vector import ArmOnVesselVectorEnv
from rtc.errors import ScenarioError

SEA = {"type": "irregular", "spectrum": "jonswap", "sea_state": 5, "heading_deg": 45}
REFS = {"theta": {"type": "sine", "amplitude": 0.2, "w": 1.0}}


def _actions(n, steps, seed=0):
    return np.random.default_rng(seed).uniform(-150, 150, size=(steps, n, 2))  # some saturate


def _single_runs(n, actions, *, max_steps, seed, tamper=None, **kw):
    """N single envs with gymnasium's NEXT_STEP autoreset done by hand (the reference).

    ``tamper(step, envs)`` runs before each step (to corrupt a state as MuJoCo would)."""
    envs = [ArmOnVesselEnv(**kw) for _ in range(n)]
    out = {"obs": [], "rew": [], "term": [], "trunc": [], "t": [], "why": []}
    obs = np.array([e.reset(seed=seed + i)[0] for i, e in enumerate(envs)])
    steps, pending = np.zeros(n, int), np.zeros(n, bool)
    out["obs0"] = obs
    for k, a in enumerate(actions):
        if tamper is not None:
            tamper(k, envs)
        o, r = np.empty_like(obs), np.zeros(n)
        te, tr, t, why = np.zeros(n, bool), np.zeros(n, bool), np.zeros(n), [None] * n
        for i, e in enumerate(envs):
            if pending[i]:
                o[i], info = e.reset()
                steps[i] = 0
            else:
                o[i], r[i], te[i], _, info = e.step(a[i])
                steps[i] += 1
                tr[i] = max_steps is not None and steps[i] >= max_steps and not te[i]
            t[i], why[i] = info["t"], info.get("divergence")
        pending = te | tr
        for key, v in zip(("obs", "rew", "term", "trunc", "t", "why"), (o, r, te, tr, t, why)):
            out[key].append(v)
    return {k: np.array(v) for k, v in out.items()}


def _vector_runs(vec, actions, *, seed, tamper=None):
    """The same record of the vector env; checks that each step's arrays are new ones."""
    obs0, _ = vec.reset(seed=seed)
    got = {"obs": [], "rew": [], "term": [], "trunc": [], "t": [], "why": []}
    for k, a in enumerate(actions):
        if tamper is not None:
            tamper(k, vec.envs)
        o, r, te, tr, info = vec.step(a)
        assert info["_t"].all()
        why = info.get("divergence", np.full(vec.num_envs, None, dtype=object))
        if "divergence" in info:
            np.testing.assert_array_equal(info["_divergence"], [w is not None for w in why])
        for key, v in zip(("obs", "rew", "term", "trunc", "t", "why"), (o, r, te, tr, info["t"], why)):
            if got[key] and isinstance(v, np.ndarray) and v.dtype != object:
                assert not np.shares_memory(v, got[key][-1]), key  # the caller may keep them
            got[key].append(v)
    return obs0, {k: np.array(v) for k, v in got.items()}


def _assert_same(ref, obs0, got):
    np.testing.assert_array_equal(obs0, ref["obs0"])
    for k in got:
        np.testing.assert_array_equal(got[k], ref[k], err_msg=k)


@pytest.mark.parametrize("threads, adaptive", [(1, True), (2, True), (2, False)])
def test_vector_env_equals_n_single_envs_bit_for_bit(threads, adaptive):
    """2.3 s of sea state 5 crosses a table chunk; episodes of 700 steps truncate and autoreset.
    Every output is compared: obs, rewards, both flags, info["t"] (threads=2, False: always the
    pool; True: the adaptive choice, which switches between the caller alone and the pool)."""
    n, steps, max_steps = 3, 2300, 700
    acts = _actions(n, steps)
    ref = _single_runs(n, acts, max_steps=max_steps, seed=10, sea=SEA, references=REFS)
    vec = ArmOnVesselVectorEnv(n, max_episode_steps=max_steps, threads=threads, adaptive_threads=adaptive,
                               sea=SEA, references=REFS)
    _assert_same(ref, *_vector_runs(vec, acts, seed=10))
    assert ref["trunc"].sum() == 3 * n  # at steps 700, 1401 and 2102 of each env


def test_vector_env_on_many_arms_and_threads_equals_single_envs():
    n, steps = 9, 300
    acts = _actions(n, steps, seed=3)
    ref = _single_runs(n, acts, max_steps=100, seed=0, references=REFS)
    vec = ArmOnVesselVectorEnv(n, max_episode_steps=100, threads=3, adaptive_threads=False, references=REFS)
    _assert_same(ref, *_vector_runs(vec, acts, seed=0))


def test_divergences_equal_single_envs_with_penalty_and_autoreset():
    """Sub-envs diverge at different steps (rates past rate_limit), pay the penalty, autoreset
    on the next step and go on; every output and message equals the single envs'."""
    n, steps = 4, 400
    acts = np.zeros((steps, n, 2))
    acts[:, :, 0] = [30.0, -60.0, 0.0, 90.0]  # each diverges (env 2: its unbalance), at its own steps
    kw = dict(rate_limit=2.0, divergence_penalty=7.5, sea=SEA)
    ref = _single_runs(n, acts, max_steps=None, seed=4, **kw)
    vec = ArmOnVesselVectorEnv(n, threads=2, adaptive_threads=False, **kw)
    obs0, got = _vector_runs(vec, acts, seed=4)
    _assert_same(ref, obs0, got)
    assert got["term"].sum(axis=0).min() >= 2 and len({tuple(np.flatnonzero(c)) for c in got["term"].T}) == n
    assert (got["rew"][got["term"]] < -7.5).all()


def test_a_clock_jump_terminates_as_in_the_single_env():
    """MuJoCo resets a bad state and its clock; the C step reads mjData.time (at the offset found
    in MuJoCo's struct) and hands the env to Python's full check, as the single env does."""
    def tamper(k, envs):
        if k == 50:
            envs[1].data.time = 0.0  # what MuJoCo's reset leaves

    n, steps = 3, 120
    acts = _actions(n, steps, seed=5)
    ref = _single_runs(n, acts, max_steps=None, seed=1, tamper=tamper)
    vec = ArmOnVesselVectorEnv(n, threads=2, adaptive_threads=False)
    obs0, got = _vector_runs(vec, acts, seed=1, tamper=tamper)
    _assert_same(ref, obs0, got)
    assert got["term"][50].tolist() == [False, True, False] and "MuJoCo reset the state" in got["why"][50, 1]


def test_the_compiled_step_reads_mujocos_clock():
    """kernel.time_address is mjData.time; the env's compiled step checks it every period (RTC_CLOCK),
    so a clock that MuJoCo (here: we) moved ends the episode as a reset, in one env and in the batch."""
    import ctypes

    import mujoco

    from rtc.envs.arm_on_vessel import ArmOnVesselEnv
    from rtc.envs.vector import ArmOnVesselVectorEnv
    from rtc.plant import kernel
    from rtc.plant.model import ArmModel

    arm = ArmModel()
    d = arm.make_data()
    for _ in range(7):
        mujoco.mj_step(arm.model, d)
    assert ctypes.c_double.from_address(kernel.time_address(d)).value == d.time == 7 * arm.timestep
    env = ArmOnVesselEnv()
    env.reset(seed=0)
    for k in range(3):
        *_, term, _, info = env.step(np.zeros(2))
        assert not term and info["t"] == pytest.approx((k + 1) * env.dt)
    env.data.time += 0.4 * env.dt  # within half a period: still the period's clock
    *_, term, _, info = env.step(np.zeros(2))
    assert not term
    env.data.time += 0.6 * env.dt
    *_, term, _, info = env.step(np.zeros(2))
    assert term and "MuJoCo reset the state" in info["divergence"]
    venv = ArmOnVesselVectorEnv(num_envs=2)
    venv.reset(seed=0)
    venv.step(np.zeros((2, 2)))
    venv.envs[1].data.time += env.dt
    _, _, term, _, info = venv.step(np.zeros((2, 2)))
    assert term.tolist() == [False, True] and "MuJoCo reset the state" in info["divergence"][1]


def test_refused_torques_and_huge_ones_equal_single_envs():
    """torque_limit beyond MuJoCo's control limit: a refused torque (nothing applied, the clock
    stays) and a torque that blows the state up (MuJoCo resets it) are reported as by one env."""
    n, steps = 3, 6
    acts = np.zeros((steps, n, 2))
    acts[:, 0] = [2e10, 0.0]   # refused: beyond 1e10 N m
    acts[:, 1] = [1e9, -1e9]   # accepted, then MuJoCo finds a huge rate and resets
    kw = dict(torque_limit=1e11, rate_limit=1e300)
    ref = _single_runs(n, acts, max_steps=None, seed=2, **kw)
    vec = ArmOnVesselVectorEnv(n, threads=2, adaptive_threads=False, **kw)
    obs0, got = _vector_runs(vec, acts, seed=2)
    _assert_same(ref, obs0, got)
    assert "controller torque" in got["why"][0, 0] and got["t"][0, 0] == 0.0
    assert got["term"][:, 1].any() and not got["term"][:, 2].any()


class _PD:
    """A stateless PD baseline [N m] (no design to wait for)."""

    def reset(self):
        pass

    def update(self, t, q, qd, r, rd, rdd):
        return 80.0 * (r - q) + 10.0 * (rd - qd)


@pytest.mark.parametrize("mode", ["normalized", "residual"])
def test_action_modes_equal_single_envs(mode):
    """normalized is mapped in C; residual (a Python baseline per step) steps each sub-env."""
    n, steps = 2, 150
    acts = np.random.default_rng(1).uniform(-1.2, 1.2, size=(steps, n, 2))
    if mode == "residual":
        acts *= 20.0
    kw = dict(action_mode=mode, references=REFS, sea=SEA)
    if mode == "residual":
        kw["baseline"] = _PD()
    ref = _single_runs(n, acts, max_steps=60, seed=8, **kw)
    vec = ArmOnVesselVectorEnv(n, max_episode_steps=60, threads=2, **kw)
    _assert_same(ref, *_vector_runs(vec, acts, seed=8))
    assert vec._fast == (mode == "normalized")


def test_motors_and_friction_in_the_c_step_equal_single_envs():
    n, steps = 2, 200
    acts = _actions(n, steps, seed=4) * 0.2
    kw = dict(motors=True, friction=True, references=REFS)
    ref = _single_runs(n, acts, max_steps=90, seed=6, **kw)
    vec = ArmOnVesselVectorEnv(n, max_episode_steps=90, threads=2, adaptive_threads=False, **kw)
    _assert_same(ref, *_vector_runs(vec, acts, seed=6))
    assert vec._fast


def test_sensors_and_full_info_equal_single_envs():
    """Options the C step does not cover step each sub-env; the infos are batched by Gymnasium's rule."""
    n, steps = 2, 40
    acts = _actions(n, steps, seed=2)
    kw = dict(realistic=True, info="full", sea=SEA)
    ref = _single_runs(n, acts, max_steps=15, seed=3, **kw)
    vec = ArmOnVesselVectorEnv(n, max_episode_steps=15, **kw)
    _assert_same(ref, *_vector_runs(vec, acts, seed=3))
    singles = [ArmOnVesselEnv(**kw) for _ in range(n)]
    infos = [e.reset(seed=3 + i)[1] for i, e in enumerate(singles)]
    _, info = vec.reset(seed=3)
    for key in infos[0]:
        np.testing.assert_array_equal(info[key], np.array([i[key] for i in infos]), err_msg=key)


def test_the_pool_steps_arms_on_both_threads_and_counts_them():
    from rtc.envs.vector import pool_stats

    vec = ArmOnVesselVectorEnv(4, threads=2, adaptive_threads=False)
    vec.reset(seed=0)
    before = pool_stats()
    for _ in range(50):
        vec.step(np.zeros((4, 2)))
    after = pool_stats()
    arms = sum(after[k] - before[k] for k in ("caller_arms", "worker_arms"))
    assert after["jobs"] - before["jobs"] == 50 and arms == 200  # each arm once per step


def test_two_vector_envs_stepped_from_two_threads_at_once():
    """The pool serves one step at a time; a second vector env stepping meanwhile (another Python
    thread, the GIL released by the C call) steps its arms on its own thread, with the same floats."""
    import threading

    n, steps = 3, 300
    acts = _actions(n, steps, seed=9)
    ref = _single_runs(n, acts, max_steps=120, seed=5, references=REFS)
    runs = [None, None]

    def run(j):
        vec = ArmOnVesselVectorEnv(n, max_episode_steps=120, threads=2, adaptive_threads=False, references=REFS)
        runs[j] = _vector_runs(vec, acts, seed=5)

    threads = [threading.Thread(target=run, args=(j,)) for j in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for obs0, got in runs:
        _assert_same(ref, obs0, got)


def test_adaptive_threads_time_both_choices():
    vec = ArmOnVesselVectorEnv(2, threads=2)
    vec.reset(seed=0)
    a = np.zeros((2, 2))
    for _ in range(600):  # a period of 256 steps with each (and 4 untimed after the switch)
        vec.step(a)
    choice = vec.thread_choice
    assert choice["step_us_alone"] > 0 and choice["step_us_pool"] > 0
    assert ArmOnVesselVectorEnv(2, threads=1).thread_choice["pool"] is False


def test_a_diverging_sub_env_terminates_alone_and_autoresets():
    vec = ArmOnVesselVectorEnv(2, rate_limit=0.5)
    vec.reset(seed=0)
    a = np.array([[100.0, 0.0], [0.0, 0.0]])  # env 0 spins up past 0.5 rad/s
    for k in range(200):
        obs, r, te, tr, info = vec.step(a)
        if te.any():
            break
    assert te.tolist() == [True, False] and "rate_limit=0.5" in info["divergence"][0]
    assert info["_divergence"].tolist() == [True, False]
    obs2, r2, te2, tr2, _ = vec.step(a)  # next step: env 0 is reset, env 1 steps on
    np.testing.assert_array_equal(obs2[0, :4], np.zeros(4))
    assert r2[0] == 0.0 and not te2.any() and not tr2.any()


def test_make_vec_gives_the_native_vector_env_with_its_spec():
    v = gymnasium.make_vec("rtc/ArmOnVessel-v0", num_envs=2, vectorization_mode="vector_entry_point",
                           max_episode_steps=5)
    assert isinstance(v, ArmOnVesselVectorEnv) and v.num_envs == 2
    assert v.observation_space.shape == (2, 16) and v.action_space.shape == (2, 2)
    obs, _ = v.reset(seed=[1, 2])
    for _ in range(5):
        obs, r, te, tr, info = v.step(np.zeros((2, 2)))
    assert tr.all() and obs.shape == (2, 16) and info["t"].tolist() == [0.005, 0.005]


@pytest.mark.parametrize("kwargs, match", [
    ({"num_envs": 0}, "num_envs"), ({"num_envs": 2, "threads": 0}, "threads"),
    ({"num_envs": 2, "render_mode": "rgb_array"}, "does not render"),
    ({"num_envs": 2, "adaptive_threads": 1}, "adaptive_threads"),
])
def test_bad_vector_options(kwargs, match):
    with pytest.raises(ScenarioError, match=match):
        ArmOnVesselVectorEnv(**kwargs)


def test_bad_actions_and_order():
    v = ArmOnVesselVectorEnv(2)
    with pytest.raises(ScenarioError, match="call reset"):
        v.step(np.zeros((2, 2)))
    v.reset(seed=0)
    with pytest.raises(ScenarioError, match=r"\(2, 2\) finite torques"):
        v.step(np.zeros((3, 2)))
    with pytest.raises(ScenarioError, match="finite"):
        v.step(np.full((2, 2), np.nan))
    obs, *_ = v.step(np.zeros((2, 2)))  # a refused action changed nothing
    assert v._k.tolist() == [1, 1] and obs.shape == (2, 16)
    with pytest.raises(ScenarioError, match="finite"):
        v.step([[0.0, 1.0], [np.inf, 0.0]])
    with pytest.raises(ScenarioError, match="finite"):
        v.step([["a", "b"], [0.0, 0.0]])
