"""The Gymnasium environment, the vector environment, built-in policies, evaluate and the
delay wrappers."""

import sys
import threading
import time
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import tdadp
from tdadp.envs import WMREnv, WMRVectorEnv
from tdadp.wrappers import ActionDelay, ObservationDelay


def paper(steps):
    return tdadp.Scenario("paper", overrides={"steps": steps})


def checked_warnings(**kwargs):
    env = gym.make("tdadp/WMR-v0", scenario=paper(500), **kwargs)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    return [str(w.message) for w in caught]


def test_check_env_passes():
    # Actions in N·m at the actuator limit (the default) draw Gymnasium's one recommendation;
    # the normalized option draws none.
    default = checked_warnings()
    print("check_env warnings (default):", default)
    assert len(default) == 1 and "symmetric and normalized" in default[0]
    assert checked_warnings(normalized_actions=True) == []


def test_the_observation_layout_is_documented_and_hides_the_true_delays():
    env = WMREnv(paper(100))
    names = env.observation_names
    assert names[:13] == [
        "t_s", "y_v", "y_omega", "lug_phase_1_rad", "lug_phase_2_rad",
        "ref_v", "ref_omega", "ref_next_v", "ref_next_omega",
        "ref_preview_v", "ref_preview_omega", "ref_preview_next_v", "ref_preview_next_omega",
    ]
    assert names[13:15] == ["tau1_lag1", "tau2_lag1"]
    assert len(names) == 1 + 2 + 2 + 8 + 28 == env.observation_space.shape[0]
    assert names[-1] == "tau2_lag14"
    assert not any("delay" in n for n in names)
    assert env.delay_estimates == (18, 12)
    assert env.action_space.low.tolist() == [-10.0, -10.0]


def random_episode(env, seed, steps, action_seed=0):
    rng = np.random.default_rng(action_seed)
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for _ in range(steps):
        obs, r, term, trunc, info = env.step(rng.uniform(-10, 10, size=2))
        out += [obs, np.array([r, term, trunc]), info["tracking_error"]]
        if term or trunc:
            break
    return np.concatenate(out)


def test_reset_with_a_seed_reproduces_an_episode_bit_for_bit():
    env = WMREnv("paper-noise", overrides={"steps": 300})
    a = random_episode(env, 7, 300)
    b = random_episode(env, 7, 300)
    assert a.tobytes() == b.tobytes()
    assert random_episode(env, 8, 300).tobytes() != a.tobytes()
    again = random_episode(WMREnv("paper-noise", overrides={"steps": 300}), 7, 300)
    assert again.tobytes() == a.tobytes()


def test_reward_is_minus_the_stage_cost_and_the_episode_truncates_at_the_steps():
    env = gym.make("tdadp/WMR-v0", scenario=paper(50))
    obs, info = env.reset(seed=1)
    e = info["tracking_error"]
    w = env.unwrapped.reward_weights
    u = np.array([2.0, -1.0])
    obs, r, term, trunc, info = env.step(u)
    # k = 0: e(k − T̂1) = e(0), τ(k − T̂2) = the input history (0).
    want = np.sum(w["p1"] * e * e + 2 * w["p2"] * e * e + w["p3"] * e * e) + np.sum(w["s1"] * u * u)
    assert r == pytest.approx(-want, rel=1e-14)
    assert obs[-28:-26].tolist() == u.tolist(), "the last command is first in flight"
    flags = [env.step(u)[3] for _ in range(49)]
    assert flags == [False] * 48 + [True]


def test_a_diverging_action_terminates():
    env = WMREnv(paper(50))
    env.reset(seed=1)
    obs, r, term, trunc, _ = env.step(np.array([np.nan, 0.0]))
    assert term and not trunc and np.isfinite(r) and r < 0
    assert env.observation_space.contains(obs)


def test_a_builtin_policy_on_the_env_gives_the_bits_of_run():
    s = tdadp.Scenario("paper-pid", overrides={"steps": 2000})
    run = tdadp.run(s, seed=4)
    env = WMREnv(s, record=True)
    policy = tdadp.policies.builtin(env, seed=4)
    obs, _ = env.reset(seed=4)
    while True:
        obs, _r, term, trunc, _ = env.step(policy(obs))
        if term or trunc:
            break
    mine = env.finish()
    shared = [c for c in mine.columns if c in run.columns]
    assert len(shared) >= 15
    for c in shared:
        assert mine.column(c).tobytes() == run.column(c).tobytes(), c
    assert mine.metrics == run.metrics
    assert policy.name == "pid"


def test_the_vector_env_is_n_single_envs_bit_for_bit_with_autoreset_and_draws():
    n, steps = 6, 25
    draws = {"plant.soil.k_rc": (0.05, 0.2), "plant.delay.input_max": (12, 14)}
    s = tdadp.Scenario("paper-noise", overrides={"steps": steps})
    vec = gym.make_vec("tdadp/WMR-v0", num_envs=n, scenario=s, draws=draws)
    assert isinstance(vec.unwrapped, WMRVectorEnv)
    singles = [WMREnv(s, draws=draws) for _ in range(n)]
    rng = np.random.default_rng(3)
    obs, info = vec.reset(seed=40)
    want = [e.reset(seed=40 + i)[0] for i, e in enumerate(singles)]
    assert obs.tobytes() == np.stack(want).tobytes()
    done = [False] * n
    for k in range(60):
        actions = rng.uniform(-10, 10, size=(n, 2))
        if k == 5:
            actions[2, 0] = np.inf
        obs, rew, term, trunc, info = vec.step(actions)
        for i, e in enumerate(singles):
            if done[i]:
                o, _ = e.reset()
                r, t, u = 0.0, False, False
            else:
                o, r, t, u, _ = e.step(actions[i])
            done[i] = t or u
            assert obs[i].tobytes() == o.tobytes(), (k, i)
            assert (rew[i], term[i], trunc[i]) == (r, t, u), (k, i)
    assert vec.unwrapped.core.episode_seeds != [40 + i for i in range(n)], "autoresets drew new seeds"


