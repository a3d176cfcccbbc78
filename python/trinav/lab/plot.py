"""Figures of a navigation run (headless, Agg backend).

:func:`report` draws the map (obstacles, start as a green dot, goal as a red star, the
global, simplified, DWA, MPC and actual paths, a few DWA candidate fans, the robot's outline
at the end; with a sensor, the obstacles the map lacks outlined in brown, what the lidar
found of them, the last scan and every replanned path; the movers' tracks over the run,
dotted, with their disks where the run ended), the heading, the velocities, the
motor signals and the commands of the planning layers over time. Panels of layers the run's
architecture does not have say so instead of showing zeros. :func:`animate` writes a GIF of
the robot driving, its path drawn as it goes, its scans and the movers where they are.
With the CBF safety filter its interventions are marked (crosses on the map, ticks under
the velocities).
"""

from __future__ import annotations

import math
import os
from os import PathLike
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.patches import Circle, Polygon, Rectangle  # noqa: E402

if TYPE_CHECKING:
    from ..robot import Robot
    from ..sim.result import NavResult
    from ..sim.scenario import Scenario

#: Colours of the map's elements (the robot is never drawn in the start's green).
START, GOAL, ROBOT, ACTUAL = "tab:green", "tab:red", "tab:blue", "k"
DWA_COLOUR, MPC_COLOUR, PATH_COLOUR = "tab:orange", "tab:purple", "tab:cyan"
#: What the map lacks (drawn hatched, outlined), what the sensor found of it, the scan.
UNKNOWN, SENSED, SCAN = "tab:brown", "tab:red", "tab:olive"
#: The movers (tracks dotted, disks outlined), and what the tracker made of them (estimated
#: centres and constant-velocity predictions over :data:`PREDICT_S` seconds).
MOVER, TRACKED = "tab:gray", "tab:pink"
PREDICT_S = 2.0
#: Where the CBF safety filter changed the command.
CBF_COLOUR = "tab:red"
_NA = "n/a"


