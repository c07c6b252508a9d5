"""Save a :class:`~toe_env.bullet.walk.TreadmillWalk` mid-walk and go back to it.

A planner that uses the simulator as its own model needs to try a step, look, and undo
it. PyBullet's ``saveState()`` / ``restoreState(stateId)`` keep the bodies' positions,
velocities and joint states in the client's memory, but not what the walk keeps on the
Python side, and not the motors' settings. :func:`save` takes both; :func:`restore` puts
both back and re-sends every motor command from the restored bookkeeping:

- the walk: stance side, time (``TreadmillWalk.time`` and ``BulletSim.time``), step
  count, fall code, which feet touch, knees to release at the next lift-off, the last
  strike's time, the feet's lift-off times, the last footprint;
- the walker: which knees are latched (the latch motor), the pins' commanded heights and
  held heights (the pin motors' targets);
- the incline (gravity's direction);
- the treadmill, per belt axis: speed (the belt motor's target velocity), unwrapped
  travel, wraps, wrap offset, the belt-speed law's filtered hip velocity.

The passive joints' motors (velocity control with zero force) are set once at load and
never change, so they are not re-sent.

What a restore does not put back exactly: PyBullet's contact caches. ``restoreState``
refreshes the contact manifolds of the pairs that touch in the world *now* and then
overwrites those it can match from the saved state; a manifold of a contact that ended
during the trial steps is not brought back, and a new contact's cached points are kept.
The next physics step then starts from other warm-started contact points: after a trial
step that lifted a foot, the walk restored at that strike (launch seed 1_000_003 of the
treadmill task, strike 4) differs from the walk never saved by 4e-5 in its state after
one step, 4e-3 after two, and a different walk after three. Positions, velocities, joints
and the bookkeeping are restored exactly (``tests/bullet/test_snapshot.py``); where no
contact began or ended between the save and the restore the walk goes on bit for bit.
This is why a copy of the env (``copy.deepcopy``, pickle) replays its episode instead of
restoring a saved state (:mod:`toe_env.envs.base`).

``save(walk, fresh=True)`` also writes the world to a ``.bullet`` file, and its restores
rebuild the world (:meth:`TreadmillWalk.rebuild`: no contact cache survives) and restore
the file into it: every such restore gives the same world whatever ran before, so trial
walks from it repeat bit for bit (what finite differences need,
:mod:`toe_env.bullet.step_map`). That world differs from the walk never saved by the
contact caches, as above; and a rebuild reloads the bodies as their URDFs say, so a
fresh snapshot is for walks without scaled masses or friction (the env's randomisation).

A snapshot belongs to the client it was taken in and to the world as loaded: after
``TreadmillWalk.rebuild()`` (every env reset) its PyBullet state id is stale; call
:func:`discard` on snapshots that are no longer needed (each holds a copy of the world
in the client's memory). No Gymnasium here.
"""

from __future__ import annotations

import copy
import os
import tempfile
from dataclasses import dataclass
from typing import Any

from toe_env.bullet.walk import TreadmillWalk
from toe_env.bullet.walker import PINS, SIDE_NAMES

#: TreadmillWalk attributes a snapshot keeps (plain values or small dicts).
WALK_FIELDS = ("stance", "time", "steps", "fallen", "_touch", "_release_knee", "_t_strike",
               "_air_time", "_prev_print")
#: BulletWalker attributes a snapshot keeps.
WALKER_FIELDS = ("knee_locked", "pin_targets", "pin_hold")
#: BeltAxis attributes a snapshot keeps, per axis.
AXIS_FIELDS = ("speed", "travel", "wraps", "_offset", "_v_filtered")


@dataclass(frozen=True)
class WalkSnapshot:
    """A saved walk: PyBullet's in-memory state id plus the Python-side bookkeeping."""

    state_id: int
    """``saveState()``'s id in the walk's client (-1 for a fresh snapshot)."""
    client_id: int
    """The PyBullet client the state belongs to."""
    walk: dict[str, Any]
    walker: dict[str, Any]
    axes: tuple[dict[str, Any], ...]
    sim_time: float
    slope_deg: float
    """The incline [deg] (gravity is not part of PyBullet's saved state)."""
    path: str | None = None
    """The ``.bullet`` file of a fresh snapshot (restores rebuild the world), else None."""


def save(walk: TreadmillWalk, fresh: bool = False) -> WalkSnapshot:
    """The walk's state now (physics and bookkeeping); ``fresh``: restores rebuild the
    world and load the state from a file (module docstring)."""
    sid = -1 if fresh else walk.sim.client.saveState()
    path = None
    if fresh:
        fd, path = tempfile.mkstemp(suffix=".bullet")
        os.close(fd)
        walk.sim.client.saveBullet(path)
    return WalkSnapshot(
        state_id=sid, client_id=walk.sim.client_id,
        walk={k: copy.deepcopy(getattr(walk, k)) for k in WALK_FIELDS},
        walker={k: copy.deepcopy(getattr(walk.walker, k)) for k in WALKER_FIELDS},
        axes=tuple({k: getattr(a, k) for k in AXIS_FIELDS} for a in walk.treadmill.axes),
        sim_time=walk.sim.time, slope_deg=walk.sim.slope_deg, path=path)


def restore(walk: TreadmillWalk, snap: WalkSnapshot) -> None:
    """Put ``walk`` back into ``snap`` (taken from the same walk, since its last rebuild)."""
    if snap.client_id != walk.sim.client_id:
        raise ValueError("this snapshot was taken in another PyBullet client")
    c = walk.sim.client
    if snap.path is None:
        c.restoreState(stateId=snap.state_id)
    else:
        walk.rebuild()
        c.restoreState(fileName=snap.path)
    for k, v in snap.walk.items():
        setattr(walk, k, copy.deepcopy(v))
    w = walk.walker
    for k, v in snap.walker.items():
        setattr(w, k, copy.deepcopy(v))
    walk.sim.time = snap.sim_time
    if walk.sim.slope_deg != snap.slope_deg:
        walk.sim.set_slope(snap.slope_deg)
    sp = walk.sim.params
    for s in SIDE_NAMES:
        if w.knee_locked[s]:
            w.lock_knee(s)
        else:
            w.unlock_knee(s)
        held = w.pin_hold[s]
        if held is None:
            w._drive_pins(s)
        else:
            for kind, h in zip(PINS, held, strict=True):
                c.setJointMotorControl2(w.uid, w.pin[s][kind], c.POSITION_CONTROL,
                                        targetPosition=h, targetVelocity=0.0, positionGain=1.0,
                                        velocityGain=1.0, maxVelocity=sp.pin_speed,
                                        force=sp.pin_force)
    for axis, st in zip(walk.treadmill.axes, snap.axes, strict=True):
        for k, v in st.items():
            setattr(axis, k, v)
        axis.set_speed(axis.speed)  # the belt motor's target velocity


def discard(walk: TreadmillWalk, snap: WalkSnapshot) -> None:
    """Free the client's copy of ``snap``'s world (and its file)."""
    if snap.path is not None and os.path.exists(snap.path):
        os.unlink(snap.path)
    if snap.client_id == walk.sim.client_id and walk.sim.connected and snap.path is None:
        walk.sim.client.removeState(snap.state_id)
