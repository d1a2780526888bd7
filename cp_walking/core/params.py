"""Parameter specifications shared by the ROS nodes and the in-process loop.

Every tunable lives in ``config/cp_walking.yaml`` in ``node_name: ros__parameters:`` form. The
nodes declare exactly these specs with rclpy; the in-process loop (``cp-walking simulate``) reads
the same file through :func:`load_node_params`, so both run the same numbers.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Self, get_type_hints

import yaml

from cp_walking.core.errors import ParameterError
from cp_walking.description.yaml_text import parse_yaml

PACKAGE = "cp_walking"


def package_config_dir() -> Path:
    """The package's ``config/`` folder (parameter file, plans, suite).

    From a source checkout (or an editable install) it is the one next to the code; from an
    install space (a plain ``colcon build``, a wheel) it is ``share/cp_walking/config`` of the
    prefix the ament index names (``ament_index_python``, i.e. ``AMENT_PREFIX_PATH`` as
    ``setup.bash`` sets it), else of this interpreter's prefix (a pip install in a venv).
    """
    source = Path(__file__).resolve().parents[2] / "config"
    if (source / "cp_walking.yaml").is_file():
        return source
    candidates = []
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

        try:
            candidates.append(Path(get_package_share_directory(PACKAGE)) / "config")
        except (PackageNotFoundError, OSError):  # OSError: AMENT_PREFIX_PATH unset
            pass
    except ImportError:  # ament_index_python is an install requirement; be lenient anyway
        pass
    candidates.append(Path(sys.prefix) / "share" / PACKAGE / "config")
    for path in candidates:
        if (path / "cp_walking.yaml").is_file():
            return path
    return source  # what errors will name: nothing installed anywhere


CONFIG_DIR = package_config_dir()
#: the params file section whose values every node takes (ROS 2's wildcard node name); a
#: node's own section overrides it
SHARED_SECTION = "/**"
DEFAULT_PARAMS_FILE = CONFIG_DIR / "cp_walking.yaml"


class ParamsConfig:
    """Base of the stages' frozen config dataclasses: each field declares its parameter
    (:func:`param`, or :func:`shared_param` for a spec two nodes declare), and
    :func:`param_specs` derives the :class:`ParamSpec` of every field from it."""

    @classmethod
    def from_params(cls, p: Mapping[str, Any]) -> Self:
        """The config of the validated parameters ``p`` (extra keys are ignored; a missing
        one raises ``KeyError`` naming it)."""
        return cls(**{f.name: p[f.name] for f in fields(cls)})  # type: ignore[arg-type]


@dataclass(frozen=True)
class ParamSpec:
    """One declared parameter, for the in-process loop and the nodes alike.

    ``kind`` is one of float, int, bool, str, float_list, str_list. ``default`` None means
    required (the value must come from the params file). ``minimum``/``maximum`` (inclusive)
    apply to float/int values and to each element of a float_list. ``live``: the parameter may
    be set on a running node (checked by :func:`check_value`, applied by the stage at a tick
    boundary, :func:`retuned`); every other parameter is read-only once the node runs.
    """

    name: str
    kind: str
    description: str
    minimum: float | None = None
    maximum: float | None = None
    choices: tuple[str, ...] = ()
    default: Any = None
    live: bool = False

    def __post_init__(self) -> None:
        # choices may be given as a StrEnum: kept as their plain string values
        object.__setattr__(self, "choices", tuple(str(c) for c in self.choices))
        if self.kind not in KINDS:
            raise TypeError(f"parameter {self.name!r}: unknown kind {self.kind!r} (one of "
                            f"{KINDS})")


KINDS = ("float", "int", "bool", "str", "float_list", "str_list")


#: the key of a config field's parameter declaration in its ``dataclasses.field`` metadata
PARAM_KEY = "cp_walking.param"


def param(description: str, *, minimum: float | None = None, maximum: float | None = None,
          choices: Iterable[str] = (), default: Any = None,
          live: bool = False) -> Any:  # noqa: ANN401 - as dataclasses.field
    """A :class:`ParamsConfig` field declaring its parameter: the :class:`ParamSpec` fields
    but name (the field's) and kind (its type, :func:`param_specs`). The field gets no
    dataclass default, it stays required: ``default`` is the parameter's (the value when the
    params file has none)."""
    return field(metadata={PARAM_KEY: {
        "description": description, "minimum": minimum, "maximum": maximum,
        "choices": tuple(choices), "default": default, "live": live}})


def shared_param(spec: ParamSpec) -> Any:  # noqa: ANN401 - as dataclasses.field
    """A :class:`ParamsConfig` field whose parameter is ``spec``, declared once elsewhere
    because another node declares it too (its name and kind must be the field's)."""
    return field(metadata={PARAM_KEY: spec})


#: the parameter kind of each supported field type (the validated list values are lists)
_KIND_OF_TYPE: dict[Any, str] = {
    float: "float", int: "int", bool: "bool", str: "str",
    tuple[float, ...]: "float_list", list[float]: "float_list",
    tuple[str, ...]: "str_list", list[str]: "str_list",
}


def param_specs(cls: type[ParamsConfig]) -> tuple[ParamSpec, ...]:
    """The :class:`ParamSpec` of each field of the config dataclass ``cls``, in field order:
    name = the field's, kind from its type (float, int, bool, str; ``tuple[float, ...]`` or
    ``list[float]``: float_list; the same of str: str_list), the rest from its :func:`param`
    (or :func:`shared_param`) metadata. TypeError naming the field for an unsupported type or
    a field declared without them. Called once per class, at import."""
    hints = get_type_hints(cls)
    out = []
    for f in fields(cls):  # type: ignore[arg-type]
        where = f"{cls.__name__}.{f.name}"
        kind = _KIND_OF_TYPE.get(hints[f.name])
        if kind is None:
            raise TypeError(f"{where}: unsupported parameter type {hints[f.name]!r} (float, "
                            "int, bool, str, or a tuple or list of float or of str)")
        declared = f.metadata.get(PARAM_KEY)
        if isinstance(declared, ParamSpec):
            if (declared.name, declared.kind) != (f.name, kind):
                raise TypeError(f"{where}: {kind} field declared as the {declared.kind} "
                                f"parameter {declared.name!r}")
            out.append(declared)
        elif isinstance(declared, Mapping):
            out.append(ParamSpec(f.name, kind, **declared))
        else:
            raise TypeError(f"{where}: no parameter declaration (declare the field with "
                            "param(...) or shared_param(...))")
    return tuple(out)


def check_bounds(where: str, spec: ParamSpec, value: Any) -> None:
    """Raise :class:`ParameterError` (message prefixed ``where``) if a value of the right type
    is not among ``spec.choices``, or (float, int, each float_list element) is not finite or
    outside ``[minimum, maximum]``. Shared by :func:`validate_params` and the nodes'
    ``declare_parameters``."""
    if spec.choices and value not in spec.choices:
        raise ParameterError(f"{where} = {value!r} must be one of {list(spec.choices)}")
    if spec.kind not in ("float", "int", "float_list"):
        return
    lo, hi = spec.minimum, spec.maximum
    allowed = f"[{'-inf' if lo is None else lo}, {'inf' if hi is None else hi}]"
    for v in value if spec.kind == "float_list" else (value,):
        if not math.isfinite(v):
            raise ParameterError(f"{where} = {value!r} must be finite, in {allowed}")
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            raise ParameterError(f"{where} = {value!r} is out of range {allowed}")


def _check_type(node: str, spec: ParamSpec, value: Any) -> Any:
    where = f"node '{node}': parameter '{spec.name}'"
    if spec.kind == "float":
        if isinstance(value, bool) or not isinstance(value, float):
            raise ParameterError(f"{where} must be a double (write 1.0, not 1), got {value!r}")
    elif spec.kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ParameterError(f"{where} must be an integer, got {value!r}")
    elif spec.kind == "bool":
        if not isinstance(value, bool):
            raise ParameterError(f"{where} must be true or false, got {value!r}")
    elif spec.kind == "str":
        if not isinstance(value, str):
            raise ParameterError(f"{where} must be a string, got {value!r}")
    elif spec.kind == "str_list":
        if not isinstance(value, list | tuple) or not all(isinstance(v, str) for v in value):
            raise ParameterError(f"{where} must be a list of strings, got {value!r}")
        value = list(value)
    elif spec.kind == "float_list":
        if not isinstance(value, list | tuple) or not all(
            isinstance(v, float) and not isinstance(v, bool) for v in value
        ):
            raise ParameterError(f"{where} must be a list of doubles, got {value!r}")
        value = list(value)
    else:  # pragma: no cover - a programming error in a spec table
        raise ParameterError(f"unknown parameter kind {spec.kind!r}")
    check_bounds(where, spec, value)
    return value


def check_value(node: str, spec: ParamSpec, value: Any) -> Any:
    """``value`` of ``spec`` checked as at start-up (type, choices, range; lists as lists);
    raises :class:`ParameterError` naming ``node`` and the parameter."""
    return _check_type(node, spec, value)


def retuned(config: Any, specs: tuple[ParamSpec, ...], changes: Mapping[str, Any],
            node: str) -> Any:
    """A copy of the frozen stage ``config`` with ``changes`` applied: each a live parameter
    of ``specs`` (:attr:`ParamSpec.live`) that is a field of ``config``, checked by
    :func:`check_value`. Raises :class:`ParameterError` naming ``node`` and the parameter."""
    by_name = {s.name: s for s in specs}
    names = {f.name for f in fields(config)}
    out = {}
    for name, value in changes.items():
        spec = by_name.get(name)
        if spec is None or name not in names:
            raise ParameterError(f"node '{node}': parameter '{name}' is not one of this "
                                 "stage's")
        if not spec.live:
            raise ParameterError(f"node '{node}': parameter '{name}' is read-only at run "
                                 "time")
        out[name] = check_value(node, spec, value)
    return replace(config, **out)


def validate_params(node: str, specs: tuple[ParamSpec, ...], values: dict[str, Any]) -> dict:
    """Check ``values`` against ``specs``: every spec present, right type, in range, no extras."""
    unknown = sorted(set(values) - {s.name for s in specs})
    if unknown:
        raise ParameterError(f"node '{node}': unknown parameter(s) {unknown}")
    out: dict[str, Any] = {}
    for spec in specs:
        if spec.name not in values and spec.default is None:
            raise ParameterError(f"node '{node}': parameter '{spec.name}' is missing "
                                 f"({spec.description})")
        out[spec.name] = _check_type(node, spec, values.get(spec.name, spec.default))
    return out


def node_key(node: str) -> str:
    """The section key of ``node`` in the package's params file: ``/**/node``, which rcl
    matches in any namespace (a plain ``node`` key matches only ``/node``)."""
    return f"{SHARED_SECTION}/{node}"


def node_section(data: Mapping[str, Any], node: str) -> Any:
    """``node``'s section of a parsed params file, under any key rcl would match for the node
    in the root namespace: ``/**/node``, ``node`` or ``/node`` ({} if none)."""
    for key in (node_key(node), node, f"/{node}"):
        if key in data:
            return data[key]
    return {}


def parsed_params_file(path: str | Path) -> Any:  # noqa: ANN401 - whatever the YAML holds
    """The parsed content of the params YAML file ``path`` (a deep copy: callers may change
    it). A walk builds its stages from one file many times (one section per node and
    stage); the file is read each time but parsed once per content
    (:func:`~cp_walking.description.yaml_text.parse_yaml`), so an edited file is parsed
    again. ParameterError if it is not valid YAML."""
    text = Path(path).read_text()
    try:
        return parse_yaml(text) or {}
    except yaml.YAMLError as exc:
        raise ParameterError(f"{path}: not valid YAML: {exc}") from None


def load_node_params(node: str, specs: tuple[ParamSpec, ...],
                     path: str | Path = DEFAULT_PARAMS_FILE,
                     overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """Read ``node``'s ``ros__parameters`` from a params YAML file and validate them.

    As rclpy does, the values of the shared ``/**`` section apply first (those ``node``
    declares), then the node's own section, then ``overrides``."""
    data = parsed_params_file(path)
    if not isinstance(data, dict):
        raise ParameterError(f"{path}: a params file maps node names to sections")
    section = node_section(data, node)
    if not isinstance(section, dict) or "ros__parameters" not in section:
        raise ParameterError(f"{path}: no '{node_key(node)}: ros__parameters:' section")
    shared = data.get(SHARED_SECTION) or {}
    shared = (shared.get("ros__parameters") if isinstance(shared, dict) else None) or {}
    own = section["ros__parameters"] or {}
    if not isinstance(shared, dict) or not isinstance(own, dict):
        raise ParameterError(f"{path}: 'ros__parameters' must map names to values")
    names = {s.name for s in specs}
    values = {k: v for k, v in shared.items() if k in names}
    values.update(own)
    values.update(overrides or {})
    return validate_params(node, specs, values)
