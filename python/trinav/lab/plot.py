"""Figures of a navigation run, like the originating report's (headless, Agg backend).

:func:`report` draws six panels: the map with obstacles, start (green dot), goal (red star),
global, simplified, DWA, MPC and actual paths and a few DWA candidate fans; heading over
time; velocities over time; motor signals; DWA vs MPC linear and angular commands.
:func:`animate` writes a GIF of the robot driving.
"""

from __future__ import annotations

import os
from os import PathLike
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

if TYPE_CHECKING:
    from ..sim.navigator import NavResult
    from ..sim.scenario import Scenario


def trajectory(ax, result: NavResult, scenario: Scenario, *, fans: bool = True, label=None):
    """The map panel: obstacles, paths, start and goal."""
    world = scenario.world
    for x, y, r in world.circles:
        ax.add_patch(Circle((x, y), r, color="0.55", zorder=1))
    xmin, xmax, ymin, ymax = world.bounds
    ax.plot([xmin, xmax, xmax, xmin, xmin], [ymin, ymin, ymax, ymax, ymin], color="0.3", lw=1)
    if fans:
        for _, trajs in result.fan:
            if len(trajs):
                segs = [t[:, :2] for t in trajs[:: max(1, len(trajs) // 40)]]
                ax.add_collection(LineCollection(segs, colors="tab:orange", lw=0.4, alpha=0.35))
    if len(result.global_path):
        ax.plot(*result.global_path.T, color="tab:blue", lw=1, ls=":", label="A* path")
    if len(result.simplified_path):
        ax.plot(*result.simplified_path.T, "o--", color="tab:blue", ms=3, lw=1, label="simplified")
    if result.dwa_trajectories:
        ends = np.array([tr[min(len(tr) - 1, 5), :2] for tr in result.dwa_trajectories])
        ax.plot(*ends.T, color="tab:orange", lw=0.8, alpha=0.8, label="DWA (0.5 s ahead)")
    if result.mpc_trajectories:
        ends = np.array([tr[-1, :2] for tr in result.mpc_trajectories])
        ax.plot(*ends.T, color="tab:purple", lw=0.8, alpha=0.8, label="MPC (horizon end)")
    ax.plot(*result.states[:, :2].T, color="k", lw=1.6, label=label or "actual")
    ax.plot(*scenario.start_xy, "o", color="tab:green", ms=9, label="start")
    ax.plot(*scenario.goal, "*", color="tab:red", ms=14, label="goal")
    ax.set_aspect("equal")
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def report(result: NavResult, scenario: Scenario, path: str | PathLike[str] | None = None):
    """The six-panel report figure; saved as PNG to `path` when given. Returns the figure."""
    fig = plt.figure(figsize=(18, 9), constrained_layout=True)
    grid = fig.add_gridspec(3, 4)
    ax = fig.add_subplot(grid[0:3, 0:2])
    trajectory(ax, result, scenario)
    m = result.metrics
    ax.set_title(
        f"{scenario.name}: {result.reason}, t = {m.get('sim_time', 0):.1f} s, "
        f"min clearance {m.get('min_clearance', float('nan')):.2f} m"
    )
    ax.legend(loc="upper left", fontsize=7)
    t = result.times
    s = result.states
    ax = fig.add_subplot(grid[0, 2])
    ax.plot(t, np.unwrap(s[:, 2]), color="k")
    ax.set_ylabel("heading (rad)")
    ax.set_title("heading")
    ax = fig.add_subplot(grid[1, 2])
    ax.plot(t, s[:, 3], label="v (m/s)")
    ax.plot(t, s[:, 4], label="omega (rad/s)")
    ax.set_title("velocities")
    ax.legend(fontsize=7)
    ax = fig.add_subplot(grid[2, 2])
    if len(result.motor_signals):
        tm = t[1 : len(result.motor_signals) + 1]
        ax.plot(tm, result.motor_signals[:, 0], label="forward")
        ax.plot(tm, result.motor_signals[:, 1], label="turn")
    ax.set_ylim(-1.05, 1.05)
    ax.set_title("motor signals")
    ax.set_xlabel("time (s)")
    ax.legend(fontsize=7)
    for row, (k, name, unit) in enumerate(((0, "linear", "m/s"), (1, "angular", "rad/s"))):
        ax = fig.add_subplot(grid[row, 3])
        tp = result.plan_times
        if len(result.dwa_commands):
            ax.step(
                tp[: len(result.dwa_commands)],
                result.dwa_commands[:, k],
                where="post",
                label="DWA",
                color="tab:orange",
            )
        if len(result.mpc_commands):
            ax.step(
                tp[: len(result.mpc_commands)],
                result.mpc_commands[:, k],
                where="post",
                label="MPC",
                color="tab:purple",
            )
        ax.set_title(f"DWA vs MPC {name} command ({unit})")
        ax.legend(fontsize=7)
    ax = fig.add_subplot(grid[2, 3])
    ax.axis("off")
    lines = [
        f"{key}: {m[key]:.3f}" if isinstance(m.get(key), float) else f"{key}: {m.get(key)}"
        for key in (
            "time_to_goal",
            "path_length",
            "path_length_ratio",
            "min_clearance",
            "rms_jerk",
            "rms_angular_jerk",
            "dwa_tv_omega",
            "mpc_tv_omega",
        )
    ]
    ax.text(0.0, 1.0, "\n".join(lines), va="top", family="monospace", fontsize=9)
    if path is not None:
        fig.savefig(path, dpi=110)
    return fig


def animate(
    result: NavResult,
    scenario: Scenario,
    path: str | PathLike[str],
    *,
    fps: int = 10,
    speedup: float = 4.0,
    max_frames: int = 150,
) -> int:
    """Write a GIF of the run: the robot disk moving over the map, its trail and, at each
    planning cycle shown, the DWA rollout it chose. `speedup` is simulated seconds per
    second of animation. Returns the number of frames written."""
    from matplotlib.animation import FuncAnimation, PillowWriter

    fig, ax = plt.subplots(figsize=(7, 5.5), constrained_layout=True)
    trajectory(ax, result, scenario, fans=False)
    times, states = result.times, result.states
    step = max(1, round(speedup / fps / max(float(np.median(np.diff(times))), 1e-9)))
    frames = list(range(0, len(states), step))[:max_frames]
    radius = scenario.robot_radius or 0.3
    body = Circle(tuple(states[0, :2]), radius, color="tab:green", alpha=0.6, zorder=5)
    ax.add_patch(body)
    (heading,) = ax.plot([], [], color="k", lw=2, zorder=6)
    (plan,) = ax.plot([], [], color="tab:orange", lw=2, zorder=4)
    plan_times = result.plan_times

    def draw(i: int):
        x, y, th = states[i, :3]
        body.center = (x, y)
        heading.set_data([x, x + radius * np.cos(th)], [y, y + radius * np.sin(th)])
        if result.dwa_trajectories:
            k = int(np.searchsorted(plan_times, times[i], side="right")) - 1
            k = min(max(k, 0), len(result.dwa_trajectories) - 1)
            plan.set_data(*result.dwa_trajectories[k][:, :2].T)
        ax.set_title(f"{scenario.name}: t = {times[i]:.1f} s")
        return body, heading, plan

    anim = FuncAnimation(fig, draw, frames=frames, blit=False)
    anim.save(os.fspath(path), writer=PillowWriter(fps=fps))
    plt.close(fig)
    return len(frames)
