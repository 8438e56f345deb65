"""Bad URDF numbers and bad load_robot arguments give named errors (issue 9, first part)."""

import numpy as np
import pytest

import symctl
from symctl import errors

BODY = """<link name="a"><inertial><origin xyz="0 0 0"/><mass value="1"/>
<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>"""


def _urdf(tmp_path, limit='<limit lower="-1" upper="1" effort="5" velocity="2"/>', dynamics=""):
    p = tmp_path / "b.urdf"
    p.write_text(f"""<?xml version="1.0"?><robot name="b"><link name="base"/>{BODY}
<joint name="shoulder" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/>
{limit}{dynamics}</joint></robot>""")
    return p


@pytest.mark.parametrize("limit, field", [
    ('<limit lower="1" upper="-1" effort="5" velocity="2"/>', "lower"),
    ('<limit lower="-1" upper="1" effort="-5" velocity="2"/>', "effort"),
    ('<limit lower="-1" upper="1" effort="5" velocity="-2"/>', "velocity"),
    ('<limit lower="abc" upper="1" effort="5" velocity="2"/>', "lower"),
])
def test_bad_limits_name_the_joint_and_field(tmp_path, limit, field):
    with pytest.raises(errors.URDFError, match=f"shoulder.*{field}"):
        symctl.load_robot(_urdf(tmp_path, limit=limit))


@pytest.mark.parametrize("dynamics, field", [('<dynamics damping="-0.1"/>', "damping"),
                                             ('<dynamics damping="0.1" friction="-1"/>', "friction")])
def test_negative_damping_or_friction_name_the_joint(tmp_path, dynamics, field):
    with pytest.raises(errors.URDFError, match=f"shoulder.*{field}"):
        symctl.load_robot(_urdf(tmp_path, dynamics=dynamics))


@pytest.mark.parametrize("kw, field", [({"payload": "abc"}, "payload"), ({"payload": -1.0}, "payload"),
                                       ({"payload": True}, "payload"), ({"gravity": "abc"}, "gravity"),
                                       ({"gravity": [0, 0]}, "gravity"), ({"gravity": [0, "x", 1]}, "gravity")])
def test_bad_load_arguments_are_input_errors(kw, field):
    with pytest.raises(errors.InputError) as raised:
        symctl.load_robot("planar2dof", **kw)
    assert raised.value.field == field


def test_finite_inputs_that_overflow_inside_the_graph_raise_named_errors():
    r = symctl.load_robot("planar2dof")
    with pytest.raises(errors.NonFiniteError) as raised:
        r.rnea([0.1, 0.2], [1e160, 1e160], [0.0, 0.0])
    assert raised.value.field == "rnea output tau"
    assert raised.value.value == "non-finite values from finite inputs"
    assert abs(float(r.rnea([0.1, 0.2], [0.0, 0.0], [0.0, 0.0])[0])) > 0  # a normal call still works


# --- inertia_check, dropped inertials, singular mass matrices ---------------------------------

def _arm(tmp_path, origin='xyz="0 0 0"', ixx=0.1, iyy=0.1, izz=0.1, ixy=0.0, leaf=""):
    p = tmp_path / "c.urdf"
    p.write_text(f"""<?xml version="1.0"?><robot name="c"><link name="base"/>
<link name="a"><inertial><origin {origin}/><mass value="1"/>
<inertia ixx="{ixx}" ixy="{ixy}" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/></inertial></link>
<joint name="shoulder" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 1 0"/>
<limit lower="-2" upper="2" effort="5" velocity="2"/></joint>{leaf}</robot>""")
    return p


LEAF = """<link name="tip"/><joint name="wrist" type="revolute"><parent link="a"/><child link="tip"/>
<origin xyz="0.5 0 0"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="5" velocity="2"/></joint>"""


