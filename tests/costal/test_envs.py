"""The Gymnasium environment: registration, the env checker, seeded determinism, and agreement
of a costal policy driven as an agent with `run_lockstep`, single and vectorised."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
from gymnasium.utils.env_checker import check_env

from costal.envs import ExploreConfig, ExploreEnv, ExploreVectorEnv, PolicyAgent
from costal.errors import InputError
from costal.loop import LoopConfig, RunSpec, run_lockstep
from costal.movers import make_mover
from costal.surfaces import get_surface
from models import PRESETS

BUDGET = 6


def _episode(env: ExploreEnv, agent: PolicyAgent, seed: int, trial: int) -> tuple[list[float], dict]:
    obs, info = env.reset(seed=seed, options={"trial": trial})
    rewards, done = [], False
    while not done:
        obs, reward, done, truncated, info = env.step(agent(env))
        rewards.append(reward)
        assert not truncated
    return rewards, info


def _assert_same_metrics(got: object, want: object) -> None:
    """Equal field by field, bit for bit (NaN equal to NaN: the kinematic mover measures no energy)."""
    np.testing.assert_equal(dataclasses.asdict(got), dataclasses.asdict(want))  # type: ignore[call-overload]


def _reference(policy: str, trials: list[int], seed: int, surface: str = "townsend") -> list:
    s = get_surface(surface)
    config = LoopConfig(budget=BUDGET, fit=PRESETS["fast"])
    return run_lockstep(s, [RunSpec(policy=policy, trial=t) for t in trials], seed=seed,
                        mover=make_mover("kinematic", s), config=config)


@pytest.mark.multiprocess
def test_make_from_a_bare_interpreter_registers_and_builds() -> None:
    code = ("import gymnasium as gym; env = gym.make('costal.envs:costal/Explore-v0', fit='fast', budget=2); "
            "obs, info = env.reset(seed=1); print(env.action_space, obs['variance'].shape, int(info['action_mask'].sum()))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["Discrete(441)", "(21,", "21)", "430"]  # 441 points, 11 sampled by the walk


def test_env_checker_passes() -> None:
    env = gym.make("costal.envs:costal/Explore-v0", fit="fast", budget=3).unwrapped  # make sets the spec
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env)
    # The only advice is about unbounded Boxes (posterior mean, energy): no failed check.
    assert all("infinity" in str(w.message) for w in caught), [str(w.message) for w in caught]


@pytest.mark.parametrize("spec", ["normalized", "constrained:2", "lookahead:2"])
def test_a_policy_agent_reproduces_run_lockstep_exactly(spec: str) -> None:
    env = ExploreEnv(fit="fast", budget=BUDGET, policy=spec)
    _, info = _episode(env, PolicyAgent(spec), seed=3, trial=1)
    (expected,) = _reference(spec, [1], seed=3)
    got = info["result"]
    pd.testing.assert_frame_equal(got.records.drop(columns="fit_s"), expected.records.drop(columns="fit_s"))
    _assert_same_metrics(got.metrics, expected.metrics)


def test_seeded_resets_are_paired_trials_and_deterministic() -> None:
    env = ExploreEnv(fit="fast", budget=BUDGET)
    agent = PolicyAgent("normalized")
    first, info_a = _episode(env, agent, seed=5, trial=0)
    again, info_b = _episode(env, agent, seed=5, trial=0)
    assert first == again
    pd.testing.assert_frame_equal(info_a["result"].records.drop(columns="fit_s"),
                                  info_b["result"].records.drop(columns="fit_s"))
    # Every policy starts trial t from the same point, noise field and walk.
    obs_other, _ = ExploreEnv(fit="fast", budget=BUDGET, cost_model="terrain").reset(seed=5, options={"trial": 0})
    obs_same, _ = env.reset(seed=5, options={"trial": 0})
    np.testing.assert_array_equal(obs_other["position"], obs_same["position"])
    # A reset without a seed moves on to the next trial.
    env.reset(seed=5)
    _, info = env.reset()
    assert info["trial"] == 1 and info["seed"] == 5


def test_rewards_sum_to_the_drop_of_the_rewarded_quantity() -> None:
    env = ExploreEnv(fit="fast", budget=BUDGET, reward="rmse", energy_weight=0.5)
    rewards, info = _episode(env, PolicyAgent("normalized"), seed=0, trial=0)
    records = info["result"].records
    scored = records[records["rmse_all"].notna()]
    energy = env.batch.energy_J(env.batch.runs[0])
    walk = int((records["phase"] == "init").sum())
    expected = scored["rmse_all"].iloc[0] - scored["rmse_all"].iloc[-1] - 0.5 * energy[walk:].sum()
    assert sum(rewards) == pytest.approx(expected, rel=1e-9)
    assert energy[walk:].min() > 0  # kinematic legs priced by the terrain estimate


def test_vector_env_steps_the_lockstep_batch_like_run_lockstep() -> None:
    envs = ExploreVectorEnv(3, fit="fast", budget=BUDGET, policy="normalized")
    obs, info = envs.reset(seed=2)
    assert obs["variance"].shape == (3, 21, 21) and info["action_mask"].shape == (3, 441)
    agent = PolicyAgent("normalized")
    for step in range(BUDGET):
        obs, rewards, terminated, truncated, info = envs.step(agent(envs))
        assert rewards.shape == (3,) and not truncated.any()
        assert terminated.all() == (step == BUDGET - 1)
    expected = _reference("normalized", [0, 1, 2], seed=2)
    for got, want in zip(info["result"], expected):
        pd.testing.assert_frame_equal(got.records.drop(columns="fit_s"), want.records.drop(columns="fit_s"))
        _assert_same_metrics(got.metrics, want.metrics)
    obs, rewards, terminated, _, info = envs.step(np.zeros(3, dtype=np.int64))  # next-step autoreset
    assert not terminated.any() and list(info["trial"]) == [3, 4, 5] and not rewards.any()


def test_bad_options_say_how_to_fix() -> None:
    with pytest.raises(InputError, match="reward must be one of variance, rmse"):
        ExploreConfig(reward="energy")
    with pytest.raises(InputError, match="energy_weight must be a finite number >= 0"):
        ExploreConfig(energy_weight=-1.0)
    env = ExploreEnv(fit="fast", budget=2)
    env.reset(seed=0)
    with pytest.raises(InputError, match="make the environment with cost_model='terrain'"):
        PolicyAgent("normalized@terrain")(env)
