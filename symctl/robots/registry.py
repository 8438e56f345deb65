"""Where robot names resolve to: symctl's own ``urdf/`` directory and example-robot-data."""

from __future__ import annotations

import json
import os
import site
import sys
from pathlib import Path

from symctl.errors import RobotNotFoundError

__all__ = ["SHIPPED", "ERD_ARMS", "ERD_FLOATING", "urdf_dir", "erd_dir", "resolve"]

#: Robots shipped in ``urdf/`` (thesis robots).
SHIPPED = ("planar2dof", "scara3dof", "mico4dof", "puma560")

#: example-robot-data arms: name -> (path below robots/, end-effector frame).
ERD_ARMS = {
    "ur3": ("ur_description/urdf/ur3_robot.urdf", "tool0"),
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "tool0"),
    "ur10": ("ur_description/urdf/ur10_robot.urdf", "tool0"),
    "panda": ("panda_description/urdf/panda.urdf", "panda_hand_tcp"),
    "kinova": ("kinova_description/robots/kinova.urdf", "j2s6s200_end_effector"),
    "xarm7": ("xarm_description/urdf/xarm7.urdf", "link_eef"),
    "z1": ("z1_description/urdf/z1.urdf", "link06"),
    "so101": ("so_arm_description/urdf/so101.urdf", "gripper_frame_link"),
    "double_pendulum": ("double_pendulum_description/urdf/double_pendulum.urdf", None),
    "asr_twodof": ("asr_twodof_description/urdf/TwoDofs.urdf", "Tip"),
}

#: example-robot-data legged robots and humanoids (``load_robot(name, floating_base=True)``):
#: name -> (path below robots/, a foot / hand frame as the default frame).
ERD_FLOATING = {
    "solo12": ("solo_description/robots/solo12.urdf", "FL_FOOT"),
    "anymal": ("anymal_b_simple_description/robots/anymal.urdf", "LF_FOOT"),
    "go2": ("go2_description/urdf/go2.urdf", "FL_foot"),
    "talos": ("talos_data/robots/talos_reduced.urdf", "left_sole_link"),
}


def urdf_dir() -> Path:
    """The directory of shipped URDF files (``$SYMCTL_URDF_DIR`` overrides)."""
    env = os.environ.get("SYMCTL_URDF_DIR")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[2] / "urdf"


def erd_dir() -> Path | None:
    """``.../cmeel.prefix/share/example-robot-data/robots`` of the installed wheel, if any."""
    candidates = list(sys.path)
    try:
        candidates += site.getsitepackages()
    except AttributeError:  # pragma: no cover - virtualenv without site.getsitepackages
        pass
    for base in candidates:
        d = Path(base) / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
        if d.is_dir():
            return d
    return None


def resolve(name_or_path) -> tuple[str, Path, dict]:
    """Return (name, urdf path, metadata) for a shipped name, an ERD arm or a file path."""
    key = str(name_or_path)
    if key in SHIPPED:
        path = urdf_dir() / f"{key}.urdf"
        meta_path = urdf_dir() / f"{key}.json"
        meta = json.loads(meta_path.read_text()) if meta_path.is_file() else {}
        return key, path, meta
    if key in ERD_ARMS or key in ERD_FLOATING:
        d = erd_dir()
        if d is None:
            raise RobotNotFoundError(
                f"robot '{key}': example-robot-data is not installed (pip install example-robot-data)"
            )
        rel, ee = ERD_ARMS[key] if key in ERD_ARMS else ERD_FLOATING[key]
        return key, d / rel, ({"ee_frame": ee} if ee else {})
    path = Path(key).expanduser()
    if path.suffix.lower() in (".urdf", ".xml") or path.exists():
        meta_path = path.with_suffix(".json")
        meta = json.loads(meta_path.read_text()) if meta_path.is_file() else {}
        return path.stem, path, meta
    raise RobotNotFoundError(
        f"robot '{key}': not a shipped robot {list(SHIPPED)}, not an example-robot-data robot "
        f"{sorted(ERD_ARMS) + sorted(ERD_FLOATING)}, and not a path to a URDF file"
    )
