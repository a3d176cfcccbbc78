"""A control barrier function (CBF) safety filter: the last layer before the PID loops.

Given the planned velocity command ``u_ref = (v, omega)`` and the state, :class:`CBFFilter`
returns the command closest to it in the weighted least-squares sense,

    minimise   w_v (v - v_ref)^2 + w_omega (omega - omega_ref)^2
    subject to h_i(x_{k+1}) >= (1 - gamma) h_i(x_k)   for every nearby obstacle i
               v_min <= v <= v_max,  |omega| <= omega_max        (the robot's limits)

The barrier. A look-ahead point ``p = (x + l cos theta, y + l sin theta)`` moves with
``v`` and ``omega`` directly (``dp/dt = v e(theta) + l omega e_perp(theta)``), so a barrier of
``p`` has relative degree one in both commands. The disk of radius ``R = robot.radius + l``
about ``p`` covers the robot (its circumscribed disk about the centre lies inside it), and
``h_i = d_i(p) - R - margin`` with ``d_i`` the distance from ``p`` to obstacle ``i``.

One step. The model is the project's one kinematic model over one step ``dt``: the
velocities lag the command (``v' = v + a (u_v - v)``, ``a = dt / tau_v``; ``omega'`` the same
with ``b = dt / tau_omega``), ``x' = x + v' cos(theta) dt`` (likewise ``y'``) and
``theta' = theta + omega' dt``. Then ``p' - p = dt (v' e(theta) + l omega' e_perp(theta)) +
err`` with ``|err| <= l (omega' dt)^2 / 2`` (the chord of the look-ahead's turn against its
tangent), affine in the command up to `err`.

Linearisation, and why it is conservative. Every obstacle is convex (a circle, a convex
polygon, a box, a wall segment, a disk), and the distance to a convex set is a convex
function of the point outside it, so it lies above its tangent plane:
``d_i(p') >= d_i(p) + n_i . (p' - p)`` with ``n_i`` the unit gradient. For a moving disk
(centre ``c``, velocity ``w``, predicted at ``c + w dt``) the same holds jointly in
``p - c`` by Cauchy-Schwarz. The constraint handed to the QP is therefore

    n_i . dt (v' e + l omega' e_perp) - n_i . (w_i dt) - l (omega_bound dt)^2 / 2 >= -gamma h_i

which implies the true ``h_i(x_{k+1}) >= (1 - gamma) h_i(x_k)`` under the model: the
linearisation and the dropped second-order term only make it stricter. The map's bounds are
four half-planes, linear and exact. Obstacles whose barrier cannot bind in one step
(``gamma h_i`` beyond the farthest the look-ahead point can move) are left out: their
constraint holds for every command in the box.

What the map offers: the nearest shape of each kind (:data:`~trinav.planning.world.KINDS`)
by :meth:`World.nearest_of` (a second shape of the same kind that becomes the nearest within
one step is not constrained in that step), and every disk handed in (the costmap's sensed
cells and the movers, ``(m, 5)`` rows ``(x, y, r, vx, vy)``, each predicted at ``t + dt``).

Feasibility. With ``gamma <= dt / tau_v`` a state that meets the barrier with a command
that does not brake at ``v_min`` keeps meeting it (the allowed closing speed shrinks by
``1 - gamma`` per step, the lagged speed can shrink by ``1 - a``). When the constraints
and the box leave nothing (too late, or the obstacle comes at the robot), the filter
returns the command that violates the barriers least (one slack, penalised far above the
tracking cost) and says so (``feasible=False``).

Solver: Clarabel (an interior-point conic solver, maintained, pure Rust under its Python
binding) on the 2-variable QP. Where ``u_ref`` already meets every constraint it is the
answer (the unconstrained minimum is feasible) and no solver runs. ``docs/cbf.md`` has the
measured times against OSQP and SLSQP.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import clarabel  # type: ignore[import-untyped,unused-ignore]
import numpy as np
import scipy.sparse as sp  # type: ignore[import-untyped,unused-ignore]
from numpy.typing import ArrayLike, NDArray

from .._validate import disks as check_disks
from .._validate import finite, float_array, non_negative, positive, short
from ..errors import InvalidInputError
from ..planning.world import KINDS, World
from ..robot import Robot

__all__ = ["CBFConfig", "CBFFilter", "CBFResult", "Constraints"]

#: Weight of the slack (per m of barrier violation, linear and squared) when the barrier
#: constraints cannot all hold: far above any tracking cost in the box.
SLACK_WEIGHT = 1e6
#: The QP solvers of :attr:`CBFConfig.solver`.
SOLVERS = ("exact", "clarabel")
#: Feasibility tolerance (m in the weighted command space, rows normalised) of the exact
#: solver's candidates.
EXACT_TOL = 1e-10
#: A command counts as changed (an intervention) when it moves more than this.
CHANGED = 1e-9


@dataclass(frozen=True)
class CBFConfig:
    """CBF safety filter tuning (m, s, rad). The robot's radius, limits and lags come from
    its :class:`~trinav.robot.Robot`."""

    gamma: float = 0.1
    """Largest fraction (in (0, 1]) of the barrier lost per step: ``h' >= (1 - gamma) h``.
    Smaller is more cautious; ``<= dt / tau_v`` keeps the filter feasible (module doc)."""
    lookahead: float = 0.1
    """Distance ``l`` (m, > 0) of the look-ahead point ahead of the robot's centre."""
    margin: float = 0.05
    """Clearance (m, >= 0) kept beyond the look-ahead disk of radius ``radius + l``."""
    weight_v: float = 1.0
    """Weight of ``(v - v_ref)^2`` ((m/s)^-2): the cost of braking or speeding up."""
    weight_omega: float = 0.25
    """Weight of ``(omega - omega_ref)^2`` ((rad/s)^-2); below `weight_v`, so the filter
    would rather steer round (a turn of 1 rad/s costs as much as 0.5 m/s of speed)."""
    dt: float = 0.02
    """The step (s) the barrier looks ahead: the period the filter runs at (the navigator
    sets it to the control period)."""
    lag: bool = True
    """Model the velocities' lag (the robot's ``tau_v``, ``tau_omega``): the command moves
    the next velocity by ``dt / tau`` of the way. False: the command is the velocity."""
    solver: str = "exact"
    """``"exact"``: every vertex and edge candidate of the 2-variable QP (exact, the
    fastest measured); ``"clarabel"``: the Clarabel interior-point solver. Both hand a
    problem no command meets to Clarabel with a slack."""
    robot: Robot | None = None
    """The robot; None: the filter's (or the default)."""

    def __post_init__(self) -> None:
        if self.solver not in SOLVERS:
            raise InvalidInputError(f"solver must be one of {SOLVERS}, got {short(self.solver)}")
        g = finite("gamma", self.gamma)
        if not 0.0 < g <= 1.0:
            raise InvalidInputError(f"gamma must be in (0, 1], got {g}")
        object.__setattr__(self, "gamma", g)
        object.__setattr__(self, "lookahead", positive("lookahead", self.lookahead))
        object.__setattr__(self, "margin", non_negative("margin", self.margin))
        object.__setattr__(self, "weight_v", positive("weight_v", self.weight_v))
        object.__setattr__(self, "weight_omega", positive("weight_omega", self.weight_omega))
        object.__setattr__(self, "dt", positive("dt", self.dt))
        if not isinstance(self.lag, (bool, np.bool_)):
            raise InvalidInputError(f"lag must be a bool, got {short(self.lag)}")
        if self.robot is not None and not isinstance(self.robot, Robot):
            raise InvalidInputError(f"robot must be a trinav.Robot, got {short(self.robot)}")


