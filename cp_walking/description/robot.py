"""A robot as data: one model file (MJCF) and one YAML, read by :func:`load_robot`.

The YAML (``robots/<name>/robot.yaml``, or any path) names everything the package looks up
in the model, so nothing robot-specific stays in code::

    robot:
      model: biped.xml                 # MJCF, relative to the YAML (MuJoCo and pinocchio)
      model_builder: build_mjcf.py     # optional: a Python file next to the YAML whose
                                       # build_model(cache_dir) returns the MJCF path (a model
                                       # made on the user's machine, e.g. from a URDF of an
                                       # installed package that may not be redistributed)
      joints: [left_hip_yaw, ...]      # the 12 leg joints, the commands' order: the left leg
                                       # hip yaw, hip roll, hip pitch, knee, ankle pitch,
                                       # ankle roll, then the right leg
      base_body: pelvis                # the floating base (freejoint), carries the IMU
      torso_body: torso                # the upper body (the model error's CoM offset)
      imu: {site: imu_site, quat: imu_quat, gyro: imu_gyro, accelerometer: imu_acc}
      feet:                            # per side: the light body below the F/T sensor, its
        left: {sole_body: left_sole, sole_geom: left_sole_geom, ft_site: left_foot_ft_site,
               sole_site: left_sole_site, force: left_foot_ft_force,
               torque: left_foot_ft_torque}
        right: {...}
      encoders: {position: "{joint}_pos", velocity: "{joint}_vel"}   # sensor name templates
      reach: {max_dx: 0.45, ...}       # footsteps.ReachLimits of this robot (its fields)
      parameters:                      # node parameters this robot needs, over the params
        zmp_admittance_controller: {k_f: 0.5}   # file's values (each with its reason)

The mass, the inertias, the sole size, the joint ranges and the nominal CoM height
(``<custom><numeric name="nominal_com_height">``) are the model's. A name is
``robots/<name>/robot.yaml`` of this package; anything else is a path to a YAML file.
"""

from __future__ import annotations

import importlib.util
import os
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from cp_walking.description.yaml_text import parse_yaml

ROBOTS_DIR = Path(__file__).resolve().parent / "robots"
DEFAULT_ROBOT = "biped"
SIDES: tuple[str, str] = ("left", "right")
_FOOT_KEYS = ("sole_body", "sole_geom", "ft_site", "sole_site", "force", "torque")
_IMU_KEYS = ("site", "quat", "gyro", "accelerometer")
_KEYS = ("model", "model_builder", "joints", "base_body", "torso_body", "imu", "feet",
         "encoders", "reach", "parameters")


class RobotDescriptionError(ValueError):
    """A robot YAML that cannot be used; the message names the file and the field."""


@dataclass(frozen=True)
class FootNames:
    """The model's names for one foot (see the module docstring)."""

    sole_body: str
    sole_geom: str
    ft_site: str
    sole_site: str
    force: str
    torque: str


@dataclass(frozen=True)
class RobotDescription:
    """One robot: its YAML's content, the model path resolved."""

    name: str
    path: Path  #: the YAML
    model_path: Path
    joints: tuple[str, ...]
    base_body: str
    torso_body: str
    imu_site: str
    imu_sensors: tuple[str, str, str]  #: framequat, gyro, accelerometer sensor names
    feet: Mapping[str, FootNames]
    encoder_templates: tuple[str, str]  #: position, velocity sensor name templates
    reach: Mapping[str, float] = field(default_factory=dict)
    parameters: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)

    def leg(self, side: str) -> tuple[str, ...]:
        """The 6 joints of one leg, hip yaw to ankle roll."""
        i = SIDES.index(side)
        return self.joints[6 * i:6 * i + 6]

    def encoder(self, joint: str) -> tuple[str, str]:
        """The position and velocity sensor names of ``joint``."""
        pos, vel = self.encoder_templates
        return pos.format(joint=joint), vel.format(joint=joint)


def robot_yaml(name_or_path: str | Path | None = None) -> Path:
    """The YAML of a robot name (``robots/<name>/robot.yaml``) or path (None: the default)."""
    spec = str(name_or_path) if name_or_path not in (None, "") else DEFAULT_ROBOT
    named = ROBOTS_DIR / spec / "robot.yaml"
    if "/" not in spec and not spec.endswith((".yaml", ".yml")):
        if not named.is_file():
            known = sorted(p.parent.name for p in ROBOTS_DIR.glob("*/robot.yaml"))
            raise RobotDescriptionError(f"unknown robot '{spec}': the package has {known}; "
                                        "or give the path of a robot YAML")
        return named
    return Path(spec).expanduser().resolve()


def _str(where: str, d: Mapping[str, Any], key: str) -> str:
    v = d.get(key)
    if not isinstance(v, str) or not v:
        raise RobotDescriptionError(f"{where} field '{key}': must be a non-empty string, "
                                    f"got {v!r}")
    return v


def _mapping(where: str, v: Any, keys: tuple[str, ...] | None = None) -> Mapping[str, Any]:
    if not isinstance(v, Mapping):
        raise RobotDescriptionError(f"{where}: must be a mapping, got {type(v).__name__}")
    if keys is not None:
        extra = sorted(set(v) - set(keys))
        missing = [k for k in keys if k not in v]
        if extra or missing:
            raise RobotDescriptionError(f"{where}: unknown fields {extra}, missing {missing} "
                                        f"(fields: {list(keys)})")
    return v


