"""An extended Kalman filter on ``(x, y, theta, v, omega)``, and the gyro's bias.

**State.** ``(x, y, theta, v, omega)`` (m, m, rad, m/s, rad/s) as everywhere, plus the gyro's
bias ``b`` (rad/s) kept inside the filter (a constant bias left out of the state would make
the filter overconfident); :attr:`EKF.state` and :attr:`EKF.covariance` are the five
public components.

**Prediction** per control step ``dt`` from the one kinematic model
(:mod:`trinav.kinematics`) driven by the velocity command the PID loops track: ``v' = v +
(v_cmd - v) dt / tau_v``, ``omega'`` likewise, ``x' = x + v' cos(theta) dt``, ``y'``
likewise, ``theta' = theta + omega' dt``. Its process noise is white acceleration on ``v``
and ``omega`` (``accel_std``, ``angular_accel_std``: the robot's wheels and PID loops do not
follow the model's lags exactly), passed into the pose by the same model, a small random
walk on the pose and one on the bias.

**Odometry** (wheel encoders): over a period ``T`` the wheels turn ``dphi_l, dphi_r``
(rad). On the ground each rim speed ``g = r dphi / T`` is lost to slip (uniform in
``[0, s]``) and blurred by noise ``n`` (``N(0, sigma_n)``), so the filter measures ``v`` and
``omega`` as ``(1 - s/2) (g_r + g_l) / 2`` and ``(1 - s/2) (g_r - g_l) / L`` with each
wheel's variance ``g^2 s^2 / 12 + sigma_n^2``: the expected slip is taken out, its spread
is the noise. ``s`` and ``sigma_n`` are the filter's model of the ground
(:attr:`EKFConfig.slip_fraction`, :attr:`EKFConfig.wheel_noise_std`; by default the
plant's own: the filter knows the statistics of the simulated ground, not its draws).

**Gyro**: ``z = omega + b`` with the gyro's white noise.

**Scan matching** gives an absolute pose ``z = (x, y, theta)`` with the fit's covariance
(:mod:`.scan_match`). Its innovation is gated: when its squared Mahalanobis distance
exceeds the chi-square quantile of ``gate_probability`` (3 degrees of freedom), or the fit
explains too few returns (``min_inlier_fraction``), the match is rejected, not fused.
``kidnap_scans`` rejections in a row mean the pose the filter holds is not where the robot
is: a kidnapped robot. It is reported (:attr:`EKF.events`), never silently absorbed.

Updates use the Joseph form, so the covariance stays symmetric positive semi-definite.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.stats import chi2  # type: ignore[import-untyped,unused-ignore]

from .._validate import STATE, finite, float_array, integer, non_negative, positive
from ..errors import InvalidInputError
from ..kinematics import wrap_angle
from ..robot import Robot
from .scan_match import ScanMatch, ScanMatcherConfig, inverse_spd3

__all__ = ["EKFConfig", "EKF", "EstimatorEvent"]


@dataclass(frozen=True)
class EKFConfig:
    """Tuning of the :class:`EKF` (m, s, rad); see the module docs for each term."""

    accel_std: float = 1.0
    """White linear acceleration noise (m/s^2) of the prediction."""
    angular_accel_std: float = 3.0
    """White angular acceleration noise (rad/s^2) of the prediction."""
    position_walk_std: float = 0.002
    """Random walk of the position (m per sqrt(s)): what the model leaves out."""
    heading_walk_std: float = 0.0008
    """Random walk of the heading (rad per sqrt(s))."""
    bias_walk_std: float = 1e-4
    """Random walk of the gyro bias (rad/s per sqrt(s))."""
    slip_fraction: float | None = None
    """Largest slip the filter assumes (0 <= s < 1); None: the plant's."""
    wheel_noise_std: float | None = None
    """Ground-speed noise (m/s) the filter assumes per wheel; None: the plant's."""
    initial_std: tuple[float, float, float, float, float] = (0.02, 0.02, 0.01, 0.01, 0.01)
    """Standard deviations of the initial ``(x, y, theta, v, omega)`` (the bias starts at
    the gyro's bias spread)."""
    gate_probability: float = 0.999
    """A scan match whose innovation lies outside this chi-square probability mass (3
    degrees of freedom) is rejected."""
    min_inlier_fraction: float = 0.3
    """A scan match explaining fewer of its returns than this is rejected."""
    kidnap_scans: int = 3
    """This many rejected scan matches in a row report a kidnapped robot."""
    scan_match: ScanMatcherConfig = field(default_factory=ScanMatcherConfig)
    """The scan matcher's tuning."""

    def __post_init__(self) -> None:
        for name in ("accel_std", "angular_accel_std"):
            object.__setattr__(self, name, positive(name, getattr(self, name)))
        for name in ("position_walk_std", "heading_walk_std", "bias_walk_std"):
            object.__setattr__(self, name, non_negative(name, getattr(self, name)))
        if self.slip_fraction is not None:
            s = non_negative("slip_fraction", self.slip_fraction)
            if s >= 1.0:
                raise InvalidInputError(f"slip_fraction must be < 1, got {s}")
            object.__setattr__(self, "slip_fraction", s)
        if self.wheel_noise_std is not None:
            object.__setattr__(
                self, "wheel_noise_std", non_negative("wheel_noise_std", self.wheel_noise_std)
            )
        std = float_array("initial_std", self.initial_std, (5,))
        if (std <= 0).any():
            raise InvalidInputError(f"initial_std must be > 0, got {tuple(std)}")
        object.__setattr__(self, "initial_std", tuple(float(s) for s in std))
        p = finite("gate_probability", self.gate_probability)
        if not 0.0 < p < 1.0:
            raise InvalidInputError(f"gate_probability must be in (0, 1), got {p}")
        object.__setattr__(self, "gate_probability", p)
        f = finite("min_inlier_fraction", self.min_inlier_fraction)
        if not 0.0 <= f <= 1.0:
            raise InvalidInputError(f"min_inlier_fraction must be in [0, 1], got {f}")
        object.__setattr__(self, "min_inlier_fraction", f)
        k = integer("kidnap_scans", self.kidnap_scans)
        if k < 1:
            raise InvalidInputError(f"kidnap_scans must be >= 1, got {k}")
        object.__setattr__(self, "kidnap_scans", k)
        if not isinstance(self.scan_match, ScanMatcherConfig):
            raise InvalidInputError(
                f"scan_match must be a ScanMatcherConfig, got {type(self.scan_match).__name__}"
            )

    @property
    def gate(self) -> float:
        """The gate on a scan match's squared Mahalanobis innovation (3 dof)."""
        return float(chi2.ppf(self.gate_probability, 3))


