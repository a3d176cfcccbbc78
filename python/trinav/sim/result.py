"""The record of one run: its logs, outcome and metrics (:class:`NavResult`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..estimation.ekf import EstimatorEvent
from ..robot import Robot
from ..sensing.lidar import scan_points
from ..sensing.tracking import Track
from .architecture import ARCHITECTURES, Architecture, Outcome

if TYPE_CHECKING:
    from .navigator import NavConfig
    from .scenario import Scenario

__all__ = ["NavResult"]


@dataclass(eq=False)
class NavResult:
    """Logs of one run. Per control step: `times`, `states` (the true states),
    `setpoints` (the command the planners sent), `filtered_setpoints` (after the PID's
    setpoint smoothing), `motor_signals`; per planning cycle: `plan_times`, `dwa_commands`,
    `mpc_commands` (empty where the layer did not run)."""

    success: bool
    collided: bool
    reason: str
    """What happened, in words (the navigator's own; :attr:`outcome` is the class)."""
    outcome: Outcome
    times: NDArray[np.float64]
    states: NDArray[np.float64]
    setpoints: NDArray[np.float64]
    filtered_setpoints: NDArray[np.float64]
    motor_signals: NDArray[np.float64]
    plan_times: NDArray[np.float64]
    dwa_commands: NDArray[np.float64]
    mpc_commands: NDArray[np.float64]
    global_path: NDArray[np.float64]
    simplified_path: NDArray[np.float64]
    dwa_trajectories: list[NDArray[np.float64]]
    mpc_trajectories: list[NDArray[np.float64]]
    layer_times: dict[str, NDArray[np.float64]]
    replans: int
    recoveries: int
    mpc_fallbacks: int
    astar_length: float
    final_path_heading: float | None
    robot: Robot = field(default_factory=Robot)
    """The robot that drove."""
    architecture: Architecture = field(default_factory=lambda: ARCHITECTURES["full"])
    """The layers that ran."""
    metrics: dict[str, Any] = field(default_factory=dict)
    fan: list[tuple[float, NDArray[np.float64]]] = field(default_factory=list)
    """A few planning cycles' DWA candidate rollouts ``(time, (n, steps + 1, 5))``."""
    scan_times: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    """Times (s) of the lidar scans (empty without a sensor)."""
    scans: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 0)))
    """``(K, beams)`` ranges (m) of each scan; NaN where a beam gave no return."""
    scan_poses: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 3)))
    """``(K, 3)`` sensor poses ``(x, y, theta)`` of the scans."""
    beam_angles: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    """Beam angles (rad) relative to the heading."""
    sensed: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 3)))
    """``(k, 3)`` circles over the obstacles the sensor found that the map lacks (at the
    end of the run)."""
    replan_log: list[tuple[float, str]] = field(default_factory=list)
    """``(time, reason)`` of each global replan (``blocked``, ``periodic``, ``stuck``,
    ``strayed``, ``no progress``; ``: no path`` appended when it failed)."""
    paths: list[tuple[float, NDArray[np.float64]]] = field(default_factory=list)
    """``(time, (n, 2))`` every global path the robot drove along, the first at time 0."""
    tracks: list[tuple[float, list[Track]]] = field(default_factory=list)
    """``(time, confirmed tracks)`` at every scan (with a sensor and a tracker)."""
    estimates: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 5)))
    """``(T, 5)`` the estimated states the stack drove on, beside :attr:`states` (empty
    with ``estimator=None``: the stack read the truth)."""
    covariances: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 5, 5)))
    """``(T, 5, 5)`` their covariances."""
    estimator_events: list[EstimatorEvent] = field(default_factory=list)
    """What the estimator noticed (a kidnapping: ``time``, ``kind``, ``detail``)."""
    cbf_interventions: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    """Times (s) of the control steps where the CBF safety filter changed the command
    (empty without ``safety="cbf"``)."""
    scenario: Scenario | None = None
    """The scenario that was driven (None when not known)."""
    config: NavConfig | None = None
    """The configuration it was driven with (None when not known)."""

    def save(self, path: str | PathLike[str]) -> Path:
        """Write the run to `path` as an NPZ file (:mod:`trinav.sim.runfile`: every log
        array, the scenario, config, robot, metrics and the TriNav version, loaded back bit
        for bit by :meth:`load` or ``trinav.load_result``); returns the path."""
        from . import runfile

        return runfile.save(self, path)

    @classmethod
    def load(cls, path: str | PathLike[str]) -> NavResult:
        """A run saved by :meth:`save`; raises :class:`~trinav.sim.runfile.RunFileError`
        naming the file and the problem for a damaged file or one of another format
        version."""
        from . import runfile

        return runfile.load(path)

    def scan_points(self, k: int) -> NDArray[np.float64]:
        """World points ``(beams, 2)`` (m) of scan `k`'s returns (NaN rows for none)."""
        return scan_points(self.scans[k], self.scan_poses[k], self.beam_angles)
