"""The linearised heel-strike-to-heel-strike map of the treadmill walk, by finite
differences in the simulator.

The section is the moment a heel strike is detected (:meth:`TreadmillWalk.step`
returns). From a post-strike state x0 of a walk, :func:`linearise` perturbs one state
coordinate (or one pin command) at a time, walks ``steps`` heel strikes with the given
pin commands, and reads the state there: column j of A is (F(x0 + h_j e_j) - F(x0 - h_j
e_j)) / (2 h_j), a central difference; column k of B is the forward difference
(F(x0; u + d e_k) - F(x0; u)) / d, one-sided since the flush pins (0 m) sit at the bottom
of their travel. The world is put back between perturbations with a fresh snapshot of
:mod:`toe_env.bullet.snapshot` (the world rebuilt and the state loaded from a file), so
every rollout starts from the same world, contact caches included: with in-memory
restores each rollout would start from caches left by the one before, an error of about
1e-5 after one step that the differences would divide by h.

Default ``steps`` = 2 (a stride: the same foot in stance at both ends, so the state
coordinates mean the same thing at both ends; the walk alternates sides and is not
mirror-symmetric enough to fold into a one-step map).

State coordinates (:data:`STATE_NAMES`, 24, world frame = the treadmill frame):

| names | what | unit |
|---|---|---|
| x, y, z | hip link's centre of mass | m |
| rot_x, rot_y, rot_z | the hip link's orientation as a rotation vector from x0's (world axes) | rad |
| vx, vy, vz | hip link's velocity | m/s |
| wx, wy, wz | hip link's angular velocity | rad/s |
| left_hip, right_hip, left_knee, right_knee | passive joint angles | rad |
| ..._rate | their rates | rad/s |
| belt_speed, belt_lateral_speed | belt speeds (the motors' targets and joint velocities) | m/s |
| belt_vf, belt_lateral_vf | the belt-speed law's filtered hip velocities | m/s |

Not perturbed: the pins' joint positions (set by their commands in the air, held in
stance), the belt's position (it wraps; the surface is uniform) and the bookkeeping
(knee latches, times). Positions are perturbed as they are: a change of z or of the
roll/pitch presses a foot into the belt or lifts it by about h times a lever arm, which
the contact solver answers at once; those directions come out with small multipliers.

Inputs (B's columns, :data:`INPUT_NAMES`): the toe and arch commands [m] of the first
step's swing foot (the env's action at this decision: that foot lands at the first
strike and stands through the second step), then those of the second step's swing foot
(it lands at the section).

No Gymnasium here. ``python -m toe_env.bullet.step_map --help``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from toe_env.bullet import snapshot
from toe_env.bullet.walk import TreadmillWalk

STATE_NAMES: tuple[str, ...] = (
    "x", "y", "z", "rot_x", "rot_y", "rot_z", "vx", "vy", "vz", "wx", "wy", "wz",
    "left_hip", "right_hip", "left_knee", "right_knee",
    "left_hip_rate", "right_hip_rate", "left_knee_rate", "right_knee_rate",
    "belt_speed", "belt_lateral_speed", "belt_vf", "belt_lateral_vf")
INPUT_NAMES: tuple[str, ...] = ("toe_1", "arch_1", "toe_2", "arch_2")

#: Default central-difference steps per coordinate kind: positions [m], angles [rad],
#: velocities [m/s], angular rates [rad/s].
STEP_SIZES = {"position": 1e-5, "angle": 1e-4, "velocity": 1e-4, "rate": 1e-3}


def _kind(name: str) -> str:
    if name in ("x", "y", "z"):
        return "position"
    if name.startswith("rot_") or name.endswith(("_hip", "_knee")):
        return "angle"
    if name.startswith("w") or name.endswith("_rate"):
        return "rate"
    return "velocity"


def default_steps() -> np.ndarray:
    """The default step h_j of each state coordinate (:data:`STEP_SIZES`)."""
    return np.array([STEP_SIZES[_kind(n)] for n in STATE_NAMES])


def _matrix(quat) -> np.ndarray:
    x, y, z, w = quat
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _quat(r: np.ndarray) -> list[float]:
    w = math.sqrt(max(0.0, 1 + np.trace(r))) / 2
    x = math.copysign(math.sqrt(max(0.0, 1 + r[0, 0] - r[1, 1] - r[2, 2])) / 2, r[2, 1] - r[1, 2])
    y = math.copysign(math.sqrt(max(0.0, 1 - r[0, 0] + r[1, 1] - r[2, 2])) / 2, r[0, 2] - r[2, 0])
    z = math.copysign(math.sqrt(max(0.0, 1 - r[0, 0] - r[1, 1] + r[2, 2])) / 2, r[1, 0] - r[0, 1])
    return [x, y, z, w]


def _exp(v: np.ndarray) -> np.ndarray:
    """Rotation matrix of the rotation vector ``v`` [rad] (Rodrigues)."""
    a = float(np.linalg.norm(v))
    if a < 1e-15:
        return np.eye(3)
    k = v / a
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(a) * kx + (1 - math.cos(a)) * kx @ kx


def _log(r: np.ndarray) -> np.ndarray:
    """Rotation vector [rad] of the rotation matrix ``r``."""
    c = max(-1.0, min(1.0, (np.trace(r) - 1) / 2))
    a = math.acos(c)
    v = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]]) / 2
    return v if a < 1e-12 else v * (a / math.sin(a))


def read_state(walk: TreadmillWalk, r_ref: np.ndarray) -> np.ndarray:
    """The walk's state now as :data:`STATE_NAMES` (orientation relative to ``r_ref``)."""
    w = walk.walker
    pos, orn = walk.sim.get_base_pose(w.uid)
    lin, ang = walk.sim.get_base_velocity(w.uid)
    q, qd = walk.joint_states()
    axes = walk.treadmill.axes
    speeds = [a.speed for a in axes] + [0.0] * (2 - len(axes))
    filt = [a._v_filtered for a in axes] + [0.0] * (2 - len(axes))
    rot = _log(_matrix(orn) @ r_ref.T)
    return np.concatenate([pos, rot, lin, ang, q, qd, speeds, filt])


