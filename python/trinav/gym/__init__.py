"""TriNav as a Gymnasium environment (``pip install "trinav[gym]"``).

Importing this module registers ``trinav/Nav-v0``::

    import gymnasium
    import trinav as tn
    import trinav.gym

    env = gymnasium.make("trinav/Nav-v0", scenario=tn.scenarios.seed())
    obs, info = env.reset(seed=0)
    policy = trinav.gym.ArchitecturePolicy("astar_dwa")  # a classical baseline
    obs, reward, terminated, truncated, info = env.step(policy(env))

``gymnasium.make("trinav.gym:trinav/Nav-v0", ...)`` imports it by itself, and
``gymnasium.make_vec("trinav/Nav-v0", num_envs, vectorization_mode="vector_entry_point",
...)`` makes a :class:`VecNavEnv`. The spaces, the reward and the termination are those of
:mod:`trinav.gym.env`.
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

from .env import Driver, EnvConfig, NavEnv, ScenarioSource, spaces_for
from .policy import ArchitecturePolicy
from .vector import MAX_ENVS, VecNavEnv

__all__ = [
    "ENV_ID",
    "EnvConfig",
    "NavEnv",
    "VecNavEnv",
    "ArchitecturePolicy",
    "ScenarioSource",
    "Driver",
    "spaces_for",
    "MAX_ENVS",
]

#: The id ``gymnasium.make`` knows the environment by.
ENV_ID = "trinav/Nav-v0"

if ENV_ID not in registry:
    register(
        id=ENV_ID,
        entry_point="trinav.gym.env:NavEnv",
        vector_entry_point="trinav.gym.vector:VecNavEnv",
    )
