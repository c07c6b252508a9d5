"""The treadmill: a belt link on a prismatic joint, driven at a set speed.

The belt's surface (z = 0) moves towards -x at ``speed`` [m/s] under velocity control, so
it drags what rests on it by friction (a teleported static plane would not). When the
belt has moved ``wrap_distance`` from its centre it is put back by ``2 * wrap_distance``
with its velocity unchanged; the surface is flat everywhere under the walker, so a foot
standing on it sees no jump in surface velocity. ``travel`` counts the belt's unwrapped
displacement, so positions can be expressed in the belt's own frame.

Belt speed is set (``set_speed``) or, under the belt-speed law (:meth:`Treadmill.control`,
``belt_mode="match"`` in :class:`~toe_env.bullet.walk.TreadmillWalk`), driven by the
walker's position on the belt, as an auto-paced treadmill does: every
``control_period`` the belt accelerates by

    a = omega**2 * x + 2 * zeta * omega * v_f,   |a| <= max_acceleration,

where x [m] is the hip's position along the treadmill (0 = its centre, + ahead), v_f
[m/s] its velocity over the treadmill frame, low-pass filtered with time constant
``velocity_filter_time``, omega = ``centring_frequency`` and zeta = ``centring_damping``.
The walker's velocity over the frame is its speed over the belt minus the belt speed, so
while the acceleration bound is not reached its position obeys
x'' + 2 zeta omega x' + omega**2 x = (the walker's own change of speed): the belt
takes on the walker's mean speed and brings it back to the centre, without ever
accelerating faster than ``max_acceleration`` (a real treadmill motor's limit) or
running faster than ``max_speed``. No Gymnasium here.
"""

from __future__ import annotations

import math

from toe_env.bullet.params import TreadmillParams
from toe_env.bullet.sim import BulletSim


class Treadmill:
    """The treadmill body in ``sim``; ``speed`` [m/s] is positive when the belt surface
    moves towards -x (against the walking direction)."""

    def __init__(self, sim: BulletSim, params: TreadmillParams | None = None, text: str | None = None):
        self.sim = sim
        self.params = params or TreadmillParams()
        self.body = sim.load("treadmill.urdf", text=text, fixed_base=True)
        self.uid = self.body.uid
        self.belt_link = self.body.link("belt")
        self.slide = self.body.joint("belt_slide")
        c = sim.client
        for link in (-1, self.belt_link):
            c.changeDynamics(self.uid, link, lateralFriction=self.params.friction, restitution=0.0,
                             rollingFriction=0.0, spinningFriction=0.0,
                             linearDamping=0.0, angularDamping=0.0)
        self.speed = 0.0
        self.travel = 0.0
        self.wraps = 0
        self._offset = 0.0
        self._v_filtered = 0.0
        self.reset(0.0)

    def reset(self, speed: float) -> None:
        """Belt back to its centre, moving at ``speed`` [m/s]."""
        self.travel = 0.0
        self.wraps = 0
        self._offset = 0.0
        self.set_speed(speed, reset=True)

    def set_speed(self, speed: float, reset: bool = False) -> None:
        if not math.isfinite(speed) or abs(speed) > 5.0:
            raise ValueError(f"belt speed {speed!r} m/s is outside its valid range [-5, 5] m/s")
        self.speed = float(speed)
        c = self.sim.client
        if reset:
            c.resetJointState(self.uid, self.slide, 0.0, -self.speed)
        c.setJointMotorControl2(self.uid, self.slide, c.VELOCITY_CONTROL, targetVelocity=-self.speed,
                                force=self.params.max_drive_force)

    def position(self) -> float:
        """Belt joint position [m] (wrapped)."""
        return self.sim.get_joint_states(self.uid, [self.slide])[0][0]

    def update(self) -> None:
        """Wrap the belt back if it has gone ``wrap_distance`` from its centre."""
        q, v = self.sim.get_joint_states(self.uid, [self.slide])[0][:2]
        w = self.params.wrap_distance
        if q < -w or q > w:
            jump = -2 * w if q > w else 2 * w
            self.sim.client.resetJointState(self.uid, self.slide, q + jump, v)
            self._offset -= jump
            self.wraps += 1
            q += jump
        self.travel = -(q + self._offset)

    def belt_x(self, world_x: float) -> float:
        """x of a world point in the belt's frame (the frame moving with the surface) [m]."""
        return world_x + self.travel

    def start_control(self, hip_vx: float) -> None:
        """Start the belt-speed law from the hip's velocity over the treadmill [m/s]."""
        self._v_filtered = float(hip_vx)

    def control(self, hip_x: float, hip_vx: float) -> None:
        """One update of the belt-speed law (call every ``control_period`` seconds) from the
        hip's position [m] and velocity [m/s] along the treadmill frame's x."""
        p = self.params
        t = p.control_period
        if not math.isfinite(hip_x) or not math.isfinite(hip_vx):
            return  # the walk is diverging; the fall check ends it
        if p.velocity_filter_time > 0:
            self._v_filtered += min(1.0, t / p.velocity_filter_time) * (hip_vx - self._v_filtered)
        else:
            self._v_filtered = hip_vx
        w, z = p.centring_frequency, p.centring_damping
        a = w * w * hip_x + 2.0 * z * w * self._v_filtered
        a = min(max(a, -p.max_acceleration), p.max_acceleration)
        self.set_speed(min(max(self.speed + a * t, -p.max_speed), p.max_speed))