def trajectory(
    ax: Any,
    result: NavResult,
    scenario: Scenario,
    *,
    fans: bool = True,
    label: str | None = None,
    actual: bool = True,
) -> None:
    """The map panel: obstacles, paths, start and goal (and the driven path if `actual`)."""
    world = scenario.world
    grid_map = getattr(scenario, "grid_map", None)
    if grid_map is not None:
        # The map's own cells: occupied dark, unknown light, free white.
        shade = np.where(grid_map.occupied, 0.45, 1.0)
        if grid_map.unknown is not None:
            shade = np.where(grid_map.unknown, 0.82, shade)
        xmin, xmax, ymin, ymax = grid_map.extent
        ax.imshow(shade, cmap="gray", vmin=0.0, vmax=1.0, origin="lower", zorder=0,
                  extent=(xmin, xmax, ymin, ymax), interpolation="nearest")  # fmt: skip
    else:
        _shapes(ax, world, color="0.55")
    unknown = getattr(scenario, "unknown", None)
    if unknown is not None and len(unknown):
        _shapes(ax, unknown, fill=False, ec=UNKNOWN, hatch="////", lw=1.0, label="not on the map")
    _movers(ax, scenario, getattr(result, "times", ()))
    _tracks(ax, getattr(result, "tracks", ()))
    if len(result.sensed):
        ax.scatter(*result.sensed[:, :2].T, s=2, color=SENSED, zorder=3, label="sensed")
    if len(result.scans):
        pts = result.scan_points(len(result.scans) - 1)
        hit = np.isfinite(result.scans[-1]) & (result.scans[-1] < _range_max(result))
        ax.scatter(*pts[hit].T, s=1.5, color=SCAN, zorder=3, label="last scan")
    for k, (_, p) in enumerate(result.paths[:-1]):  # the last is the simplified path below
        ax.plot(
            *p.T, color=PATH_COLOUR, lw=0.7, alpha=0.45, label="earlier paths" if k == 0 else None
        )
    xmin, xmax, ymin, ymax = world.bounds
    ax.plot([xmin, xmax, xmax, xmin, xmin], [ymin, ymin, ymax, ymax, ymin], color="0.3", lw=1)
    if fans:
        for _, trajs in result.fan:
            if len(trajs):
                segs = [t[:, :2] for t in trajs[:: max(1, len(trajs) // 40)]]
                ax.add_collection(LineCollection(segs, colors=DWA_COLOUR, lw=0.4, alpha=0.35))
    if len(result.global_path):
        ax.plot(*result.global_path.T, color=PATH_COLOUR, lw=1, ls=":", label="A* path")
    if len(result.simplified_path):
        ax.plot(
            *result.simplified_path.T, "o--", color=PATH_COLOUR, ms=3, lw=1, label="simplified path"
        )
    if result.dwa_trajectories:
        ends = np.array([tr[min(len(tr) - 1, 5), :2] for tr in result.dwa_trajectories])
        ax.plot(*ends.T, color=DWA_COLOUR, lw=0.8, alpha=0.8, label="DWA (0.5 s ahead)")
    if result.mpc_trajectories:
        ends = np.array([tr[-1, :2] for tr in result.mpc_trajectories])
        ax.plot(*ends.T, color=MPC_COLOUR, lw=0.8, alpha=0.8, label="MPC (horizon end)")
    if actual:
        ax.plot(*result.states[:, :2].T, color=ACTUAL, lw=1.6, label=label or "actual path")
        _estimates(ax, result)
    ax.plot(*scenario.start_xy, "o", color=START, ms=9, label="start", zorder=6)
    ax.plot(*scenario.goal, "*", color=GOAL, ms=14, label="goal", zorder=6)
    ax.set_aspect("equal")
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


#: Colour of the estimated path, its covariance ellipses and the estimator's events.
ESTIMATE = "tab:cyan"
#: Radius of the 95 % ellipse of a 2-D Gaussian, in standard deviations: sqrt(chi2(2, 0.95)).
_ELLIPSE_95 = math.sqrt(-2.0 * math.log(0.05))


def _estimates(ax: Any, result: NavResult, every: float = 1.0) -> None:
    """The estimated path beside the true one, the 95 % ellipses of its position every
    `every` seconds (magnified by a stated power of ten when they would be too small to
    see) and the estimator's events (a cross where the truth was then)."""
    est = getattr(result, "estimates", np.zeros((0, 5)))
    if not len(est) or len(est) != len(result.times):
        return
    ax.plot(*est[:, :2].T, color=ESTIMATE, lw=1.0, ls="--", label="estimated path", zorder=5)
    period = float(np.median(np.diff(result.times))) if len(result.times) > 1 else 1.0
    idx = np.arange(0, len(est), max(1, round(every / period)))
    cov = result.covariances[idx, :2, :2]
    vals, vecs = np.linalg.eigh(cov)
    major = 2.0 * _ELLIPSE_95 * np.sqrt(np.maximum(vals[:, 1], 0.0))
    size = float(np.median(major)) if len(major) else 0.0
    span = max(np.ptp(result.states[:, 0]), np.ptp(result.states[:, 1]), 1.0)
    gain = 1.0
    if 0.0 < size < 0.01 * span:
        gain = 10.0 ** math.ceil(math.log10(0.02 * span / size))
    from matplotlib.patches import Ellipse

    for k, i in enumerate(idx):
        w, h = 2.0 * _ELLIPSE_95 * np.sqrt(np.maximum(vals[k, ::-1], 0.0)) * gain
        angle = math.degrees(math.atan2(vecs[k, 1, 1], vecs[k, 0, 1]))
        ax.add_patch(
            Ellipse(
                tuple(est[i, :2]), w, h, angle=angle, fill=False, ec=ESTIMATE, lw=0.8, zorder=5,
                label=(f"95 % ellipses (x{gain:g})" if gain != 1 else "95 % ellipses")
                if k == 0
                else None,
            )
        )  # fmt: skip
    for k, ev in enumerate(getattr(result, "estimator_events", [])):
        j = min(int(np.searchsorted(result.times, ev.time)), len(result.states) - 1)
        ax.plot(*result.states[j, :2], "x", color=ESTIMATE, ms=10, mew=2, zorder=7,
                label=ev.kind if k == 0 else None)  # fmt: skip


def _shapes(ax: Any, world: Any, label: str | None = None, **style: Any) -> None:
    """Every shape of `world` as patches (walls as lines), `label` on the first."""
    patches: list[Any] = [Circle((x, y), r) for x, y, r in world.circles]
    patches += [Polygon(np.asarray(p), closed=True) for p in world.polygons]
    patches += [Rectangle((x0, y0), x1 - x0, y1 - y0) for x0, x1, y0, y1 in world.boxes]
    for i, patch in enumerate(patches):
        patch.set(zorder=1, label=label if i == 0 else None, **style)
        ax.add_patch(patch)
    if len(world.walls):
        colour = style.get("ec", "0.3")
        segments = list(world.walls.reshape(-1, 2, 2))
        lines = LineCollection(segments, colors=colour, lw=2, zorder=1)
        if not patches and label:
            lines.set_label(label)
        ax.add_collection(lines)


def _movers(ax: Any, scenario: Scenario, times: Any) -> None:
    """Each mover's track over `times` (dotted) and its disk at the last time (gid
    ``mover<i>``, for an animation to move)."""
    t = np.asarray(times, dtype=np.float64) if len(times) else np.zeros(1)
    for i, m in enumerate(getattr(scenario, "movers", ())):
        xy = m.positions(t)
        first = i == 0
        ax.plot(*xy.T, ":", color=MOVER, lw=1, zorder=2, label="mover tracks" if first else None)
        disk = Circle(tuple(xy[-1]), m.radius, fill=False, ec=MOVER, lw=1.5, zorder=4,
                      label="movers" if first else None, gid=f"mover{i}")  # fmt: skip
        ax.add_patch(disk)


def _tracks(ax: Any, log: Any) -> None:
    """The tracker's estimate of each confirmed track over the run (its centres, solid) and
    its prediction from the last scan it was in (dashed, :data:`PREDICT_S` seconds)."""
    paths: dict[int, list[Any]] = {}
    last: dict[int, Any] = {}
    for _, tracks in log:
        for tr in tracks:
            paths.setdefault(tr.id, []).append(tr.position)
            last[tr.id] = tr
    for k, (tid, pts) in enumerate(paths.items()):
        xy = np.asarray(pts)
        ax.plot(*xy.T, color=TRACKED, lw=1.2, zorder=3, label="tracked" if k == 0 else None)
        tr = last[tid]
        ahead = tr.position + PREDICT_S * tr.velocity
        ax.plot(*np.array([tr.position, ahead]).T, "--", color=TRACKED, lw=1, zorder=3,
                label=f"predicted {PREDICT_S:g} s" if k == 0 else None)  # fmt: skip


def _predictions(log: Any, t: float) -> list[Any]:
    """Segments from each confirmed track's centre to where it is predicted in
    :data:`PREDICT_S` seconds, at the last scan at or before `t` (s)."""
    times = [s for s, _ in log]
    k = int(np.searchsorted(times, t, side="right")) - 1
    if k < 0:
        return []
    return [[tuple(tr.position), tuple(tr.position + PREDICT_S * tr.velocity)] for tr in log[k][1]]


def _range_max(result: NavResult) -> float:
    """The largest range of the run's scans (what a beam reads when nothing is hit)."""
    finite = result.scans[np.isfinite(result.scans)]
    return float(finite.max()) if finite.size else math.inf


def robot_patch(robot: Robot, pose: Any, **style: Any) -> Polygon:
    """The robot's outline at `pose` ``(x, y, theta)`` as a patch."""
    return Polygon(_outline(robot, pose), closed=True, **style)


def _outline(robot: Robot, pose: Any) -> np.ndarray:
    x, y, th = float(pose[0]), float(pose[1]), float(pose[2])
    c, s = math.cos(th), math.sin(th)
    local = robot.outline()
    return np.column_stack(
        (x + c * local[:, 0] - s * local[:, 1], y + s * local[:, 0] + c * local[:, 1])
    )


def _not_run(ax: Any, what: str) -> None:
    """Mark a panel whose layer did not run."""
    ax.text(0.5, 0.5, what, ha="center", va="center", transform=ax.transAxes, color="0.4")
    ax.set_xticks([])
    ax.set_yticks([])


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return _NA if not math.isfinite(value) else f"{value:.3f}"
    return str(value)


def _cbf_marks(ax: Any, result: NavResult, *, times: bool = False) -> None:
    """The CBF safety filter's interventions: where the robot was (map panel), or ticks
    along the time axis (`times`)."""
    when = np.asarray(getattr(result, "cbf_interventions", ()), dtype=np.float64)
    if not len(when) or not len(result.states):
        return
    label = f"CBF interventions ({len(when)})"
    if times:
        lo = ax.get_ylim()[0]
        ax.plot(when, np.full(len(when), lo), "|", color=CBF_COLOUR, ms=8, label=label)
        return
    k = np.clip(np.searchsorted(result.times, when), 0, len(result.states) - 1)
    pts = result.states[k]
    ax.plot(pts[:, 0], pts[:, 1], "x", color=CBF_COLOUR, ms=4, label=label, zorder=6)


def report(result: NavResult, scenario: Scenario, path: str | PathLike[str] | None = None):
    """The report figure; saved as PNG to `path` when given. Returns the figure."""
    arch = result.architecture
    local = "DWA" if arch.uses_dwa else "MPPI" if arch.uses_mppi else "pure pursuit"
    fig = plt.figure(figsize=(18, 9), constrained_layout=True)
    grid = fig.add_gridspec(3, 4)
    ax = fig.add_subplot(grid[0:3, 0:2])
    trajectory(ax, result, scenario)
    if len(result.states):
        ax.add_patch(
            robot_patch(
                result.robot,
                result.states[-1],
                fill=False,
                ec=ROBOT,
                lw=1.5,
                label="robot (end)",
                zorder=5,
            )
        )
    m = result.metrics
    ax.set_title(
        f"{scenario.name} ({arch.name}): {result.reason}, t = {m.get('sim_time', 0):.1f} s, "
        f"min clearance {_fmt(m.get('min_clearance', math.nan))} m"
    )
    _cbf_marks(ax, result)
    ax.legend(loc="upper left", fontsize=7)
    t, s = result.times, result.states
    ax = fig.add_subplot(grid[0, 2])
    ax.plot(t, np.unwrap(s[:, 2]), color="k")
    ax.set_ylabel("heading (rad)")
    ax.set_xlabel("time (s)")
    ax.set_title("heading")
    ax = fig.add_subplot(grid[1, 2])
    ax.plot(t, s[:, 3], label="v (m/s)")
    ax.plot(t, s[:, 4], label="omega (rad/s)")
    _cbf_marks(ax, result, times=True)
    ax.set_title("velocities")
    ax.set_ylabel("m/s, rad/s")
    ax.set_xlabel("time (s)")
    ax.legend(fontsize=7)
    ax = fig.add_subplot(grid[2, 2])
    if len(result.motor_signals):
        tm = t[1 : len(result.motor_signals) + 1]
        ax.plot(tm, result.motor_signals[:, 0], label="forward")
        ax.plot(tm, result.motor_signals[:, 1], label="turn")
        ax.legend(fontsize=7)
    ax.set_ylim(-1.05, 1.05)
    ax.set_title("motor signals")
    ax.set_ylabel("signal (1 = full)")
    ax.set_xlabel("time (s)")
    for row, (k, name, unit) in enumerate(((0, "linear", "m/s"), (1, "angular", "rad/s"))):
        ax = fig.add_subplot(grid[row, 3])
        tp = result.plan_times
        title = f"{local} vs MPC" if arch.uses_mpc else local
        ax.set_title(f"{title} {name} command ({unit})")
        if len(result.dwa_commands):
            ax.step(
                tp[: len(result.dwa_commands)],
                result.dwa_commands[:, k],
                where="post",
                label=local,
                color=DWA_COLOUR,
            )
        if len(result.mpc_commands):
            ax.step(
                tp[: len(result.mpc_commands)],
                result.mpc_commands[:, k],
                where="post",
                label="MPC",
                color=MPC_COLOUR,
            )
        if not len(result.dwa_commands) and not len(result.mpc_commands):
            _not_run(ax, "no planning cycle ran")
            continue
        if not arch.uses_mpc:
            ax.text(
                0.99,
                0.02,
                "no MPC in this architecture",
                ha="right",
                va="bottom",
                transform=ax.transAxes,
                fontsize=7,
                color="0.4",
            )
        ax.set_ylabel(unit)
        ax.set_xlabel("time (s)")
        ax.legend(fontsize=7)
    ax = fig.add_subplot(grid[2, 3])
    ax.axis("off")
    rows = [
        ("time_to_goal", "s"),
        ("path_length", "m"),
        ("path_length_ratio", ""),
        ("min_clearance", "m"),
        ("rms_jerk", "m/s^3"),
        ("rms_angular_jerk", "rad/s^3"),
        ("dwa_tv_omega", "rad/s"),
        ("mpc_tv_omega", "rad/s"),
    ]
    if getattr(scenario, "movers", ()):
        rows += [("min_mover_clearance", "m"), ("time_yielding", "s")]
    lines = []
    for key, unit in rows:
        value = m.get(key, math.nan)
        label = key.replace("dwa_", "local_" if not arch.uses_dwa else "dwa_")
        if key == "mpc_tv_omega" and not arch.uses_mpc:
            value = _NA
        shown = _fmt(value)
        lines.append(f"{label}: {shown}" + (f" {unit}" if unit and shown != _NA else ""))
    lines.append(f"robot radius: {result.robot.radius:g} m")
    ax.text(0.0, 1.0, "\n".join(lines), va="top", family="monospace", fontsize=9)
    if path is not None:
        fig.savefig(path, dpi=110)
        plt.close(fig)  # saved: pyplot need not keep it (the returned figure stays usable)
    return fig


def animate(
    result: NavResult,
    scenario: Scenario,
    path: str | PathLike[str],
    *,
    fps: int = 10,
    speedup: float = 4.0,
    max_frames: int = 150,
    progress: bool = False,
) -> int:
    """Write a GIF of the run: the robot's outline moving over the map, its path drawn as it
    is driven and, at each planning cycle shown, the DWA rollout it chose, the lidar's
    returns and the global path it then followed. `speedup` is
    simulated seconds per second of animation; `progress` shows a progress bar on stderr.
    Returns the number of frames written."""
    from matplotlib.animation import FuncAnimation, PillowWriter

    fig, ax = plt.subplots(figsize=(7, 5.5), constrained_layout=True)
    trajectory(ax, result, scenario, fans=False, actual=False)
    times, states = result.times, result.states
    movers = list(getattr(scenario, "movers", ()))
    # The movers' disks trajectory() drew (in mover order), moved frame by frame.
    disks = [
        p for p in ax.patches if isinstance(p, Circle) and str(p.get_gid()).startswith("mover")
    ]
    dt = float(np.median(np.diff(times))) if len(times) > 1 else 1.0
    step = max(1, round(speedup / fps / max(dt, 1e-9)))
    frames = list(range(0, len(states), step))[:max_frames]
    if frames[-1] != len(states) - 1 and len(frames) < max_frames:
        frames.append(len(states) - 1)  # the last frame shows where the run ended
    robot = result.robot
    body = robot_patch(robot, states[0], color=ROBOT, alpha=0.6, zorder=5, label="robot")
    ax.add_patch(body)
    (trail,) = ax.plot([], [], color=ACTUAL, lw=1.6, label="driven so far")
    (heading,) = ax.plot([], [], color="k", lw=2, zorder=6)
    (plan,) = ax.plot([], [], color=DWA_COLOUR, lw=2, zorder=4, label="chosen rollout")
    (scan,) = ax.plot([], [], ".", color=SCAN, ms=1.5, zorder=3, label="scan")
    (route,) = ax.plot([], [], color=PATH_COLOUR, lw=1.2, zorder=2, label="global path now")
    log = list(getattr(result, "tracks", ()))
    ahead = LineCollection([], colors=TRACKED, lw=2, zorder=5)
    ax.add_collection(ahead)
    ax.legend(loc="upper left", fontsize=7)
    plan_times = result.plan_times
    far = _range_max(result) if len(result.scans) else math.inf
    path_times = np.array([p[0] for p in result.paths])

    def draw(i: int):
        x, y, th = states[i, :3]
        body.set_xy(_outline(robot, states[i]))
        trail.set_data(states[: i + 1, 0], states[: i + 1, 1])
        reach = robot.radius
        heading.set_data([x, x + reach * np.cos(th)], [y, y + reach * np.sin(th)])
        if result.dwa_trajectories:
            k = int(np.searchsorted(plan_times, times[i], side="right")) - 1
            k = min(max(k, 0), len(result.dwa_trajectories) - 1)
            plan.set_data(*result.dwa_trajectories[k][:, :2].T)
        if len(result.scans):
            k = int(np.searchsorted(result.scan_times, times[i], side="right")) - 1
            k = min(max(k, 0), len(result.scans) - 1)
            hit = np.isfinite(result.scans[k]) & (result.scans[k] < far)
            scan.set_data(*result.scan_points(k)[hit].T)
        if len(path_times):
            k = max(int(np.searchsorted(path_times, times[i], side="right")) - 1, 0)
            route.set_data(*result.paths[k][1].T)
        for m, disk in zip(movers, disks):
            disk.set_center(tuple(m.positions(times[i : i + 1])[0]))
        if log:
            ahead.set_segments(_predictions(log, times[i]))
        ax.set_title(f"{scenario.name} ({result.architecture.name}): t = {times[i]:.1f} s")
        return body, trail, heading, plan, scan, route, ahead, *disks

    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(frames), desc="GIF frames", unit="frame", leave=False)
    anim = FuncAnimation(fig, draw, frames=frames, blit=False)
    try:
        anim.save(
            os.fspath(path),
            writer=PillowWriter(fps=fps),
            progress_callback=(lambda i, n: bar.update(1)) if bar is not None else None,
        )
    finally:
        if bar is not None:
            bar.close()
        plt.close(fig)
    return len(frames)
