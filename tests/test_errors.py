"""Bad input raises symctl.errors exceptions that name what is wrong."""

import numpy as np
import pytest
from helpers import robot

import symctl
from symctl import errors
from symctl.compare import compare_model

GOOD_LINK = """<link name="{name}"><inertial><origin xyz="0 0 0"/><mass value="{m}"/>
<inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/></inertial></link>"""


def urdf(tmp_path, joint_type="revolute", m=1.0, ixx=0.1, iyy=0.1, izz=0.1, extra=""):
    text = f"""<?xml version="1.0"?><robot name="t"><link name="base"/>
{GOOD_LINK.format(name="arm", m=m, ixx=ixx, iyy=iyy, izz=izz)}
<joint name="shoulder" type="{joint_type}"><parent link="base"/><child link="arm"/>
<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>{extra}</robot>"""
    p = tmp_path / "t.urdf"
    p.write_text(text)
    return p


def test_good_minimal_urdf_loads(tmp_path):
    assert symctl.load_robot(urdf(tmp_path)).nq == 1


def test_missing_file_names_the_path(tmp_path):
    with pytest.raises(errors.RobotNotFoundError, match="nope.urdf"):
        symctl.load_robot(tmp_path / "nope.urdf")


def test_unknown_robot_name_lists_choices():
    with pytest.raises(errors.RobotNotFoundError, match="puma560"):
        symctl.load_robot("no_such_robot")


def test_malformed_xml(tmp_path):
    p = tmp_path / "bad.urdf"
    p.write_text("<robot name='x'><link name='a'></robot>")
    with pytest.raises(errors.URDFError) as raised:
        symctl.load_robot(p)
    assert raised.value.where.startswith("URDF file ")
    assert "malformed XML" in raised.value.problem


def test_no_movable_joint(tmp_path):
    with pytest.raises(errors.URDFError) as raised:
        symctl.load_robot(urdf(tmp_path, joint_type="fixed"))
    assert raised.value.where.startswith("URDF file ")
    assert "no movable joint" in raised.value.problem


@pytest.mark.parametrize("jtype", ["floating", "planar", "spherical"])
def test_unsupported_joint_type_names_the_joint(tmp_path, jtype):
    with pytest.raises(errors.UnsupportedJointError, match=f"joint 'shoulder': type '{jtype}'"):
        symctl.load_robot(urdf(tmp_path, joint_type=jtype))


def test_negative_mass_names_the_link_under_every_inertia_check(tmp_path):
    for mode in ("warn", "error", "off"):
        with pytest.raises(errors.InertiaError) as raised:
            symctl.load_robot(urdf(tmp_path, m=-1.0), inertia_check=mode)
        assert raised.value.where == "link 'arm'"


def test_zero_mass_with_inertia_names_the_link_under_error(tmp_path):
    with pytest.raises(errors.InertiaError) as raised:
        symctl.load_robot(urdf(tmp_path, m=0.0), inertia_check="error")
    assert raised.value.where == "link 'arm'"
    assert "inertia_check='warn'" in raised.value.problem


def test_indefinite_inertia_names_the_link(tmp_path):
    with pytest.raises(errors.InertiaError) as raised:
        symctl.load_robot(urdf(tmp_path, ixx=-0.1), inertia_check="error")
    assert raised.value.where == "link 'arm'"
    assert "positive semi-definite" in raised.value.problem


def test_inertia_violating_triangle_inequality(tmp_path):
    with pytest.raises(errors.InertiaError) as raised:
        symctl.load_robot(urdf(tmp_path, ixx=0.01, iyy=0.01, izz=1.0), inertia_check="error")
    assert raised.value.where == "link 'arm'"
    assert "triangle inequality" in raised.value.problem


def test_wrong_vector_length_names_the_input():
    with pytest.raises(errors.ShapeError) as raised:
        robot("puma560").mass_matrix(np.zeros(5))
    assert raised.value.field == "mass_matrix(q)"
    assert raised.value.value == (5,)


