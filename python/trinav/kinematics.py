"""The one kinematic model: a unicycle with first-order velocity lags.

``v' = v + (v_cmd - v) * dt / tau_v``, ``omega' = omega + (omega_cmd - omega) * dt / tau_omega``,
``x' = x + v' cos(theta) dt``, ``y' = y + v' sin(theta) dt``, ``theta' = wrap(theta + omega' dt)``.
States are ``(x, y, theta, v, omega)`` in m, m, rad, m/s, rad/s; commands ``(v, omega)``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from ._validate import COMMAND, STATE, as_array, finite, float_array, positive
from ._validate import backend as check_backend


def wrap_angle(a: float) -> float:
    """Wrap an angle (rad) to (-pi, pi]; angles already in range are returned unchanged (the
    core's ``wrap_angle``)."""
    return _core.wrap_angle(finite("angle", a))


def check_dt(dt: float, tau_v: float, tau_omega: float) -> None:
    """Raise unless `dt` (s) is finite, > 0 and < 2 * min(tau_v, tau_omega): the explicit
    lag update is unstable beyond (the core's check)."""
    _core.UnicycleModel(positive("tau_v", tau_v), positive("tau_omega", tau_omega)).check_dt(
        finite("dt", dt)
    )


class UnicycleModel:
    """Unicycle with velocity lag time constants `tau_v` and `tau_omega` (s).

    The explicit update is stable only for ``dt < 2 * min(tau_v, tau_omega)``; larger steps
    raise :class:`~trinav.errors.InvalidInputError`.
    """

    __slots__ = ("_tau_v", "_tau_omega", "_inner")

    def __init__(self, tau_v: float = 0.2, tau_omega: float = 0.1):
        self._tau_v = positive("tau_v", tau_v)
        self._tau_omega = positive("tau_omega", tau_omega)
        self._inner = _core.UnicycleModel(self._tau_v, self._tau_omega)

    @property
    def tau_v(self) -> float:
        """Linear velocity time constant (s)."""
        return self._tau_v

    @property
    def tau_omega(self) -> float:
        """Angular velocity time constant (s)."""
        return self._tau_omega

    def __repr__(self) -> str:
        return f"UnicycleModel(tau_v={self._tau_v}, tau_omega={self._tau_omega})"

    def check_dt(self, dt: float) -> float:
        """`dt` (s) as a float if it is a stable step, else raise."""
        d = finite("dt", dt)
        check_dt(d, self._tau_v, self._tau_omega)
        return d

    def step(self, state: ArrayLike, command: ArrayLike, dt: float, *, backend: str = "rust"):
        """Next state ``(5,)`` after `dt` (s) under `command` ``(2,)``."""
        u = float_array("command", command, (2,), COMMAND).reshape(1, 2)
        return self.rollout(state, u, dt, backend=backend)[1]

    def rollout(
        self, state: ArrayLike, commands: ArrayLike, dt: float, *, backend: str = "rust"
    ) -> NDArray[np.float64]:
        """States ``(n + 1, 5)`` from `state` ``(5,)`` under `commands` ``(n, 2)``."""
        be = check_backend(backend)
        s = float_array("state", state, (5,), STATE)
        u = float_array("commands", commands, (None, 2), COMMAND)
        d = self.check_dt(dt)
        if be == "rust":
            return self._inner.rollout(s, u, d)
        from .reference import kinematics as reference  # the twin, only when asked for

        traj = reference.rollout(s.tolist(), u.tolist(), d, self._tau_v, self._tau_omega)
        return np.asarray(traj, dtype=np.float64).reshape(-1, 5)

    def rollout_batch(
        self, states: ArrayLike, commands: ArrayLike, dt: float, *, backend: str = "rust"
    ) -> NDArray[np.float64]:
        """Rollouts ``(m, n + 1, 5)`` of `commands` ``(m, n, 2)``.

        `states` is one start state ``(5,)`` shared by all sequences, or ``(m, 5)``.
        """
        be = check_backend(backend)
        u = float_array("commands", commands, (None, None, 2), COMMAND)
        m, n = u.shape[0], u.shape[1]
        raw = as_array("states", states)
        s = (
            float_array("states", raw, (5,), STATE).reshape(1, 5)
            if raw.ndim == 1
            else float_array("states", raw, (m, 5), STATE)
        )
        d = self.check_dt(dt)
        if m == 0 or n == 0:
            return np.broadcast_to(s, (m, 5)).reshape(m, 1, 5).repeat(n + 1, axis=1)
        if be == "rust":
            return self._inner.rollout_batch(s, u, d)
        from .reference import kinematics as reference

        out = reference.rollout_batch(s.tolist(), u.tolist(), d, self._tau_v, self._tau_omega)
        return np.asarray(out, dtype=np.float64).reshape(m, n + 1, 5)
