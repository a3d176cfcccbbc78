"""Many episodes stepped together: :class:`VecNavEnv`, a :class:`gymnasium.vector.VectorEnv`.

Each sub-environment is the same simulation as :class:`~trinav.gym.NavEnv` (one
:class:`~trinav.gym.episode.Driver` each, stepped by the same core code), so
sub-environment ``i`` reset with seed ``seed + i`` matches a :class:`~trinav.gym.NavEnv`
reset with that seed step for step, bit for bit. A step advances every sub-environment's
PID loops and plant and takes all ``num_envs`` lidar scans in one Rust call
(:class:`~trinav.gym.batch.Batch`, the GIL released).

Finished sub-environments reset on the *next* step (Gymnasium's ``NEXT_STEP`` autoreset
mode): that step returns the new episode's first observation with reward 0 and neither
flag set, and ignores its action.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import ArrayLike, NDArray

from .._validate import integer, short
from ..errors import InvalidInputError
from ..lab import scenarios as generators
from .batch import MAX_ENVS, Batch
from .episode import Driver, EnvConfig, ScenarioSource, spaces_for

__all__ = ["VecNavEnv", "MAX_ENVS"]


class VecNavEnv(VectorEnv[NDArray[Any], NDArray[Any], NDArray[Any]]):
    """``num_envs`` TriNav environments stepped together (see the module docs).

    ``VecNavEnv(num_envs, scenario, config)`` with the arguments of
    :class:`~trinav.gym.NavEnv`; every sub-environment draws its own scenarios from the
    same source. Also ``gymnasium.make_vec("trinav/Nav-v0", num_envs,
    vectorization_mode="vector_entry_point", scenario=...)``. Observations ``(num_envs,
    beams + 4)``, actions ``(num_envs, 2)``; ``infos`` holds one array per key of
    :meth:`NavEnv.step`'s info.
    """

    metadata: dict[str, Any] = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 1,
        scenario: ScenarioSource | None = None,
        config: EnvConfig | None = None,
        *,
        render_mode: str | None = None,
    ):
        n = integer("num_envs", num_envs)
        if not 1 <= n <= MAX_ENVS:
            raise InvalidInputError(f"num_envs must be in 1..{MAX_ENVS}, got {n}")
        self.config = config if config is not None else EnvConfig()
        if not isinstance(self.config, EnvConfig):
            raise InvalidInputError(f"config must be a trinav.gym.EnvConfig, got {short(config)}")
        if render_mode is not None:
            raise InvalidInputError(f"VecNavEnv renders nothing, got render_mode={render_mode!r}")
        self.render_mode = None
        source = generators.seed() if scenario is None else scenario
        self.drivers = [Driver(self.config, source) for _ in range(n)]
        self.num_envs = n
        self.single_observation_space, self.single_action_space = spaces_for(
            self.config, self.drivers[0].robot
        )
        self.observation_space = batch_space(self.single_observation_space, n)
        self.action_space = batch_space(self.single_action_space, n)
        self._done = np.zeros(n, dtype=bool)
        self._batch = Batch(self.drivers)

    @property
    def states(self) -> NDArray[np.float64]:
        """``(num_envs, 5)`` true states ``(x, y, theta, v, omega)`` (a copy)."""
        return self._batch.states.copy()

    def _infos(self) -> dict[str, Any]:
        rows = [d.info() for d in self.drivers]
        return {k: np.array([r[k] for r in rows]) for k in rows[0]}

    def reset(
        self,
        *,
        seed: int | list[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        """Reset every sub-environment: `seed` an int (sub-environment ``i`` gets ``seed +
        i``), a list of one seed (or None) per sub-environment, or None (continue each
        generator's stream). ``options={"scenario": s}`` drives `s` in all of them."""
        n = self.num_envs
        if seed is None:
            seeds: list[int | None] = [None] * n
        elif isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            seeds = [int(seed) + i for i in range(n)]
        elif isinstance(seed, (list, tuple)) and len(seed) == n:
            seeds = list(seed)
        else:
            raise InvalidInputError(
                f"seed must be None, an int or a list of {n} seeds, got {short(seed)}"
            )
        forced = (options or {}).get("scenario")
        for i, (d, s) in enumerate(zip(self.drivers, seeds)):
            if s is not None:
                d.rng, _ = seeding.np_random(s)
            self._batch.reset(i, forced)
        self._done[:] = False
        self._batch.step(None)
        return self._batch.observations(), self._infos()

    def step(self, actions: ArrayLike) -> tuple[Any, Any, Any, Any, dict[str, Any]]:
        """Advance every sub-environment one step with its row of `actions` ``(num_envs,
        2)``; ``(observations, rewards, terminated, truncated, infos)``."""
        n = self.num_envs
        try:
            a = np.asarray(actions, dtype=np.float64)
        except (TypeError, ValueError):
            raise InvalidInputError(f"actions must be numbers, got {short(actions)}") from None
        if a.shape != (n, 2):
            raise InvalidInputError(f"actions must have shape ({n}, 2), got {a.shape}")
        bad = np.flatnonzero(~self._done & ~np.isfinite(a).all(axis=1))
        if bad.size:  # before the autoresets, so that a refused step changes nothing
            k = int(bad[0])
            raise InvalidInputError(
                f"action {k} must be 2 finite numbers (v, omega), got {a[k].tolist()}"
            )
        for i in np.flatnonzero(self._done):
            self._batch.reset(int(i))
        rewards, terminated, truncated = self._batch.step(a, ~self._done)
        self._done = terminated | truncated
        return self._batch.observations(), rewards, terminated, truncated, self._infos()
