"""Reference twin of ``trinav-core/src/kinematics.rs``: the unicycle with first-order
velocity lags, integrated with the same operations in the same order."""

from __future__ import annotations

import math

PI = math.pi
TAU = 2.0 * math.pi

State = list[float]


def wrap_angle(a: float) -> float:
    """Wrap an angle (rad) to (-pi, pi], as the core does: angles in range are unchanged."""
    if -PI < a <= PI:
        return a
    # The modulo may round up to TAU itself, which would give -pi: map that to pi.
    r = PI - (PI - a) % TAU
    return r if r > -PI else PI


def step(s: State, u: list[float], dt: float, tau_v: float, tau_omega: float) -> State:
    """One step from state `s` under command `u` for `dt` seconds."""
    return advance(s, u, dt, dt / tau_v, dt / tau_omega)


def advance(s: State, u: list[float], dt: float, kv: float, kw: float) -> State:
    """One step with the lag gains ``kv = dt / tau_v`` and ``kw = dt / tau_omega``."""
    x, y, th, v, w = s
    v = v + (u[0] - v) * kv
    w = w + (u[1] - w) * kw
    return [
        x + v * math.cos(th) * dt,
        y + v * math.sin(th) * dt,
        wrap_angle(th + w * dt),
        v,
        w,
    ]


def rollout(
    s: State, commands: list[list[float]], dt: float, tau_v: float, tau_omega: float
) -> list[State]:
    """States ``[s, s1, ..., sn]`` under the command sequence."""
    kv, kw = dt / tau_v, dt / tau_omega
    out = [list(s)]
    for u in commands:
        out.append(advance(out[-1], u, dt, kv, kw))
    return out


def rollout_batch(
    states: list[State],
    commands: list[list[list[float]]],
    dt: float,
    tau_v: float,
    tau_omega: float,
) -> list[list[State]]:
    """One rollout per command sequence, sequence ``i`` from ``states[i]`` (or ``states[0]``)."""
    return [
        rollout(states[0] if len(states) == 1 else states[i], seq, dt, tau_v, tau_omega)
        for i, seq in enumerate(commands)
    ]