def perturb(walk: TreadmillWalk, j: int, h: float) -> None:
    """Add ``h`` to state coordinate ``j`` of :data:`STATE_NAMES` in the world now."""
    c = walk.sim.client
    w = walk.walker
    pos, orn = (np.array(v) for v in walk.sim.get_base_pose(w.uid))
    lin, ang = (np.array(v) for v in walk.sim.get_base_velocity(w.uid))
    if j < 6:
        if j < 3:
            pos[j] += h
        else:
            d = np.zeros(3)
            d[j - 3] = h
            orn = np.array(_quat(_exp(d) @ _matrix(orn)))
        c.resetBasePositionAndOrientation(w.uid, pos.tolist(), orn.tolist())
        c.resetBaseVelocity(w.uid, lin.tolist(), ang.tolist())
    elif j < 12:
        (lin if j < 9 else ang)[(j - 6) % 3] += h
        c.resetBaseVelocity(w.uid, lin.tolist(), ang.tolist())
    elif j < 20:
        joint = w.passive_joints[(j - 12) % 4]
        qv = c.getJointState(w.uid, joint)[:2]
        if j < 16:
            c.resetJointState(w.uid, joint, qv[0] + h, qv[1])
        else:
            c.resetJointState(w.uid, joint, qv[0], qv[1] + h)
    else:
        k = (j - 20) % 2
        axes = walk.treadmill.axes
        if k >= len(axes):
            return  # a 1-D belt: the lateral coordinates do not exist (zero columns)
        a = axes[k]
        if j < 22:
            qv = c.getJointState(a.uid, a.joint)[:2]
            a.set_speed(a.speed + h)
            c.resetJointState(a.uid, a.joint, qv[0], -a.speed)
        else:
            a._v_filtered += h