@dataclass(frozen=True)
class Constraints:
    """The linearised barrier constraints of one step: ``G @ u >= b`` for the command
    ``u = (v, omega)``, one row per obstacle, with its barrier value ``h`` (m) now and a
    label (``"circle"``, ``"polygon"``, ``"box"``, ``"wall"``: the nearest of that kind;
    ``"bound:left"`` etc.; ``"disk:k"``: row ``k`` of the disks)."""

    G: NDArray[np.float64]
    """``(m, 2)``."""
    b: NDArray[np.float64]
    """``(m,)``."""
    h: NDArray[np.float64]
    """``(m,)`` barrier values (m) at the current state."""
    labels: tuple[str, ...]


@dataclass(frozen=True)
class CBFResult:
    """What the filter returned for one command."""

    v: float
    """Linear velocity command (m/s)."""
    omega: float
    """Angular velocity command (rad/s)."""
    intervened: bool
    """True when the command differs from the planned one."""
    h_min: float
    """Smallest barrier value (m) among the obstacles considered (``inf`` when none was
    within one step's reach)."""
    active: tuple[str, ...]
    """Labels of the barrier constraints that hold with equality at the answer."""
    feasible: bool = True
    """False when no command in the box met every barrier (the least violating one was
    returned)."""
    multipliers: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    """The solver's multipliers (>= 0) of the barrier rows (zeros where no solver ran)."""
    box_multipliers: NDArray[np.float64] = field(default_factory=lambda: np.zeros(4))
    """The multipliers (>= 0) of the box rows ``v <= v_max``, ``-v <= -v_min``,
    ``omega <= omega_max``, ``-omega <= omega_max``."""


