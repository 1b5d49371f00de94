"""
Forward kinematics of a URDF parsed by yourdfpy, composed exactly for every configuration.

yourdfpy places links through trimesh's scene graph, which skips an edge update
when the new transform is within 1e-8 (``allclose``) of the one it holds: a
joint moved by less than that keeps its old transform, so a frame lags by up
to 1e-8 rad times its lever arm (1e-10 to 1e-8 m on a loader near its layout,
or between two ticks of a slow motion).  Here each link's pose is the product
of its chain's joint origins (as yourdfpy parsed them) and joint motions
(rotation about the axis for revolute and continuous joints, translation
along it for prismatic ones), computed afresh.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np


def _motion(joint, q: float) -> np.ndarray:
    """Return the 4x4 transform of a joint's own motion by ``q`` (rad or m)."""
    out = np.eye(4)
    if joint.type == 'fixed':
        return out
    axis = np.asarray(joint.axis if joint.axis is not None else (1.0, 0.0, 0.0), dtype=float)
    axis = axis / np.linalg.norm(axis)
    if joint.type == 'prismatic':
        out[:3, 3] = axis * q
        return out
    if joint.type not in ('revolute', 'continuous'):
        raise ValueError(f'joint {joint.name!r}: type {joint.type!r} is not handled')
    x, y, z = axis
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    out[:3, :3] = np.eye(3) + np.sin(q) * k + (1.0 - np.cos(q)) * (k @ k)  # Rodrigues
    return out


def link_poses(robot, configuration: Mapping[str, float]) -> dict[str, np.ndarray]:
    """Return every link's 4x4 pose in the root link, joints at ``configuration`` (0 if absent)."""
    joints = {j.child: j for j in robot.robot.joints}
    for joint in joints.values():
        if joint.mimic is not None:
            raise ValueError(f'joint {joint.name!r}: mimic joints are not handled')
    unknown = set(configuration) - {j.name for j in joints.values()}
    if unknown:
        raise KeyError(f'no such joints: {sorted(unknown)}')
    poses: dict[str, np.ndarray] = {}

    def pose(link: str) -> np.ndarray:
        if link not in poses:
            joint = joints.get(link)
            if joint is None:  # the root
                poses[link] = np.eye(4)
            else:
                origin = joint.origin if joint.origin is not None else np.eye(4)
                poses[link] = pose(joint.parent) @ origin @ _motion(
                    joint, float(configuration.get(joint.name, 0.0)))
        return poses[link]

    for link in robot.link_map:
        pose(link)
    return poses


def frame_positions(robot, configuration: Mapping[str, float], names) -> dict[str, np.ndarray]:
    """Return the positions (x, y, z) of links ``names`` in the root link."""
    poses = link_poses(robot, configuration)
    return {name: poses[name][:3, 3] for name in names}
