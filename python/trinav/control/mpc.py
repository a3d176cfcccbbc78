"""MPC refinement of the DWA command: a short-horizon SLSQP over ``(v, omega)`` commands.

Problem
-------
Decision variables: commands ``u_k = (v_k, omega_k)``, ``k = 0 .. N-1`` (``N = horizon``),
each held for one step of ``dt`` through the one kinematic model of
:mod:`trinav.kinematics`, stacked as ``z = (v_0 .. v_{N-1}, omega_0 .. omega_{N-1})``
(all ``v`` first); :attr:`MPCResult.commands` is the ``(N, 2)`` view. ``s_{k+1}`` is the
predicted state after command ``k``; it is compared with row ``k + 1`` of the DWA rollout
(the DWA rollout step must equal ``dt``, so that row is where the DWA command would put the
robot after step ``k``). The cost, summed over ``k = 0 .. N-1``::

    w_pos  * rho(p_{k+1} - p_ref_{k+1})                  position   (m)
  + w_head * alpha(theta_{k+1} - theta_ref_{k+1})        heading    (rad)
  + w_obs  * J_obs(p_{k+1})                              clearance  (1 at contact)
  + w_dv   * (v_k - v_{k-1})**2 + w_dw * (omega_k - omega_{k-1})**2     smoothness
  + w_v    * (v_k - v_DWA)**2   + w_w  * (omega_k - omega_DWA)**2       stay near DWA

with ``(v_{-1}, omega_{-1})`` the previously applied command (the controller's memory;
the state's own velocities on the first call and after :meth:`MPCController.reset`).
The non-smooth terms are replaced by smooth versions, and the gradient handed to SLSQP is
the exact gradient of the smooth cost:

* ``rho(e) = sqrt(|e|**2 + eps**2) - eps`` for the norm ``|e|`` (C-infinity;
  ``|e| - eps <= rho(e) <= |e|``, about ``|e|**2 / (2 eps)`` for ``|e| << eps``);
* ``alpha(a) = sqrt(wrap(a)**2 + eps**2) - eps`` for ``|wrap(a)|``, ``wrap`` to (-pi, pi]
  (smooth except at ``a = pi`` mod 2 pi, where it is continuous but its slope flips: a
  heading error of 180 degrees has no preferred turning direction);
* ``J_obs(p) = sum_i h(|p - c_i| - r_i - R) + sum_walls h(distance to wall - R)
  + h(d_S(p) - R)`` with the hinge-squared ``h(d) = max(0, 1 - d / obstacle_range)**2``
  over every circle ``(c_i, r_i)`` and each of the four walls of the world bounds,
  ``R = robot_radius``, and ``d_S(p)`` the signed distance from ``p`` to the nearest
  polygon, box or wall segment of the World (negative inside a polygon or box; the circles
  and the bounds, which have their own terms, left out; no such term in a World without
  those shapes). ``h`` is 1 when the robot disk touches the obstacle, 0 beyond
  ``obstacle_range`` of clearance, and C1 (its derivative ``-2 max(0, 1 - d / range) /
  range`` is continuous; the second derivative jumps at ``d = range``, which SLSQP's
  quasi-Newton model does not need). The gradient of ``|p - c_i|`` is taken as 0 at the
  circle's centre, the one point where it is undefined.
* The shape term ``h(d_S(p) - R)``, gradient ``h'(d_S - R) grad d_S``, comes from
  :meth:`World.nearest_of <trinav.planning.world.World.nearest_of>` over the kinds
  ``polygon``, ``box`` and ``wall``: the exact signed distance, and the gradient that
  :meth:`~trinav.planning.world.World.distance_gradient` gives among those shapes. It is
  the nearest shape's alone, not a sum over shapes: a grid map's boxes, or the pieces of a
  floor plan's walls, are an arbitrary cut of one obstacle, and the nearest distance does
  not depend on the cut (a wall drawn as ten boxes costs what one box costs) where a sum
  would. ``d_S`` is 1-Lipschitz, and differentiable except where two sides are equally
  near: points equidistant from two shapes, the medial axis inside a polygon or box, a
  polygon's or box's vertex, and a wall segment itself (distance 0). There the gradient
  handed to SLSQP is ``h'`` times the World's convention, the gradient of one of the pieces
  that meet: the nearest shape with the smaller number (polygons, then boxes, then walls,
  each in input order), inside it on a medial axis or on its boundary the outward normal
  of the first nearest side, on a wall its left normal. These points have measure zero;
  everywhere else the term is C1 (outside a convex shape its distance is C1, around the
  vertices too).

Exactness of the obstacle cutoff: for each solve only the circles and walls that can come
within ``obstacle_range`` of the robot disk during the horizon are kept. The speed after
``k`` steps obeys ``|v_{k+1}| <= |1 - dt/tau_v| |v_k| + (dt/tau_v) max(|v_min|, |v_max|)``
for every command within the bounds, so every predicted position lies within
``reach = dt * sum_k bound_k`` of the start. A circle with
``|p_0 - c| - r - R - reach >= obstacle_range`` has clearance ``>= obstacle_range`` at every
such position and contributes exactly 0 (value and gradient) to the cost: dropping it does
not change the cost anywhere in the feasible set (SLSQP's iterates stay in it, up to
rounding, from a feasible start: the constraints are linear). The shape term is dropped
the same way, after one capped query at the start: when ``d_S(p_0) - R - reach >=
obstacle_range`` (with the same rounding slack), every such position has
``d_S(p) - R >= obstacle_range``, because ``d_S`` is 1-Lipschitz (the signed distance to a
convex set is, and so is a minimum of such). When it is kept, each evaluation asks for
``d_S`` capped at ``R + obstacle_range`` at the N predicted positions, in one call; a
capped distance is a term of exactly 0.

Constraints: box bounds ``v_min <= v_k <= v_max``, ``|omega_k| <= omega_max`` and the rate
limits ``|v_k - v_{k-1}| <= dv_max``, ``|omega_k - omega_{k-1}| <= dw_max`` (``k = 0`` against
the previous command), all ``8 N`` of them as one block of linear inequalities
``A z + b >= 0`` with the constant Jacobian ``A`` (:meth:`MPCProblem.constraints`). The box
is passed as rows of that block rather than as SciPy ``bounds``: the solution is the same,
and SciPy's bound bookkeeping costs about 50 us per call, a tenth of the time budget.

Solve
-----
SLSQP (Kraft's sequential least squares programming) with the cost and its gradient from
one function: forward-mode sensitivities ``d s_k / d u_j`` of the model, derived by hand
(see :meth:`MPCProblem.sensitivities`), evaluated in the Rust core
(``trinav._core.MpcCost``, O(N^2 + N m) for m circles and disks, a microsecond or two at
N = 2); :meth:`MPCProblem.cost_grad_vector` is its NumPy twin. :attr:`MPCConfig.solver`
picks the SLSQP: the core's (the default; the ``slsqp`` crate, a translation of NLopt's
SLSQP, the whole loop in Rust without the GIL) or SciPy's
(``scipy.optimize.minimize(method="SLSQP", jac=True)``, calling the core's evaluator
from Python, several hundred microseconds of per-call overhead). Both start from the
same point in the same scaled variable, take the same constraints and stop on the same
absolute change ``ftol`` of the cost; their answers agree to about ``ftol`` (not
bit for bit: the two implementations differ in their line searches).

Long horizons: ``MPCConfig(solver="sqp")`` (:attr:`MPCSolver.SQP`) minimises the same cost
under the same rows by sequential quadratic programming in the core
(``trinav_core::mpc::solve_sqp``, without the GIL, interruptible): each step solves the QP
``min g^T d + d^T H d / 2`` s.t. ``A (z + d) + b >= 0`` exactly, by Goldfarb-Idnani's dual
active-set method (``trinav_core::qp``; Clarabel's interior point as its fallback, or alone
with :attr:`MPCConfig.sqp_qp` ``= "clarabel"``), ``H`` the Newton Hessian (exact but for
the shape term's curvature: the model's second derivatives and the clearance penalties'
curvature included) where it is positive definite, else the generalised Gauss-Newton one
(the exact Hessian of the quadratic command terms and of the smoothed norm and absolute
value, ``2 grad(pen) grad(pen)^T`` for each clearance penalty, the model's second
derivatives left out: positive semidefinite); with Clarabel always the Gauss-Newton one. So
every QP is strictly convex. Each QP is first tried on a guess of its active rows (the
previous QP's), checked exact. Then a backtracking (Armijo) line search on the true cost,
the step cut back to stay feasible: every iterate is feasible and the cost never rises. It
stops when the KKT residual at the point, with the QP's multipliers, is at most
:attr:`MPCConfig.kkt_tol` (:attr:`MPCResult.kkt`), or after ``maxiter`` steps. It starts
from the same point as the SLSQPs. The QP is the condensed one (the ``2N`` commands;
docs/mpc-solvers.md says why).

Start: the previous solution shifted by one step (last command repeated) when it is
feasible for the new constraints, else the DWA command held for all steps; when the DWA
command is feasible and cheaper than the shifted solution, SLSQP starts from it instead.
When neither is feasible (the DWA command breaks a rate limit and there is no usable warm
start), SLSQP starts from the DWA command clamped step by step into the feasible set.

SLSQP runs in the scaled variable ``y`` with ``z = z_start + L y`` (``y = 0`` is the start
exactly): ``L = C^-T`` for the Cholesky factor ``C`` of the constant Hessian of the quadratic
command terms (``w_dv``, ``w_v``; ``w_dw``, ``w_w``), so that SLSQP's initial identity
quasi-Newton model is right for that part of the cost. Its gradient is ``L^T`` times the
exact gradient in ``z``, its constraints ``A L y + (A z_start + b) >= 0``. This saves about one
iteration in five; the solution is the same.

Guarantee: the returned command never costs more than the DWA command held for all ``N``
steps (``cost_before``). If SLSQP reports failure, raises, ends with a higher cost, or ends
outside the bounds or rate limits by more than ``1e-9``, the result is the DWA command with
``success=False`` and ``fallback=True``, and :attr:`MPCController.fallbacks` counts it.
That holds even when the DWA command itself breaks a rate limit: the DWA window is centred
on the measured velocity, the rate limits on the previous command, and with the velocity
lag the two can disagree. The returned command becomes the previous command of the next
solve; a fallback also drops the warm start.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from enum import Enum
from typing import Any, Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

try:  # SciPy is needed to solve, not to import trinav
    from scipy.optimize import minimize  # type: ignore[import-untyped,unused-ignore]
except ImportError:  # pragma: no cover - exercised only without SciPy
    minimize = None

from .. import _core
from .._validate import STATE, finite, float_array, member, non_negative, positive, short
from .._validate import disks as check_disks
from ..errors import InvalidInputError
from ..kinematics import UnicycleModel
from ..planning.world import World
from ..robot import Robot, RobotView
from .dwa import DWAConfig

__all__ = ["MPCConfig", "MPCController", "MPCProblem", "MPCResult", "MPCSolver"]

PI = math.pi
TAU = 2.0 * math.pi
#: Largest horizon accepted by :class:`MPCConfig`.
MAX_HORIZON = 50
#: Tolerance on bounds and rate limits of an accepted solution.
FEASIBILITY_TOL = 1e-9

#: The core's SLSQP counts cost evaluations, SciPy's iterations (each one or a few
#: evaluations, with the line search): the core stops after this many per ``maxiter``.
CORE_EVALUATIONS_PER_ITERATION = 3
#: Messages of the core solver's statuses.
_CORE_MESSAGES = {
    0: "Optimization terminated successfully",
    9: "Evaluation limit reached",
    20: "Rounding limited the progress (the best point found)",
    -1: "SLSQP failed",
}
#: Core statuses whose point is accepted when it passes the cost and feasibility checks:
#: NLopt's SLSQP can idle in its line search at a minimum (the cost unchanged to the last
#: bits) until the evaluation limit, so the limit is no sign of a bad point there.
_CORE_ACCEPTED = (0, 9, 20)
#: Messages of the SQP's statuses; its point is accepted on 0, 9 and 20 (a feasible
#: iterate no costlier than its start) when it passes the cost and feasibility checks.
_SQP_MESSAGES = {
    0: "KKT residual within kkt_tol",
    9: "Iteration limit reached",
    20: "Line search found no decrease (the last iterate)",
    -1: "A QP subproblem failed",
}
#: The SQP's QP methods (:attr:`MPCConfig.sqp_qp`).
_SQP_QP = ("dual", "clarabel")
_WEIGHTS = ("w_pos", "w_head", "w_obs", "w_dv", "w_dw", "w_v", "w_w")
#: The obstacle kinds of the shape term (the circles and the bounds have their own terms).
SHAPE_KINDS = ["polygon", "box", "wall"]
#: Empty disk rows, radii and wall rows, shared by every problem without them (read-only).
_NO_DISKS, _NO_RADII, _NO_WALLS = np.zeros((0, 5)), np.zeros(0), np.zeros((0, 3))
for _empty in (_NO_DISKS, _NO_RADII, _NO_WALLS):
    _empty.setflags(write=False)


class MPCSolver(str, Enum):
    """Which solver minimises the MPC cost. ``CORE`` and ``SCIPY`` are Kraft's SLSQP with the
    same start, scaling, constraints and stopping tolerance (they differ in where the loop
    runs); ``SQP`` is the structured solver for long horizons, from the same start."""

    SQP = "sqp"
    """Sequential quadratic programming in the core (``trinav_core::mpc::solve_sqp``:
    Newton or Gauss-Newton Hessian, dual active-set QP subproblems, line search on the cost,
    KKT stopping test), without the GIL: the solver for long horizons (see the module docs)."""
    CORE = "core"
    """The Rust core's (``trinav_core::mpc::solve``, the ``slsqp`` crate, a translation of
    NLopt's SLSQP): cost, gradient and iterations in Rust, without the GIL."""
    SCIPY = "scipy"
    """``scipy.optimize.minimize(method="SLSQP")`` calling the core's cost and gradient
    once per evaluation from Python (the reference; slower by its per-call overhead)."""


