"""The generated URDF files, the parameter dataclasses and their errors."""

import math

import pytest

from toe_env.bullet import urdf_gen
from toe_env.bullet.params import BulletWalkerParams, ParameterError, SimParams, TreadmillParams
from toe_env.bullet.sim import BulletSim, URDFNotFoundError, urdf_path
from toe_env.bullet.walker import BulletWalker, LaunchState

pytestmark = pytest.mark.bullet


def test_checked_in_files_match_the_generator():
    for name, text in urdf_gen.generate().items():
        with open(urdf_path(name)) as fh:
            assert fh.read() == text, f"{name} is stale: run `python -m toe_env.bullet.urdf_gen`"
    assert urdf_gen.main(["--check"]) == 0


def test_generator_check_flags_a_difference(tmp_path):
    urdf_gen.write(tmp_path)
    assert urdf_gen.main(["--check", "--out", str(tmp_path)]) == 0
    (tmp_path / "walker.urdf").write_text("<robot/>")
    assert urdf_gen.main(["--check", "--out", str(tmp_path)]) == 1


def test_paper_dimensions():
    p = BulletWalkerParams()
    assert 0.27 <= p.height <= 0.33  # about 300 mm tall
    assert 0.17 <= p.width <= 0.23  # about 200 mm wide
    assert p.weight_mass == 0.45


@pytest.mark.parametrize("field,value", [("sole_radius", math.nan), ("thigh_length", -0.1),
                                         ("hip_half_width", 1.0), ("weight_count", 2.5)])
def test_invalid_walker_parameter_names_field_and_range(field, value):
    with pytest.raises(ParameterError) as err:
        BulletWalkerParams(**{field: value})
    msg = str(err.value)
    assert field in msg
    assert "[" in msg and "]" in msg


def test_invalid_other_parameters():
    with pytest.raises(ParameterError, match=r"time_step.*\[0.0001, 0.005\]"):
        SimParams(time_step=0.1)
    with pytest.raises(ParameterError, match="slope_deg"):
        SimParams(slope_deg=float("inf"))
    with pytest.raises(ParameterError, match="friction"):
        TreadmillParams(friction=-1)
    with pytest.raises(ParameterError, match="weight_on"):
        BulletWalkerParams(weight_on="knee")
    with pytest.raises(ParameterError, match="stance"):
        LaunchState(stance="middle")
    with pytest.raises(ParameterError, match="pitch_rate"):
        LaunchState(pitch_rate=float("nan"))


def test_missing_urdf_file_is_a_clear_error():
    with pytest.raises(URDFNotFoundError, match="nope.urdf.*urdf_gen"):
        urdf_path("nope.urdf")


def test_bodies_and_joints_by_name_and_inertia_from_file():
    sim = BulletSim()
    try:
        w = BulletWalker(sim)
        names = set(w.body.joints)
        for side in ("left", "right"):
            for j in ("hip", "knee", "ankle", "toe_pin", "arch_pin"):
                assert f"{side}_{j}" in names
        with pytest.raises(KeyError, match="no joint 'elbow'"):
            w.body.joint("elbow")
        # mass of the hip link comes from the file (axle + two 0.45 kg weights)
        p = w.params
        m = sim.client.getDynamicsInfo(w.uid, -1)[0]
        assert m == pytest.approx(p.hip_mass + p.weight_count * p.weight_mass)
        n_links = sim.client.getNumJoints(w.uid)
        total = sum(sim.client.getDynamicsInfo(w.uid, i)[0] for i in range(-1, n_links))
        assert total == pytest.approx(p.total_mass)
        # passive joints: motors off and no damping, so in free fall (no gravity) a hip
        # set spinning keeps spinning
        c = sim.client
        c.setGravity(0, 0, 0)
        c.resetBasePositionAndOrientation(w.uid, [0, 0, 1.0], [0, 0, 0, 1])
        c.resetJointState(w.uid, w.hip["left"], 0.0, 1.0)
        for _ in range(200):
            sim.step()
        rel = c.getJointState(w.uid, w.hip["left"])[1] - c.getJointState(w.uid, w.hip["right"])[1]
        assert abs(rel) > 0.9
    finally:
        sim.close()
        sim.close()


def test_no_gymnasium_import_in_bullet_layer():
    import pathlib

    root = pathlib.Path(urdf_gen.__file__).parent
    for f in root.glob("*.py"):
        text = f.read_text()
        assert "import gymnasium" not in text and "from gymnasium" not in text, f
