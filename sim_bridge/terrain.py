"""The world's terrain built into the simulated robot's MuJoCo model at load time (MjSpec).

No ROS. :func:`model_with_world` loads the robot's MJCF (a file, or the text of a model-error
variant) as an ``mujoco.MjSpec``, adds one static box geom per
:class:`~cp_walking.core.terrain.world.TerrainBox` of the world to the world body (named
``terrain_...``, after the ``floor``, with the floor's contact parameters: friction, solref,
solimp, condim, contype, conaffinity) and compiles it. The robot file is not changed, and a
world without terrain is not built at all (:func:`sim_bridge.physics.simulated_robot` then
loads the MJCF as before, bit for bit).
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from cp_walking.core.terrain.world import TerrainBox, World

#: prefix of every terrain geom's name (the ground truth counts these as ground)
TERRAIN_PREFIX = "terrain_"
#: colour of the terrain geoms (RGBA), darker than the floor so edges show in the video
TERRAIN_RGBA = (0.55, 0.5, 0.45, 1.0)


def box_quat(box: TerrainBox) -> np.ndarray:
    """The box's orientation as a MuJoCo quaternion (w, x, y, z)."""
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, box.rotation().reshape(9))
    return q


def add_terrain(spec: mujoco.MjSpec, world: World) -> None:
    """Add the world's boxes to ``spec``'s world body with the floor's contact parameters."""
    floor = spec.geom("floor")
    if floor is None:
        raise ValueError("the robot model has no geom 'floor' to build the terrain on")
    for box in world.boxes():
        g = spec.worldbody.add_geom()
        g.name = box.name
        g.type = mujoco.mjtGeom.mjGEOM_BOX
        g.size = np.array(box.half)
        g.pos = np.array(box.center)
        g.quat = box_quat(box)
        g.rgba = np.array(TERRAIN_RGBA)
        for attr in ("friction", "solref", "solimp", "condim", "contype", "conaffinity",
                     "priority", "margin", "gap"):
            setattr(g, attr, getattr(floor, attr))


def model_with_world(world: World, model_path: str | Path | None = None,
                     xml: str | None = None) -> mujoco.MjModel:
    """The MJCF at ``model_path`` (or the text ``xml``) with the world's terrain, compiled."""
    spec = (mujoco.MjSpec.from_string(xml) if xml is not None
            else mujoco.MjSpec.from_file(str(model_path)))
    add_terrain(spec, world)
    return spec.compile()
