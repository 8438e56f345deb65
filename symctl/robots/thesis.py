"""The four robots of the reference thesis, generated into ``urdf/``.

Every number below is tagged with its source (thesis table / equation, or the published
reference the issue cites); every value the thesis does not give is marked ASSUMPTION and
listed in ``urdf/README.md``.  Regenerate with::

    python -m symctl.robots.thesis urdf/

``tests/test_thesis_robots.py`` checks that the shipped files equal what this module writes.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from .urdf_writer import LinkSpec, box_inertia, cylinder_inertia, rot_x, trans, write_urdf

__all__ = ["ROBOTS", "build", "write_all", "PUMA_MDH", "PUMA_AKB", "PUMA_SDH"]

PI = np.pi
HALF_PI = np.pi / 2


# ---------------------------------------------------------------------------------------
# 1. planar2dof: thesis section 2.4.1, eq. 2.24, Table 2.1, torque limits section 2.4.3
# ---------------------------------------------------------------------------------------
PLANAR = dict(m1=0.3929243, m2=0.0944039, l1=0.2032, l2=0.1524, r1=0.104648, r2=0.081788,
              I1=0.00114111, I2=0.00202470, mu1=0.141231, mu2=0.353078, mL=0.2, g=9.81)


def planar2dof():
    p = PLANAR
    # Joint frames: x along the link, z = -y_world (so a positive angle raises the link
    # towards +z_world, angles measured from the horizontal as in eq. 2.24), y = +z_world.
    # Links are slender rods: the centroidal inertia about the joint axis is I_i (Table 2.1);
    # the in-plane moment about the other transverse axis equals it and the moment about the
    # rod axis is 0 (ASSUMPTION; neither enters planar dynamics).
    links = [
        LinkSpec("link1", "base_link", "joint1", "revolute", rot_x(HALF_PI), mass=p["m1"],
                 com=(p["r1"], 0, 0), inertia=np.diag([0.0, p["I1"], p["I1"]]),
                 lower=-PI, upper=PI, effort=15.0, velocity=10.0, damping=p["mu1"],
                 comment="Table 2.1: m1, r1, I1, mu1; tau1 in [-15, 15] N m (section 2.4.3)"),
        LinkSpec("link2", "link1", "joint2", "revolute", trans(p["l1"]), mass=p["m2"],
                 com=(p["r2"], 0, 0), inertia=np.diag([0.0, p["I2"], p["I2"]]),
                 lower=-PI, upper=PI, effort=7.0, velocity=10.0, damping=p["mu2"],
                 comment="Table 2.1: l1, m2, r2, I2, mu2; tau2 in [-7, 7] N m (section 2.4.3)"),
        LinkSpec("ee", "link2", "ee_joint", "fixed", trans(p["l2"]), inertial=False,
                 comment="tip of link 2 (l2, Table 2.1)"),
        LinkSpec("payload", "link2", "payload_joint", "fixed", trans(p["l2"]), mass=p["mL"],
                 comment="point tip load m_L = 0.2 kg at the end of link 2 (Table 2.1)"),
    ]
    meta = {"ee_frame": "ee", "payload_link": "payload",
            "description": "2-DoF arm in a vertical plane, thesis section 2.4.1 (Table 2.1)"}
    return links, meta


# ---------------------------------------------------------------------------------------
# 2. scara3dof: thesis section 2.5, Table 2.11 (RRP, vertical prismatic z), IK eq. 2.27
# ---------------------------------------------------------------------------------------
SCARA = dict(m1=2.30, m2=0.60, m3=2.36, l1=0.1380, l2=0.1965, l3=0.3400, d1=0.1750, d2=0.1650)
SCARA_SECTION = 0.04  # ASSUMPTION: links 1 and 2 are uniform 40 mm x 40 mm bars
SCARA_ROD_RADIUS = 0.015  # ASSUMPTION: link 3 is a uniform solid rod of radius 15 mm


def scara3dof():
    p = SCARA
    w = SCARA_SECTION
    links = [
        LinkSpec("link1", "base_link", "joint1", "revolute", trans(z=p["d1"]), mass=p["m1"],
                 com=(p["l1"] / 2, 0, 0), inertia=box_inertia(p["m1"], p["l1"], w, w),
                 lower=-PI, upper=PI, effort=10.0, velocity=1.3,
                 comment="joint 1 at height d1 (Table 2.11); link 1: uniform bar of length l1, mass m1"),
        LinkSpec("link2", "link1", "joint2", "revolute", trans(p["l1"], 0, p["d2"]), mass=p["m2"],
                 com=(p["l2"] / 2, 0, 0), inertia=box_inertia(p["m2"], p["l2"], w, w),
                 lower=-PI, upper=PI, effort=10.0, velocity=1.3,
                 comment="joint 2 at (l1, 0, d2) from joint 1 (Table 2.11); link 2: uniform bar l2, m2"),
        LinkSpec("link3", "link2", "joint3", "prismatic", trans(p["l2"]), mass=p["m3"],
                 com=(0, 0, -p["l3"] / 2),
                 inertia=cylinder_inertia(p["m3"], SCARA_ROD_RADIUS, p["l3"], axis=2),
                 lower=0.0, upper=p["d2"], effort=50.0, velocity=0.1,
                 comment="vertical prismatic z at the tip of link 2; link 3: uniform rod of length l3 hanging down"),
        LinkSpec("ee", "link3", "ee_joint", "fixed", trans(z=-p["l3"]), inertial=False,
                 comment="electromagnet at the lower end of the rod: z_ee = d1 + d2 - l3 + q3 = q3"),
    ]
    meta = {"ee_frame": "ee",
            "description": "3-DoF RRP SCARA of thesis section 2.5 (Table 2.11)"}
    return links, meta


# ---------------------------------------------------------------------------------------
# 3. mico4dof: thesis section 3.2, modified DH Table 3.1, masses and lengths Table 3.2
# ---------------------------------------------------------------------------------------
MICO = dict(m1=0.182, m2=0.424, m3=0.211, m4=0.016, l1=0.2755, l2=0.2900, l3=0.1233, l4=0.0160)
MICO_RADIUS = 0.035  # ASSUMPTION: every link is a uniform solid cylinder of radius 35 mm
# ASSUMPTION: torque and velocity limits of joints 1-4 of the Kinova Jaco2 (j2s6s200) URDF of
# example-robot-data, the same actuator family as the MICO; the thesis cites them from [169]
# without numbers.
MICO_EFFORT = (40.0, 80.0, 40.0, 20.0)
MICO_VELOCITY = (0.628318530718, 0.628318530718, 0.628318530718, 0.837758040957)


def mico_mdh():
    """Table 3.1 rows (alpha_{i-1}, a_{i-1}, d_i)."""
    p = MICO
    return [(0.0, 0.0, p["l1"]), (-HALF_PI, 0.0, 0.0), (0.0, p["l2"], 0.0), (-HALF_PI, 0.0, p["l3"] + p["l4"])]


def mico4dof():
    p = MICO
    r = MICO_RADIUS
    rows = mico_mdh()
    # Each URDF link frame is the MDH frame i (the joint-i frame), so joint origins are
    # Rx(alpha_{i-1}) Tx(a_{i-1}) Tz(d_i).  Link geometry (ASSUMPTION, consistent with the
    # table): link 1 spans z1 in [-l1, 0]; link 2 spans x2 in [0, l2]; link 3 spans y3 in
    # [0, l3] (frame 4's origin is at (0, l3 + l4, 0) in frame 3); link 4 spans z4 in [-l4, 0].
    geom = [((0, 0, -p["l1"] / 2), p["l1"], 2), ((p["l2"] / 2, 0, 0), p["l2"], 0),
            ((0, p["l3"] / 2, 0), p["l3"], 1), ((0, 0, -p["l4"] / 2), p["l4"], 2)]
    links = []
    parent = "base_link"
    for i, ((alpha, a, d), (com, length, ax)) in enumerate(zip(rows, geom), start=1):
        m = p[f"m{i}"]
        links.append(LinkSpec(
            f"link{i}", parent, f"joint{i}", "revolute", rot_x(alpha) @ trans(x=a) @ trans(z=d),
            mass=m, com=com, inertia=cylinder_inertia(m, r, length, ax), lower=-PI, upper=PI,
            effort=MICO_EFFORT[i - 1], velocity=MICO_VELOCITY[i - 1],
            comment=f"Table 3.1 row {i}: alpha={alpha:.6g}, a={a:.6g}, d={d:.6g}; m{i} (Table 3.2)"))
        parent = f"link{i}"
    links.append(LinkSpec("ee", "link4", "ee_joint", "fixed", np.eye(4), inertial=False,
                          comment="end-effector = DH frame 4 (eq. 3.4 gives its position)"))
    meta = {"ee_frame": "ee", "description": "4-DoF MICO, thesis section 3.2 (Tables 3.1, 3.2)"}
    return links, meta


# ---------------------------------------------------------------------------------------
# 4. puma560: standard DH of thesis Table 4.3 + Armstrong-Khatib-Burdick (1986) inertias
# ---------------------------------------------------------------------------------------
#: MDH rows (alpha_{i-1}, a_{i-1}, d_i), Corke's mdl_puma560akb
PUMA_MDH = [(0.0, 0.0, 0.0), (-HALF_PI, 0.0, 0.2435), (0.0, 0.4318, -0.0934),
            (HALF_PI, -0.0203, 0.4331), (-HALF_PI, 0.0, 0.0), (HALF_PI, 0.0, 0.0)]
#: thesis Table 4.3 rows (alpha_i, a_i, d_i)
PUMA_SDH = [(-HALF_PI, 0.0, 0.0), (0.0, 0.4318, 0.2435), (HALF_PI, -0.0203, -0.0934),
            (-HALF_PI, 0.0, 0.4331), (HALF_PI, 0.0, 0.0), (0.0, 0.0, 0.0)]
#: AKB (1986) inertial parameters in the MDH link frames
PUMA_AKB = dict(
    m=[0.0, 17.4, 4.8, 0.82, 0.34, 0.09],
    r=[(0, 0, 0), (0.068, 0.006, -0.016), (0, -0.070, 0.014), (0, 0, -0.019), (0, 0, 0), (0, 0, 0.032)],
    I=[(0, 0, 0.35), (0.13, 0.524, 0.539), (0.066, 0.0125, 0.066), (1.8e-3, 1.8e-3, 1.3e-3),
       (0.3e-3, 0.3e-3, 0.4e-3), (0.15e-3, 0.15e-3, 0.04e-3)],
    Jm=[291e-6, 409e-6, 299e-6, 35e-6, 35e-6, 35e-6],
    G=[-62.6111, 107.815, -53.7063, 76.0364, 71.923, 76.686],
)
# ASSUMPTION: AKB give link 1 no mass (its centre of mass lies on axis 1, so the mass never
# enters M, C or G) and only Izz.  A URDF body needs m > 0 and a realisable tensor, so link 1
# is written as a 1 g body with Ixx = Iyy = Izz/2 (a flat disc about axis 1).  The test
# tests/test_thesis_robots.py::test_puma_urdf_equals_mdh_model proves M and G unchanged.
PUMA_LINK1_MASS = 1e-3
PUMA_LINK1_IXY = 0.35 / 2
# ASSUMPTION: the thesis gives no limits.  Torque limits: the maximum joint torques commonly
# quoted for the PUMA 560 (97.6, 186.4, 89.4, 24.2, 20.1, 21.3 N m); velocity 8 rad/s and
# positions +-pi are placeholders that do not enter the dynamics.
PUMA_EFFORT = (97.6, 186.4, 89.4, 24.2, 20.1, 21.3)


def puma_armature():
    return [jm * g**2 for jm, g in zip(PUMA_AKB["Jm"], PUMA_AKB["G"])]


def puma_sdh_inertials():
    """AKB centres of mass and inertias transformed into the standard-DH frames of Table 4.3.

    SDH frame i = MDH frame i * Tx(a_i) Rx(alpha_i), so r_sdh = Rx(alpha_i)^T (r_mdh - a_i x)
    and I_sdh = Rx(alpha_i)^T I_mdh Rx(alpha_i).
    """
    out = []
    for i in range(6):
        alpha, a, _ = PUMA_SDH[i]
        R = rot_x(alpha)[:3, :3]
        r = np.asarray(PUMA_AKB["r"][i], dtype=float)
        I = np.diag(PUMA_AKB["I"][i]).astype(float)
        out.append((R.T @ (r - np.array([a, 0.0, 0.0])), R.T @ I @ R))
    return out


def puma560():
    links = []
    parent = "base_link"
    sdh = puma_sdh_inertials()
    for i in range(6):
        # URDF link i frame = SDH frame (i-1) rotated by q_i about its z axis (axis i).
        # Joint origin: the constant part of A_{i-1} = Tz(d_{i-1}) Tx(a_{i-1}) Rx(alpha_{i-1}).
        if i == 0:
            origin = np.eye(4)
        else:
            alpha, a, d = PUMA_SDH[i - 1]
            origin = trans(z=d) @ trans(x=a) @ rot_x(alpha)
        # SDH frame i in link-i frame: B_i = Tz(d_i) Tx(a_i) Rx(alpha_i)
        alpha, a, d = PUMA_SDH[i]
        B = trans(z=d) @ trans(x=a) @ rot_x(alpha)
        r_sdh, I_sdh = sdh[i]
        com = B[:3, :3] @ r_sdh + B[:3, 3]
        inertia = B[:3, :3] @ I_sdh @ B[:3, :3].T
        m = PUMA_AKB["m"][i]
        if i == 0:
            m = PUMA_LINK1_MASS
            inertia = np.diag([PUMA_LINK1_IXY, PUMA_LINK1_IXY, 0.35])
        links.append(LinkSpec(
            f"link{i + 1}", parent, f"joint{i + 1}", "revolute", origin, mass=m, com=tuple(com),
            inertia=inertia, lower=-PI, upper=PI, effort=PUMA_EFFORT[i], velocity=8.0,
            comment=f"Table 4.3 row {i + 1}; AKB m={PUMA_AKB['m'][i]}, r_mdh={PUMA_AKB['r'][i]}, "
                    f"I_mdh={PUMA_AKB['I'][i]}"))
        parent = f"link{i + 1}"
    alpha, a, d = PUMA_SDH[5]
    links.append(LinkSpec("ee", "link6", "ee_joint", "fixed", trans(z=d) @ trans(x=a) @ rot_x(alpha),
                          inertial=False, comment="standard-DH frame 6 (flange, no tool)"))
    meta = {"ee_frame": "ee", "armature": puma_armature(),
            "armature_source": "Jm * G^2, Jm and G of Armstrong-Khatib-Burdick (1986) via Corke mdl_puma560akb",
            "description": "PUMA 560, standard DH of thesis Table 4.3, AKB (1986) inertial parameters"}
    return links, meta


ROBOTS = {"planar2dof": planar2dof, "scara3dof": scara3dof, "mico4dof": mico4dof, "puma560": puma560}


def build(name: str) -> tuple[str, str]:
    """(URDF text, metadata JSON text) of a thesis robot."""
    links, meta = ROBOTS[name]()
    header = (f"{name}: generated by symctl.robots.thesis (python -m symctl.robots.thesis urdf/).\n"
              f"{meta['description']}. Sources and assumptions: urdf/README.md")
    return write_urdf(name, "base_link", links, header), json.dumps(meta, indent=2) + "\n"


def write_all(out_dir) -> list[Path]:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name in ROBOTS:
        urdf, meta = build(name)
        (out / f"{name}.urdf").write_text(urdf)
        (out / f"{name}.json").write_text(meta)
        written += [out / f"{name}.urdf", out / f"{name}.json"]
    return written


if __name__ == "__main__":  # pragma: no cover
    for p in write_all(sys.argv[1] if len(sys.argv) > 1 else "urdf"):
        print(p)
