"""Bad URDF numbers and bad load_robot arguments give named errors (issue 9, first part)."""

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
    with pytest.raises(errors.InputError, match=field):
        symctl.load_robot("planar2dof", **kw)


def test_finite_inputs_that_overflow_inside_the_graph_raise_named_errors():
    r = symctl.load_robot("planar2dof")
    with pytest.raises(errors.NonFiniteError, match="rnea output"):
        r.rnea([0.1, 0.2], [1e160, 1e160], [0.0, 0.0])
    assert abs(float(r.rnea([0.1, 0.2], [0.0, 0.0], [0.0, 0.0])[0])) > 0  # a normal call still works