def test_wrong_number_of_arguments():
    with pytest.raises(errors.ShapeError) as raised:
        robot("puma560").rnea(np.zeros(6))
    assert raised.value.field == "rnea arguments"
    assert raised.value.value == 1


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_state_names_the_input(bad):
    dq = np.zeros(6)
    dq[2] = bad
    with pytest.raises(errors.NonFiniteError) as raised:
        robot("puma560").forward_dynamics(np.zeros(6), dq, np.zeros(6))
    assert raised.value.field == "forward_dynamics(dq)"


def test_symbolic_calls_are_not_checked():
    import casadi as ca

    assert robot("planar2dof").mass_matrix(ca.SX.sym("q", 2)).shape == (2, 2)


@pytest.mark.parametrize("kw, field", [({"payload": -1.0}, "payload"), ({"armature": [1.0, 2.0]}, "armature"),
                                       ({"gravity": [0, 9.81]}, "gravity"), ({"ee_frame": "nope"}, "ee_frame")])
def test_bad_load_options_name_the_field(kw, field):
    with pytest.raises(errors.InputError) as raised:
        symctl.load_robot("mico4dof", **kw)
    assert raised.value.field == field


def test_bad_friction_smoothing():
    with pytest.raises(errors.InputError) as raised:
        robot("planar2dof").friction_function(smooth=-1.0)
    assert raised.value.field == "smooth"
    assert raised.value.value == -1.0


def test_compare_spec_refuses_code(tmp_path):
    p = tmp_path / "evil.toml"
    p.write_text('robot = "planar2dof"\n[terms.M11]\nexpr = "__import__(\'os\').system(\'true\')"\nreference = "M[0,0]"\n')
    with pytest.raises(errors.CompareSpecError, match="not allowed"):
        compare_model(p)


def test_compare_spec_unknown_symbol(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text('robot = "planar2dof"\n[terms.M11]\nexpr = "m9 * cos(q2)"\nreference = "M[0,0]"\n')
    with pytest.raises(errors.CompareSpecError, match="unknown symbol 'm9'"):
        compare_model(p)


def test_compare_spec_bad_reference(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text('robot = "planar2dof"\n[terms.M11]\nexpr = "1"\nreference = "M[5,0]"\n')
    with pytest.raises(errors.CompareSpecError, match="out of range"):
        compare_model(p)


# --- the URDF errors' structure --------------------------------------------------------------------

def test_a_urdf_error_is_where_then_what():
    e = errors.InertiaError("link 'arm'", "<inertial> has no <mass>")
    assert str(e) == "link 'arm': <inertial> has no <mass>"


def test_a_urdf_error_without_a_place_is_its_problem():
    e = errors.URDFError("the mass matrix is singular")
    assert e.where == ""
    assert str(e) == "the mass matrix is singular"


def test_a_urdf_error_keeps_its_fields_through_a_process_boundary():
    import copy

    e = copy.copy(errors.UnsupportedJointError("joint 'j'", "type 'planar' is not supported"))
    assert type(e) is errors.UnsupportedJointError
    assert e.where == "joint 'j'"
    assert e.problem == "type 'planar' is not supported"


def test_a_floating_base_error_is_an_input_error_with_fields():
    e = errors.FloatingBaseError("robot", "solo12", "a fixed-base robot")
    assert e.field == "robot"
    assert isinstance(e, errors.UnsupportedJointError)


def test_an_ik_error_names_the_point_and_its_coordinates():
    e = errors.IKError(2, (0.5, 0.25, 1.0), "is out of reach")
    assert str(e) == "point 2 (x=0.5, y=0.25, z=1) is out of reach"


def test_an_ik_error_keeps_its_fields_through_a_process_boundary():
    import copy

    e = copy.copy(errors.IKError(1, (0.4, 0.1), "is out of reach"))
    assert e.point == 1
    assert e.position == (0.4, 0.1)
