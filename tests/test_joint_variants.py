"""Every Pinocchio 1-DoF joint model variant, from one mechanism, against Pinocchio's own dynamics."""

import numpy as np
import pinocchio as pin
import pytest

import symctl
from symctl import errors

LINK = """<link name="{n}"><inertial><origin xyz="0.1 0.02 -0.03" rpy="0.1 0.2 0.3"/><mass value="{m}"/>
<inertia ixx="0.02" ixy="0.001" ixz="0" iyy="0.03" iyz="0.002" izz="0.04"/></inertial></link>"""

VARIANTS = {  # (URDF type, axis): revolute / prismatic / unbounded, aligned / unaligned
    "revolute-aligned": ("revolute", "0 0 1"), "revolute-unaligned": ("revolute", "0.6 0.8 0"),
    "continuous-aligned": ("continuous", "0 1 0"), "continuous-unaligned": ("continuous", "0.6 0.8 0"),
    "prismatic-aligned": ("prismatic", "1 0 0"), "prismatic-unaligned": ("prismatic", "0 0.6 0.8"),
}


def _urdf(tmp_path, jtype, axis):
    lim = '<limit lower="-1" upper="1" effort="50" velocity="5"/>' if jtype != "continuous" else \
        '<limit effort="50" velocity="5"/>'
    text = f"""<?xml version="1.0"?><robot name="v"><link name="base"/>{LINK.format(n="a", m=1.2)}{LINK.format(n="b", m=0.7)}
<joint name="j1" type="{jtype}"><parent link="base"/><child link="a"/><origin xyz="0 0 0.2" rpy="0.3 0 0"/>
<axis xyz="{axis}"/>{lim}<dynamics damping="0.1" friction="0"/></joint>
<joint name="j2" type="revolute"><parent link="a"/><child link="b"/><origin xyz="0.3 0 0" rpy="0 0.2 0"/>
<axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="20" velocity="5"/></joint></robot>"""
    p = tmp_path / "v.urdf"
    p.write_text(text)
    return p


@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_variant_matches_pinocchio(tmp_path, variant):
    path = _urdf(tmp_path, *VARIANTS[variant])
    r = symctl.load_robot(path, armature=False)
    model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(20):
        q, dq, ddq = rng.uniform(-1, 1, 2), rng.normal(size=2), rng.normal(size=2)
        qp = r.pin_q(q)
        M = pin.crba(model, data, qp)
        M = np.triu(M) + np.triu(M, 1).T
        tau = pin.rnea(model, data, qp, dq, ddq)
        worst = max(worst, np.abs(np.array(r.mass_matrix(q)) - M).max(),
                    np.abs(np.array(r.rnea(q, dq, ddq)).ravel() - tau).max())
    assert worst < 1e-10


def test_a_helical_or_multi_dof_joint_is_refused_by_name(tmp_path):
    p = tmp_path / "f.urdf"
    p.write_text(f"""<?xml version="1.0"?><robot name="f"><link name="base"/>{LINK.format(n="a", m=1.0)}
<joint name="free" type="floating"><parent link="base"/><child link="a"/></joint></robot>""")
    with pytest.raises(errors.SymctlError) as raised:
        symctl.load_robot(p)
    assert raised.value.where == "joint 'free'"
