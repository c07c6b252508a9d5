"""The symbolic derivation, the generated code, and the paper's Appendix, term by term."""

import random

import numpy as np
import pytest
import sympy as sp

from toe_env.analytic import _generated, derive
from toe_env.analytic.paper_equations import appendix

th, ph, al = derive.Q
thd, phd, ald = derive.QD
l, k, g, gam, px, py, pz = derive.PARAMS


@pytest.mark.slow
def test_generated_code_is_what_the_derivation_gives():
    """Regenerate _generated.py in memory and compare it with the checked-in file."""
    fresh = derive.generate_source()
    if _generated.SYMPY_VERSION == sp.__version__:
        assert fresh == derive.GENERATED_PATH.read_text()
    else:  # another sympy may order the common subexpressions differently: compare values
        ns: dict = {}
        exec(compile(fresh, "<fresh>", "exec"), ns)
        rng = np.random.default_rng(0)
        for _ in range(20):
            args = list(rng.uniform(-0.5, 0.5, 6)) + [1.0, 0.5, 9.8, 0.02] + list(rng.uniform(-0.1, 0.1, 3))
            for name in ("eom_terms", "hip_kinematics", "swing_kinematics"):
                np.testing.assert_allclose(ns[name](*args), getattr(_generated, name)(*args),
                                           rtol=1e-12, atol=1e-12)


def test_heel_phase_positions_are_model_md():
    """With the pivot at the heel, r2 and r3 are exactly the paper's heel-phase positions (docs/model.md)."""
    kin = derive.kinematics()
    R = derive.roll(al)
    r2 = R * sp.Matrix([-l * sp.sin(th), -k, l * sp.cos(th)])
    r3 = R * sp.Matrix([-l * sp.sin(th) - l * sp.sin(ph - th), -2 * k,
                        l * sp.cos(th) - l * sp.cos(ph - th)])
    sub = {px: 0, py: 0, pz: 0}
    assert sp.simplify(kin["r2"].subs(sub) - r2) == sp.zeros(3, 1)
    assert sp.simplify(kin["r3"].subs(sub) - r3) == sp.zeros(3, 1)


def _terms(expr):
    """Split an acceleration into its parts: gravity (rates zero) and the coefficients of
    theta_dot^2, alpha_dot^2 and theta_dot*alpha_dot."""
    zero = {thd: 0, ald: 0, phd: 0}
    return {
        "gravity": expr.subs(zero),
        "theta_dot^2": (sp.diff(expr, thd, 2) / 2).subs(zero),
        "alpha_dot^2": (sp.diff(expr, ald, 2) / 2).subs(zero),
        "theta_dot*alpha_dot": sp.diff(expr, thd, ald).subs(zero),
    }


def _agree(a, b, n=8, seed=1):
    rnd = random.Random(seed)
    fa, fb = sp.lambdify((th, al, gam, k, l), a), sp.lambdify((th, al, gam, k, l), b)
    worst = 0.0
    for _ in range(n):
        s = (rnd.uniform(-0.6, 0.6), rnd.uniform(-0.4, 0.4), rnd.uniform(0, 0.1),
             rnd.uniform(0.1, 0.6), rnd.uniform(0.5, 1.5))
        va, vb = float(fa(*s)), float(fb(*s))
        worst = max(worst, abs(va - vb) / max(1e-12, abs(va)))
    return worst


# What the comparison shows (docs/model.md says the same): the roll equation of the
# Appendix agrees with the derivation in every term; the stance equation's printed
# form differs in every term by a few per cent.
EXPECTED = {
    ("alpha", "gravity"): True, ("alpha", "theta_dot^2"): True,
    ("alpha", "alpha_dot^2"): True, ("alpha", "theta_dot*alpha_dot"): True,
    ("theta", "gravity"): False, ("theta", "theta_dot^2"): False,
    ("theta", "alpha_dot^2"): False, ("theta", "theta_dot*alpha_dot"): False,
}


def test_appendix_term_by_term():
    thdd, _, aldd = derive.accelerations_symbolic()
    sub = {px: 0, py: 0, pz: 0, g: sp.Rational(98, 10)}
    ours = {"theta": thdd.subs(sub), "alpha": aldd.subs(sub)}
    paper_th, _, paper_al = (e.subs(g, sp.Rational(98, 10)) for e in appendix())
    theirs = {"theta": paper_th, "alpha": paper_al}
    found = {}
    for eq in ("theta", "alpha"):
        to, tt = _terms(ours[eq]), _terms(theirs[eq])
        for part in to:
            found[(eq, part)] = _agree(to[part], tt[part]) < 1e-10
    assert found == EXPECTED


def test_mass_matrix_is_symmetric_positive_definite():
    M = derive.equations_of_motion()["M"]
    f = sp.lambdify((th, al, k, l, px, py, pz), M)
    rng = np.random.default_rng(3)
    for _ in range(20):
        m = np.array(f(*rng.uniform(-0.5, 0.5, 2), 0.5, 1.0, *rng.uniform(-0.1, 0.1, 3)), float)
        np.testing.assert_allclose(m, m.T)
        assert np.all(np.linalg.eigvalsh(m) > 0)


@pytest.mark.slow
def test_planar_limit_is_garcia():
    """k = 0, alpha = 0: theta'' = (g/l) sin(theta - gamma) and Garcia's swing equation."""
    thdd, phdd, _ = derive.accelerations_symbolic(planar=True)
    sub = {k: 0, al: 0, ald: 0, px: 0, py: 0, pz: 0}
    assert sp.simplify(thdd.subs(sub) - g / l * sp.sin(th - gam)) == 0
    # Garcia (scaled time, phi measured as here):
    # phi'' = theta'' + thd^2 sin(phi) - (g/l) cos(theta - gam) sin(phi)
    garcia_phdd = g / l * sp.sin(th - gam) + thd**2 * sp.sin(ph) - g / l * sp.cos(th - gam) * sp.sin(ph)
    assert sp.simplify(sp.expand_trig(phdd.subs(sub) - garcia_phdd)) == 0