def _cache_home() -> Path:
    """$XDG_CACHE_HOME, or ~/.cache if it is unset, empty or relative (the XDG spec)."""
    xdg = os.environ.get("XDG_CACHE_HOME", "")
    return Path(xdg) if os.path.isabs(xdg) else Path.home() / ".cache"


#: where model builders put what they make (``<cache>/<robot name>/``)
CACHE_DIR = _cache_home() / "cp_walking" / "robots"


def _built_model(builder: Path, name: str, where: str) -> Path:
    """The MJCF that ``builder``'s ``build_model(cache_dir)`` makes (it caches it)."""
    if not builder.is_file():
        raise RobotDescriptionError(f"{where} field 'model_builder': no file {builder}")
    module_name = f"cp_walking_robot_builder_{name}"
    module = sys.modules.get(module_name)
    if module is None or Path(getattr(module, "__file__", "")).resolve() != builder.resolve():
        spec = importlib.util.spec_from_file_location(module_name, builder)
        if spec is None or spec.loader is None:
            raise RobotDescriptionError(f"{where} field 'model_builder': cannot import "
                                        f"{builder}")
        module = importlib.util.module_from_spec(spec)
        # registered before it runs, as an import does (dataclasses look their module up)
        sys.modules[module_name] = module
        try:
            spec.loader.exec_module(module)
        except Exception as exc:
            del sys.modules[module_name]
            raise RobotDescriptionError(f"{where} field 'model_builder': importing {builder} "
                                        f"failed: {exc}") from exc
    build = getattr(module, "build_model", None)
    if not callable(build):
        raise RobotDescriptionError(f"{where} field 'model_builder': {builder} has no "
                                    "build_model(cache_dir) function")
    cache = CACHE_DIR / name
    try:
        cache.mkdir(parents=True, exist_ok=True)
        return Path(build(cache))
    except Exception as exc:  # e.g. the builder's source package is not installed
        raise RobotDescriptionError(f"{where} field 'model_builder': {builder} could not make "
                                    f"the model in {cache}: {exc}") from exc


def load_robot(name_or_path: str | Path | None = None) -> RobotDescription:
    """The robot of a name or YAML path (module docstring); RobotDescriptionError naming
    the file and the field if it is unusable (the model file must exist)."""
    path = robot_yaml(name_or_path)
    try:
        raw = parse_yaml(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise RobotDescriptionError(f"robot YAML {path}: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise RobotDescriptionError(f"robot YAML {path}: not valid YAML: {exc}") from None
    top = _mapping(f"{path}", raw, ("robot",))
    d = _mapping(f"{path} 'robot'", top["robot"])
    extra = sorted(set(d) - set(_KEYS))
    if extra:
        raise RobotDescriptionError(f"{path} 'robot': unknown fields {extra} (fields: "
                                    f"{list(_KEYS)})")
    where = f"{path} 'robot'"
    name = path.parent.name if path.name == "robot.yaml" else path.stem
    if "model_builder" in d:
        model = _built_model(path.parent / _str(where, d, "model_builder"), name, where)
    else:
        model = path.parent / _str(where, d, "model")
    if not model.is_file():
        raise RobotDescriptionError(f"{where} field 'model': no file {model}")
    joints = d.get("joints")
    if not (isinstance(joints, list) and len(joints) == 12
            and all(isinstance(j, str) and j for j in joints) and len(set(joints)) == 12):
        raise RobotDescriptionError(f"{where} field 'joints': must list 12 distinct joint "
                                    f"names (left leg then right leg), got {joints!r}")
    imu = _mapping(f"{where} 'imu'", d.get("imu"), _IMU_KEYS)
    feet_raw = _mapping(f"{where} 'feet'", d.get("feet"), SIDES)
    feet = {s: FootNames(*(_str(f"{where} 'feet' '{s}'",
                                _mapping(f"{where} 'feet' '{s}'", feet_raw[s], _FOOT_KEYS), k)
                           for k in _FOOT_KEYS)) for s in SIDES}
    enc = _mapping(f"{where} 'encoders'", d.get("encoders"), ("position", "velocity"))
    templates = (_str(f"{where} 'encoders'", enc, "position"),
                 _str(f"{where} 'encoders'", enc, "velocity"))
    for t in templates:
        if "{joint}" not in t:
            raise RobotDescriptionError(f"{where} 'encoders': the template {t!r} needs "
                                        "'{joint}'")
    reach = _mapping(f"{where} 'reach'", d.get("reach", {}))
    for k, v in reach.items():
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise RobotDescriptionError(f"{where} 'reach' field '{k}': must be a number, "
                                        f"got {v!r}")
    params = _mapping(f"{where} 'parameters'", d.get("parameters", {}))
    for node, values in params.items():
        _mapping(f"{where} 'parameters' '{node}'", values)
    return RobotDescription(
        name=name, path=path, model_path=model, joints=tuple(joints),
        base_body=_str(where, d, "base_body"), torso_body=_str(where, d, "torso_body"),
        imu_site=_str(f"{where} 'imu'", imu, "site"),
        imu_sensors=(_str(f"{where} 'imu'", imu, "quat"), _str(f"{where} 'imu'", imu, "gyro"),
                     _str(f"{where} 'imu'", imu, "accelerometer")),
        feet=feet, encoder_templates=templates,
        reach={k: float(v) for k, v in reach.items()},
        parameters={n: dict(v) for n, v in params.items()})
