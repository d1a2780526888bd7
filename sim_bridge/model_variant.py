"""Model error: the simulated robot differs from the model the controller uses.

The controller (estimator, CP controller, whole-body IK) always uses ``biped.xml`` as it is.
With a :class:`ModelError` the simulator builds a variant of that MJCF instead, so that the
controller's mass, CoM and link lengths are wrong by known amounts:

* ``mass_scale``: every body's mass and inertia times this factor (the controller's
  z_ddot = F_z / m - g then carries a bias of (scale - 1) g in standing);
* ``com_offset`` (x, y, z) [m]: the whole-body CoM moves by this much, by moving the torso's
  CoM by offset * M / m_torso (the torso is the heaviest body);
* ``length_scale``: the legs' link lengths (every body offset below the pelvis, the hip
  offsets, thigh, shank and ankle-to-sole, and the link CoMs with them) times this factor;
  the soles keep their size.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

from cp_walking.core.errors import RobotModelError
from cp_walking.core.params import ParamSpec
from cp_walking.description import MODEL_PATH

MODEL_ERROR_PARAMS = (
    ParamSpec("model_mass_scale", "float", "mass and inertia of every simulated body relative "
              "to the controller's model (model error)", default=1.0, minimum=0.5, maximum=1.5),
    ParamSpec("model_com_offset", "float_list", "shift (x, y, z) of the simulated robot's "
              "whole-body CoM relative to the controller's model [m] (model error)",
              default=[0.0, 0.0, 0.0], minimum=-0.05, maximum=0.05),
    ParamSpec("model_length_scale", "float", "the simulated legs' link lengths relative to the "
              "controller's model (model error)", default=1.0, minimum=0.9, maximum=1.1),
)
#: the body whose CoM carries the CoM offset
TORSO = "torso"  #: the package biped's upper body, floating base and sole bodies
BASE = "pelvis"
SOLES = ("left_sole", "right_sole")


def _vec(text: str | None) -> list[float]:
    return [float(v) for v in (text or "0 0 0").split()]


def _fmt(values: list[float]) -> str:
    return " ".join(repr(v) for v in values)


@dataclass(frozen=True)
class ModelError:
    """How the simulated robot differs from the controller's model (see the module)."""

    mass_scale: float = 1.0
    com_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    length_scale: float = 1.0

    @staticmethod
    def from_params(p: Mapping[str, Any]) -> ModelError:
        """From the validated ``sim_bridge`` parameters (:data:`MODEL_ERROR_PARAMS`; the three
        values of ``model_com_offset``: :func:`cp_walking.ros.node_params.check_graph`)."""
        x, y, z = p["model_com_offset"]
        return ModelError(p["model_mass_scale"], (x, y, z), p["model_length_scale"])

    @property
    def is_identity(self) -> bool:
        """No model error: the simulator loads the MJCF itself."""
        return (self.mass_scale == 1.0 and self.com_offset == (0.0, 0.0, 0.0)
                and self.length_scale == 1.0)


def variant_mjcf(error: ModelError, path: str | Path = MODEL_PATH, base: str = BASE,
                 torso_body: str = TORSO, soles: tuple[str, ...] = SOLES) -> str:
    """The MJCF text of the robot at ``path`` with ``error`` applied; ``base``, ``torso_body``
    and ``soles``: the robot YAML's floating base, upper body and sole bodies."""
    tree = ET.parse(path)
    root = tree.getroot()
    pelvis = root.find(f".//body[@name='{base}']")
    torso = root.find(f".//body[@name='{torso_body}']")
    if pelvis is None or torso is None:
        raise RobotModelError(f"{path}: the model error needs the bodies '{base}' and "
                              f"'{torso_body}'")
    bodies = list(pelvis.iter("body"))
    inertials = [i for i in (b.find("inertial") for b in bodies) if i is not None]
    total = sum(float(i.get("mass", "0")) for i in inertials)
    # biped.xml's torso has an inertial with a mass (a model without one fails here, as before)
    torso_inertial = cast(ET.Element, torso.find("inertial"))
    ratio = total / float(cast(str, torso_inertial.get("mass")))  # CoM shift per torso shift
    s = error.length_scale
    for body in bodies:
        inertial = body.find("inertial")
        if inertial is not None and error.mass_scale != 1.0:
            inertial.set("mass", repr(float(inertial.get("mass", "0")) * error.mass_scale))
            inertia = _vec(inertial.get("diaginertia"))
            inertial.set("diaginertia", _fmt([v * error.mass_scale for v in inertia]))
        if s == 1.0 or body is pelvis or body is torso:
            continue
        body.set("pos", _fmt([v * s for v in _vec(body.get("pos"))]))
        if inertial is not None and body.get("name", "") not in soles:
            inertial.set("pos", _fmt([v * s for v in _vec(inertial.get("pos"))]))
        for geom in body.findall("geom"):
            if geom.get("fromto"):
                geom.set("fromto", _fmt([v * s for v in _vec(geom.get("fromto"))]))
    if error.com_offset != (0.0, 0.0, 0.0):
        pos = _vec(torso_inertial.get("pos"))
        torso_inertial.set("pos", _fmt([p + ratio * d for p, d in zip(pos, error.com_offset,
                                                                     strict=True)]))
    return ET.tostring(root, encoding="unicode")