def test_the_vector_step_runs_with_the_interpreter_detached():
    vec = WMRVectorEnv(num_envs=1024, scenario=paper(20000))
    vec.reset(seed=0)
    actions = np.zeros((1024, 2))
    count = [0]
    stop = threading.Event()

    def counter():
        while not stop.is_set():
            count[0] += 1
            time.sleep(0)  # hands the interpreter back at once

    # With a long switch interval, a thread waiting for the interpreter gets it only when the
    # holder lets it go: a step that keeps it attached leaves the counter frozen for the whole
    # loop (well under the interval); a detached step lets it count during every step.
    old = sys.getswitchinterval()
    sys.setswitchinterval(2.0)
    t = threading.Thread(target=counter)
    t.start()
    time.sleep(0.01)
    try:
        start = time.perf_counter()
        before = count[0]
        for _ in range(50):
            vec.step(actions)
        during = count[0] - before
        elapsed = time.perf_counter() - start
    finally:
        stop.set()
        t.join()
        sys.setswitchinterval(old)
    assert elapsed < 2.0, "the loop must stay within the switch interval"
    assert during >= 50, (during, elapsed)


def test_evaluate_puts_a_python_policy_into_the_table_of_compare():
    s = tdadp.Scenario("paper", overrides={"steps": 1500})

    class Tracker:
        """The scenario's own ADP tracker, wrapped as a user would wrap an RL agent."""

        def __init__(self):
            self.env = WMREnv(s)
            self.inner = tdadp.policies.builtin(self.env)

        def reset(self, seed):
            self.inner.reset(seed)

        def __call__(self, obs):
            return self.inner(obs)

    c = tdadp.evaluate(Tracker(), s, seeds=2, name="mine", against=["adp"])
    assert c.variants == ["adp", "mine"]
    runs = c.runs()
    assert runs["mine"] == runs["adp"]
    assert c.corner_runs()["mine"] == c.corner_runs()["adp"]
    # The four constant corners and the square profile between them.
    assert len(c.corner_runs()["mine"]) == 5
    assert "mine" in c.markdown()


def test_a_hand_written_policy_is_evaluated_on_the_same_seeds():
    s = tdadp.Scenario("paper", overrides={"steps": 1000})

    def proportional(obs):
        return np.clip(20.0 * (obs[5:7] - obs[1:3]), -10, 10)

    c = tdadp.evaluate(proportional, s, seeds=2, corners=False)
    assert c.variants == ["policy"] and c.seeds == [1, 2]
    assert len(c.runs()["policy"]) == 2
    with pytest.raises(tdadp.ScenarioError):
        tdadp.evaluate(proportional, s, seeds=[1001])


def test_action_delay_shifts_the_actions_by_d_steps():
    d = 3
    rng = np.random.default_rng(1)
    actions = rng.uniform(-10, 10, size=(20, 2))
    delayed = ActionDelay(WMREnv(paper(100)), d)
    plain = WMREnv(paper(100))
    o1, _ = delayed.reset(seed=2)
    o2, _ = plain.reset(seed=2)
    shifted = np.vstack([np.zeros((d, 2)), actions])
    for k in range(20):
        o1 = delayed.step(actions[k])[0]
        o2 = plain.step(shifted[k])[0]
        assert o1.tobytes() == o2.tobytes(), k


def test_observation_delay_shows_the_observation_of_d_steps_before():
    d = 4
    delayed = ObservationDelay(WMREnv(paper(100)), d)
    plain = WMREnv(paper(100))
    first, _ = delayed.reset(seed=2)
    seen = [plain.reset(seed=2)[0]]
    for k in range(15):
        a = np.array([1.0, -1.0]) * k
        o = delayed.step(a)[0]
        seen.append(plain.step(a)[0])
        want = seen[max(0, k + 1 - d)]
        assert o.tobytes() == want.tobytes(), k


def test_a_render_mode_is_refused_as_stable_baselines3_expects():
    # SB3's make_vec_env calls gym.make(id, render_mode="rgb_array") and retries without it
    # on a TypeError; the environments draw no frames, so they raise exactly that.
    for make in (
        lambda: WMREnv("paper-pid", render_mode="rgb_array"),
        lambda: WMRVectorEnv("paper-pid", 2, render_mode="rgb_array"),
        lambda: gym.make("tdadp/WMR-v0", render_mode="rgb_array"),
    ):
        with pytest.raises(TypeError, match="render_mode"):
            make()
    try:
        env = gym.make("tdadp/WMR-v0", render_mode="rgb_array")
    except TypeError:
        env = gym.make("tdadp/WMR-v0")
    obs, _ = env.reset(seed=0)
    assert obs.shape == env.observation_space.shape
    env.close()
