"""Costal policies as Gymnasium agents.

`PolicyAgent("normalized")(env)` returns the action the policy would take in `env`
(`ExploreEnv`, or `ExploreVectorEnv` for a batch), computed by the loop's own pick or plan, so an
episode driven by it reproduces that policy's `run_lockstep` / `costal run` results exactly.
`RandomAgent` samples uniformly among the unmasked actions.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from costal.compat import Compat
from costal.policies import make_policy


class PolicyAgent:
    """A costal policy spec (e.g. ``"constrained:2"``, ``"lookahead:3"``) acting in an environment."""

    def __init__(self, spec: str, compat: Compat | None = None) -> None:
        self.policy = make_policy(spec, compat)

    def __call__(self, env: Any) -> Any:
        """The action (an int, or `(num_envs,)` for a vector environment)."""
        inner = getattr(env, "unwrapped", env)
        if hasattr(inner, "policy_actions"):
            return inner.policy_actions(self.policy)
        return inner.policy_action(self.policy)


class RandomAgent:
    """Uniformly random among the actions `info["action_mask"]` allows."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng

    def __call__(self, info: dict[str, Any]) -> int:
        return int(self.rng.choice(np.flatnonzero(info["action_mask"])))
