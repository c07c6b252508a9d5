"""Symbolic derivation of the walker's equations of motion (sympy).

This is the single source of the analytic model's continuous dynamics. It follows the
seed paper's eqs. (1)-(6) -- positions of the point masses, gravity, Jacobians, the
principle of virtual work -- with the kinematics of ``docs/model.md`` (which fixes the
typos of the paper's eq. (1)) and a general stance pivot: the stance leg-and-foot is one
rigid body that pitches (theta) and rolls (alpha) about a single point ``p`` of the foot
(heel ``p = 0``, toe tip, arch pin tip).

With ``S(theta, alpha) = R(alpha) Ry(theta)`` the stance body's rotation and the pivot
fixed at the slope-frame origin,

- hip:        ``r2 = S (h - p)``,  ``h = (0, -k, l)`` the hip in the foot frame;
- swing foot: ``r3 = r2 + R(alpha) (-l sin(phi - theta), -k, -l cos(phi - theta))``.

For ``p = 0`` these are exactly the paper's heel-phase positions (``docs/model.md``).

The foot masses are taken to zero analytically: the stance and roll equations are the
hip's alone, ``J2^T (m_h r2'' - m_h g) = 0``, i.e. ``M qs'' = f`` with
``M = m_h J2^T J2`` (the mass matrix, exposed) and ``f = m_h J2^T (g - J2' qs')``; the
swing equation is the O(m_f) equation divided by m_f,
``a3 . (r3'' - g) = 0`` with ``a3 = dr3/dphi``, linear in the three accelerations:
``c_theta theta'' + c_phi phi'' + c_alpha alpha'' = d``.

Run ``python -m toe_env.analytic.derive`` to regenerate ``_generated.py`` (checked in;
a test regenerates it and compares).
"""

from __future__ import annotations

import functools
import pathlib
import sys

import sympy as sp

GENERATED_PATH = pathlib.Path(__file__).with_name("_generated.py")

# Symbols. State: th, ph, al and their rates; parameters: l, k, g, gam (slope),
# px, py, pz (pivot offset in the foot frame). The generated code takes gravity as its
# slope-frame components gx = g sin(gam), gz = g cos(gam) (two trigonometric calls fewer
# in every right-hand side); the symbolic results are given in g and gam.
th, ph, al = sp.symbols("th ph al", real=True)
thd, phd, ald = sp.symbols("thd phd ald", real=True)
l, k, g, gam = sp.symbols("l k g gam", positive=True)
gx, gz = sp.symbols("gx gz", real=True)
px, py, pz = sp.symbols("px py pz", real=True)

Q = (th, ph, al)
QD = (thd, phd, ald)
PARAMS = (l, k, g, gam, px, py, pz)
ARGS = Q + QD + PARAMS
"""Arguments of the symbolic results (``accelerations_symbolic``)."""
CODE_ARGS = Q + QD + (l, k, gx, gz, px, py, pz)
"""Arguments of the generated functions."""
_GRAVITY = {gx: g * sp.sin(gam), gz: g * sp.cos(gam)}


def roll(a):
    """R(alpha) of ``docs/model.md``: (x, y, z) -> (x, y cos a + z sin a, -y sin a + z cos a)."""
    return sp.Matrix([[1, 0, 0], [0, sp.cos(a), sp.sin(a)], [0, -sp.sin(a), sp.cos(a)]])


def pitch(t):
    """Pitch of the leg by theta: (0, 0, l) -> (-l sin t, 0, l cos t)."""
    return sp.Matrix([[sp.cos(t), 0, -sp.sin(t)], [0, 1, 0], [sp.sin(t), 0, sp.cos(t)]])


def _time_derivative(expr, coords, rates):
    """d/dt of an expression in the coordinates (rates = their time derivatives)."""
    return sum((sp.diff(expr, c) * r for c, r in zip(coords, rates, strict=True)), sp.S.Zero)


@functools.cache
def kinematics():
    """Positions and Jacobians: dict of sympy matrices."""
    S = roll(al) * pitch(th)
    hip_in_foot = sp.Matrix([0, -k, l])
    pivot = sp.Matrix([px, py, pz])
    r2 = S * (hip_in_foot - pivot)
    r3 = r2 + roll(al) * sp.Matrix([-l * sp.sin(ph - th), -k, -l * sp.cos(ph - th)])
    J2 = r2.jacobian([th, al])          # 3x2, stance coordinates (theta, alpha)
    J3 = r3.jacobian([th, ph, al])      # 3x3, all coordinates
    return {"S": S, "r2": r2, "r3": r3, "J2": J2, "J3": J3}


