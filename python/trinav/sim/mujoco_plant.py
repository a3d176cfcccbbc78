"""The robot simulated in MuJoCo: a rigid differential drive rolling on a floor among the
world's obstacles (``pip install "trinav[mujoco]"``; headless, nothing is rendered).

The model is MJCF generated from the :class:`~trinav.robot.Robot` (its size, wheels and
motors; :func:`mjcf` returns the text) and the :class:`~trinav.planning.world.World`:

* **Body**: a chassis on a free joint whose origin is the midpoint of the wheel axle (the
  robot's position), a cylinder of ``robot.radius`` (or, with a footprint, the footprint's
  convex prism) that touches obstacles and never the floor.
* **Wheels**: two cylinders of ``robot.wheel_radius`` on hinge joints at ``+-wheel_base / 2``
  beside the axle midpoint, with friction against the floor, and a frictionless sphere caster
  (``condim=1``) behind the axle. The chassis' centre of mass lies between the axle and the
  caster, so the robot rests on three points.
* **Motors**: each wheel has a velocity actuator (a servo of torque ``k (c - w)``) fed the
  wheel command of the PID's motor signals, mixed and saturated as
  :func:`~trinav.sim.plant.mix` does for :class:`~trinav.sim.plant.DifferentialDrive`:
  ``c = u * max_wheel_speed``. The robot's yaw inertia about the axle midpoint is set to
  ``M (wheel_base / 2)^2`` (``M`` its whole mass; the chassis' own inertia makes up the
  difference), so that a wheel meets the same inertia ``I = I_w + M r^2 / 2`` whether the
  wheels drive together or turn against each other, and the gain is ``k = I / motor_tau``
  (:func:`wheel_servo_gain`): as long as the wheels do not slip, each one's speed follows
  ``dw/dt = (c - w) / motor_tau``, :class:`DifferentialDrive`'s motor. Where the command asks
  for more than the floor's friction gives, the wheels slip, which that plant does not
  model.
* **Obstacles** (static geoms of the world body): circles as vertical cylinders; convex
  polygons as prisms (a mesh of the polygon at two heights, whose convex hull MuJoCo
  collides with; :class:`World` admits convex polygons only, so a non-convex obstacle arrives
  already cut into convex pieces); axis-aligned boxes (grid maps) as boxes; walls (segments
  of zero thickness) as boxes :data:`WALL_HALF_THICKNESS` thick on either side of the
  segment; the bounds as four boxes whose inner faces are the bounds.

**Collision**: MuJoCo reports the chassis' contacts with obstacles closer than
:attr:`MujocoPlantConfig.contact_margin` but lets them act only on penetration (the
chassis' geom has ``margin="0"`` and ``gap`` the contact margin: contacts up to
``margin + gap`` are detected, those beyond ``margin`` are excluded from the solver). The
robot collides at the first physics step at whose start such a contact's distance is
negative; it stops there (the state of that instant, velocities zero),
:attr:`MujocoPlant.collision` records when and where, with the clearance measured on the
exact geometry (``world.distance`` minus the radius, or the footprint distance). Later
steps only advance the clock. Walls are thicker than the World's: a contact with one is
reported up to :data:`WALL_HALF_THICKNESS` early. Movers are not in the model (the
navigator checks them against the logged states).

**Odometry**: :attr:`MujocoPlant.wheel_speeds` are the hinge joints' velocities (rad/s) and
:attr:`MujocoPlant.wheel_angles` their angles (rad), what wheel encoders measure;
:func:`wheel_odometry` turns the speeds into ``(v, omega)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import finite_pair, positive
from ..errors import InvalidInputError, TrinavError
from ..kinematics import wrap_angle
from ..planning.world import World
from ..robot import Robot
from .plant import MAX_STEP, Collision, PlantBase, mix, start_state

if TYPE_CHECKING:
    import mujoco

__all__ = [
    "MujocoPlantConfig",
    "MujocoPlant",
    "MujocoUnavailableError",
    "mjcf",
    "wheel_odometry",
    "WALL_HALF_THICKNESS",
]

#: Half the thickness (m) of the box that stands for a wall (a segment of zero thickness).
WALL_HALF_THICKNESS = 1e-3
#: Thickness (m) of the boxes beyond the bounds.
BOUND_THICKNESS = 1.0
#: Height (m) of the obstacles and half the height of the chassis, which spans the axle's
#: height +- this.
OBSTACLE_HEIGHT = 1.0
CHASSIS_HALF_HEIGHT = 0.05
#: The caster's radius as a fraction of the wheel radius, and its distance behind the axle
#: as a fraction of the robot's inscribed radius (the caster stays inside the outline).
CASTER_RADIUS = 0.5
CASTER_BACK = 0.6
#: Width (m) of a wheel: narrow, as MuJoCo's cylinder meets the floor at both rims, and
#: the rims of a wide wheel scrub when the robot turns (a torque the kinematic model lacks).
WHEEL_WIDTH = 0.004
#: Seconds the model settles at rest when built (its resting height and tilt are the pose
#: of every reset).
SETTLE_TIME = 0.5
# Collision classes (contype / conaffinity bits): the floor meets the wheels and the
# caster, the obstacles meet the chassis, nothing else meets.
_FLOOR, _OBSTACLE = 1, 2


class MujocoUnavailableError(TrinavError, ImportError):
    """MuJoCo does not import (``pip install "trinav[mujoco]"``)."""


@dataclass(frozen=True)
class MujocoPlantConfig:
    """Simulation settings of :class:`MujocoPlant` (SI units); the robot's size, wheels and
    motors come from its :class:`~trinav.robot.Robot`. The masses exist only in this model:
    with the wheels servoed to their lagged commands they decide how hard the wheels push
    on the floor, not how fast they turn."""

    timestep: float = 0.002
    """MuJoCo's physics step (s); a control step of ``dt`` takes ``round(dt / timestep)``
    of them (``dt`` must be a whole multiple)."""
    contact_margin: float = 0.01
    """Distance (m) within which the chassis' contacts with obstacles are reported
    (:attr:`MujocoPlant.contact_distance`); they act and count as a collision from 0 on."""
    body_mass: float = 10.0
    """Mass (kg) of the chassis (the caster's included)."""
    wheel_mass: float = 0.5
    """Mass (kg) of each wheel."""
    wheel_friction: float = 1.0
    """Sliding friction coefficient of the wheels on the floor."""

    def __post_init__(self) -> None:
        for name in (
            "timestep",
            "contact_margin",
            "body_mass",
            "wheel_mass",
            "wheel_friction",
        ):
            object.__setattr__(self, name, positive(name, getattr(self, name)))
        if self.timestep > 0.01:
            raise InvalidInputError(f"timestep must be <= 0.01 s, got {self.timestep}")

    kind = "mujoco"
    """The :class:`~trinav.sim.plants.PlantKind` value of this plant."""

    def build(
        self, *, robot: Robot | None = None, world: World | None = None, seed: Any = 0
    ) -> MujocoPlant:
        """A :class:`MujocoPlant` of `robot` in `world` (`seed` is accepted for the
        :class:`~trinav.sim.plants.Plant` interface; the model has no noise)."""
        del seed
        return MujocoPlant(self, robot=robot, world=world)


def _import_mujoco() -> Any:
    try:
        import mujoco
    except ImportError as exc:
        raise MujocoUnavailableError(
            f'the MuJoCo plant needs mujoco: pip install "trinav[mujoco]" ({exc})'
        ) from exc
    return mujoco


def wheel_servo_gain(robot: Robot, config: MujocoPlantConfig) -> float:
    """The velocity servo gain (N m s/rad) of a wheel: the inertia a wheel drives (its own
    spin and its half of the robot's mass, ``I_w + M r^2 / 2``) over ``robot.motor_tau``,
    so that without slip its speed follows the command with that time constant."""
    r = robot.wheel_radius
    total = config.body_mass + 2 * config.wheel_mass
    spin = config.wheel_mass * r**2 / 2
    return (spin + total * r**2 / 2) / robot.motor_tau


def wheel_odometry(wheel_speeds: ArrayLike, robot: Robot) -> tuple[float, float]:
    """``(v, omega)`` (m/s, rad/s) of wheel angular speeds ``(left, right)`` (rad/s):
    ``v = r (w_R + w_L) / 2``, ``omega = r (w_R - w_L) / wheel_base`` (no slip assumed)."""
    wl, wr = finite_pair("wheel_speeds", wheel_speeds, ("left", "right"))
    r = robot.wheel_radius
    return r * (wr + wl) / 2.0, r * (wr - wl) / robot.wheel_base


def _f(*values: float) -> str:
    return " ".join(repr(float(v)) for v in values)


def mjcf(robot: Robot, world: World | None, config: MujocoPlantConfig | None = None) -> str:
    """The MJCF text of `robot` in `world` (None: an empty floor) under `config` (see the
    module docs for the model)."""
    cfg = config if config is not None else MujocoPlantConfig()
    r, half_base = robot.wheel_radius, robot.wheel_base / 2.0
    hz = CHASSIS_HALF_HEIGHT
    rc = CASTER_RADIUS * r
    xc = -CASTER_BACK * robot.inscribed_radius
    mc, mw = cfg.body_mass, cfg.wheel_mass
    total = mc + 2 * mw
    d_com = xc / 4  # a quarter of the way to the caster: the wheels carry most of the weight
    # The yaw inertia of the whole robot about the axle midpoint is total * (L / 2)^2: a
    # wheel then meets the same inertia whether the wheels turn together (driving) or
    # against each other (turning), and a velocity servo of gain inertia / motor_tau is the
    # motor lag of both (see the module docs).
    wheel_yaw = mw * (3 * r**2 + WHEEL_WIDTH**2) / 12
    chassis_z = total * half_base**2 - mc * d_com**2 - 2 * (wheel_yaw + mw * half_base**2)
    chassis_z = max(chassis_z, 1e-6 * mc * robot.radius**2)
    pitch = mc * (3 * robot.radius**2 + 4 * hz**2) / 12
    inertia = _f(pitch, pitch, chassis_z)
    gain = _f(wheel_servo_gain(robot, cfg))
    margin = _f(cfg.contact_margin)
    assets: list[str] = []
    if robot.footprint is None:
        chassis = f'type="cylinder" size="{_f(robot.radius, hz)}"'
    else:
        verts = [(*p, z) for z in (-hz, hz) for p in robot.footprint]
        assets.append(f'<mesh name="footprint" vertex="{_f(*np.ravel(verts))}"/>')
        chassis = 'type="mesh" mesh="footprint"'
    wheel_rows = []
    for name, side in (("left", 1.0), ("right", -1.0)):
        wheel_rows.append(
            f'<body name="{name}_wheel" pos="{_f(0, side * half_base, 0)}">'
            f'<joint name="{name}" type="hinge" axis="0 1 0"/>'
            f'<geom name="{name}_wheel" type="cylinder" size="{_f(r, WHEEL_WIDTH / 2)}" '
            f'zaxis="0 1 0" condim="3" mass="{_f(cfg.wheel_mass)}" contype="0" '
            f'conaffinity="{_FLOOR}" '
            f'friction="{_f(cfg.wheel_friction, 0.005, 0.0001)}"/></body>'
        )
    actuators = [f'<velocity name="{n}" joint="{n}" kv="{gain}"/>' for n in ("left", "right")]
    static = _obstacle_geoms(world, assets)
    return f"""<mujoco model="trinav">
<compiler angle="radian" autolimits="true"/>
<option timestep="{_f(cfg.timestep)}" integrator="implicitfast"/>
<asset>{"".join(assets)}</asset>
<default><geom contype="0" conaffinity="0"/></default>
<worldbody>
<geom name="floor" type="plane" size="0 0 1" condim="1" friction="0 0 0"
 contype="{_FLOOR}" conaffinity="0"/>
{static}
<body name="chassis" pos="{_f(0, 0, r)}">
<freejoint name="base"/>
<inertial pos="{_f(d_com, 0, 0)}" mass="{_f(mc)}" diaginertia="{inertia}"/>
<geom name="chassis" {chassis} contype="0" conaffinity="{_OBSTACLE}"
 margin="0" gap="{margin}"/>
<geom name="caster" type="sphere" size="{_f(rc)}" pos="{_f(xc, 0, rc - r)}" condim="1"
 contype="0" conaffinity="{_FLOOR}"/>
{"".join(wheel_rows)}
</body>
</worldbody>
<actuator>{"".join(actuators)}</actuator>
</mujoco>
"""


def _obstacle_geoms(world: World | None, assets: list[str]) -> str:
    """The world's obstacles and bounds as static geoms (polygon meshes go to `assets`)."""
    if world is None:
        return ""
    h = OBSTACLE_HEIGHT / 2
    obstacle = f'contype="{_OBSTACLE}" conaffinity="0"'
    rows = []

    def box(cx: float, cy: float, hx: float, hy: float, yaw: float = 0.0) -> None:
        rows.append(
            f'<geom type="box" pos="{_f(cx, cy, h)}" size="{_f(hx, hy, h)}" '
            f'euler="{_f(0, 0, yaw)}" {obstacle}/>'
        )

    for x, y, rad in world.circles:
        rows.append(f'<geom type="cylinder" pos="{_f(x, y, h)}" size="{_f(rad, h)}" {obstacle}/>')
    for i, poly in enumerate(world.polygons):
        verts = [(*p, z) for z in (0.0, OBSTACLE_HEIGHT) for p in poly]
        assets.append(f'<mesh name="polygon{i}" vertex="{_f(*np.ravel(verts))}"/>')
        rows.append(f'<geom type="mesh" mesh="polygon{i}" {obstacle}/>')
    for x0, x1, y0, y1 in world.boxes:
        box((x0 + x1) / 2, (y0 + y1) / 2, (x1 - x0) / 2, (y1 - y0) / 2)
    for x0, y0, x1, y1 in world.walls:
        length = math.hypot(x1 - x0, y1 - y0)
        yaw = math.atan2(y1 - y0, x1 - x0)
        # A point wall is a square of the thickness.
        box(
            (x0 + x1) / 2,
            (y0 + y1) / 2,
            max(length / 2, WALL_HALF_THICKNESS),
            WALL_HALF_THICKNESS,
            yaw,
        )
    xmin, xmax, ymin, ymax = world.bounds
    t = BOUND_THICKNESS
    cx, cy, hx, hy = (xmin + xmax) / 2, (ymin + ymax) / 2, (xmax - xmin) / 2, (ymax - ymin) / 2
    box(xmin - t / 2, cy, t / 2, hy + t)
    box(xmax + t / 2, cy, t / 2, hy + t)
    box(cx, ymin - t / 2, hx + t, t / 2)
    box(cx, ymax + t / 2, hx + t, t / 2)
    return "\n".join(rows)


class MujocoPlant(PlantBase):
    """A differential-drive robot simulated by MuJoCo (see the module docs for the model).

    The same interface as :class:`~trinav.sim.plant.DifferentialDrive`:
    ``plant.step((u_forward, u_turn), dt)`` holds the motor signals for `dt` seconds and
    returns the true state ``(x, y, theta, v, omega)`` (the chassis' pose and the velocity
    of the axle midpoint: ``v`` along the heading, ``omega`` about the vertical). The world
    is the one given here; passing another to :meth:`step` rebuilds the model for it.
    """

    def __init__(
        self,
        config: MujocoPlantConfig | None = None,
        *,
        robot: Robot | None = None,
        world: World | None = None,
        state: ArrayLike | None = None,
    ):
        self.config = config if config is not None else MujocoPlantConfig()
        if not isinstance(self.config, MujocoPlantConfig):
            raise InvalidInputError(
                f"config must be a MujocoPlantConfig, got {type(config).__name__}"
            )
        self._set_robot(robot)
        self._mj = _import_mujoco()
        self._build(world)
        self.reset(state)

    def _build(self, world: World | None) -> None:
        if world is not None and not isinstance(world, World):
            raise InvalidInputError(f"world must be a trinav.World, got {type(world).__name__}")
        mj = self._mj
        self.world = world
        self.xml = mjcf(self.robot, world, self.config)
        """The MJCF text of the model."""
        self.model: mujoco.MjModel = mj.MjModel.from_xml_string(self.xml)
        self.data: mujoco.MjData = mj.MjData(self.model)
        m = self.model
        self._chassis = mj.mj_name2id(m, mj.mjtObj.mjOBJ_GEOM, "chassis")
        self._wheel_dof = [
            int(m.jnt_dofadr[mj.mj_name2id(m, mj.mjtObj.mjOBJ_JOINT, n)]) for n in ("left", "right")
        ]
        self._wheel_qpos = [
            int(m.jnt_qposadr[mj.mj_name2id(m, mj.mjtObj.mjOBJ_JOINT, n)])
            for n in ("left", "right")
        ]
        # Settle at rest once: the resting height and tilt are every reset's.
        d = self.data
        mj.mj_resetData(m, d)
        mj.mj_step(m, d, nstep=max(1, round(SETTLE_TIME / self.config.timestep)))
        self._rest_z = float(d.qpos[2])
        self._rest_quat = d.qpos[3:7].copy()

    # --- state ----------------------------------------------------------------------------

    def reset(self, state: ArrayLike | None = None, *, seed: Any = None) -> NDArray[np.float64]:
        """Put the robot at `state` ``(x, y, theta, v, omega)`` (default: origin, at rest) on
        the floor, time 0, not collided, the wheels turning at the speeds of ``v, omega``.
        Returns the state (`seed` is accepted for the interface)."""
        del seed
        x, y, th, v, w = start_state(state)
        mj, m, d = self._mj, self.model, self.data
        mj.mj_resetData(m, d)
        yaw = np.array([math.cos(th / 2), 0.0, 0.0, math.sin(th / 2)])
        quat = np.empty(4)
        mj.mju_mulQuat(quat, yaw, self._rest_quat)
        d.qpos[:3] = (x, y, self._rest_z)
        d.qpos[3:7] = quat
        wheels = self._wheels_for(v, w)
        d.qvel[:6] = (v * math.cos(th), v * math.sin(th), 0.0, 0.0, 0.0, w)
        d.qvel[self._wheel_dof] = wheels
        mj.mj_forward(m, d)
        self._restart()
        self._contact: float | None = self._nearest_contact()
        return self.state

    @property
    def state(self) -> NDArray[np.float64]:
        """``(x, y, theta, v, omega)`` (m, m, rad, m/s, rad/s), a new array."""
        q, qd = self.data.qpos, self.data.qvel
        th = _heading(q)
        v = float(qd[0]) * math.cos(th) + float(qd[1]) * math.sin(th)
        return np.array([float(q[0]), float(q[1]), th, v, float(qd[5])])

    @property
    def pose(self) -> tuple[float, float, float]:
        """``(x, y, theta)``."""
        q = self.data.qpos
        return float(q[0]), float(q[1]), _heading(q)

    @property
    def wheel_speeds(self) -> tuple[float, float]:
        """Angular speeds ``(left, right)`` (rad/s) of the wheel joints (odometry)."""
        qd = self.data.qvel
        return float(qd[self._wheel_dof[0]]), float(qd[self._wheel_dof[1]])

    @property
    def wheel_angles(self) -> tuple[float, float]:
        """Angles ``(left, right)`` (rad) the wheel joints turned since the reset (encoders)."""
        q = self.data.qpos
        return float(q[self._wheel_qpos[0]]), float(q[self._wheel_qpos[1]])

    @property
    def contact_distance(self) -> float | None:
        """The smallest distance (m) MuJoCo reported between the chassis and an obstacle at
        the start of the last physics step (negative: penetration), None when nothing was
        within :attr:`MujocoPlantConfig.contact_margin`."""
        return self._contact

    # --- simulation -----------------------------------------------------------------------

    def _nearest_contact(self) -> float | None:
        d = self.data
        if d.ncon == 0:
            return None
        geoms = d.contact.geom
        mine = (geoms[:, 0] == self._chassis) | (geoms[:, 1] == self._chassis)
        if not mine.any():
            return None
        # Some of MuJoCo's colliders return contacts a little beyond the margin too.
        nearest = float(d.contact.dist[mine].min())
        return nearest if nearest < self.config.contact_margin else None

    def step(
        self, motor_signals: ArrayLike, dt: float, world: World | None = None
    ) -> NDArray[np.float64]:
        """Hold `motor_signals` ``(u_forward, u_turn)`` (clipped to [-1, 1]) for `dt` seconds
        (a whole number of physics steps) and return the new state; stop at the first
        contact with an obstacle. A `world` other than the plant's rebuilds the model for it
        (the state is kept)."""
        uf, ut = finite_pair("motor_signals", motor_signals, ("u_forward", "u_turn"))
        dt = positive("dt", dt)
        if dt > MAX_STEP:
            raise InvalidInputError(f"dt must be <= {MAX_STEP} s per step, got {dt}")
        n = round(dt / self.config.timestep)
        if n < 1 or abs(n * self.config.timestep - dt) > 1e-9 * dt:
            raise InvalidInputError(
                f"dt must be a whole multiple of the MuJoCo timestep {self.config.timestep} s, "
                f"got {dt}"
            )
        if world is not None and world is not self.world:
            self._rebuild(world)
        if self._collision is not None:
            self._time += dt
            return self.state
        mj, m, d = self._mj, self.model, self.data
        ul, ur = mix(uf, ut)
        self._wheel_commands = (ul, ur)
        d.ctrl[:] = (ul * self.robot.max_wheel_speed, ur * self.robot.max_wheel_speed)
        h = self.config.timestep
        qpos, qvel = d.qpos.copy(), d.qvel.copy()
        for k in range(n):
            qpos[:], qvel[:] = d.qpos, d.qvel
            mj.mj_step(m, d)
            # The contacts just computed are those of the step's start.
            self._contact = self._nearest_contact()
            if self._contact is not None and self._contact < 0.0:
                self._collide(self._time + k * h, qpos, qvel)
                break
        self._time += dt
        return self.state

    def _rebuild(self, world: World) -> None:
        """The model of `world`, the robot where it is (at rest if it had collided)."""
        state, t, hit = self.state, self._time, self._collision
        self._build(world)
        self.reset(state)
        self._time, self._collision = t, hit

    def _collide(self, t: float, qpos: NDArray[np.float64], qvel: NDArray[np.float64]) -> None:
        """Stop at time `t` where the contact was seen (`qpos`, `qvel` of then)."""
        mj, m, d = self._mj, self.model, self.data
        d.qpos[:], d.qvel[:] = qpos, qvel
        mj.mj_forward(m, d)
        hit = self.state
        hit.setflags(write=False)
        rb, world = self.robot, self.world
        assert world is not None  # contacts need obstacles
        if rb.footprint is None:
            clearance = float(world.distance(hit[:2])) - rb.radius
        else:
            clearance = float(world.footprint_distance(hit[:3], rb.footprint))
        self._collision = Collision(time=t, state=hit, clearance=clearance)
        d.qvel[:] = 0.0
        mj.mj_forward(m, d)


def _heading(q: NDArray[np.float64]) -> float:
    """The heading (rad) of the body x axis of the free joint's quaternion ``q[3:7]``
    (projected on the floor)."""
    w, x, y, z = (float(c) for c in q[3:7])
    return wrap_angle(math.atan2(2.0 * (x * y + w * z), 1.0 - 2.0 * (y * y + z * z)))
