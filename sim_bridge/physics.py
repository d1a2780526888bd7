"""Pure MuJoCo wrapper of the biped (no ROS): stepping, sensor reads and ground truth.

Runs at 1 kHz, so all ids and address slices are resolved once in ``__init__``.
Units: m, s, N, Nm, rad. Quaternions are w x y z.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from cp_walking.core.errors import InputError, RobotModelError
from cp_walking.core.model.robot_model import robot_description
from cp_walking.core.terrain.world import World, load_world
from cp_walking.description import JOINT_NAMES, SIDES
from cp_walking.description import MODEL_PATH as DEFAULT_MODEL_PATH
from cp_walking.description.robot import RobotDescription
from sim_bridge.model_variant import ModelError, variant_mjcf
from sim_bridge.plant import Plant, is_spring_joint
from sim_bridge.plant_model import add_plant
from sim_bridge.terrain import TERRAIN_PREFIX, add_terrain, model_with_world

__all__ = ["DEFAULT_MODEL_PATH", "JOINT_NAMES", "LOADED_SOLE_FORCE", "SIDES", "BipedSim",
           "simulated_robot"]

#: [N] a sole whose floor contacts push harder than this carries load
#: (:meth:`BipedSim.sole_contact_truth`): 4 % of the biped's weight, below the estimator's
#: contact-off threshold (25 N)
LOADED_SOLE_FORCE = 20.0


def _sensor_slice(model: mujoco.MjModel, name: str) -> slice:
    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, name)
    if sid < 0:
        raise RobotModelError(f"sensor '{name}' not in model")
    adr = int(model.sensor_adr[sid])
    return slice(adr, adr + int(model.sensor_dim[sid]))


def _id(model: mujoco.MjModel, obj: mujoco.mjtObj, name: str) -> int:
    i = mujoco.mj_name2id(model, obj, name)
    if i < 0:
        raise RobotModelError(f"'{name}' not in model")
    return int(i)


def sole_size(model: mujoco.MjModel,
              robot: RobotDescription | str | None = None) -> tuple[float, float]:
    """(length, width) [m] of the left sole box of a compiled model of ``robot`` (the video
    and the live view draw footprints of it); RobotModelError if it has none."""
    name = robot_description(robot).feet["left"].sole_geom
    g = _id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
    if int(model.geom_type[g]) != int(mujoco.mjtGeom.mjGEOM_BOX):
        raise RobotModelError(f"'{name}' is not a box")
    return 2.0 * float(model.geom_size[g][0]), 2.0 * float(model.geom_size[g][1])


class BipedSim:
    """MuJoCo simulation of a biped with name-based, preallocated accessors."""

    def __init__(self, model_path: str | Path | None = None, xml: str | None = None,
                 robot: RobotDescription | str | None = None,
                 model: mujoco.MjModel | None = None) -> None:
        """``robot`` (a description, name or YAML path; None: the package's biped) simulated
        from its MJCF, the MJCF file ``model_path``, the MJCF text ``xml`` or the compiled
        ``model`` (with a terrain: :func:`sim_bridge.terrain.model_with_world`), with the
        names of its YAML."""
        desc = self.robot = robot_description(robot)
        if model is not None:
            self.model = model
        else:
            self.model = (mujoco.MjModel.from_xml_string(xml) if xml is not None
                          else mujoco.MjModel.from_xml_path(str(model_path or desc.model_path)))
        self.data = mujoco.MjData(self.model)
        m = self.model
        J = mujoco.mjtObj
        names = desc.joints
        jids = [_id(m, J.mjOBJ_JOINT, n) for n in names]
        self._qadr = np.array([m.jnt_qposadr[j] for j in jids])
        self._vadr = np.array([m.jnt_dofadr[j] for j in jids])
        # the compliant plant's ankle springs (sim_bridge/plant.py) sit between the actuated
        # joints in qpos; the encoders and the commands keep to the actuated ones
        springs = [m.joint(j).name for j in range(m.njnt)
                   if j not in jids and int(m.jnt_type[j]) != int(mujoco.mjtJoint.mjJNT_FREE)]
        if springs:
            if not all(is_spring_joint(n) for n in springs) or m.nq != 19 + len(springs) or \
                    self._qadr[0] != 7 or not np.all(np.diff(self._qadr) > 0):
                raise RobotModelError("joint qpos layout differs from (free base, 12 joints "
                                      f"and the plant's ankle springs): extra joints {springs}")
        elif not np.array_equal(self._qadr, np.arange(7, 19)):
            raise RobotModelError("joint qpos layout differs from (free base, 12 joints)")
        #: the compliant plant's ankle spring joints by name: (qpos address, dof address)
        self.spring_joints = {n: (int(m.jnt_qposadr[j]), int(m.jnt_dofadr[j])) for n, j in
                              ((n, _id(m, J.mjOBJ_JOINT, n)) for n in springs)}
        self._act = np.array([_id(m, J.mjOBJ_ACTUATOR, n) for n in names])
        if not np.array_equal(self._act, np.arange(12)):
            raise RobotModelError(f"actuator order differs from the joints of {desc.path}")
        self._base_body = _id(m, J.mjOBJ_BODY, desc.base_body)
        self._imu = tuple(_sensor_slice(m, n) for n in desc.imu_sensors)
        self._enc_q = np.array([_sensor_slice(m, desc.encoder(n)[0]).start for n in names])
        self._enc_dq = np.array([_sensor_slice(m, desc.encoder(n)[1]).start for n in names])
        feet = desc.feet
        self._ft = {s: (_sensor_slice(m, feet[s].force), _sensor_slice(m, feet[s].torque))
                    for s in SIDES}
        self._ft_site = {s: _id(m, J.mjOBJ_SITE, feet[s].ft_site) for s in SIDES}
        self._sole_site = {s: _id(m, J.mjOBJ_SITE, feet[s].sole_site) for s in SIDES}
        self._sole_geom = {s: _id(m, J.mjOBJ_GEOM, feet[s].sole_geom) for s in SIDES}
        self._floor = _id(m, J.mjOBJ_GEOM, "floor")
        #: geoms allowed to touch the floor (the soles)
        self._may_touch_floor = frozenset(self._sole_geom.values())
        if self._floor != 0:
            raise RobotModelError("the floor must be the first geom")
        #: the ground: the floor and the terrain's geoms (:mod:`sim_bridge.terrain`)
        self._ground = frozenset([self._floor] + [
            g for g in range(m.ngeom) if m.geom(g).name.startswith(TERRAIN_PREFIX)])
        self._ground_ids = np.array(sorted(self._ground))
        # subtree CoM of the pelvis = whole robot (world body excluded)
        self.total_mass = float(m.body_subtreemass[self._base_body])
        self._cf = np.zeros(6)
        self._ctrl_lo = m.actuator_ctrlrange[:, 0].copy()
        self._ctrl_hi = m.actuator_ctrlrange[:, 1].copy()
        mujoco.mj_forward(m, self.data)

    # --- time -------------------------------------------------------------------------------
    @property
    def time(self) -> float:
        """Simulation time (s)."""
        return float(self.data.time)

    @property
    def timestep(self) -> float:
        """Integration step (s)."""
        return float(self.model.opt.timestep)

    # --- stepping ---------------------------------------------------------------------------
    def reset(
        self, q_joints: NDArray[np.float64], base_xy_yaw: tuple[float, float, float] = (0, 0, 0),
        ground_z: float = 0.0,
    ) -> None:
        """Joints to ``q_joints`` (rad), base level at (x, y, yaw), lowest sole bottom at
        z = ``ground_z`` [m] (the initial footholds' height: 0 on the floor)."""
        q = np.asarray(q_joints, dtype=float)
        if q.shape != (12,) or not np.all(np.isfinite(q)):
            raise InputError(f"q_joints must be 12 finite angles, got {q!r}")
        x, y, yaw = (float(v) for v in base_xy_yaw)
        d = self.data
        mujoco.mj_resetData(self.model, d)
        d.qpos[0:3] = (x, y, 0.0)
        d.qpos[3:7] = (np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2))
        d.qpos[self._qadr] = q
        mujoco.mj_kinematics(self.model, d)
        lowest = min(self._sole_bottom_z(s) for s in SIDES)
        d.qpos[2] = -lowest if ground_z == 0.0 else ground_z - lowest
        d.ctrl[:] = q
        if self.model.na:  # a servo lag (sim_bridge/plant.py): its filter starts at rest at q
            d.act[self.model.actuator_actadr[self._act]] = q
        mujoco.mj_forward(self.model, d)

    def _sole_bottom_z(self, side: str) -> float:
        """Lowest corner height of the sole box (m) in the current kinematics."""
        g = self._sole_geom[side]
        half = self.model.geom_size[g]
        R = self.data.geom_xmat[g].reshape(3, 3)
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        return float(np.min(self.data.geom_xpos[g][2] + (corners * half) @ R[2]))

    def step(self, q_command: NDArray[np.float64]) -> None:
        """Set the 12 position targets (rad, clipped to ctrlrange) and advance one time step
        (:meth:`command`, then :meth:`advance`)."""
        self.command(q_command)
        self.advance()

    def command(self, q_command: NDArray[np.float64]) -> None:
        """Set the 12 position targets (rad, clipped to ctrlrange); InputError if one is not
        finite."""
        if not np.isfinite(q_command).all():
            raise InputError(f"q_command is not finite: {q_command!r}")
        np.clip(q_command, self._ctrl_lo, self._ctrl_hi, out=self.data.ctrl)

    def advance(self) -> None:
        """One time step of the physics (``mj_step``) towards the targets set last (the
        benchmark times it apart from the rest of a tick)."""
        mujoco.mj_step(self.model, self.data)

    def body_id(self, name: str) -> int:
        """The MuJoCo id of body ``name``; InputError naming it if the model has none. A
        robot without a body ``pelvis`` (the pushes' default body) takes it to mean its
        floating base (the robot YAML's ``base_body``)."""
        i = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, name)
        if i < 0 and name == "pelvis":
            return self._base_body
        if i <= 0:  # 0 is the world body: not part of the robot
            names = [self.model.body(b).name for b in range(1, self.model.nbody)]
            raise InputError(f"unknown body {name!r} (the robot's bodies: {names})")
        return int(i)

    def set_external_forces(self, forces: Mapping[str, tuple[float, float, float]]) -> None:
        """The external forces [N, world frame, at each body's CoM] acting from now on, by
        body name (``data.xfrc_applied``); every other body gets none. Torques stay zero."""
        x = self.data.xfrc_applied
        x[:, :3] = 0.0
        for name, f in forces.items():
            x[self.body_id(name), :3] = f

    def external_force(self, name: str) -> NDArray[np.float64]:
        """The external force [N, world] currently applied on body ``name``."""
        return self.data.xfrc_applied[self.body_id(name), :3].copy()

    def total_momentum(self) -> NDArray[np.float64]:
        """Whole-robot linear momentum [kg m/s] in world of the current ``qpos``, ``qvel``:
        mass * CoM velocity (ground truth, on a scratch copy: after :meth:`step`
        :meth:`true_com_velocity` is that of the step's start, MuJoCo's last forward pass)."""
        if not hasattr(self, "_scratch"):
            self._scratch = mujoco.MjData(self.model)
        d = self._scratch
        d.qpos[:] = self.data.qpos
        d.qvel[:] = self.data.qvel
        mujoco.mj_forward(self.model, d)
        mujoco.mj_subtreeVel(self.model, d)
        return self.total_mass * d.subtree_linvel[self._base_body].copy()

    # --- measurements -----------------------------------------------------------------------
    def joint_positions(self) -> NDArray[np.float64]:
        """Encoder angles (rad), (12,), of the state the other sensors measured."""
        return self.data.sensordata[self._enc_q]

    def joint_velocities(self) -> NDArray[np.float64]:
        """Encoder velocities (rad/s), (12,), of the state the other sensors measured."""
        return self.data.sensordata[self._enc_dq]

    def joint_efforts(self) -> NDArray[np.float64]:
        """Actuator torques (Nm), (12,)."""
        return self.data.actuator_force[:12].copy()

    def imu(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """IMU: orientation quat (w x y z), gyro (rad/s, site frame), specific force (m/s^2)."""
        s = self.data.sensordata
        return s[self._imu[0]].copy(), s[self._imu[1]].copy(), s[self._imu[2]].copy()

    def foot_wrench(self, side: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """F/T sensor: force (N) and torque (Nm) that the sole exerts on the ankle.

        At the sensor site origin, in the sensor site frame. MuJoCo's force/torque sensors give
        the wrench the parent (ankle) exerts on the child (sole), hence the sign flip. Standing,
        Fz > 0. The sole's own weight (below the sensor) is not part of the reading.
        """
        f, t = self._ft[side]
        s = self.data.sensordata
        return -s[f], -s[t]

    # --- ground truth (evaluation only) -----------------------------------------------------
    def true_com(self) -> NDArray[np.float64]:
        """Whole-robot CoM in world (m)."""
        return self.data.subtree_com[self._base_body].copy()

    def true_com_velocity(self) -> NDArray[np.float64]:
        """Whole-robot CoM velocity in world (m/s)."""
        # subtree_linvel needs mj_subtreeVel (computed by velocity-dependent sensors or on demand)
        mujoco.mj_subtreeVel(self.model, self.data)
        return self.data.subtree_linvel[self._base_body].copy()

    def base_pose(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Pelvis position (m) and orientation quaternion (w x y z) in world."""
        return self.data.qpos[0:3].copy(), self.data.qpos[3:7].copy()

    def sensor_pose(self, side: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """F/T sensor site position (m) and rotation matrix (3, 3) in world."""
        i = self._ft_site[side]
        return self.data.site_xpos[i].copy(), self.data.site_xmat[i].reshape(3, 3).copy()

    def sole_pose(self, side: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Sole site (centre of the sole bottom) position (m) and rotation (3, 3) in world."""
        i = self._sole_site[side]
        return self.data.site_xpos[i].copy(), self.data.site_xmat[i].reshape(3, 3).copy()

    def non_foot_floor_contact(self) -> bool:
        """True if any robot geom other than the two soles touches the ground (the floor or
        the terrain: a fall)."""
        ok, ground = self._may_touch_floor, self._ground
        # 1 kHz path: a few contacts, plain ints (1 us; boolean-mask numpy took 10 us)
        for a, b in self.data.contact.geom.tolist():  # (ncon, 2) geom ids
            if (a in ground and b not in ok) or (b in ground and a not in ok):
                return True
        return False

    def has_fallen(self, fall_height: float) -> bool:
        """Ground-truth fall: the pelvis is below ``fall_height`` [m] or a body other than the
        soles touches the floor (the one fall detector of the bridge and the in-process loop;
        the controller's :mod:`~cp_walking.core.control.fall_detection` uses the sensors)."""
        return bool(self.data.qpos[2] < fall_height) or self.non_foot_floor_contact()

    def sole_contact_truth(self) -> tuple[float, float]:
        """(tilt [rad], on an edge 1/0) of the soles that carry load on the floor (ground
        truth, evaluation only: the controller never sees it).

        ``tilt`` is the largest angle between a loaded sole's normal and the vertical (0 when
        no sole carries load); a sole is *on an edge* when it carries load on at most two
        contact points: its support is then a line or a point and it can rotate about it (a
        sole flat on the floor has four, one at each corner of its box). A sole is loaded when
        its floor contacts push with more than :data:`LOADED_SOLE_FORCE` [N] in all."""
        d, m = self.data, self.model
        ground, cf = self._ground, self._cf
        points = dict.fromkeys(self._sole_geom.values(), 0)
        force = dict.fromkeys(self._sole_geom.values(), 0.0)
        for k, (a, b) in enumerate(d.contact.geom.tolist()):
            g = b if a in ground else a if b in ground else -1
            if g in points:
                mujoco.mj_contactForce(m, d, k, cf)
                if cf[0] > 0.0:
                    points[g] += 1
                    force[g] += float(cf[0])
        tilt, edge = 0.0, 0.0
        for g, f in force.items():
            if f > LOADED_SOLE_FORCE:
                tilt = max(tilt, float(np.arccos(min(1.0, float(d.geom_xmat[g][8])))))
                if points[g] <= 2:
                    edge = 1.0
        return tilt, edge

    def sole_floor_force_truth(self, side: str) -> float:
        """Sum of the normal contact forces between this sole and the ground (N)."""
        d = self.data
        g = self._sole_geom[side]
        total = 0.0
        pairs = d.contact.geom
        # the ground's geoms (world body) come before the robot's: the smaller id of a pair
        for k in np.flatnonzero(np.isin(pairs.min(axis=1), self._ground_ids)
                                & (pairs.max(axis=1) == g)):
            mujoco.mj_contactForce(self.model, d, int(k), self._cf)
            total += float(self._cf[0])
        return total


def simulated_robot(params: Mapping[str, Any],
                    robot: RobotDescription | str | None = None) -> BipedSim:
    """The simulated ``robot`` (None: the package's biped) of the validated ``sim_bridge``
    parameters: its MJCF, or the variant with the model error of
    :mod:`sim_bridge.model_variant`, with the terrain of the world file ``world`` (if one is
    given: :mod:`sim_bridge.terrain`; WorldError naming the file and the field) and the
    compliant plant's ankle springs and servo lag (if any: :mod:`sim_bridge.plant`)."""
    desc = robot_description(robot)
    error = ModelError.from_params(params)
    world = load_world(params["world"]) if params.get("world") else World()
    plant = Plant.from_params(params)
    xml = None if error.is_identity else variant_mjcf(
        error, desc.model_path, desc.base_body, desc.torso_body,
        tuple(desc.feet[s].sole_body for s in SIDES))
    if not plant.is_rigid:  # built with MjSpec: the terrain, then the plant
        spec = (mujoco.MjSpec.from_string(xml) if xml is not None
                else mujoco.MjSpec.from_file(str(desc.model_path)))
        if world.terrain:
            add_terrain(spec, world)
        add_plant(spec, plant, tuple(desc.feet[s].sole_body for s in SIDES))
        return BipedSim(robot=desc, model=spec.compile())
    if xml is None:
        if not world.terrain:
            return BipedSim(robot=desc)
        return BipedSim(robot=desc, model=model_with_world(world, desc.model_path))
    if not world.terrain:
        return BipedSim(xml=xml, robot=desc)
    return BipedSim(robot=desc, model=model_with_world(world, xml=xml))