@functools.cache
def equations_of_motion():
    """Mass matrix, forcing and swing-equation coefficients (per unit hip mass).

    Returns a dict with ``M`` (2x2, J2^T J2), ``f`` (2x1), ``c`` (1x3 swing coefficients
    on (theta'', phi'', alpha'')) and ``d`` (swing right-hand side). Multiply M and f by
    m_h for physical units; the accelerations do not depend on m_h. Gravity enters as
    (gx, 0, -gz) = g (sin gam, 0, -cos gam).
    """
    kin = kinematics()
    J2, J3, r3 = kin["J2"], kin["J3"], kin["r3"]
    gvec = sp.Matrix([gx, 0, -gz])
    qs_d = sp.Matrix([thd, ald])
    J2dot = J2.applyfunc(lambda e: _time_derivative(e, Q, QD))
    M = J2.T * J2
    f = J2.T * (gvec - J2dot * qs_d)
    a3 = r3.diff(ph)
    qd = sp.Matrix(QD)
    J3dot = J3.applyfunc(lambda e: _time_derivative(e, Q, QD))
    c = (a3.T * J3)                      # 1x3
    d = (a3.T * (gvec - J3dot * qd))[0, 0]
    return {"M": M, "f": f, "c": c, "d": d}


def accelerations_symbolic(planar: bool = False):
    """Closed-form (theta'', phi'', alpha'') as sympy expressions (slow; for tests/docs)."""
    eom = equations_of_motion()
    M, f, c, d = eom["M"], eom["f"], eom["c"], eom["d"]
    if planar:
        thdd = f[0] / M[0, 0]
        aldd = sp.S.Zero
    else:
        det = M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0]
        thdd = (M[1, 1] * f[0] - M[0, 1] * f[1]) / det
        aldd = (M[0, 0] * f[1] - M[1, 0] * f[0]) / det
    phdd = (d - c[0] * thdd - c[2] * aldd) / c[1]
    return tuple(sp.sympify(e).subs(_GRAVITY) for e in (thdd, phdd, aldd))


def _flatten():
    kin = kinematics()
    eom = equations_of_motion()
    M, f, c = eom["M"], eom["f"], eom["c"]
    planar = {k: 0, al: 0, ald: 0}
    outputs = {
        "eom_terms": [M[0, 0], M[0, 1], M[1, 1], f[0], f[1], c[0], c[1], c[2], eom["d"]],
        # the sagittal limit (k = 0, alpha = alpha_dot = 0): far shorter expressions
        # (sin and cos of phi - theta expanded: four trigonometric calls instead of six)
        "eom_terms_planar": [sp.expand_trig(sp.simplify(e.subs(planar)))
                             for e in (M[0, 0], f[0], c[0], c[1], eom["d"])],
        "hip_kinematics": list(kin["r2"]) + list(kin["J2"]),
        "swing_kinematics": list(kin["r3"]) + list(kin["J3"]),
    }
    return outputs


_DOCS = {
    "eom_terms": "(M00, M01, M11, f0, f1, c_theta, c_phi, c_alpha, d) per unit hip mass.",
    "eom_terms_planar": "(M00, f0, c_theta, c_phi, d) with k = 0, alpha = alpha_dot = 0.",
    "hip_kinematics": "(r2[0..2], J2 row-major 3x2) of the hip relative to the pivot.",
    "swing_kinematics": "(r3[0..2], J3 row-major 3x3) of the swing foot relative to the pivot.",
}


def _code(expr) -> str:
    """Python source of one output; constants as floats so every output is a float."""
    if expr.is_number:
        return repr(float(expr))
    return sp.pycode(expr, fully_qualified_modules=False)


def generate_source() -> str:
    """The text of ``_generated.py``."""
    lines = [
        '"""Generated by ``python -m toe_env.analytic.derive`` -- do not edit.',
        "",
        "Equations of motion and kinematics of the analytic walker, from the sympy",
        f"derivation in ``derive.py`` (sympy {sp.__version__}). Arguments:",
        "(th, ph, al, thd, phd, ald, l, k, gx, gz, px, py, pz) with gx = g sin(gamma),",
        "gz = g cos(gamma).",
        '"""',
        "",
        "from math import cos, sin",
        "",
        f'SYMPY_VERSION = "{sp.__version__}"',
        "",
    ]
    argnames = ", ".join(str(a) for a in CODE_ARGS)
    for name, exprs in _flatten().items():
        replacements, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("x"), optimizations="basic")
        lines.append("")
        lines.append(f"def {name}({argnames}):")
        lines.append(f'    """{_DOCS[name]}"""')
        used = set().union(*(e.free_symbols for e in reduced)) | set().union(
            *(e.free_symbols for _, e in replacements)) if replacements else set().union(
            *(e.free_symbols for e in reduced))
        for a in CODE_ARGS:
            if a not in used:
                lines.append(f"    _ = {a}  # unused")
        for sym, expr in replacements:
            lines.append(f"    {sym} = {sp.pycode(expr, fully_qualified_modules=False)}")
        outs = ", ".join(_code(e) for e in reduced)
        lines.append(f"    return ({outs},)")
        lines.append("")
    text = "\n".join(lines)
    return text.replace("math.", "")


def write_generated(path: pathlib.Path = GENERATED_PATH) -> pathlib.Path:
    path.write_text(generate_source())
    return path


def main(argv=None) -> int:
    out = write_generated()
    print(f"wrote {out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
