"""Parameters declared once (cp_walking/core/params.py): each field of a stage's config dataclass
declares its parameter (``param``), and the ``*_PARAMS`` tuples the nodes and the in-process loop
declare are derived from the fields (``param_specs``), so a field and its spec cannot drift
apart."""

from __future__ import annotations

import dataclasses
import importlib
import pkgutil
from dataclasses import dataclass
from typing import get_type_hints

import pytest

import cp_walking
import sim_bridge
from cp_walking.core.control.cp_controller import CP_CONTROLLER_PARAMS, CpControllerConfig
from cp_walking.core.control.fall_detection import FALL_DETECTION_PARAMS, FallDetectorConfig
from cp_walking.core.control.safe_posture import SAFE_POSTURE_PARAMS, SafePostureConfig
from cp_walking.core.control.whole_body_controller import WHOLE_BODY_PARAMS, WholeBodyConfig
from cp_walking.core.control_rate import CONTROL_RATE_PARAM
from cp_walking.core.estimation.state_estimation import STATE_ESTIMATOR_PARAMS, EstimatorConfig
from cp_walking.core.params import (
    DEFAULT_PARAMS_FILE,
    ParamsConfig,
    ParamSpec,
    load_node_params,
    param,
    param_specs,
    shared_param,
)
from sim_bridge.config import SIM_BRIDGE_PARAMS
from sim_bridge.plant import PLANT_PARAMS, Plant
from sim_bridge.sensor_model import SENSOR_PARAMS, SensorModelConfig

#: the kind each field type stands for (core/params.py's table, restated so that it is tested)
KIND = {float: "float", int: "int", bool: "bool", str: "str", tuple[float, ...]: "float_list",
        list[float]: "float_list", tuple[str, ...]: "str_list", list[str]: "str_list"}


def _package_configs() -> set[type[ParamsConfig]]:
    """Every ParamsConfig subclass defined in cp_walking or sim_bridge (all modules imported)."""
    for pkg in (cp_walking, sim_bridge):
        for info in pkgutil.walk_packages(pkg.__path__, f"{pkg.__name__}."):
            importlib.import_module(info.name)
    found: set[type[ParamsConfig]] = set()
    todo = list(ParamsConfig.__subclasses__())
    while todo:
        cls = todo.pop()
        todo.extend(cls.__subclasses__())
        if cls.__module__.split(".")[0] in ("cp_walking", "sim_bridge"):
            found.add(cls)
    return found


def test_every_config_of_the_package_derives_one_spec_per_field() -> None:
    configs = _package_configs()
    assert {WholeBodyConfig, CpControllerConfig, FallDetectorConfig, SafePostureConfig,
            EstimatorConfig, SensorModelConfig, Plant} <= configs
    for cls in configs:
        specs = param_specs(cls)
        hints = get_type_hints(cls)
        fields = dataclasses.fields(cls)
        assert [s.name for s in specs] == [f.name for f in fields], cls
        assert [s.kind for s in specs] == [KIND[hints[f.name]] for f in fields], cls
        # no dataclass default: every field stays required
        assert all(f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
                   for f in fields), cls


def test_the_node_tuples_are_the_configs_specs() -> None:
    assert SAFE_POSTURE_PARAMS == param_specs(SafePostureConfig)
    assert FALL_DETECTION_PARAMS == param_specs(FallDetectorConfig)
    assert WHOLE_BODY_PARAMS == (*param_specs(WholeBodyConfig), *SAFE_POSTURE_PARAMS)
    assert CP_CONTROLLER_PARAMS == (*param_specs(CpControllerConfig), *FALL_DETECTION_PARAMS)
    assert STATE_ESTIMATOR_PARAMS == param_specs(EstimatorConfig)
    assert SENSOR_PARAMS == param_specs(SensorModelConfig)
    assert PLANT_PARAMS == param_specs(Plant)
    for specs in (SENSOR_PARAMS, PLANT_PARAMS, (CONTROL_RATE_PARAM,)):
        assert all(s in SIM_BRIDGE_PARAMS for s in specs)


