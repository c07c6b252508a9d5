"""Generate the walker and treadmill URDF files from the parameter dataclasses.

The files in ``urdf/`` at the top of the repository (installed as ``toe_env/urdf/``; see
:func:`urdf_dir`) are the output of this module with default parameters, checked in; a test
regenerates them and compares. Regenerate with::

    python -m toe_env.bullet.urdf_gen            # writes urdf/*.urdf and urdf/params.json
    python -m toe_env.bullet.urdf_gen --check    # exit 1 if the checked-in files differ

Inertias are written explicitly (solid cylinders, spheres and boxes about their own
centres, combined with the parallel-axis theorem where one link holds several parts);
the simulator loads them with ``URDF_USE_INERTIA_FROM_FILE`` so they never come from the
collision shapes.

Names (the simulator finds everything by these):

- walker links: ``hip`` (base: axle and added weights), ``{side}_thigh``,
  ``{side}_shank``, ``{side}_foot``, ``{side}_toe_pin``, ``{side}_arch_pin`` for side in
  ``left``/``right``; joints ``{side}_hip``, ``{side}_knee`` (revolute, +y, positive
  flexes: the distal part swings backward), ``{side}_ankle`` (fixed),
  ``{side}_toe_pin``, ``{side}_arch_pin`` (prismatic along the foot's +z; the joint
  position is the pin tip's height above the sole plane).
- treadmill links: ``frame`` (base), ``belt``; joint ``belt_slide`` (prismatic, +x); with
  ``TreadmillParams.lateral_follow`` the x slide carries a link ``belt_carriage`` whose
  joint ``belt_slide_lateral`` (prismatic, +y) carries the belt.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

from toe_env.bullet.params import BulletWalkerParams, TreadmillParams

SIDES = (("left", 1.0), ("right", -1.0))
WALKER_FILE = "walker.urdf"
TREADMILL_FILE = "treadmill.urdf"
PARAMS_FILE = "params.json"


def _f(x: float) -> str:
    """Deterministic, compact number formatting."""
    x = float(x)
    if x == 0.0:
        return "0"
    return f"{x:.8g}"


def _v(*xs: float) -> str:
    return " ".join(_f(x) for x in xs)


# ---- inertia helpers (about the part's own centre, principal axes = link axes) --------
def _cyl(m: float, r: float, h: float, axis: str) -> np.ndarray:
    """Solid cylinder of mass m, radius r, length h along ``axis``."""
    ia = 0.5 * m * r * r
    it = m * (3 * r * r + h * h) / 12.0
    d = {"x": (ia, it, it), "y": (it, ia, it), "z": (it, it, ia)}[axis]
    return np.diag(d)


def _sph(m: float, r: float) -> np.ndarray:
    return np.eye(3) * 0.4 * m * r * r


def _box(m: float, sx: float, sy: float, sz: float) -> np.ndarray:
    return np.diag([m * (sy**2 + sz**2), m * (sx**2 + sz**2), m * (sx**2 + sy**2)]) / 12.0


def _combine(parts: list[tuple[float, np.ndarray, np.ndarray]]) -> tuple[float, np.ndarray, np.ndarray]:
    """Combine (mass, centre, inertia-about-centre) parts into one rigid body."""
    mass = float(sum(m for m, _, _ in parts))
    com = np.asarray(sum(m * np.asarray(c) for m, c, _ in parts)) / mass
    inertia = np.zeros((3, 3))
    for m, c, i in parts:
        d = np.asarray(c) - com
        inertia += i + m * (np.dot(d, d) * np.eye(3) - np.outer(d, d))
    return mass, com, inertia


def _inertial(mass: float, com, inertia: np.ndarray) -> str:
    i = inertia
    return (
        f'    <inertial>\n      <origin xyz="{_v(*com)}" rpy="0 0 0"/>\n'
        f'      <mass value="{_f(mass)}"/>\n'
        f'      <inertia ixx="{_f(i[0, 0])}" ixy="{_f(i[0, 1])}" ixz="{_f(i[0, 2])}"'
        f' iyy="{_f(i[1, 1])}" iyz="{_f(i[1, 2])}" izz="{_f(i[2, 2])}"/>\n'
        "    </inertial>\n"
    )


def _geom(kind: str, xyz, size, rpy=(0.0, 0.0, 0.0), material: str | None = None,
          visual: bool = True, collision: bool = True) -> str:
    if kind == "sphere":
        g = f'<sphere radius="{_f(size)}"/>'
    elif kind == "cylinder":
        g = f'<cylinder radius="{_f(size[0])}" length="{_f(size[1])}"/>'
    elif kind == "box":
        g = f'<box size="{_v(*size)}"/>'
    else:  # pragma: no cover - programming error
        raise ValueError(kind)
    origin = f'<origin xyz="{_v(*xyz)}" rpy="{_v(*rpy)}"/>'
    out = ""
    if visual:
        mat = f'<material name="{material}"/>' if material else ""
        out += f"    <visual>{origin}<geometry>{g}</geometry>{mat}</visual>\n"
    if collision:
        out += f"    <collision>{origin}<geometry>{g}</geometry></collision>\n"
    return out


_MATERIALS = (
    '  <material name="frame"><color rgba="0.55 0.57 0.6 1"/></material>\n'
    '  <material name="leg"><color rgba="0.85 0.85 0.82 1"/></material>\n'
    '  <material name="weight"><color rgba="0.95 0.45 0.7 1"/></material>\n'
    '  <material name="sole"><color rgba="0.2 0.2 0.22 1"/></material>\n'
    '  <material name="pin"><color rgba="0.9 0.55 0.1 1"/></material>\n'
    '  <material name="belt"><color rgba="0.12 0.13 0.15 1"/></material>\n'
)

_ROT_Y_AXIS = (1.5707963267948966, 0.0, 0.0)  # rpy turning a z-cylinder onto the y axis


def _link(name: str, body: str) -> str:
    return f'  <link name="{name}">\n{body}  </link>\n'


def _joint(name: str, kind: str, parent: str, child: str, xyz, axis=None,
           limits: tuple[float, float] | None = None) -> str:
    s = f'  <joint name="{name}" type="{kind}">\n    <parent link="{parent}"/>\n'
    s += f'    <child link="{child}"/>\n    <origin xyz="{_v(*xyz)}" rpy="0 0 0"/>\n'
    if axis is not None:
        s += f'    <axis xyz="{_v(*axis)}"/>\n'
    if limits is not None:
        s += (f'    <limit lower="{_f(limits[0])}" upper="{_f(limits[1])}" effort="0"'
              ' velocity="100"/>\n    <dynamics damping="0" friction="0"/>\n')
    return s + "  </joint>\n"


def foot_geometry(p: BulletWalkerParams, side_sign: float) -> dict[str, tuple[float, float, float]]:
    """Key points of one foot in its own frame (the ankle) [m].

    ``outer_runner``/``inner_runner``: lowest points of the two sole runners;
    ``toe_pin``/``arch_pin``: the pin tips at zero height (on the sole plane).
    """
    zc = -p.foot_height
    yc = -side_sign * p.foot_inset
    half = p.foot_width / 2
    return {
        "outer_runner": (p.foot_forward, yc + side_sign * half, zc),
        "inner_runner": (p.foot_forward, yc - side_sign * half, zc),
        "toe_pin": (p.foot_forward + p.toe_x, yc, zc),
        "arch_pin": (p.foot_forward + p.arch_x, yc + side_sign * (half + p.arch_y), zc),
    }


def walker_urdf(p: BulletWalkerParams) -> str:
    """The walker's URDF text for parameters ``p``."""
    p.validate()
    out = ['<?xml version="1.0"?>\n',
           "<!-- GENERATED by `python -m toe_env.bullet.urdf_gen`: do not edit. -->\n",
           '<robot name="treadmill_walker">\n', _MATERIALS]

    # --- hip: axle plus the added weights --------------------------------------------
    axle_len = 2 * p.hip_half_width
    parts = [(p.hip_mass, np.zeros(3), _cyl(p.hip_mass, p.hip_radius, axle_len, "y"))]
    body = ""
    wpos: list[tuple[float, float, float]] = []
    if p.weight_on == "hip" and p.weight_count > 0:
        if p.weight_count == 1:
            wpos = [(p.weight_forward, 0.0, -p.weight_drop)]
        elif p.weight_count == 2:
            wpos = [(p.weight_forward, s * p.weight_lateral, -p.weight_drop) for s in (1, -1)]
        else:
            ys = (p.weight_lateral, p.weight_lateral * 0.5)
            wpos = [(p.weight_forward, s * y, -p.weight_drop)
                    for s in (1, -1) for y in ys[: p.weight_count // 2]]
            if p.weight_count == 3:
                wpos.append((p.weight_forward, 0.0, -p.weight_drop))
        for w in wpos:
            parts.append((p.weight_mass, np.array(w), _sph(p.weight_mass, p.weight_radius)))
    m, c, i = _combine(parts)
    body += _inertial(m, c, i)
    body += _geom("cylinder", (0, 0, 0), (p.hip_radius, axle_len + 2 * p.leg_radius),
                  _ROT_Y_AXIS, "frame")
    for w in wpos:
        body += _geom("sphere", w, p.weight_radius, material="weight")
        if p.weight_drop > p.weight_radius:
            body += _geom("cylinder", (w[0], w[1], w[2] / 2), (0.003, abs(w[2])), material="frame",
                          collision=False)
    out.append(_link("hip", body))

    for side, s in SIDES:
        # thigh
        parts = [(p.thigh_mass, np.array([0, 0, -p.thigh_length / 2]),
                  _cyl(p.thigh_mass, p.leg_radius, p.thigh_length, "z"))]
        body = ""
        if p.weight_on == "thigh" and p.weight_count == 2:
            w = (p.weight_forward, s * p.weight_lateral, -p.weight_drop)
            parts.append((p.weight_mass, np.array(w), _sph(p.weight_mass, p.weight_radius)))
            body += _geom("sphere", w, p.weight_radius, material="weight")
        m, c, i = _combine(parts)
        body = _inertial(m, c, i) + body
        body += _geom("cylinder", (0, 0, -p.thigh_length / 2),
                      (p.leg_radius, p.thigh_length - 2 * p.leg_radius), material="leg")
        out.append(_link(f"{side}_thigh", body))
        out.append(_joint(f"{side}_hip", "revolute", "hip", f"{side}_thigh",
                          (0, s * p.hip_half_width, 0), (0, 1, 0), (-p.hip_range, p.hip_range)))
        # shank
        body = _inertial(p.shank_mass, (0, 0, -p.shank_length / 2),
                         _cyl(p.shank_mass, p.leg_radius, p.shank_length, "z"))
        body += _geom("cylinder", (0, 0, -p.shank_length / 2),
                      (p.leg_radius * 0.9, p.shank_length - 2 * p.leg_radius), material="leg")
        body += _geom("sphere", (0, 0, 0), p.leg_radius, material="frame", collision=False)
        out.append(_link(f"{side}_shank", body))
        out.append(_joint(f"{side}_knee", "revolute", f"{side}_thigh", f"{side}_shank",
                          (0, 0, -p.thigh_length), (0, 1, 0), (0.0, p.knee_max_flex)))
        # foot: two rounded runners (sphere caps) and a plate for the eye
        g = foot_geometry(p, s)
        plate = (0.006, p.foot_width + 0.008, 0.004)
        body = _inertial(p.foot_mass, (0, 0, 0), _box(p.foot_mass, 0.04, p.foot_width + 0.01, 0.01))
        for key in ("outer_runner", "inner_runner"):
            x, y, z = g[key]
            body += _geom("sphere", (x, y, z + p.sole_radius), p.sole_radius, visual=False)
            body += _geom("box", (x, y, z + 0.004), (p.toe_x + 0.03, 0.006, 0.008),
                          material="sole", collision=False)
        x0 = p.foot_forward + p.toe_x / 2 - 0.015
        body += _geom("box", (x0, g["toe_pin"][1], -p.foot_height + 0.01),
                      (p.toe_x + 0.03, plate[1], plate[2]), material="sole", collision=False)
        body += _geom("cylinder", (0, 0, -p.foot_height / 2), (p.leg_radius * 0.6, p.foot_height),
                      material="leg", collision=False)
        out.append(_link(f"{side}_foot", body))
        out.append(_joint(f"{side}_ankle", "fixed", f"{side}_shank", f"{side}_foot",
                          (0, 0, -p.shank_length)))
        # pins: the link origin is the centre of the tip's sphere; joint position = tip height
        for pin, travel in (("toe_pin", p.toe_travel), ("arch_pin", p.arch_travel)):
            x, y, z = g[pin]
            body = _inertial(p.pin_mass, (0, 0, 0), _sph(p.pin_mass, p.pin_radius))
            body += _geom("sphere", (0, 0, 0), p.pin_radius, material="pin")
            body += _geom("cylinder", (0, 0, 0.0125), (p.pin_radius * 0.7, 0.025), material="pin",
                          collision=False)
            out.append(_link(f"{side}_{pin}", body))
            out.append(_joint(f"{side}_{pin}", "prismatic", f"{side}_foot", f"{side}_{pin}",
                              (x, y, z + p.pin_radius), (0, 0, 1), (0.0, travel)))
    out.append("</robot>\n")
    return "".join(out)


def treadmill_urdf(t: TreadmillParams) -> str:
    """The treadmill's URDF text: a fixed frame and a sliding belt whose top is z = 0 (on
    one joint along x, or with ``lateral_follow`` on an x joint and a y joint)."""
    t.validate()
    out = ['<?xml version="1.0"?>\n',
           "<!-- GENERATED by `python -m toe_env.bullet.urdf_gen`: do not edit. -->\n",
           '<robot name="treadmill">\n', _MATERIALS]
    # The frame has no collision shapes: a walker that leaves the belt falls through.
    rail_y = t.width / 2 + 0.02
    body = _inertial(1.0, (0, 0, -t.thickness), _box(1.0, t.length, t.width, t.thickness))
    for y in (rail_y, -rail_y):
        body += _geom("box", (0, y, -t.thickness / 2), (t.length + 0.1, 0.03, t.thickness + 0.01),
                      material="frame", collision=False)
    for x in (t.length / 2 + 0.03, -t.length / 2 - 0.03):
        body += _geom("cylinder", (x, 0, -t.thickness / 2), (t.thickness / 2, t.width), _ROT_Y_AXIS,
                      material="frame", collision=False)
    out.append(_link("frame", body))
    bw = t.box_width
    body = _inertial(t.belt_mass, (0, 0, -t.thickness / 2),
                     _box(t.belt_mass, t.box_length, bw, t.thickness))
    body += _geom("box", (0, 0, -t.thickness / 2), (t.box_length, bw, t.thickness),
                  visual=False)
    # Visual: stripes every 0.1 m across the belt so that motion shows (and, on a belt that
    # moves sideways, every 0.25 m along it).
    body += _geom("box", (0, 0, -t.thickness / 2 - 0.0005), (t.box_length, bw, t.thickness),
                  material="belt", collision=False)
    n = int(t.box_length / 0.1)
    for k in range(n):
        x = -t.box_length / 2 + (k + 0.5) * t.box_length / n
        body += _geom("box", (x, 0, 0.0), (0.01, bw * 0.96, 0.0004), material="frame",
                      collision=False)
    if t.lateral_follow:
        n = int(bw / 0.25)
        for k in range(n):
            y = -bw / 2 + (k + 0.5) * bw / n
            body += _geom("box", (0, y, 0.0), (t.box_length * 0.98, 0.01, 0.0004), material="frame",
                          collision=False)
        # The x slide carries a carriage (no shapes), the carriage's y slide the belt.
        carriage = _inertial(t.belt_mass, (0, 0, -t.thickness / 2),
                             _box(t.belt_mass, t.box_length, bw, t.thickness))
        out.append(_link("belt_carriage", carriage))
        out.append(_joint("belt_slide", "prismatic", "frame", "belt_carriage", (0, 0, 0), (1, 0, 0),
                          (1.0, -1.0)))  # lower > upper: no limit
        out.append(_link("belt", body))
        out.append(_joint("belt_slide_lateral", "prismatic", "belt_carriage", "belt", (0, 0, 0),
                          (0, 1, 0), (1.0, -1.0)))
    else:
        out.append(_link("belt", body))
        out.append(_joint("belt_slide", "prismatic", "frame", "belt", (0, 0, 0), (1, 0, 0),
                          (1.0, -1.0)))  # lower > upper: no limit
    out.append("</robot>\n")
    return "".join(out)


def params_json(walker: BulletWalkerParams, treadmill: TreadmillParams) -> str:
    """The parameters the files were generated from, as JSON (written beside them)."""
    data = {"walker": dataclasses.asdict(walker), "treadmill": dataclasses.asdict(treadmill)}
    return json.dumps(data, indent=2, sort_keys=True) + "\n"


def generate(walker: BulletWalkerParams | None = None,
             treadmill: TreadmillParams | None = None) -> dict[str, str]:
    """File name -> text for every generated file."""
    walker = walker or BulletWalkerParams()
    treadmill = treadmill or TreadmillParams()
    return {
        WALKER_FILE: walker_urdf(walker),
        TREADMILL_FILE: treadmill_urdf(treadmill),
        PARAMS_FILE: params_json(walker, treadmill),
    }


def urdf_dir() -> Path:
    """The folder of the generated files, the checkout's or the installed copy
    (:func:`toe_env.bullet.sim.urdf_path` says when a file is missing from it).

    Two places, the checkout first:

    - a source checkout (the repository on ``sys.path``, as ``python -m pytest`` runs, or an
      editable install): ``urdf/`` at the repository's top, beside ``pyproject.toml`` and
      the ``toe_env`` package this module was imported from;
    - an installed wheel: ``toe_env/urdf/`` inside the package (pyproject.toml maps ``urdf/``
      there).

    The checkout wins because its ``urdf/`` is the tracked copy that goes with the code
    running (the generator writes there and its test compares there), whereas a
    ``toe_env/urdf/`` inside a checkout is a leftover of the old layout (``git checkout``
    leaves its untracked ``__pycache__`` behind). A checkout is told by ``pyproject.toml``
    beside ``urdf/``, so a stray top-level ``urdf`` folder in site-packages is never taken.
    """
    package = Path(__file__).resolve().parents[1]
    root = package.parent
    if (root / "pyproject.toml").is_file() and (root / "urdf").is_dir():
        return root / "urdf"
    return package / "urdf"


def write(directory: Path | str, walker: BulletWalkerParams | None = None,
          treadmill: TreadmillParams | None = None) -> list[Path]:
    """Write the generated files into ``directory``; returns their paths."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, text in generate(walker, treadmill).items():
        path = directory / name
        path.write_text(text)
        paths.append(path)
    return paths


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m toe_env.bullet.urdf_gen", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=urdf_dir(), help="output directory")
    ap.add_argument("--check", action="store_true",
                    help="compare with the files in --out instead of writing; exit 1 on a difference")
    args = ap.parse_args(argv)
    if args.check:
        bad = [n for n, t in generate().items()
               if not (args.out / n).exists() or (args.out / n).read_text() != t]
        for n in bad:
            sys.stderr.write(f"{args.out / n} differs from the generator's output\n")
        return 1 if bad else 0
    for path in write(args.out):
        sys.stdout.write(f"wrote {path}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