@dataclass(frozen=True)
class MPCConfig(RobotView):
    """MPC tuning (m, s, rad); the limits, lags and radius are the robot's (``robot``, or
    the controller's). Defaults match :class:`~trinav.control.dwa.DWAConfig`'s (``dt``,
    period, obstacle range)."""

    horizon: int = 2
    """Number of commands N (1 .. 50)."""
    dt: float = 0.1
    """Step (s) each command is held; must equal the DWA rollout step."""
    period: float = 0.1
    """Planning period (s): consecutive commands may differ by the robot's acceleration
    limits times this (``dv_max``, ``dw_max``)."""
    obstacle_range: float = 0.45
    """Clearance (m) of the robot disk below which the obstacle penalty grows."""
    w_pos: float = 1.0
    """Weight (1/m) of the position error to the DWA rollout."""
    w_head: float = 0.3
    """Weight (1/rad) of the heading error."""
    w_obs: float = 0.2
    """Weight of the clearance penalty (1 per obstacle touched, per step). Keep
    ``w_obs * 2 / obstacle_range < w_pos`` (0.89 < 1 with the defaults): the penalty's
    steepest slope, at contact, then never outweighs the pull of the position term (slope
    ``w_pos`` once the error passes ``eps``) back to the DWA's rollout, which the DWA has
    checked against the obstacles. The MPC bends its smoothing towards clearance but does
    not hold the robot back from where the DWA sends it; at 0.5 it did, in tight gaps,
    and the two fell into a limit cycle in front of the gap (docs/mpc-solvers.md)."""
    w_dv: float = 4.0
    """Weight ((s/m)^2) of command changes in v: with the defaults a jump of the DWA
    command is spread over a few cycles (the tracking terms pull towards it)."""
    w_dw: float = 0.4
    """Weight ((s/rad)^2) of command changes in omega."""
    w_v: float = 0.5
    """Weight ((s/m)^2) of the distance of v to the DWA command."""
    w_w: float = 0.05
    """Weight ((s/rad)^2) of the distance of omega to the DWA command."""
    eps: float = 1e-2
    """Smoothing (m for positions, rad for angles) of the norm and absolute value."""
    ftol: float = 1e-9
    """SLSQP's ``ftol``: the absolute change of the cost at which it stops."""
    maxiter: int = 50
    """SLSQP's iteration limit (the core's SLSQP, which counts cost evaluations, stops
    after ``3 * maxiter`` of them); the SQP's step limit."""
    kkt_tol: float = 1e-7
    """The SQP's stopping tolerance: the KKT residual (largest of the stationarity
    residual, complementarity and violation, in cost units per unit of command)."""
    solver: MPCSolver = MPCSolver.CORE
    """Which solver runs (:class:`MPCSolver`; its value as a string is accepted). The
    core's SLSQP, five times faster per solve at N = 2 than SciPy's, which answers the same
    cycles alike (commands within about 1e-5) and stays as the reference; the SQP for long
    horizons (docs/mpc-solvers.md)."""
    robot: Robot | None = None
    """The robot (its limits, lags and radius); None: the controller's (default Robot)."""
    sqp_qp: str = "dual"
    """The SQP's QP method: ``"dual"`` (Goldfarb-Idnani's dual active-set method, exact,
    with Clarabel as its fallback) or ``"clarabel"`` (Clarabel's interior point alone, the
    reference; several times slower, docs/mpc-solvers.md)."""

    def __post_init__(self) -> None:
        for name in ("horizon", "maxiter"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                raise InvalidInputError(f"{name} must be an integer, got {short(value)}")
            object.__setattr__(self, name, int(value))
        if not 1 <= self.horizon <= MAX_HORIZON:
            raise InvalidInputError(f"horizon must be in 1..{MAX_HORIZON}, got {self.horizon}")
        if not 1 <= self.maxiter <= 10_000:
            raise InvalidInputError(f"maxiter must be in 1..10000, got {self.maxiter}")
        if self.robot is not None and not isinstance(self.robot, Robot):
            raise InvalidInputError(f"robot must be a trinav.Robot, got {short(self.robot)}")
        object.__setattr__(self, "solver", member("solver", self.solver, MPCSolver))
        if self.sqp_qp not in _SQP_QP:
            raise InvalidInputError(f"sqp_qp must be one of {_SQP_QP}, got {short(self.sqp_qp)}")
        for f in fields(self):
            if f.name not in ("horizon", "maxiter", "robot", "solver", "sqp_qp"):
                object.__setattr__(self, f.name, finite(f.name, getattr(self, f.name)))
        for name in ("dt", "period", "obstacle_range", "eps", "ftol", "kkt_tol"):
            positive(name, getattr(self, name))
        for name in _WEIGHTS:
            non_negative(name, getattr(self, name))
        UnicycleModel(self.tau_v, self.tau_omega).check_dt(self.dt)

    @property
    def robot_radius(self) -> float:
        """The robot's radius (m)."""
        return self._the_robot.radius

    @property
    def dv_max(self) -> float:
        """Largest change (m/s) of v between consecutive commands: ``accel_v * period``."""
        return self.accel_v * self.period

    @property
    def dw_max(self) -> float:
        """Largest change (rad/s) of omega between consecutive commands."""
        return self.accel_omega * self.period

    @classmethod
    def from_dwa(cls, dwa: DWAConfig, **overrides: Any) -> MPCConfig:
        """The MPC config that matches `dwa`: its robot, obstacle range, rollout step and
        planning period; `overrides` set any field."""
        if not isinstance(dwa, DWAConfig):
            raise InvalidInputError(f"dwa must be a DWAConfig, got {type(dwa).__name__}")
        kw: dict[str, Any] = {
            "dt": dwa.dt,
            "period": dwa.period,
            "obstacle_range": dwa.obstacle_range,
            "robot": dwa.robot,
        }
        kw.update(overrides)
        return cls(**kw)


@dataclass(frozen=True, eq=False)
class MPCResult:
    """The outcome of :meth:`MPCController.solve`."""

    v: float
    """Command to apply now (m/s): ``commands[0, 0]``."""
    omega: float
    """Command to apply now (rad/s): ``commands[0, 1]``."""
    success: bool
    """True when the solver's solution was accepted; False = DWA fallback."""
    commands: NDArray[np.float64]
    """``(N, 2)`` returned command sequence (the DWA command repeated on fallback)."""
    predicted: NDArray[np.float64]
    """``(N + 1, 5)`` rollout of `commands` from the state."""
    iterations: int
    """SLSQP iterations (SciPy's ``nit``; the core's SLSQP reports its evaluations; the
    SQP its steps); 0 if the solver raised."""
    status: int
    """SLSQP exit mode: 0 converged, 9 iteration (evaluation) limit, SciPy's other modes
    1-8 and the core's -1 failures, the core's 20 rounding limited the progress near a
    minimum (NLopt's ``ROUNDOFF_LIMITED``); -1 also if the solver raised. SciPy's point is
    accepted on 0 only, the core's on 0, 9 and 20 (NLopt's SLSQP can idle in its line
    search at a minimum until the limit), in both cases only when it passes the cost and
    feasibility checks. The SQP's: 0 KKT residual within ``kkt_tol``, 9 the step limit, 20
    the line search stalled, -1 a QP failed or the solver raised; accepted on 0, 9 and 20
    under the same checks."""
    message: str
    """SLSQP's message; on fallback prefixed with the reason."""
    cost_before: float
    """Cost of the DWA command held for all N steps."""
    cost_after: float
    """Cost of the returned `commands` (``<= cost_before`` always)."""
    fallback: bool
    """True when the DWA command was returned because the solution was not accepted."""
    solver_cost: float
    """Cost of SLSQP's final point (nan if the solver raised)."""
    evaluations: int
    """Cost-and-gradient evaluations by SLSQP."""
    start: NDArray[np.float64]
    """``(N, 2)`` SLSQP starting point."""
    start_kind: str
    """Where `start` came from: ``"warm"`` (shifted previous solution), ``"dwa"`` (DWA
    command held) or ``"dwa_clamped"`` (DWA command clamped into the constraints)."""
    kkt: float = math.nan
    """The SQP's KKT residual at its final point (nan for the SLSQPs, and when the SQP
    raised or a QP failed)."""
    multipliers: NDArray[np.float64] | None = None
    """The SQP's ``(8N,)`` multipliers of :meth:`MPCProblem.constraints` at its final
    point (None for the SLSQPs)."""
    costs: tuple[float, ...] = ()
    """The SQP's cost at its start and after each step (non-increasing; empty for the
    SLSQPs)."""


class _Horizon:
    """What depends on the config only, computed once per controller.

    ``a = dt / tau_v``, ``b = dt / tau_omega``; lower-triangular sensitivities
    ``Lv[i, j] = dv_{i+1}/dv_j = a (1 - a)**(i - j)``, ``Lw`` likewise,
    ``T[i, j] = dtheta_{i+1}/domega_j``, ``Tp[i, j] = dtheta_i/domega_j`` (row 0 = 0); the
    linear inequalities ``A z + b >= 0`` (rate limits, then bounds) without the previous
    command's share of ``b``.
    """

    def __init__(self, c: MPCConfig):
        n, dt = c.horizon, c.dt
        self.n = n
        self.a, self.b = a, b = c.dt / c.tau_v, c.dt / c.tau_omega
        i = np.arange(n)
        lag = np.subtract.outer(i, i)
        low = lag >= 0
        pw = np.where(low, lag, 0)
        self.Lv = np.where(low, a * (1.0 - a) ** pw, 0.0)
        self.Lw = np.where(low, b * (1.0 - b) ** pw, 0.0)
        self.Lvdt = dt * self.Lv
        self.T = dt * np.cumsum(self.Lw, axis=0)
        self.Tp = np.vstack([np.zeros((1, n)), self.T[:-1]])
        steps = np.arange(1, n + 1)
        self.decay_v = (1.0 - a) ** steps  # v_{k} = decay_v * v0 + Lv @ v_cmd
        self.decay_w = (1.0 - b) ** steps
        self.theta_w = dt * np.cumsum(self.decay_w)  # theta_{k} = theta0 + theta_w * w0 + T @ w_cmd
        # reach = reach_v0 * |v0| + reach_u: a bound on the distance covered in N steps
        umax = max(abs(c.v_min), abs(c.v_max))
        g, bound0, boundu, self.reach_v0, self.reach_u = abs(1.0 - a), 1.0, 0.0, 0.0, 0.0
        for _ in range(n):
            bound0, boundu = g * bound0, g * boundu + a * umax
            self.reach_v0 += dt * bound0
            self.reach_u += dt * boundu
        self.lower = np.concatenate([np.full(n, c.v_min), np.full(n, -c.omega_max)])
        self.upper = np.concatenate([np.full(n, c.v_max), np.full(n, c.omega_max)])
        rate = np.zeros((4 * n, 2 * n))
        rb = np.empty(4 * n)
        for k in range(n):
            for col, lim, row in ((k, c.dv_max, 4 * k), (n + k, c.dw_max, 4 * k + 2)):
                rate[row, col], rate[row + 1, col] = -1.0, 1.0
                if k:
                    rate[row, col - 1], rate[row + 1, col - 1] = 1.0, -1.0
                rb[row] = rb[row + 1] = lim
        eye = np.eye(2 * n)
        self.A = np.vstack([rate, eye, -eye])
        self.A.setflags(write=False)
        self.b0 = np.concatenate([rb, -self.lower, self.upper])
        # SLSQP starts its quasi-Newton model at the identity: it works in y with
        # z = z_start + L y, L = C^-T for the Cholesky factor C of the (constant) Hessian of
        # the quadratic command terms, so that this part of the cost is |y|^2 / 2 + linear.
        diff = np.eye(n) - np.eye(n, k=-1)
        L = np.zeros((2 * n, 2 * n))
        for sl, w_rate, w_ref in ((slice(0, n), c.w_dv, c.w_v), (slice(n, 2 * n), c.w_dw, c.w_w)):
            if w_rate + w_ref > 0.0:
                q = 2.0 * (w_rate * diff.T @ diff + w_ref * np.eye(n))
                L[sl, sl] = np.linalg.inv(np.linalg.cholesky(q)).T
            else:
                L[sl, sl] = np.eye(n)
        self.L = L
        self.LT = np.ascontiguousarray(L.T)
        self.AL = self.A @ L
        # The core cost's constant arguments; the limits as plain floats.
        self.params = (c.dt, a, b, c.eps, c.robot_radius, c.obstacle_range)
        self.weights = tuple(getattr(c, w) for w in _WEIGHTS)
        self.limits = (c.v_min, c.v_max, c.omega_max)
        self.b_head, self.b_tail = tuple(self.b0[:4].tolist()), self.b0[4:].copy()
        self.shift = np.concatenate([np.arange(1, n), [n - 1]])


class MPCProblem:
    """Cost, gradient and constraints of one MPC solve, everything precomputed.

    Built by :meth:`MPCController.problem` (validated inputs). ``z`` is the decision vector
    ``(v_0 .. v_{N-1}, omega_0 .. omega_{N-1})``. SLSQP receives :attr:`cost_grad` and the
    linear inequalities :meth:`constraints` ``>= 0`` with their constant Jacobian.
    """

    def __init__(
        self,
        config: MPCConfig,
        state: NDArray[np.float64],
        trajectory: NDArray[np.float64],
        v_dwa: float,
        omega_dwa: float,
        previous: tuple[float, float],
        circles: NDArray[np.float64],
        bounds: tuple[float, float, float, float],
        *,
        cutoff: bool = True,
        precomputed: _Horizon | None = None,
        world: World | None = None,
        disks: NDArray[np.float64] | None = None,
    ):
        h = precomputed if precomputed is not None else _Horizon(config)
        c = config
        n = c.horizon
        self.config = c
        self.horizon = n
        self._h = h
        self.state = state
        self.v_dwa, self.omega_dwa = v_dwa, omega_dwa
        self.previous = previous
        self.reference = trajectory[1 : n + 1, :3]
        """``(N, 3)`` reference ``(x, y, theta)`` for the states after each command."""
        x0, y0, th0, v0, w0 = state.tolist()
        self._s0 = (th0, v0, w0)
        rr = c.robot_radius
        if cutoff:
            reach = h.reach_v0 * abs(v0) + h.reach_u
            limit = reach + c.obstacle_range + 1e-9 * (1.0 + reach)
            if len(circles):
                gap = np.hypot(circles[:, 0] - x0, circles[:, 1] - y0) - circles[:, 2]
                circles = circles[gap < limit + rr]
            if disks is not None and len(disks):
                # A disk moves at most speed * N dt over the horizon.
                gap = np.hypot(disks[:, 0] - x0, disks[:, 1] - y0) - disks[:, 2]
                gap -= np.hypot(disks[:, 3], disks[:, 4]) * (n * c.dt)
                disks = disks[gap < limit + rr]
        else:
            limit = math.inf
        xmin, xmax, ymin, ymax = bounds
        walls = (
            (0, 1.0, xmin + rr, x0 - xmin - rr),
            (0, -1.0, rr - xmax, xmax - rr - x0),
            (1, 1.0, ymin + rr, y0 - ymin - rr),
            (1, -1.0, rr - ymax, ymax - rr - y0),
        )
        self.circles = np.ascontiguousarray(circles, dtype=np.float64).reshape(-1, 3)
        """Circles kept by the cutoff (all when ``cutoff=False``)."""
        if disks is None or not len(disks):
            d, self.disk_radii = _NO_DISKS, _NO_RADII
        else:
            d = np.asarray(disks, dtype=np.float64)
            self.disk_radii = np.ascontiguousarray(d[:, 2])
        self.disks = d
        """``(m, 5)`` disks kept by the cutoff, rows ``(x, y, r, vx, vy)``."""
        self.shapes: World | None = None
        """The World whose polygons, boxes and walls make the shape term, or None: no
        `world`, none of those shapes in it, or (cutoff) none within reach."""
        self._shape_cap = rr + c.obstacle_range
        if world is not None and len(world) > len(world.circles):
            if cutoff:
                # One capped query: the signed distance to the nearest shape is 1-Lipschitz.
                cap0 = limit + rr
                p0 = np.array([[x0, y0]])
                if world._nearest_of(p0, SHAPE_KINDS, cap0)[0][0] < cap0:
                    self.shapes = world
            else:
                self.shapes = world
        self.walls = [(ax, sg, off) for ax, sg, off, gap in walls if gap < limit]
        """Walls ``(axis, sign, offset)`` kept: the robot disk's clearance from the wall is
        ``sign * p[axis] - offset`` (axis 0 = x, 1 = y)."""
        self.lower, self.upper = h.lower, h.upper
        self.A = h.A
        """``(8N, 2N)`` constant Jacobian of :meth:`constraints`."""
        # The rate limits of step 0 are against the previous command; the rest is constant.
        (dv0, dv1, dw0, dw1), pv, pw = h.b_head, previous[0], previous[1]
        self.bvec = np.concatenate(([dv0 + pv, dv1 - pv, dw0 + pw, dw1 - pw], h.b_tail))
        walls_arr = np.array(self.walls, dtype=np.float64) if self.walls else _NO_WALLS
        self._core = _core.MpcCost(
            h.params,
            h.weights,
            np.ascontiguousarray(state, dtype=np.float64),
            np.ascontiguousarray(self.reference),
            previous,
            (v_dwa, omega_dwa),
            self.circles,
            d if d is _NO_DISKS else np.ascontiguousarray(d.reshape(-1, 5)),
            walls_arr,
            None if self.shapes is None else self.shapes._inner,
        )
        self.cost_grad = self._core.cost_grad

    # The free response (commands 0) of v, omega and theta: the twin's, built on demand.
    @property
    def _vfree(self) -> NDArray[np.float64]:
        return self._s0[1] * self._h.decay_v

    @property
    def _wfree(self) -> NDArray[np.float64]:
        return self._s0[2] * self._h.decay_w

    @property
    def _thfree(self) -> NDArray[np.float64]:
        return self._s0[0] + self._s0[2] * self._h.theta_w

    @property
    def disk_centres(self) -> NDArray[np.float64]:
        """``(N, m, 2)`` centres of the kept disks at the times of the predicted states
        (``(k + 1) dt``); their radii are :attr:`disk_radii`."""
        d = self.disks
        times = self.config.dt * np.arange(1, self.horizon + 1)
        return d[None, :, :2] + times[:, None, None] * d[None, :, 3:5]

    cost_grad: Callable[[NDArray[np.float64]], tuple[float, NDArray[np.float64]]]
    """``(cost, gradient)`` at ``z``: the core's evaluator (``trinav._core.MpcCost``), the
    one both solvers use; :meth:`cost_grad_vector` is its NumPy twin."""

    # --- public helpers -------------------------------------------------------------------

    def cost(self, z: ArrayLike) -> float:
        """The smooth cost at ``z``."""
        return self.cost_grad(np.asarray(z, dtype=np.float64))[0]

    def dwa_z(self) -> NDArray[np.float64]:
        """``z`` of the DWA command held for all steps."""
        n = self.horizon
        return np.array([self.v_dwa] * n + [self.omega_dwa] * n)

    def constraints(self, z: ArrayLike) -> NDArray[np.float64]:
        """The linear inequalities ``(8N,)``, feasible when all ``>= 0``. Rows
        ``4k .. 4k+3`` are the rate limits ``dv_max - (v_k - v_{k-1})``,
        ``dv_max + (v_k - v_{k-1})``, ``dw_max - (omega_k - omega_{k-1})``,
        ``dw_max + (omega_k - omega_{k-1})``; rows ``4N .. 6N-1`` are ``z - lower`` and
        ``6N .. 8N-1`` are ``upper - z`` (the bounds, in the same block: SciPy's bound
        handling costs more per solve than the extra rows)."""
        return self.A @ np.asarray(z, dtype=np.float64) + self.bvec

    def constraint_jacobian(self, z: ArrayLike | None = None) -> NDArray[np.float64]:
        """``(8N, 2N)`` Jacobian of :meth:`constraints` (constant: they are linear)."""
        return self.A

    def violation(self, z: ArrayLike) -> float:
        """Largest violation of the bounds and rate limits at ``z`` (0 when feasible)."""
        return max(0.0, -float(self.constraints(z).min()))

    def scaled(
        self, start: NDArray[np.float64]
    ) -> tuple[
        Callable[[NDArray[np.float64]], tuple[float, NDArray[np.float64]]],
        dict[str, Any],
        Callable[[NDArray[np.float64]], NDArray[np.float64]],
    ]:
        """What SLSQP receives, in the scaled variable ``y`` with ``z = start + L y``:
        ``(fun_y, constraint, to_z)``, ``fun_y(y) = (cost, L^T gradient)``, `constraint` the
        SciPy ``"ineq"`` dict of ``A L y + (A start + b) >= 0`` with its constant Jacobian,
        `to_z` the map back (see the module docs)."""
        h, fun = self._h, self.cost_grad
        L, LT, AL = h.L, h.LT, h.AL
        by = self.A @ start + self.bvec

        def fun_y(y: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
            f, g = fun(start + L @ y)
            return f, LT @ g

        def to_z(y: NDArray[np.float64]) -> NDArray[np.float64]:
            return start + L @ y

        constraint = {"type": "ineq", "fun": lambda y: AL @ y + by, "jac": lambda y: AL}
        return fun_y, constraint, to_z

    def commands(self, z: ArrayLike) -> NDArray[np.float64]:
        """``(N, 2)`` commands of ``z``."""
        return np.asarray(z, dtype=np.float64).reshape(2, self.horizon).T.copy()

    def to_z(self, commands: ArrayLike) -> NDArray[np.float64]:
        """``z`` of ``(N, 2)`` commands."""
        return np.ascontiguousarray(np.asarray(commands, dtype=np.float64).T.reshape(-1))

    def sensitivities(self, z: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Predicted ``(x, y, theta_unwrapped, v, omega)`` after each command ``(N, 5)`` and
        their forward-mode Jacobians ``(N, 5, 2N)`` with respect to ``z``.

        With ``a = dt / tau_v``, ``b = dt / tau_omega``, ``s_{k+1}`` the state after command k:

        * ``dv_{i+1}/dv_j = a (1 - a)**(i - j)`` (``j <= i``), likewise omega with ``b``;
        * ``dtheta_{i+1}/domega_j = dt * sum_{m=j..i} domega_{m+1}/domega_j``;
        * ``dx_{k+1}/dv_j = dt sum_{i<=k} cos(theta_i) dv_{i+1}/dv_j``,
          ``dx_{k+1}/domega_j = -dt sum_{i<=k} v_{i+1} sin(theta_i) dtheta_i/domega_j``,
          and for ``y`` the same with ``cos -> sin`` and ``-sin -> +cos``.
        """
        zz = np.asarray(z, dtype=np.float64)
        h, n = self._h, self.horizon
        v, w, th, x, y, c, s, vsd, vcd = self._predict(zz)
        jac = np.zeros((n, 5, 2 * n))
        jac[:, 0, :n] = np.cumsum(c[:, None] * h.Lvdt, axis=0)
        jac[:, 1, :n] = np.cumsum(s[:, None] * h.Lvdt, axis=0)
        jac[:, 0, n:] = -np.cumsum(vsd[:, None] * h.Tp, axis=0)
        jac[:, 1, n:] = np.cumsum(vcd[:, None] * h.Tp, axis=0)
        jac[:, 2, n:] = h.T
        jac[:, 3, :n] = h.Lv
        jac[:, 4, n:] = h.Lw
        return np.column_stack([x, y, th, v, w]), jac

    def terms(self, z: ArrayLike) -> dict[str, float]:
        """The weighted cost terms at ``z`` (they sum to :meth:`cost`)."""
        c = self.config
        zz = np.asarray(z, dtype=np.float64)
        n = self.horizon
        v, w, th, x, y = self._predict(zz)[:5]
        ex, ey = x - self.reference[:, 0], y - self.reference[:, 1]
        eth = _wrap_vec(th - self.reference[:, 2])
        e2 = c.eps * c.eps
        pos = np.sum(np.sqrt(ex * ex + ey * ey + e2) - c.eps)
        head = np.sum(np.sqrt(eth * eth + e2) - c.eps)
        obs = self._obstacle_penalty(x, y)[0]
        vc, wc = zz[:n], zz[n:]
        dv = np.diff(np.concatenate([[self.previous[0]], vc]))
        dw = np.diff(np.concatenate([[self.previous[1]], wc]))
        return {
            "position": float(c.w_pos * pos),
            "heading": float(c.w_head * head),
            "obstacle": float(c.w_obs * obs),
            "smooth_v": float(c.w_dv * np.sum(dv * dv)),
            "smooth_omega": float(c.w_dw * np.sum(dw * dw)),
            "dwa_v": float(c.w_v * np.sum((vc - self.v_dwa) ** 2)),
            "dwa_omega": float(c.w_w * np.sum((wc - self.omega_dwa) ** 2)),
        }

    # --- evaluation --------------------------------------------------------------------------

    def _predict(self, z: NDArray[np.float64]):
        h, n, dt = self._h, self.horizon, self.config.dt
        v = self._vfree + h.Lv @ z[:n]
        w = self._wfree + h.Lw @ z[n:]
        th = self._thfree + h.T @ z[n:]
        thp = np.empty(n)
        thp[0] = self.state[2]
        thp[1:] = th[:-1]
        c, s = np.cos(thp), np.sin(thp)
        vcd, vsd = v * c * dt, v * s * dt
        x = self.state[0] + np.cumsum(vcd)
        y = self.state[1] + np.cumsum(vsd)
        return v, w, th, x, y, c, s, vsd, vcd

    def _obstacle_penalty(self, x, y):
        """``(sum_k J_obs(p_k), dJ/dx (N,), dJ/dy (N,))``, unweighted (circles, the bounds'
        walls, then the shape term)."""
        c = self.config
        inv = 1.0 / c.obstacle_range
        total = 0.0
        gx = np.zeros_like(x)
        gy = np.zeros_like(y)
        # Circles (centres fixed) and disks (centres per step, (N, m)) by one formula.
        centres = self.disk_centres
        for cx, cy, r in (
            (self.circles[:, 0], self.circles[:, 1], self.circles[:, 2]),
            (centres[:, :, 0], centres[:, :, 1], self.disk_radii),
        ):
            if not len(r):
                continue
            dx, dy = x[:, None] - cx, y[:, None] - cy
            dist = np.sqrt(dx * dx + dy * dy)
            pen = np.maximum(1.0 - (dist - (r + c.robot_radius)) * inv, 0.0)
            total += float(np.sum(pen * pen))
            g = np.divide(-2.0 * inv * pen, dist, out=np.zeros_like(dist), where=dist > 0)
            gx += np.sum(g * dx, axis=1)
            gy += np.sum(g * dy, axis=1)
        for axis, sign, off in self.walls:
            pen = np.maximum(1.0 - (sign * (x if axis == 0 else y) - off) * inv, 0.0)
            total += float(np.sum(pen * pen))
            (gx if axis == 0 else gy)[:] -= 2.0 * inv * sign * pen
        if self.shapes is not None:
            cap = self._shape_cap
            d, g = self.shapes._nearest_of(np.column_stack((x, y)), SHAPE_KINDS, cap)
            near = d < cap
            if near.any():
                pen = np.where(near, np.maximum(1.0 - (d - c.robot_radius) * inv, 0.0), 0.0)
                total += float(np.sum(pen * pen))
                gx -= 2.0 * inv * pen * g[:, 0]
                gy -= 2.0 * inv * pen * g[:, 1]
        return total, gx, gy

    def cost_grad_vector(self, z: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
        """Vectorised NumPy ``(cost, gradient)``: the independent twin of the core's
        :attr:`cost_grad` (the same model and cost, other float operations)."""
        c, h = self.config, self._h
        n = self.horizon
        v, w, th, x, y, cs, sn, vsd, vcd = self._predict(z)
        ref = self.reference
        ex, ey = x - ref[:, 0], y - ref[:, 1]
        eth = _wrap_vec(th - ref[:, 2])
        e2 = c.eps * c.eps
        nrm = np.sqrt(ex * ex + ey * ey + e2)
        hn = np.sqrt(eth * eth + e2)
        obs, ogx, ogy = self._obstacle_penalty(x, y)
        gx = c.w_pos * ex / nrm + c.w_obs * ogx
        gy = c.w_pos * ey / nrm + c.w_obs * ogy
        gth = c.w_head * eth / hn
        cost = c.w_pos * float(np.sum(nrm - c.eps)) + c.w_head * float(np.sum(hn - c.eps))
        cost += c.w_obs * obs
        # Chain rule through the forward sensitivities (as in sensitivities()): g^T J.
        gv = gx @ np.cumsum(cs[:, None] * h.Lvdt, axis=0)
        gv += gy @ np.cumsum(sn[:, None] * h.Lvdt, axis=0)
        gw = gy @ np.cumsum(vcd[:, None] * h.Tp, axis=0)
        gw -= gx @ np.cumsum(vsd[:, None] * h.Tp, axis=0)
        gw += gth @ h.T
        vc, wc = z[:n], z[n:]
        dv = vc - np.concatenate([[self.previous[0]], vc[:-1]])
        dw = wc - np.concatenate([[self.previous[1]], wc[:-1]])
        ev, ew = vc - self.v_dwa, wc - self.omega_dwa
        cost += c.w_dv * float(dv @ dv) + c.w_dw * float(dw @ dw)
        cost += c.w_v * float(ev @ ev) + c.w_w * float(ew @ ew)
        sdv, sdw = 2.0 * c.w_dv * dv, 2.0 * c.w_dw * dw
        gv += sdv + 2.0 * c.w_v * ev
        gw += sdw + 2.0 * c.w_w * ew
        gv[:-1] -= sdv[1:]
        gw[:-1] -= sdw[1:]
        return cost, np.concatenate([gv, gw])


def _wrap_vec(a: NDArray[np.float64]) -> NDArray[np.float64]:
    """Wrap to (-pi, pi] with the reference formula (identity inside)."""
    inside = (a > -PI) & (a <= PI)
    if inside.all():
        return a
    return np.where(inside, a, PI - np.mod(PI - a, TAU))


class MPCController:
    """Refines DWA commands by SLSQP over a short horizon (see the module docs).

    Keeps the previous returned command (the reference of the rate limits and smoothness
    terms: the command is assumed to be applied) and the previous solution (the warm
    start); :meth:`reset` clears both. Counts :attr:`solves` and :attr:`fallbacks`.
    """

    def __init__(self, config: MPCConfig | None = None, *, robot: Robot | None = None):
        config = config if config is not None else MPCConfig()
        if not isinstance(config, MPCConfig):
            raise InvalidInputError(f"config must be an MPCConfig, got {type(config).__name__}")
        if robot is not None and not isinstance(robot, Robot):
            raise InvalidInputError(f"robot must be a trinav.Robot, got {type(robot).__name__}")
        if config.solver is MPCSolver.SCIPY and minimize is None:
            raise ImportError('MPCConfig(solver="scipy") needs SciPy: pip install scipy')
        self.robot = robot or config.robot or Robot()
        # The config the problem reads, with the robot it serves.
        self.config = replace(config, robot=self.robot)
        c = self.config
        self._h = _Horizon(c)
        self._model = UnicycleModel(c.tau_v, c.tau_omega)
        self._model.check_dt(c.dt)
        self._options = {"ftol": c.ftol, "maxiter": c.maxiter}
        self.solves = 0
        """Calls of :meth:`solve` (past input validation)."""
        self.fallbacks = 0
        """Solves that returned the DWA command because the solution was not accepted."""
        self._previous: tuple[float, float] | None = None
        self._solution: NDArray[np.float64] | None = None

    def __repr__(self) -> str:
        return (
            f"MPCController(horizon={self.config.horizon}, solves={self.solves}, "
            f"fallbacks={self.fallbacks})"
        )

    def _rollout(self, p: MPCProblem, commands: NDArray[np.float64]) -> NDArray[np.float64]:
        """``(N + 1, 5)`` states under `commands` ``(N, 2)``: the one kinematic model's
        rollout (the core's), headings wrapped."""
        return self._model._inner.rollout(p.state, commands, self.config.dt)

    def reset(self) -> None:
        """Forget the previous command and solution (the counters are kept)."""
        self._previous = None
        self._solution = None

    @property
    def previous_command(self) -> tuple[float, float] | None:
        """The last returned command ``(v, omega)``, or None (then the state's velocities)."""
        return self._previous

    @property
    def warm_start(self) -> NDArray[np.float64] | None:
        """``(N, 2)`` previous solution shifted by one step (last command repeated), or None
        (no solve yet, after :meth:`reset`, or after a fallback)."""
        if self._solution is None:
            return None
        return np.vstack([self._solution[1:], self._solution[-1:]])

    def problem(
        self,
        state: ArrayLike,
        trajectory: ArrayLike,
        v_dwa: float,
        omega_dwa: float,
        world: World,
        *,
        previous: tuple[float, float] | None = None,
        cutoff: bool = True,
        disks: ArrayLike | None = None,
    ) -> MPCProblem:
        """The :class:`MPCProblem` that :meth:`solve` would minimise (inputs validated).

        `previous` overrides the remembered previous command; `cutoff=False` keeps every
        circle and wall, and the shape term, in the obstacle term (the same cost within the
        bounds, only slower). `disks` as in :meth:`solve`.
        """
        s = _array("state", state, (5,))
        traj = _array("trajectory", trajectory, (None, 5))
        n = self.config.horizon
        if len(traj) < n + 1:
            raise InvalidInputError(
                f"trajectory must have at least horizon + 1 = {n + 1} rows, got {len(traj)}"
            )
        vd = finite("v_dwa", v_dwa)
        wd = finite("omega_dwa", omega_dwa)
        if not isinstance(world, World):
            raise InvalidInputError(f"world must be a trinav.World, got {type(world).__name__}")
        if previous is None:
            prev = self._previous if self._previous is not None else (s[3], s[4])
        else:
            prev = (finite("previous v", previous[0]), finite("previous omega", previous[1]))
        # A previous command (or measured velocity) beyond the limits is taken at the
        # nearest limit: the rate limits then always leave the box a feasible point (that
        # command held), and SLSQP never starts on an empty feasible set.
        v_min, v_max, omega_max = self._h.limits
        prev = (min(max(prev[0], v_min), v_max), min(max(prev[1], -omega_max), omega_max))
        return MPCProblem(
            self.config,
            s,
            traj,
            vd,
            wd,
            (float(prev[0]), float(prev[1])),
            world.circles,
            world.bounds,
            cutoff=cutoff,
            precomputed=self._h,
            world=world,
            disks=_NO_DISKS if disks is None else check_disks(disks),
        )

    def solve(
        self,
        state: ArrayLike,
        trajectory: ArrayLike,
        v_dwa: float,
        omega_dwa: float,
        world: World,
        *,
        disks: ArrayLike | None = None,
    ) -> MPCResult:
        """Refine the DWA command ``(v_dwa, omega_dwa)`` from `state` ``(5,)``, tracking the
        DWA rollout `trajectory` ``(>= N + 1, 5)`` (row 0 = the state, step ``dt``).

        `disks` are circles the obstacle term counts besides `world`'s, as for
        :meth:`trinav.DWAPlanner.plan`: ``(m, 3)`` rows ``(x, y, r)`` at rest or ``(m, 5)``
        rows ``(x, y, r, vx, vy)`` (m, m/s), each taken where it is at the time of the
        predicted state it is measured against.

        The returned command is remembered as the previous command of the next call."""
        p = self.problem(state, trajectory, v_dwa, omega_dwa, world, disks=disks)
        self.solves += 1
        fun = p.cost_grad
        A, bvec = p.A, p.bvec
        z_dwa = p.dwa_z()
        cost_before = fun(z_dwa)[0]
        dwa_ok = -float((A @ z_dwa + bvec).min()) <= FEASIBILITY_TOL
        start, kind = z_dwa, "dwa"
        if self._solution is not None:
            zw = self._solution[p._h.shift].T.flatten()
            if -float((A @ zw + bvec).min()) <= FEASIBILITY_TOL and not (
                dwa_ok and cost_before < fun(zw)[0]
            ):
                start, kind = zw, "warm"
        if kind == "dwa" and not dwa_ok:
            clamped = _clamp(p, z_dwa)
            if clamped is not None:
                start, kind = clamped, "dwa_clamped"
        core_cost = None  # the core's solve reports the cost at its point
        kkt, multipliers = math.nan, None
        costs: tuple[float, ...] = ()
        try:
            if self.config.solver is MPCSolver.SQP:
                c = self.config
                z, core_cost, status, nit, nfev, kkt, multipliers, cl, _ = p._core.solve_sqp(
                    A, bvec, start, c.kkt_tol, c.maxiter, c.sqp_qp
                )
                costs = tuple(cl)
                ok = status in _CORE_ACCEPTED
                message = _SQP_MESSAGES[status]
            elif self.config.solver is MPCSolver.CORE:
                c = self.config
                z, core_cost, status, nfev = p._core.solve(
                    A, bvec, start, p._h.L, c.ftol, CORE_EVALUATIONS_PER_ITERATION * c.maxiter
                )
                nit, ok = nfev, status in _CORE_ACCEPTED
                message = _CORE_MESSAGES[status]
            else:
                fun_y, constraint, to_z = p.scaled(start)
                res = minimize(
                    fun_y,
                    np.zeros(len(start)),
                    jac=True,
                    method="SLSQP",
                    constraints=(constraint,),
                    options=self._options,
                )
                z = to_z(np.asarray(res.x, dtype=np.float64))
                nit, status, message = int(res.nit), int(res.status), str(res.message)
                nfev, ok = int(res.nfev), bool(res.success)
        except KeyboardInterrupt:
            raise
        except Exception as exc:  # the controller must answer: fall back and say why
            z = np.full_like(z_dwa, np.nan)
            nit, status, message, nfev, ok = 0, -1, f"{type(exc).__name__}: {exc}", 0, False
        finite_z = bool(np.isfinite(z).all())
        if not finite_z:
            solver_cost = math.nan
        else:
            solver_cost = core_cost if core_cost is not None else fun(z)[0]
        reason = None
        if not ok:
            reason = "solver failed"
        elif not solver_cost <= cost_before:
            reason = f"cost {solver_cost:.6g} > DWA cost {cost_before:.6g}"
        else:
            viol = p.violation(z) if finite_z else math.inf
            if not viol <= FEASIBILITY_TOL:
                reason = f"constraint violation {viol:.3g}"
        if reason is None:
            commands = p.commands(z)
            cost_after = solver_cost
            self._solution = commands
        else:
            self.fallbacks += 1
            message = f"fallback to DWA ({reason}): {message}"
            commands = p.commands(z_dwa)
            cost_after = cost_before
            self._solution = None
        v, w = commands[0].tolist()
        self._previous = (v, w)
        return MPCResult(
            v=v,
            omega=w,
            success=reason is None,
            commands=commands,
            predicted=self._rollout(p, commands),
            iterations=nit,
            status=status,
            message=message,
            cost_before=cost_before,
            cost_after=cost_after,
            fallback=reason is not None,
            solver_cost=solver_cost,
            evaluations=nfev,
            start=p.commands(start),
            start_kind=kind,
            kkt=kkt,
            multipliers=multipliers,
            costs=costs,
        )


def _array(name: str, value: Any, shape: tuple[int | None, ...]) -> NDArray[np.float64]:
    """:func:`~trinav._validate.float_array` with a fast path for finite float64 arrays
    (`shape` fixes the last axis only)."""
    if (
        type(value) is np.ndarray
        and value.dtype == np.float64
        and value.ndim == len(shape)
        and value.shape[-1] == shape[-1]
        and value.flags.c_contiguous
        and np.isfinite(value).all()
    ):
        return value
    return float_array(name, value, shape, STATE)


def _clamp(p: MPCProblem, z: NDArray[np.float64]) -> NDArray[np.float64] | None:
    """`z` clamped step by step into the bounds and rate limits, or None if they leave no
    room (the previous command lies beyond a bound by more than the rate limit)."""
    c = p.config
    n = p.horizon
    out = z.copy()
    for off, lim, lo, hi, prev in (
        (0, c.dv_max, c.v_min, c.v_max, p.previous[0]),
        (n, c.dw_max, -c.omega_max, c.omega_max, p.previous[1]),
    ):
        for k in range(n):
            low, high = max(lo, prev - lim), min(hi, prev + lim)
            if low > high:
                return None
            prev = out[off + k] = min(max(out[off + k], low), high)
    return out