def test_spot_checked_specs() -> None:
    by_name = {s.name: s for s in (*WHOLE_BODY_PARAMS, *CP_CONTROLLER_PARAMS,
                                   *STATE_ESTIMATOR_PARAMS, *SENSOR_PARAMS, *PLANT_PARAMS)}
    assert by_name["k_f"] == ParamSpec("k_f", "float", "force gain k_f of (21)-(22) [1/kg]",
                                       minimum=1e-6, maximum=10.0, live=True)
    assert by_name["t_ech"] == ParamSpec(
        "t_ech", "float", "end-of-control-horizon time T_ech of (5)/(18) [s]", minimum=1e-3,
        maximum=2.0, live=True)
    assert (by_name["zmp_model"].kind, by_name["zmp_model"].choices) == ("str",
                                                                          ("measured", "lip"))
    assert by_name["controller"].choices == ("lip", "extended")
    preview = by_name["preview_steps"]
    assert (preview.kind, preview.minimum, preview.maximum, preview.live) == ("int", 1, 1000,
                                                                              False)
    assert (by_name["step_adjustment"].kind, by_name["step_adjustment"].default) == ("bool",
                                                                                     None)
    assert (by_name["ideal_sensors"].kind, by_name["ideal_sensors"].default) == ("bool", False)
    assert (by_name["sensor_seed"].kind, by_name["sensor_seed"].maximum) == ("int", 2**31 - 1)
    assert by_name["ankle_stiffness"].default == 0.0 and by_name["ankle_stiffness"].maximum == 1e5
    assert by_name["control_rate"] is CONTROL_RATE_PARAM  # declared once for two nodes
    assert [s.name for s in WHOLE_BODY_PARAMS][-3:] == ["ik_tolerance", "fall_crouch_dz",
                                                        "fall_joint_speed"]
    assert [s.name for s in CP_CONTROLLER_PARAMS if s.live] == ["t_ech"]
    assert [s.name for s in WHOLE_BODY_PARAMS if s.live] == ["k_f", "zmp_filter_time"]


def test_the_derived_specs_build_the_configs_from_the_params_file() -> None:
    p = load_node_params("zmp_admittance_controller", WHOLE_BODY_PARAMS, DEFAULT_PARAMS_FILE)
    config = WholeBodyConfig.from_params(p)
    assert config.ik_max_iterations == p["ik_max_iterations"]
    assert SafePostureConfig.from_params(p).fall_joint_speed == p["fall_joint_speed"]
    with pytest.raises(TypeError, match="fall_joint_speed"):
        SafePostureConfig(fall_crouch_dz=-0.1)


@dataclass(frozen=True)
class _Lists(ParamsConfig):
    offsets: tuple[float, ...] = param("offsets [m]", minimum=-1.0, maximum=1.0)
    names: list[str] = param("names", default=[""])
    control_rate: float = shared_param(CONTROL_RATE_PARAM)


@dataclass(frozen=True)
class _Undeclared(ParamsConfig):
    gain: float = param("a gain")
    plain: float = 1.0


@dataclass(frozen=True)
class _Unsupported(ParamsConfig):
    limit: float | None = param("an optional limit")


@dataclass(frozen=True)
class _Misnamed(ParamsConfig):
    rate_hz: float = shared_param(CONTROL_RATE_PARAM)


@dataclass(frozen=True)
class _Miskinded(ParamsConfig):
    control_rate: int = shared_param(CONTROL_RATE_PARAM)


def test_list_fields_and_a_shared_spec() -> None:
    assert param_specs(_Lists) == (
        ParamSpec("offsets", "float_list", "offsets [m]", minimum=-1.0, maximum=1.0),
        ParamSpec("names", "str_list", "names", default=[""]),
        CONTROL_RATE_PARAM)


@pytest.mark.parametrize(("cls", "message"), [
    (_Undeclared, r"_Undeclared\.plain: no parameter declaration"),
    (_Unsupported, r"_Unsupported\.limit: unsupported parameter type"),
    (_Misnamed, r"_Misnamed\.rate_hz: float field declared as the float parameter "
                "'control_rate'"),
    (_Miskinded, r"_Miskinded\.control_rate: int field declared as the float parameter"),
])
def test_a_field_without_a_declaration_or_of_another_type_is_named(
        cls: type[ParamsConfig], message: str) -> None:
    with pytest.raises(TypeError, match=message):
        param_specs(cls)