@pytest.mark.parametrize("origin", ['xyz="nan 0 0"', 'xyz="abc 0 0"', 'xyz="0 0"', 'rpy="0 inf 0"'])
def test_unreadable_inertial_origin_names_the_link(tmp_path, origin):
    # urdfdom drops such an <inertial> (stderr only): the model would silently lose 1 kg
    with pytest.raises(errors.URDFError, match="link 'a' <inertial><origin"):
        symctl.load_robot(_arm(tmp_path, origin=origin))


def test_parsed_masses_are_cross_checked_against_the_xml(tmp_path):
    import xml.etree.ElementTree as ET

    import pinocchio as pin

    from symctl.robots.robot import _cross_check_masses
    path = _arm(tmp_path)
    root = ET.parse(path).getroot()
    model = pin.buildModelFromUrdf(str(path))
    _cross_check_masses(root, model, path)  # consistent: no error
    root.find("link[@name='a']/inertial/mass").set("value", "2.5")  # what Pinocchio did not see
    with pytest.raises(errors.URDFError) as raised:
        _cross_check_masses(root, model, path)
    assert raised.value.where.startswith("URDF file ")
    assert "shoulder" in raised.value.problem


def test_inertia_check_rejects_unknown_modes():
    with pytest.raises(errors.InputError) as raised:
        symctl.load_robot("planar2dof", inertia_check="strict")
    assert raised.value.field == "inertia_check"
    assert raised.value.value == "strict"


def test_real_violation_warns_by_default_and_matches_pinocchio(tmp_path):
    import pinocchio as pin

    path = _arm(tmp_path, ixx=0.01, iyy=0.01, izz=1.0)
    with pytest.warns(errors.InertiaWarning, match="link 'a'.*triangle"):
        r = symctl.load_robot(path)
    model = pin.buildModelFromUrdf(str(path))
    q = np.array([0.7])
    M_pin = pin.crba(model, model.createData(), q)
    assert np.allclose(np.array(r.mass_matrix(q)), M_pin, rtol=1e-12, atol=1e-14)


def test_inertia_check_off_is_silent(tmp_path, recwarn):
    symctl.load_robot(_arm(tmp_path, ixx=0.01, iyy=0.01, izz=1.0), inertia_check="off")
    assert not [w for w in recwarn if issubclass(w.category, errors.InertiaWarning)]


@pytest.mark.parametrize("mode", ["warn", "error"])
def test_round_off_is_not_a_violation(tmp_path, recwarn, mode):
    # an exactly degenerate rod written with a 1e-35 off-diagonal: eigenvalue -1e-35
    symctl.load_robot(_arm(tmp_path, ixx=0.0, iyy=0.1, izz=0.1, ixy=1e-35), inertia_check=mode)
    assert not [w for w in recwarn if issubclass(w.category, errors.InertiaWarning)]


def test_singular_mass_matrix_names_the_joint_and_refuses_forward_dynamics(tmp_path):
    with pytest.warns(errors.InertiaWarning, match=r"singular.*\['wrist'\]"):
        r = symctl.load_robot(_arm(tmp_path, leaf=LEAF))
    with pytest.raises(errors.InertiaError) as raised:
        r.forward_dynamics
    assert "wrist" in raised.value.problem
    with pytest.raises(errors.InertiaError) as raised:
        r.parametric.forward_dynamics
    assert "wrist" in raised.value.problem
    assert np.isfinite(np.array(r.rnea([0.1, 0.2], [0.0, 0.0], [0.0, 0.0]))).all()  # inverse dynamics works


def test_singular_mass_matrix_is_an_error_under_error(tmp_path):
    with pytest.raises(errors.InertiaError) as raised:
        symctl.load_robot(_arm(tmp_path, leaf=LEAF), inertia_check="error")
    assert "['wrist']" in raised.value.problem
    assert "armature" in raised.value.problem


def test_armature_makes_the_mass_matrix_regular(tmp_path, recwarn):
    r = symctl.load_robot(_arm(tmp_path, leaf=LEAF), armature=[0.0, 0.01])
    assert not [w for w in recwarn if issubclass(w.category, errors.InertiaWarning)]
    assert np.isfinite(np.array(r.forward_dynamics([0.1, 0.2], [0.0, 0.0], [0.0, 0.0]))).all()