class CBFFilter:
    """The CBF safety filter (module doc); :meth:`filter` one command at a time."""

    def __init__(self, config: CBFConfig | None = None, *, robot: Robot | None = None):
        self.config = config if config is not None else CBFConfig()
        if not isinstance(self.config, CBFConfig):
            raise InvalidInputError(f"config must be a CBFConfig, got {short(config)}")
        if robot is not None and not isinstance(robot, Robot):
            raise InvalidInputError(f"robot must be a trinav.Robot, got {short(robot)}")
        self.robot = robot or self.config.robot or Robot()
        c, r = self.config, self.robot
        self.a = min(1.0, c.dt / r.tau_v) if c.lag and r.tau_v > 0 else 1.0
        self.b = min(1.0, c.dt / r.tau_omega) if c.lag and r.tau_omega > 0 else 1.0
        self.reach_radius = r.radius + c.lookahead
        """Radius (m) of the look-ahead disk: the robot's plus the look-ahead."""
        w = np.array([c.weight_v, c.weight_omega])
        self.weights = w
        # Clarabel's data that never changes: the cost's Hessian and the box rows.
        self._P = sp.csc_matrix(np.diag(2.0 * w))
        self._P3 = sp.csc_matrix(np.diag([2.0 * w[0], 2.0 * w[1], 2.0 * SLACK_WEIGHT]))
        self._settings = clarabel.DefaultSettings()
        self._settings.verbose = False
        self._box_A = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
        self._box_b = np.array([r.v_max, -r.v_min, r.omega_max, r.omega_max])
        # The barrier rows and the box as one system g . u >= c (the exact solver's form).
        self._box_g, self._box_c = -self._box_A, -self._box_b
        self._root_w = np.sqrt(w)
        self._counted: World | None = None
        self._counts = (0, 0, 0, 0)

    def constraints(
        self,
        state: ArrayLike,
        world: World | None = None,
        disks: ArrayLike | None = None,
    ) -> Constraints:
        """The linearised barrier constraints at `state` ``(x, y, theta, v, omega)`` for
        the nearest shapes of `world` (and its bounds) and the `disks` ``(m, 3)`` or
        ``(m, 5)`` (m, m/s; at their positions now, moving ones predicted at ``t + dt``)."""
        s = float_array("state", state, (5,), ("x", "y", "theta", "v", "omega"))
        d = check_disks(disks)
        if world is not None and not isinstance(world, World):
            raise InvalidInputError(f"world must be a trinav.World or None, got {short(world)}")
        return self._constraints(s, world, d)

    def _constraints(
        self, s: NDArray[np.float64], world: World | None, disks: NDArray[np.float64]
    ) -> Constraints:
        c, r = self.config, self.robot
        x, y, th, v, om = (float(t) for t in s)
        ct, st = math.cos(th), math.sin(th)
        l = c.lookahead  # noqa: E741 (the look-ahead distance, as in the docs)
        px, py = x + l * ct, y + l * st
        dt, gamma, R = c.dt, c.gamma, self.reach_radius + c.margin
        # The farthest the look-ahead point can move in one step (velocities in the box,
        # or where they are now if outside), and the chord error of its turn.
        vfast = max(r.v_max, -r.v_min, abs(v))
        wfast = max(r.omega_max, abs(om))
        err = 0.5 * l * (wfast * dt) ** 2
        # Obstacles farther than this (m, barrier value) cannot bind this step.
        cap = ((vfast + l * wfast) * dt + err) / gamma
        # Rows (nx, ny, h, shift): the obstacle's unit gradient at p, its barrier value
        # and how far it moves along the gradient in the step (m).
        rows: list[tuple[float, float, float, float]] = []
        labels: list[str] = []
        if world is not None:
            here = np.array([[px, py]])  # C-contiguous float64, as _nearest_of takes
            for kind, n_shapes in zip(KINDS, self._shape_counts(world)):
                if not n_shapes:
                    continue
                dist, grad = world._nearest_of(here, [kind], cap + R)
                h = float(dist[0]) - R
                gx, gy = float(grad[0, 0]), float(grad[0, 1])
                if h < cap and (gx or gy):
                    rows.append((gx, gy, h, 0.0))
                    labels.append(kind)
            xmin, xmax, ymin, ymax = world.bounds
            for name, nx, ny, gap in (
                ("bound:left", 1.0, 0.0, px - xmin),
                ("bound:right", -1.0, 0.0, xmax - px),
                ("bound:bottom", 0.0, 1.0, py - ymin),
                ("bound:top", 0.0, -1.0, ymax - py),
            ):
                if gap - R < cap:
                    rows.append((nx, ny, gap - R, 0.0))
                    labels.append(name)
        if len(disks):
            rx, ry = px - disks[:, 0], py - disks[:, 1]
            dist = np.hypot(rx, ry)
            h_d = dist - disks[:, 2] - R
            for k in np.flatnonzero(h_d < cap).tolist():
                dk = float(dist[k])
                # On a disk's centre any direction is a gradient: backwards.
                nx, ny = (float(rx[k]) / dk, float(ry[k]) / dk) if dk > 0 else (-ct, -st)
                shift = (nx * float(disks[k, 3]) + ny * float(disks[k, 4])) * dt
                rows.append((nx, ny, float(h_d[k]), shift))
                labels.append(f"disk:{k}")
        if not rows:
            return Constraints(np.zeros((0, 2)), np.zeros(0), np.zeros(0), ())
        # Scalar arithmetic: a handful of rows costs less than array calls.
        ga, gb = dt * self.a, dt * self.b
        v_rest, w_rest = (1.0 - self.a) * v, (1.0 - self.b) * om
        G, b, h_all = [], [], []
        for nx, ny, h, shift in rows:
            ne = nx * ct + ny * st  # along the heading
            nl = l * (ny * ct - nx * st)  # the look-ahead's turn
            G.append((ga * ne, gb * nl))
            b.append(-gamma * h + shift + err - dt * (ne * v_rest + nl * w_rest))
            h_all.append(h)
        return Constraints(np.array(G), np.array(b), np.array(h_all), tuple(labels))

    def _shape_counts(self, world: World) -> tuple[int, int, int, int]:
        """How many shapes of each kind `world` has (kept for the last world seen)."""
        if self._counted is not world:
            self._counts = (
                len(world.circles),
                len(world.polygons),
                len(world.boxes),
                len(world.walls),
            )
            self._counted = world
        return self._counts

    def filter(
        self,
        state: ArrayLike,
        command: ArrayLike,
        world: World | None = None,
        disks: ArrayLike | None = None,
    ) -> CBFResult:
        """The command closest to `command` ``(v, omega)`` (m/s, rad/s) that the barrier
        admits at `state`, among `world`'s nearest shapes and bounds and the `disks`
        (:meth:`constraints`)."""
        s = float_array("state", state, (5,), ("x", "y", "theta", "v", "omega"))
        u_ref = float_array("command", command, (2,), ("v", "omega"))
        d = check_disks(disks)
        if world is not None and not isinstance(world, World):
            raise InvalidInputError(f"world must be a trinav.World or None, got {short(world)}")
        return self._filter(s, u_ref, world, d)

    def _filter(
        self,
        s: NDArray[np.float64],
        u_ref: NDArray[np.float64],
        world: World | None,
        disks: NDArray[np.float64],
    ) -> CBFResult:
        """:meth:`filter` without the checks (for the navigator's loop)."""
        con = self._constraints(s, world, disks)
        hs, G, b = con.h.tolist(), con.G.tolist(), con.b.tolist()
        h_min = min(hs) if hs else math.inf
        m, tol, r = len(b), 1e-12, self.robot
        v0, w0 = float(u_ref[0]), float(u_ref[1])
        in_box = r.v_min - tol <= v0 <= r.v_max + tol and abs(w0) <= r.omega_max + tol
        if in_box and all(g0 * v0 + g1 * w0 >= c - tol for (g0, g1), c in zip(G, b)):
            # The unconstrained minimum is feasible: it is the answer.
            return CBFResult(v0, w0, False, h_min, (), True, np.zeros(m))
        if self.config.solver == "exact":
            u, z, feasible = self._solve_exact(con, u_ref)
        else:
            u, z, feasible = self._solve(con, u_ref)
        v1, w1 = float(u[0]), float(u[1])
        active = tuple(
            lab for lab, (g0, g1), c in zip(con.labels, G, b) if g0 * v1 + g1 * w1 - c <= 1e-7
        )
        changed = max(abs(v1 - v0), abs(w1 - w0)) > CHANGED
        return CBFResult(v1, w1, changed, h_min, active, feasible, z[:m], z[m : m + 4])

    def _solve_exact(
        self, con: Constraints, u_ref: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], bool]:
        """The QP by enumeration: in ``z = W^(1/2) (u - u_ref)`` it is the point of least
        norm in a polygon of half-planes, which lies on a side (the projection of 0 onto
        one row's line) or at a vertex (two rows' lines meeting). The answer is one of these
        candidates and no feasible candidate has a smaller norm, so the least-norm feasible
        candidate is the answer: exact but for rounding. Scalar Python (a handful of rows:
        faster than array calls). Infeasible: :meth:`_solve`."""
        m = len(con.b)
        rw0, rw1 = float(self._root_w[0]), float(self._root_w[1])
        u0, u1 = float(u_ref[0]), float(u_ref[1])
        rows: list[tuple[float, float, float, float]] = []  # unit gx, gy, c, |g|
        for (g0, g1), c in zip(
            [*con.G.tolist(), *self._box_g.tolist()], [*con.b.tolist(), *self._box_c.tolist()]
        ):
            gx, gy = g0 / rw0, g1 / rw1
            nrm = math.hypot(gx, gy)
            rows.append((gx / nrm, gy / nrm, (c - g0 * u0 - g1 * u1) / nrm, nrm))

        def feasible(zx: float, zy: float) -> bool:
            return all(gx * zx + gy * zy >= c - EXACT_TOL for gx, gy, c, _ in rows)

        best: tuple[float, float] | None = None
        best_n, best_rows = math.inf, (-1, -1)
        for i, (gx, gy, c, _) in enumerate(rows):
            if c > 0.0 and c * c < best_n and feasible(c * gx, c * gy):
                best, best_n, best_rows = (c * gx, c * gy), c * c, (i, -1)
        k = len(rows)
        for i in range(k):
            ax, ay, ac, _ = rows[i]
            for j in range(i + 1, k):
                bx, by, bc, _ = rows[j]
                det = ax * by - ay * bx
                if abs(det) <= 1e-12:
                    continue
                zx, zy = (ac * by - bc * ay) / det, (ax * bc - bx * ac) / det
                n = zx * zx + zy * zy
                if n < best_n and feasible(zx, zy):
                    best, best_n, best_rows = (zx, zy), n, (i, j)
        if best is None:
            return self._solve(con, u_ref)
        zx, zy = best
        # Multipliers of 2 z = sum lam_i g_i (g the rows in z, unnormalised).
        lam = np.zeros(k)
        i, j = best_rows
        if j < 0:
            lam[i] = 2.0 * rows[i][2] / rows[i][3]
        else:
            ax, ay, _, an = rows[i]
            bx, by, _, bn = rows[j]
            det = ax * by - ay * bx
            li, lj = (2 * zx * by - 2 * zy * bx) / det, (ax * 2 * zy - ay * 2 * zx) / det
            if li >= -1e-9 and lj >= -1e-9:
                lam[i], lam[j] = max(li, 0.0) / an, max(lj, 0.0) / bn
            else:  # a degenerate vertex (three lines through it): the active rows' NNLS
                from scipy.optimize import nnls  # type: ignore[import-untyped,unused-ignore]

                act = [
                    t for t, (gx, gy, c, _) in enumerate(rows) if abs(gx * zx + gy * zy - c) <= 1e-9
                ]
                g = np.array([[rows[t][0] * rows[t][3], rows[t][1] * rows[t][3]] for t in act])
                lam[act] = nnls(g.T, np.array([2 * zx, 2 * zy]))[0]
        u = np.array([u0 + zx / rw0, u1 + zy / rw1])
        return u, lam[: m + 4], True

    def _solve(
        self, con: Constraints, u_ref: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], bool]:
        """Clarabel on the QP; with one slack on the barrier rows if it is infeasible.
        Returns the command, the multipliers of the barrier and box rows and whether it was
        feasible."""
        w = self.weights
        q = -2.0 * w * u_ref
        m = len(con.b)
        # Clarabel's form: A u + s = b, s >= 0; a barrier row G u >= b is -G u <= -b.
        A = np.vstack([-con.G, self._box_A])
        rhs = np.concatenate([-con.b, self._box_b])
        cones = [clarabel.NonnegativeConeT(m + 4)]
        sol = clarabel.DefaultSolver(
            self._P, q, sp.csc_matrix(A), rhs, cones, self._settings
        ).solve()
        if str(sol.status) in ("Solved", "AlmostSolved"):
            return np.asarray(sol.x)[:2], np.asarray(sol.z), True
        # Too late for every barrier: the least violation (slack zeta >= 0 on each row).
        A3 = np.zeros((m + 5, 3))
        A3[:m, :2], A3[:m, 2] = -con.G, -1.0
        A3[m : m + 4, :2] = self._box_A
        A3[m + 4, 2] = -1.0
        rhs3 = np.concatenate([-con.b, self._box_b, [0.0]])
        q3 = np.concatenate([q, [SLACK_WEIGHT]])
        sol = clarabel.DefaultSolver(
            self._P3,
            q3,
            sp.csc_matrix(A3),
            rhs3,
            [clarabel.NonnegativeConeT(m + 5)],
            self._settings,
        ).solve()
        x = np.asarray(sol.x)
        if not np.isfinite(x).all() or str(sol.status) not in ("Solved", "AlmostSolved"):
            # Not expected for a box and one slack: stop.
            return np.zeros(2), np.zeros(m + 4), False
        return x[:2], np.asarray(sol.z), False
