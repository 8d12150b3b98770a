"""Evaluate two trivial agents in `costal/Explore-v0`: random among the unmasked points, and the
paper's ``normalized`` policy wrapped as an agent, on the same seeded trials.

Usage:
    python examples/gym_random_agent.py [--episodes 3] [--budget 20] [--surface townsend]

Prints each episode's return (drop of the grid's mean posterior variance, minus lambda x leg
energy) and the run's e_c (NRMSE x distance to convergence) for both agents; a few seconds with
the ``fast`` fitting preset.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

from costal.envs import PolicyAgent, RandomAgent


def evaluate(env: gym.Env, act, episodes: int, seed: int) -> list[tuple[float, float]]:
    """`(return, e_c)` per episode; episode `i` is trial `i` of campaign seed `seed`."""
    out = []
    for trial in range(episodes):
        obs, info = env.reset(seed=seed, options={"trial": trial})
        total, done = 0.0, False
        while not done:
            obs, reward, done, truncated, info = env.step(act(env, info))
            total += reward
            done = done or truncated
        out.append((total, info["result"].metrics.e_c))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--budget", type=int, default=20)
    parser.add_argument("--surface", default="townsend")
    parser.add_argument("--energy-weight", type=float, default=1e-5, help="lambda, reward units per joule")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    env = gym.make("costal.envs:costal/Explore-v0", surface=args.surface, fit="fast", budget=args.budget,
                   energy_weight=args.energy_weight)
    random_agent = RandomAgent(np.random.default_rng(args.seed))
    policy_agent = PolicyAgent("normalized")
    agents = {"random": lambda env, info: random_agent(info), "normalized": lambda env, info: policy_agent(env)}
    for name, act in agents.items():
        scores = evaluate(env, act, args.episodes, args.seed)
        returns, e_c = zip(*scores)
        print(f"{name:12s} return {np.mean(returns):+.4f} +- {np.std(returns):.4f}   "
              f"e_c {np.mean(e_c):.3f} +- {np.std(e_c):.3f}   over {args.episodes} episodes")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