def test_zero_effort_means_unlimited_with_a_warning(tmp_path):
    with pytest.warns(errors.URDFWarning, match="shoulder.*effort = 0"):
        r = symctl.load_robot(_urdf(tmp_path, limit='<limit lower="-1" upper="1" effort="0" velocity="2"/>'))
    assert r.effort_limits[0] == np.inf


ERD_REFUSED_BEFORE = ["anymal_b_simple_description/robots/anymal.urdf", "go1_description/urdf/go1.urdf",
                      "icub_description/robots/icub.urdf", "pr2_description/urdf/pr2.urdf",
                      "tiago_description/robots/tiago.urdf", "allegro_hand_description/urdf/allegro_left_hand.urdf",
                      "hyq_description/robots/hyq_no_sensors.urdf", "bolt_description/robots/bolt.urdf"]


@pytest.mark.parametrize("rel", ERD_REFUSED_BEFORE)
def test_published_urdfs_load_by_default_and_match_pinocchio(rel):
    import warnings

    import pinocchio as pin

    from symctl.robots.registry import erd_dir
    path = erd_dir() / rel
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = symctl.load_robot(path)
    q = np.random.default_rng(3).uniform(-1, 1, r.nq)
    M_pin = np.array(pin.crba(r.pin_model, r.pin_model.createData(), r.pin_q(q)))
    M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
    # snapped placements (tree.SNAP_TOL = 1e-10) move entries by ~1e-12 of the largest one
    assert np.allclose(np.array(r.mass_matrix(q)), M_pin, rtol=1e-9, atol=1e-10 * np.abs(M_pin).max())


@pytest.mark.parametrize("ee", [5, None.__class__, ["ee"]])
def test_ee_frame_of_the_wrong_type(ee):
    with pytest.raises(errors.InputError) as raised:
        symctl.load_robot("planar2dof", ee_frame=ee)
    assert raised.value.field == "ee_frame"


def test_a_directory_is_not_a_urdf(tmp_path):
    with pytest.raises(errors.RobotNotFoundError, match="is a directory"):
        symctl.load_robot(tmp_path)


def test_pin_q_checks_its_length():
    with pytest.raises(errors.ShapeError) as raised:
        symctl.load_robot("planar2dof").pin_q([1.0, 2.0, 3.0])
    assert raised.value.field == "q"
    assert raised.value.value == (3,)


_LIMITLESS = ('<?xml version="1.0"?><robot name="b"><link name="a"/><link name="c"><inertial><mass value="1"/>'
              '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>'
              '<joint name="j" type="revolute"><parent link="a"/><child link="c"/><axis xyz="0 0 1"/>{extra}</joint>'
              '</robot>')


@pytest.mark.parametrize("extra, said", [("", "Joint [j] is of type REVOLUTE but it does not specify limits"),
                                         ('<limit lower="-1" upper="1" effort="1" velocity="1"/><origin xyz="0 0 zz"/>',
                                          "Unable to parse component [zz] to a double")])
def test_the_urdf_parser_s_own_message_is_in_the_error_and_not_on_stderr(tmp_path, capfd, extra, said):
    import symctl
    from symctl import errors

    p = tmp_path / "m.urdf"
    p.write_text(_LIMITLESS.format(extra=extra))
    with pytest.raises(errors.URDFError) as exc:
        symctl.load_robot(p)
    captured = capfd.readouterr()
    assert said in str(exc.value)
    assert not ("at line" in str(exc.value))
    assert captured.err == ""


def test_parser_messages_drop_the_source_locations():
    from symctl.robots.urdf_parse import parser_messages

    text = "Error:   first\n         at line 607 in /project/joint.cpp\nError:   second\n"
    assert parser_messages(text) == "first; second"


def test_a_valid_urdf_loads_with_nothing_on_stderr(capfd):
    import symctl

    symctl.load_robot("scara3dof", floating_base=True)
    assert capfd.readouterr().err == ""