@dataclass(frozen=True)
class StepMap:
    """A linearised map x_{k+steps} = F(x_k, u): A (24 x 24), B (24 x 4) and the
    nominal output F(x0, u0), in :data:`STATE_NAMES` / :data:`INPUT_NAMES` order."""

    A: np.ndarray
    B: np.ndarray
    x0: np.ndarray
    x1: np.ndarray
    steps: int
    h: np.ndarray
    pin_step: float
    pins: tuple[float, float]
    A_half: np.ndarray | None = None
    """A again with half the steps (None if not computed): a linearity check."""


def walk_from(walk: TreadmillWalk, steps: int, cmds, r_ref: np.ndarray) -> np.ndarray | None:
    """Walk ``steps`` strikes from the state now with swing-pin commands ``cmds[k]``;
    the state at the last strike (orientation relative to ``r_ref``), or None on a fall."""
    for k in range(steps):
        walk.command_swing_pins(*cmds[k])
        if walk.step().event == "fall":
            return None
    return read_state(walk, r_ref)


def linearise(walk: TreadmillWalk, steps: int = 2, pins: tuple[float, float] = (0.0, 0.0),
              h: np.ndarray | None = None, pin_step: float = 1e-4,
              check_half: bool = True) -> StepMap:
    """The linearised map around the walk's state now (a post-strike state; the walk is
    left in that state). ``pins``: the (toe, arch) commands [m] of every swing foot;
    ``h``: the state steps (default :func:`default_steps`); ``pin_step``: the forward
    step of the pin commands [m]."""
    h = default_steps() if h is None else np.asarray(h, dtype=float)
    snap = snapshot.save(walk, fresh=True)  # (every rollout from the same world)
    r0 = _matrix(walk.sim.get_base_pose(walk.walker.uid)[1])
    x0 = read_state(walk, r0)
    nominal = [tuple(pins)] * steps

    r1 = np.eye(3)  # the nominal output's orientation, once known

    def out(j=None, dh=0.0, cmds=nominal):
        snapshot.restore(walk, snap)
        if j is not None:
            perturb(walk, j, dh)
        x = walk_from(walk, steps, cmds, r1)
        if x is None:
            raise RuntimeError(f"the walk fell in a finite-difference rollout (coordinate "
                               f"{j}, step {dh}); use smaller steps")
        return x

    try:
        out()
        r1 = _matrix(walk.sim.get_base_pose(walk.walker.uid)[1])
        x1 = out()  # (its orientation coordinates are 0: relative to itself)

        def jac(scale):
            cols = []
            for j in range(len(STATE_NAMES)):
                hj = h[j] * scale
                cols.append((out(j, hj) - out(j, -hj)) / (2 * hj))
            return np.array(cols).T

        a = jac(1.0)
        a_half = jac(0.5) if check_half else None
        bcols = []
        for k in range(2 * min(steps, 2)):
            cmds = [list(c) for c in nominal]
            cmds[k // 2][k % 2] += pin_step
            bcols.append((out(cmds=[tuple(c) for c in cmds]) - x1) / pin_step)
        b = np.array(bcols).T
    finally:
        snapshot.restore(walk, snap)
        snapshot.discard(walk, snap)
    x1r = x1.copy()
    x1r[3:6] = _log(r1 @ r0.T)  # the output's orientation relative to x0's
    return StepMap(A=a, B=b, x0=x0, x1=x1r, steps=steps, h=h, pin_step=pin_step,
                   pins=(float(pins[0]), float(pins[1])), A_half=a_half)


def fit(walk: TreadmillWalk, scale: np.ndarray, n: int = 150, sigma: float = 0.1,
        steps: int = 2, pins: tuple[float, float] = (0.0, 0.0), pin_sigma: float = 5e-4,
        seed: int = 0) -> tuple[StepMap, dict[str, float]]:
    """The linearised map around the walk's state now by least squares over ``n`` random
    perturbations, instead of one coordinate at a time.

    Each rollout perturbs every state coordinate j by ``sigma * scale[j] * z`` and adds
    ``pin_sigma * |z|`` [m] to each pin command (one-sided: the flush pins sit at the
    bottom of their travel), z standard normal from ``numpy.random.default_rng(seed)``,
    walks ``steps`` strikes and reads the state; [A B] and an intercept are the least
    squares fit of the outputs on the perturbations. Why: a heel strike is detected at a
    physics step (1 ms), so the section state jumps by a step's worth of motion when a
    perturbation moves the strike across a step boundary; central differences with small
    steps divide that jump by the step and come out dominated by it (their A changes by
    more than itself when the steps are halved), while a fit over perturbations of the
    walk's own spread averages the jumps out. Rollouts that fall are left out. Returns
    the map (``h``: ``sigma * scale``) and the fit's quality: the share of the outputs'
    variance (scaled by ``scale``) that the fit explains, and the rollouts used."""
    rng = np.random.default_rng(seed)
    snap = snapshot.save(walk, fresh=True)
    r0 = _matrix(walk.sim.get_base_pose(walk.walker.uid)[1])
    x0 = read_state(walk, r0)
    nominal = [tuple(pins)] * steps
    n_in = 2 * min(steps, 2)
    rows_x, rows_u, rows_y = [], [], []
    try:
        walk_from(walk, steps, nominal, np.eye(3))
        r1 = _matrix(walk.sim.get_base_pose(walk.walker.uid)[1])
        snapshot.restore(walk, snap)
        x1 = walk_from(walk, steps, nominal, r1)
        if x1 is None:
            raise RuntimeError("the nominal rollout fell")
        for _ in range(n):
            dx = sigma * scale * rng.standard_normal(len(STATE_NAMES))
            du = pin_sigma * np.abs(rng.standard_normal(n_in))
            cmds = [list(c) for c in nominal]
            for k in range(n_in):
                cmds[k // 2][k % 2] += du[k]
            snapshot.restore(walk, snap)
            for j in range(len(STATE_NAMES)):
                perturb(walk, j, float(dx[j]))
            y = walk_from(walk, steps, [tuple(c) for c in cmds], r1)
            if y is not None:
                rows_x.append(dx)
                rows_u.append(du)
                rows_y.append(y - x1)
    finally:
        snapshot.restore(walk, snap)
        snapshot.discard(walk, snap)
    xm, um, ym = np.array(rows_x), np.array(rows_u), np.array(rows_y)
    design = np.hstack([xm, um, np.ones((len(xm), 1))])
    coef, *_ = np.linalg.lstsq(design, ym, rcond=None)
    a, b = coef[:len(STATE_NAMES)].T, coef[len(STATE_NAMES):-1].T
    res = (ym - design @ coef) / scale
    tot = (ym - ym.mean(axis=0)) / scale
    x1r = x1.copy()
    x1r[3:6] = _log(r1 @ r0.T)
    m = StepMap(A=a, B=b, x0=x0, x1=x1r, steps=steps, h=sigma * scale, pin_step=pin_sigma,
                pins=(float(pins[0]), float(pins[1])))
    return m, {"explained": float(1 - (res ** 2).sum() / (tot ** 2).sum()),
               "rollouts": len(xm), "asked": n}


#: The coordinates :func:`identify` keeps: the hip's position along and across the belt
#: and its heading drift without settling (the belt law brings x back slowly), so they
#: are left out.
IDENTIFY_DROP = ("x", "y", "rot_z")


def identify(n_walks: int = 20, strikes: int = 300, seed: int = 0,
             toe: tuple[float, ...] = (0.0, 0.0008, 0.0016),
             arch: tuple[float, ...] = (0.0, 0.00025, 0.0006), skip: int = 10) -> dict:
    """The stride map fitted to walks instead of perturbations: ``n_walks`` walks of the
    tuned launch, each swing foot's pins drawn from ``toe`` x ``arch`` [m] (uniformly,
    ``numpy.random.default_rng(seed)``), up to ``strikes`` strikes; each left-stance strike
    k past ``skip`` and the left-stance strike k + 2 give one row (x_k, the two commands
    between, x_{k+2}) in :data:`STATE_NAMES` without :data:`IDENTIFY_DROP`. Least squares
    x_{k+2} - m = A (x_k - m) + B u + c on the walks of even index, and the share of the
    variance of x_{k+2} (scaled by its spread) it explains on those of odd index (out of
    sample). What the walker itself does near its gait, with the pins' own excitation;
    no state is set by hand. Returns A, B, the scale, both shares and the row counts."""
    from toe_env.bullet.tuned import TUNED_BELT_SPEED, TUNED_LAUNCH, TUNED_PINS

    keep = [i for i, n in enumerate(STATE_NAMES) if n not in IDENTIFY_DROP]
    rng = np.random.default_rng(seed)
    rows: list[list[tuple[np.ndarray, np.ndarray, np.ndarray]]] = [[], []]
    walk = TreadmillWalk(belt_mode="match")
    lengths = []
    try:
        for w in range(n_walks):
            walk.rebuild()
            walk.reset(TUNED_LAUNCH, belt_speed=TUNED_BELT_SPEED, stance_pins=TUNED_PINS,
                       swing_pins=TUNED_PINS)
            states, cmds, sides = [], [], []
            for _ in range(strikes):
                c = (float(rng.choice(toe)), float(rng.choice(arch)))
                walk.command_swing_pins(*c)
                if walk.step().event == "fall":
                    break
                states.append(read_state(walk, np.eye(3))[keep])
                cmds.append(c)
                sides.append(walk.stance)
            lengths.append(len(states))
            for k in range(skip, len(states) - 2):
                if sides[k] == "left":
                    rows[w % 2].append((states[k], np.array(cmds[k + 1] + cmds[k + 2]),
                                        states[k + 2]))
    finally:
        walk.close()
    fit_x, fit_u, fit_y = (np.array([r[i] for r in rows[0]]) for i in range(3))
    m = fit_x.mean(axis=0)
    scale = np.maximum(fit_y.std(axis=0), 1e-9)

    def design(x, u):
        return np.hstack([(x - m) / scale, u * 1e3, np.ones((len(x), 1))])

    coef, *_ = np.linalg.lstsq(design(fit_x, fit_u), (fit_y - m) / scale, rcond=None)
    n = len(keep)

    def explained(part):
        x, u, y = (np.array([r[i] for r in part]) for i in range(3))
        res = (y - m) / scale - design(x, u) @ coef
        tot = (y - y.mean(axis=0)) / scale
        return float(1 - (res ** 2).sum() / (tot ** 2).sum())

    return {"names": [STATE_NAMES[i] for i in keep], "A_scaled": coef[:n].T,
            "B_scaled_per_mm": coef[n:n + 4].T, "scale": scale, "mean": m,
            "explained_fit": explained(rows[0]),
            "explained_held_out": explained(rows[1]) if rows[1] else float("nan"),
            "rows": [len(rows[0]), len(rows[1])], "walk_lengths": lengths}


def identified_modes(res: dict) -> list[dict]:
    """Multipliers of :func:`identify`'s A (scaled state) and, per mode, its largest
    components and the size of each pin's projection on it (left eigenvector, scaled
    units per mm)."""
    lam, v = np.linalg.eig(res["A_scaled"])
    v = v / np.linalg.norm(v, axis=0)
    w = np.linalg.inv(v)
    names = res["names"]
    out = []
    for i in np.argsort(-np.abs(lam)):
        comp = np.abs(v[:, i])
        out.append({"abs": float(abs(lam[i])), "multiplier": [float(lam[i].real),
                                                                float(lam[i].imag)],
                    "largest_components": [[names[t], round(float(comp[t]), 3)]
                                           for t in np.argsort(-comp)[:4]],
                    "projection_per_mm": {n: float(abs(w[i] @ res["B_scaled_per_mm"][:, k]))
                                          for k, n in enumerate(INPUT_NAMES)}})
    return out


# ---- the tuned walk's map: a near-periodic post-strike state and its multipliers ---------

def tuned_walk(belt_mode: str = "match") -> TreadmillWalk:
    """A walk reset as ``TreadmillWalker-v1`` resets without noise: the tuned launch and
    pins, the tuned belt speed, the belt-speed law."""
    from toe_env.bullet.tuned import TUNED_BELT_SPEED, TUNED_LAUNCH, TUNED_PINS

    walk = TreadmillWalk(belt_mode=belt_mode)
    walk.reset(TUNED_LAUNCH, belt_speed=TUNED_BELT_SPEED, stance_pins=TUNED_PINS,
               swing_pins=TUNED_PINS)
    return walk


def strike_states(walk: TreadmillWalk, n: int, pins=(0.0, 0.0)) -> list[np.ndarray]:
    """The state (:data:`STATE_NAMES`, absolute orientation) after each of ``n`` strikes
    walked with ``pins`` on every swing foot (fewer if the walk falls)."""
    out = []
    for _ in range(n):
        walk.command_swing_pins(*pins)
        if walk.step().event == "fall":
            break
        out.append(read_state(walk, np.eye(3)))
    return out


def most_periodic(states: list[np.ndarray], scale: np.ndarray, first: int, steps: int = 2) -> int:
    """The index k >= ``first`` whose state is nearest (scaled by ``scale``, leaving out
    the hip's x, y, yaw and the belt, which a periodic gait need not repeat) to the state
    ``steps`` strikes later."""
    keep = np.array([n not in ("x", "y", "rot_z") and not n.startswith("belt")
                     for n in STATE_NAMES])
    d = [np.linalg.norm(((states[k + steps] - states[k]) / scale)[keep])
         for k in range(first, len(states) - steps)]
    return first + int(np.argmin(d))


def analyse(m: StepMap, scale: np.ndarray) -> dict:
    """Multipliers of ``m.A`` and the inputs' projections on its left eigenvectors, in
    the state scaled by ``scale`` (x / scale): eigenvectors of unit norm there, each
    projection w_i^T B[:, k] the mode's amplitude (scaled units) per mm of pin k."""
    s = np.diag(1.0 / scale)
    a = s @ m.A @ np.linalg.inv(s)
    b = s @ m.B * 1e-3
    lam, v = np.linalg.eig(a)
    v = v / np.linalg.norm(v, axis=0)
    w = np.linalg.inv(v)  # rows: left eigenvectors with w_i v_i = 1
    order = np.argsort(-np.abs(lam))
    modes = []
    for i in order:
        comp = np.abs(v[:, i])
        top = np.argsort(-comp)[:4]
        modes.append({
            "multiplier": [float(lam[i].real), float(lam[i].imag)],
            "abs": float(abs(lam[i])),
            "largest_components": [[STATE_NAMES[t], round(float(comp[t]), 3)] for t in top],
            "projection_per_mm": {n: float(abs(w[i] @ b[:, k]))
                                  for k, n in enumerate(INPUT_NAMES[:b.shape[1]])}})
    out: dict[str, object] = {"modes": modes}
    if m.A_half is not None:
        lam_h = np.linalg.eigvals(s @ m.A_half @ np.linalg.inv(s))
        out["abs_multipliers_half_steps"] = sorted((float(abs(x)) for x in lam_h), reverse=True)
        out["relative_change_half_steps"] = float(np.linalg.norm(m.A_half - m.A)
                                                  / np.linalg.norm(m.A))
    return out


def main(argv=None) -> None:
    """``python -m toe_env.bullet.step_map --walk 300 --first 50``: walk the tuned launch
    with flush pins, pick the most nearly periodic post-strike state past ``--first``,
    linearise the stride map there and print its multipliers and input projections
    (JSON)."""
    import argparse
    import json

    ap = argparse.ArgumentParser(description=main.__doc__)
    ap.add_argument("--walk", type=int, default=300, help="strikes walked to find the state")
    ap.add_argument("--first", type=int, default=50, help="first strike considered")
    ap.add_argument("--at", type=int, default=None, help="linearise after this many strikes"
                    " instead of the most periodic one (counted from 1)")
    ap.add_argument("--steps", type=int, default=2, help="strikes of the map (2: a stride)")
    ap.add_argument("--pin-step", type=float, default=1e-4, help="pin forward step [m]")
    ap.add_argument("--scale-step", type=float, default=1.0, help="multiply the state steps")
    ap.add_argument("--fit", type=int, default=0, help="fit the map over this many random "
                    "perturbations (fit()) instead of central differences; 0: differences")
    ap.add_argument("--sigma", type=float, default=0.1, help="--fit's perturbation size, "
                    "in the walk's own spread of each coordinate")
    ap.add_argument("--identify", type=int, default=0, help="fit the stride map to this "
                    "many walks with random pins (identify()) and stop")
    ap.add_argument("--out", default=None, help="write the JSON here too")
    args = ap.parse_args(argv)
    if args.identify:
        import json

        ident = identify(n_walks=args.identify, strikes=args.walk)
        summary = {k: ident[k] for k in ("explained_fit", "explained_held_out", "rows",
                                         "walk_lengths")}
        modes = identified_modes(ident)
        if args.out:
            with open(args.out, "w") as fh:
                json.dump({**summary, "modes": modes, "names": ident["names"],
                           "A_scaled": ident["A_scaled"].tolist(),
                           "B_scaled_per_mm": ident["B_scaled_per_mm"].tolist(),
                           "scale": ident["scale"].tolist()}, fh, indent=1)
        for mode in modes[:10]:
            print(f"|lambda| {mode['abs']:.3f} ({mode['multiplier'][0]:+.3f} "
                  f"{mode['multiplier'][1]:+.3f}i)  {mode['largest_components']}  B: "
                  + ", ".join(f"{n} {v:.3g}" for n, v in mode["projection_per_mm"].items()))
        print(summary)
        return
    walk = tuned_walk()
    states = strike_states(walk, args.walk)
    walk.close()
    if len(states) < args.first + 2 * args.steps + 1:
        raise SystemExit(f"the tuned walk ended after {len(states)} strikes")
    tail = np.array(states[args.first:])
    scale = np.maximum(tail.std(axis=0), default_steps())
    k = (args.at - 1 if args.at is not None
         else most_periodic(states, scale, args.first, args.steps))
    walk = tuned_walk()
    strike_states(walk, k + 1)
    quality: dict[str, float] = {}
    if args.fit:
        m, quality = fit(walk, scale, n=args.fit, sigma=args.sigma, steps=args.steps)
    else:
        m = linearise(walk, steps=args.steps, h=default_steps() * args.scale_step,
                      pin_step=args.pin_step)
    walk.close()
    gap = ((m.x1 - m.x0) / scale).tolist()
    res = {"strike": k + 1, "walked": len(states), "steps": args.steps,
           "stance": "left" if (k + 1) % 2 == 0 else "right",
           "periodicity_gap_scaled": {n: round(g, 3) for n, g in zip(STATE_NAMES, gap, strict=True)},
           "scale": dict(zip(STATE_NAMES, scale.tolist(), strict=True)),
           "h": m.h.tolist(), "pin_step": m.pin_step, "fit": quality, **analyse(m, scale),
           "A": m.A.tolist(), "B": m.B.tolist()}
    text = json.dumps(res, indent=1)
    if args.out:
        with open(args.out, "w") as fh:
            fh.write(text)
    for mode in res["modes"][:10]:
        print(f"|lambda| {mode['abs']:.3f} ({mode['multiplier'][0]:+.3f} "
              f"{mode['multiplier'][1]:+.3f}i)  {mode['largest_components']}  "
              f"B: {', '.join(f'{n} {v:.3g}' for n, v in mode['projection_per_mm'].items())}")
    if "relative_change_half_steps" in res:
        print(f"A with half the steps: relative change {res['relative_change_half_steps']:.3g}")
    if quality:
        print(f"fit: {quality}")


if __name__ == "__main__":
    main()
