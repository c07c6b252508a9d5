"""The treadmill: a belt link on two prismatic joints (along x and y), driven at set speeds.

The belt's surface (z = 0) moves towards -x at ``speed`` [m/s] under velocity control, so
it drags what rests on it by friction (a teleported static plane would not). With
``TreadmillParams.lateral_follow`` (the default) the belt also moves sideways, as an
omnidirectional treadmill's does (the Infinadeck, the Torus treadmill, the CyberWalk
platform): a second prismatic joint carries the belt along y, its surface moving towards
-y at ``lateral_speed`` [m/s]. Without it the belt has only the x joint: a plain 1-D
treadmill. Each axis is a :class:`BeltAxis`; both run the same code.

When the belt has moved ``wrap_distance`` from its centre along an axis it is put back by
``2 * wrap_distance`` along that axis with its velocity unchanged; the surface is flat
everywhere under the walker, so a foot standing on it sees no jump in surface velocity.
``travel`` counts the belt's unwrapped displacement, so positions can be expressed in the
belt's own frame.

Belt speed is set (``set_speed``) or, under the belt-speed law (:meth:`Treadmill.control`,
``belt_mode="match"`` in :class:`~toe_env.bullet.walk.TreadmillWalk`), driven by the
walker's position on the treadmill, as an auto-paced treadmill does: every
``control_period``, on each axis, the belt accelerates by

    a = omega**2 * x + 2 * zeta * omega * v_f,   |a| <= max_acceleration,

where x [m] is the hip's position along that axis (0 = the treadmill's centre, + ahead or
to the walker's left), v_f [m/s] its velocity over the treadmill frame along the axis,
low-pass filtered with time constant ``velocity_filter_time``, omega =
``centring_frequency`` and zeta = ``centring_damping``. The walker's velocity over the
frame is its speed over the belt minus the belt speed, so while the acceleration bound is
not reached its position obeys x'' + 2 zeta omega x' + omega**2 x = (the walker's own
change of speed): the belt takes on the walker's mean speed and brings it back to the
centre, without ever accelerating faster than ``max_acceleration`` (a real treadmill
motor's limit, per axis) or running faster than ``max_speed``. The same numbers serve both
axes. No Gymnasium here.
"""

from __future__ import annotations

import math

from toe_env.bullet.params import TreadmillParams
from toe_env.bullet.sim import BulletSim

#: Belt speeds a belt axis accepts [m/s], either way.
SPEED_LIMIT = 5.0


class BeltAxis:
    """One driven axis of the belt: a prismatic joint of the treadmill body under velocity
    control, its wrap and its state of the belt-speed law.

    ``speed`` [m/s] is positive when the surface moves towards the axis's negative
    direction (against the walking direction on x, towards the walker's right on y);
    ``travel`` [m] is the belt's unwrapped displacement that way.
    """

    def __init__(self, sim: BulletSim, uid: int, joint: int, name: str, params: TreadmillParams,
                 filter_time: float):
        self.sim = sim
        self.filter_time = float(filter_time)
        """Time constant [s] of the low-pass filter on the hip's velocity along this axis."""
        self.uid = uid
        self.joint = joint
        self.name = name
        self.params = params
        self.speed = 0.0
        self.travel = 0.0
        self.wraps = 0
        self._offset = 0.0
        self._v_filtered = 0.0

    def reset(self, speed: float) -> None:
        """Belt back to its centre on this axis, moving at ``speed`` [m/s]."""
        self.travel = 0.0
        self.wraps = 0
        self._offset = 0.0
        self.set_speed(speed, reset=True)

    def set_speed(self, speed: float, reset: bool = False) -> None:
        if not math.isfinite(speed) or abs(speed) > SPEED_LIMIT:
            raise ValueError(f"belt speed along {self.name} {speed!r} m/s is outside its valid range"
                             f" [-{SPEED_LIMIT:g}, {SPEED_LIMIT:g}] m/s")
        self.speed = float(speed)
        c = self.sim.client
        if reset:
            c.resetJointState(self.uid, self.joint, 0.0, -self.speed)
        c.setJointMotorControl2(self.uid, self.joint, c.VELOCITY_CONTROL, targetVelocity=-self.speed,
                                force=self.params.max_drive_force)

    def update(self, q: float, v: float) -> None:
        """Wrap the belt back if it has gone ``wrap_distance`` from its centre; ``q`` [m] and
        ``v`` [m/s] are the joint's position and velocity now."""
        w = self.params.wrap_distance
        if q < -w or q > w:
            jump = -2 * w if q > w else 2 * w
            self.sim.client.resetJointState(self.uid, self.joint, q + jump, v)
            self._offset -= jump
            self.wraps += 1
            q += jump
        self.travel = -(q + self._offset)

    def start_control(self, hip_v: float) -> None:
        """Start the belt-speed law from the hip's velocity over the treadmill [m/s]."""
        self._v_filtered = float(hip_v)

    def control(self, hip_pos: float, hip_v: float) -> None:
        """One update of the belt-speed law from the hip's position [m] and velocity [m/s]
        along this axis of the treadmill frame."""
        p = self.params
        t = p.control_period
        if self.filter_time > 0:
            self._v_filtered += min(1.0, t / self.filter_time) * (hip_v - self._v_filtered)
        else:
            self._v_filtered = hip_v
        w, z = p.centring_frequency, p.centring_damping
        a = w * w * hip_pos + 2.0 * z * w * self._v_filtered
        a = min(max(a, -p.max_acceleration), p.max_acceleration)
        self.set_speed(min(max(self.speed + a * t, -p.max_speed), p.max_speed))