@dataclass(frozen=True)
class EstimatorEvent:
    """Something the estimator noticed: at `time` (s), of `kind` (``"kidnapped"``), with
    `detail` in words."""

    time: float
    kind: str
    detail: str


_EYE6 = np.eye(6)
_H_ODO = np.array([[0, 0, 0, 1.0, 0, 0], [0, 0, 0, 0, 1.0, 0]])
_H_GYRO = np.array([[0, 0, 0, 0, 1.0, 1.0]])


class EKF:
    """The filter (see the module docs). `state` is the initial ``(x, y, theta, v, omega)``;
    `slip_fraction` and `wheel_noise_std` the ground model (used where the config leaves
    them None); `gyro_bias_std` the initial spread of the bias (rad/s)."""

    def __init__(
        self,
        robot: Robot,
        config: EKFConfig | None = None,
        *,
        state: ArrayLike,
        slip_fraction: float = 0.0,
        wheel_noise_std: float = 0.0,
        gyro_bias_std: float = 0.0,
    ):
        if not isinstance(robot, Robot):
            raise InvalidInputError(f"robot must be a trinav.Robot, got {type(robot).__name__}")
        self.robot = robot
        self.config = cfg = config if config is not None else EKFConfig()
        if not isinstance(cfg, EKFConfig):
            raise InvalidInputError(f"config must be an EKFConfig, got {type(config).__name__}")
        s0 = float_array("state", state, (5,), STATE)
        self.slip = cfg.slip_fraction if cfg.slip_fraction is not None else slip_fraction
        self.wheel_noise = (
            cfg.wheel_noise_std if cfg.wheel_noise_std is not None else wheel_noise_std
        )
        self.x = np.zeros(6)
        self.x[:5] = s0
        self.x[2] = wrap_angle(self.x[2])
        std = np.array([*cfg.initial_std, max(non_negative("gyro_bias_std", gyro_bias_std), 1e-6)])
        self.P = np.diag(std**2)
        self._gate = cfg.gate
        self._rejected = 0
        self.events: list[EstimatorEvent] = []
        """What the filter noticed (kidnappings), in time order."""
        self.accepted = self.rejected = 0
        """Scan matches fused and rejected."""

    @property
    def state(self) -> NDArray[np.float64]:
        """The estimate ``(x, y, theta, v, omega)``, a new array."""
        return self.x[:5].copy()

    @property
    def covariance(self) -> NDArray[np.float64]:
        """Its ``(5, 5)`` covariance, a new array."""
        return self.P[:5, :5].copy()

    @property
    def bias(self) -> float:
        """The estimated gyro bias (rad/s)."""
        return float(self.x[5])

    # --- prediction -----------------------------------------------------------------------

    def predict(self, command: tuple[float, float], dt: float) -> None:
        """Advance `dt` (s) under the velocity `command` ``(v, omega)`` (m/s, rad/s)."""
        rb, cfg = self.robot, self.config
        x, y, th, v, w, b = self.x
        av, aw = 1.0 - dt / rb.tau_v, 1.0 - dt / rb.tau_omega
        v1 = v + (command[0] - v) * dt / rb.tau_v
        w1 = w + (command[1] - w) * dt / rb.tau_omega
        c, s = math.cos(th), math.sin(th)
        self.x = np.array([x + v1 * c * dt, y + v1 * s * dt, wrap_angle(th + w1 * dt), v1, w1, b])
        f = np.eye(6)
        f[0, 2], f[0, 3] = -v1 * s * dt, av * c * dt
        f[1, 2], f[1, 3] = v1 * c * dt, av * s * dt
        f[2, 4] = aw * dt
        f[3, 3], f[4, 4] = av, aw
        # Acceleration noise enters v' and omega' and, through them, the pose.
        g = np.zeros((6, 2))
        g[:, 0] = (c * dt, s * dt, 0.0, 1.0, 0.0, 0.0)
        g[:, 1] = (0.0, 0.0, dt, 0.0, 1.0, 0.0)
        q = np.diag([(cfg.accel_std * dt) ** 2, (cfg.angular_accel_std * dt) ** 2])
        walk = np.diag(
            [
                cfg.position_walk_std**2 * dt,
                cfg.position_walk_std**2 * dt,
                cfg.heading_walk_std**2 * dt,
                0.0,
                0.0,
                cfg.bias_walk_std**2 * dt,
            ]
        )
        self.P = f @ self.P @ f.T + g @ q @ g.T + walk

    # --- updates --------------------------------------------------------------------------

    def _update(
        self,
        h: NDArray[np.float64],
        innovation: NDArray[np.float64],
        r: NDArray[np.float64],
    ) -> None:
        s = h @ self.P @ h.T + r
        k = np.linalg.solve(s, h @ self.P).T
        self.x = self.x + k @ innovation
        self.x[2] = wrap_angle(self.x[2])
        a = np.eye(6) - k @ h
        self.P = a @ self.P @ a.T + k @ r @ k.T
        self.P = 0.5 * (self.P + self.P.T)

    def update_odometry(self, left: float, right: float, period: float) -> None:
        """Fuse wheel rotations `left`, `right` (rad) over `period` (s)."""
        rb = self.robot
        gl = rb.wheel_radius * left / period
        gr = rb.wheel_radius * right / period
        keep = 1.0 - 0.5 * self.slip
        var_l = (gl * self.slip) ** 2 / 12.0 + self.wheel_noise**2
        var_r = (gr * self.slip) ** 2 / 12.0 + self.wheel_noise**2
        big_l = rb.wheel_base
        z = np.array([keep * (gr + gl) / 2.0, keep * (gr - gl) / big_l])
        # Variances of the kept speeds: the slip's spread is about the mean slip.
        r = np.array(
            [
                [(var_l + var_r) / 4.0, (var_r - var_l) / (2.0 * big_l)],
                [(var_r - var_l) / (2.0 * big_l), (var_l + var_r) / big_l**2],
            ]
        )
        r += np.eye(2) * 1e-12  # exact encoders on a noiseless ground: still invertible
        self._update(_H_ODO, z - _H_ODO @ self.x, r)

    def update_gyro(self, reading: float, noise_std: float) -> None:
        """Fuse a gyro `reading` (rad/s) of white noise `noise_std` (rad/s)."""
        r = np.array([[max(noise_std**2, 1e-12)]])
        self._update(_H_GYRO, np.array([reading]) - _H_GYRO @ self.x, r)

    def update_pose(self, t: float, match: ScanMatch) -> bool:
        """Gate and fuse a scan match at time `t` (s); True when fused. Rejected matches
        count towards a kidnapping (see the module docs)."""
        nu = match.pose - self.x[:3]
        nu[2] = wrap_angle(float(nu[2]))
        r = match.covariance
        s_inv = inverse_spd3(self.P[:3, :3] + r)
        d2 = float(nu @ s_inv @ nu)
        cfg = self.config
        poor = match.inlier_fraction < cfg.min_inlier_fraction
        if poor or d2 > self._gate:
            self.rejected += 1
            self._rejected += 1
            if self._rejected == cfg.kidnap_scans:
                why = (
                    f"only {match.inlier_fraction:.0%} of the returns fit the map"
                    if poor
                    else f"innovation {d2:.1f} beyond the gate {self._gate:.1f}"
                )
                self.events.append(
                    EstimatorEvent(
                        t,
                        "kidnapped",
                        f"{cfg.kidnap_scans} scan matches in a row rejected (last: {why}): "
                        "the pose held is not where the robot is",
                    )
                )
            return False
        self._rejected = 0
        self.accepted += 1
        # The update of :meth:`_update` with ``H = [I 0]`` written out: ``H P`` is the top
        # rows of ``P`` and the innovation covariance is the gate's, inverted once.
        k = self.P[:, :3] @ s_inv
        self.x = self.x + k @ nu
        self.x[2] = wrap_angle(float(self.x[2]))
        a = _EYE6.copy()
        a[:, :3] -= k
        p = a @ self.P @ a.T
        p += k @ r @ k.T
        p += p.T
        p *= 0.5
        self.P = p
        return True
