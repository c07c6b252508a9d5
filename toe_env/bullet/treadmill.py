"""The treadmill: a belt link on a prismatic joint, driven at a set speed.

The belt's surface (z = 0) moves towards -x at ``speed`` [m/s] under velocity control, so
it drags what rests on it by friction (a teleported static plane would not). When the
belt has moved ``wrap_distance`` from its centre it is put back by ``2 * wrap_distance``
with its velocity unchanged; the surface is flat everywhere under the walker, so a foot
standing on it sees no jump in surface velocity. ``travel`` counts the belt's unwrapped
displacement, so positions can be expressed in the belt's own frame.

Belt speed is set (``set_speed``) or, with ``match_speed``, moved a fraction of the way
towards the walker's speed relative to the belt at each heel strike, as an operator
keeping the walker in the middle of the treadmill would do. No Gymnasium here.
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

    def match(self, walker_speed: float, walker_x: float, gain: float = 0.1,
              centre_gain: float = 0.05, step_time: float = 0.3) -> None:
        """Move the belt speed towards the walker's speed relative to the belt, with a small
        correction that brings the walker back to x = 0 (called once per heel strike)."""
        if not math.isfinite(walker_speed) or not math.isfinite(walker_x):
            return
        target = walker_speed + centre_gain * walker_x / max(step_time, 0.05)
        new = self.speed + gain * (target - self.speed)
        self.set_speed(float(min(max(new, -2.0), 2.0)))