class Treadmill:
    """The treadmill body in ``sim``: the belt's x axis (:attr:`along`) and, with
    ``params.lateral_follow``, its y axis (:attr:`across`; ``None`` on a 1-D belt).
    ``speed`` [m/s] is positive when the belt surface moves towards -x (against the
    walking direction), ``lateral_speed`` [m/s] when it moves towards -y."""

    def __init__(self, sim: BulletSim, params: TreadmillParams | None = None, text: str | None = None):
        self.sim = sim
        self.params = params or TreadmillParams()
        self.body = sim.load("treadmill.urdf", text=text, fixed_base=True)
        self.uid = self.body.uid
        self.belt_link = self.body.link("belt")
        self.slide = self.body.joint("belt_slide")
        self.along = BeltAxis(sim, self.uid, self.slide, "x", self.params,
                              self.params.velocity_filter_time)
        self.lateral_slide: int | None = None
        self.across: BeltAxis | None = None
        if self.params.lateral_follow:
            self.lateral_slide = self.body.joint("belt_slide_lateral")
            self.across = BeltAxis(sim, self.uid, self.lateral_slide, "y", self.params,
                                   self.params.lateral_velocity_filter_time)
        self.axes = tuple(a for a in (self.along, self.across) if a is not None)
        self._joints = [a.joint for a in self.axes]
        c = sim.client
        for link in range(-1, c.getNumJoints(self.uid)):
            c.changeDynamics(self.uid, link, lateralFriction=self.params.friction, restitution=0.0,
                             rollingFriction=0.0, spinningFriction=0.0,
                             linearDamping=0.0, angularDamping=0.0)
        self.reset(0.0)

    # ---- the x axis's state, as before there was a y axis ----------------------------
    @property
    def speed(self) -> float:
        """Belt speed along x [m/s] (+: surface towards -x)."""
        return self.along.speed

    @property
    def travel(self) -> float:
        """The belt's unwrapped displacement towards -x [m]."""
        return self.along.travel

    @property
    def wraps(self) -> int:
        """Wraps of the belt along x so far."""
        return self.along.wraps

    @property
    def lateral_speed(self) -> float:
        """Belt speed along y [m/s] (+: surface towards -y); 0 on a 1-D belt."""
        return self.across.speed if self.across is not None else 0.0

    @property
    def lateral_travel(self) -> float:
        """The belt's unwrapped displacement towards -y [m]; 0 on a 1-D belt."""
        return self.across.travel if self.across is not None else 0.0

    def surface_velocity(self) -> tuple[float, float, float]:
        """Velocity of the belt's surface in the treadmill frame [m/s] (x, y, z)."""
        return (-self.speed, -self.lateral_speed, 0.0)

    def reset(self, speed: float) -> None:
        """Belt back to its centre, moving at ``speed`` [m/s] along x and at rest along y."""
        self.along.reset(speed)
        if self.across is not None:
            self.across.reset(0.0)

    def set_speed(self, speed: float, reset: bool = False) -> None:
        """Set the belt speed along x [m/s]."""
        self.along.set_speed(speed, reset=reset)

    def update(self) -> None:
        """Wrap the belt back on each axis where it has gone ``wrap_distance`` from its
        centre."""
        for axis, (q, v, *_) in zip(self.axes, self.sim.get_joint_states(self.uid, self._joints),
                                    strict=True):
            axis.update(q, v)

    def belt_x(self, world_x: float) -> float:
        """x of a world point in the belt's frame (the frame moving with the surface) [m]."""
        return world_x + self.travel

    def start_control(self, hip_vx: float, hip_vy: float = 0.0) -> None:
        """Start the belt-speed law from the hip's velocity over the treadmill [m/s]
        (``hip_vy`` is used only by a belt with a lateral axis)."""
        for axis, v in zip(self.axes, (hip_vx, hip_vy), strict=False):
            axis.start_control(v)

    def control(self, hip_x: float, hip_vx: float, hip_y: float = 0.0, hip_vy: float = 0.0) -> None:
        """One update of the belt-speed law (call every ``control_period`` seconds) from the
        hip's position [m] and velocity [m/s] in the treadmill frame, on each of the belt's
        axes (``hip_y``, ``hip_vy`` only on a belt with a lateral axis)."""
        if not all(math.isfinite(v) for v in (hip_x, hip_vx, hip_y, hip_vy)):
            return  # the walk is diverging; the fall check ends it
        for axis, (pos, vel) in zip(self.axes, ((hip_x, hip_vx), (hip_y, hip_vy)), strict=False):
            axis.control(pos, vel)
