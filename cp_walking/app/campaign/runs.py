"""The runs of a campaign: what one run is, how its key is made, and executing it.

A run is one :func:`cp_walking.app.runner.run_walk` of a plan with a CP law, the sensor-noise
seed ``seed`` (the ``sim_bridge`` parameter ``sensor_seed``), optionally a model error drawn
for that seed (:func:`draw_model_error`), optionally a push scenario, optionally on a world's
terrain. It is deterministic in what :func:`run_key` hashes: the plan file's content, the world
file's content, the law, the seed, the draw, the params file's content, the robot (name, YAML
and model file content), the pushes, and the code that walks (:func:`code_fingerprint`: the
package's Python sources and the versions of MuJoCo, pinocchio and numpy, whose numerics the
bits depend on). A store made before a change of the controller therefore shares no run with a
campaign after it: the changed controller walks again, and the old records stay in the store
under their own keys.

A :class:`RunSpec` carries the plan, the params and world files' text and the pushes themselves
(not their paths), so that a worker on another machine needs only the package installed
(:func:`materialise` writes each text to a file of its own there).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import re
import tempfile
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cp_walking.app.evaluation.metrics import METRIC_KEYS
from cp_walking.app.suite import SuitePlan
from cp_walking.core.errors import CpWalkingError
from cp_walking.core.plan.footsteps import FootstepPlan
from sim_bridge.disturbance import Push
from sim_bridge.model_variant import MODEL_ERROR_PARAMS, ModelError

#: bump when the meaning of a key changes (a store of another version shares no run);
#: 3: the world file's content
KEY_VERSION = 3
#: the packages whose sources determine a walk (the campaign's own modules excluded)
_CODE_ROOTS = ("cp_walking", "sim_bridge")
#: the model-error draws' own random stream (ASCII "MODL"): a generator seeded with
#: (STREAM_TAG, seed) is independent of the sensor noise's, which is seeded with the seed alone
STREAM_TAG = 0x4D4F444C
#: ``sensor_seed``'s range (sim_bridge/sensor_model.py)
SEED_MAX = 2**31 - 1


class CampaignError(CpWalkingError, ValueError):
    """A bad argument of ``cp-walking campaign`` (exit code 2); the message names it."""


# ---------------------------------------------------------------- seeds


def parse_seeds(text: str) -> tuple[int, ...]:
    """The seeds of ``--seeds``: ``N`` gives 1..N (N >= 1), ``A-B`` gives A..B (A <= B);
    CampaignError naming the value otherwise."""
    s = text.strip()
    if m := re.fullmatch(r"(\d+)", s):
        n = int(m.group(1))
        if n < 1:
            raise CampaignError(f"--seeds {text}: need at least one seed (N >= 1, or A-B)")
        lo, hi = 1, n
    elif m := re.fullmatch(r"(\d+)\s*-\s*(\d+)", s):
        lo, hi = int(m.group(1)), int(m.group(2))
        if lo > hi:
            raise CampaignError(f"--seeds {text}: empty range ({lo} > {hi}); write A-B with "
                                "A <= B")
    else:
        raise CampaignError(f"--seeds {text!r}: expected N (seeds 1 to N) or A-B (seeds A to "
                            "B), non-negative integers")
    if hi > SEED_MAX:
        raise CampaignError(f"--seeds {text}: seeds go up to {SEED_MAX} (sensor_seed)")
    return tuple(range(lo, hi + 1))


# ---------------------------------------------------------------- model error


def _param_limit(name: str) -> float:
    spec = next(p for p in MODEL_ERROR_PARAMS if p.name == name)
    assert spec.maximum is not None
    return float(spec.maximum)


@dataclass(frozen=True)
class ModelErrorBounds:
    """Half-widths of the uniform model-error draws: ``mass`` (model_mass_scale in
    [1 - mass, 1 + mass]), ``com`` [m] (each component of model_com_offset in [-com, com]),
    ``length`` (model_length_scale in [1 - length, 1 + length])."""

    mass: float = 0.1
    com: float = 0.01
    length: float = 0.01

    def check(self) -> None:
        """CampaignError unless every bound is finite, >= 0 and keeps the draws within the
        sim_bridge parameters' ranges (sim_bridge/model_variant.py)."""
        for option, value, limit in (
                ("--mass-error", self.mass, _param_limit("model_mass_scale") - 1.0),
                ("--com-error", self.com, _param_limit("model_com_offset")),
                ("--length-error", self.length, _param_limit("model_length_scale") - 1.0)):
            if not (math.isfinite(value) and 0.0 <= value <= limit + 1e-12):
                raise CampaignError(f"{option} {value}: must be within [0, {limit:g}]")

    def as_dict(self) -> dict[str, float]:
        """The bounds by name, for the JSON's settings."""
        return dataclasses.asdict(self)


def draw_model_error(seed: int, bounds: ModelErrorBounds) -> ModelError:
    """The model error of ``seed``: uniform within ``bounds``, a pure function of (seed,
    bounds), so a seed gives the same simulated robot on every plan and law (a paired
    comparison). Five uniforms in [-1, 1) from numpy's Generator seeded with
    (:data:`STREAM_TAG`, seed), scaled by the bounds: mass, CoM x, y, z, length."""
    u = np.random.default_rng([STREAM_TAG, seed]).uniform(-1.0, 1.0, size=5)
    com = tuple(float(bounds.com * v) for v in u[1:4])
    return ModelError(mass_scale=float(1.0 + bounds.mass * u[0]),
                      com_offset=(com[0], com[1], com[2]),
                      length_scale=float(1.0 + bounds.length * u[4]))


def model_error_dict(error: ModelError | None) -> dict[str, Any] | None:
    """A draw as recorded (mass_scale, com_offset [m], length_scale); None: no draw."""
    if error is None:
        return None
    return {"mass_scale": error.mass_scale, "com_offset": list(error.com_offset),
            "length_scale": error.length_scale}


# ---------------------------------------------------------------- specs and keys


@dataclass(frozen=True)
class PushScenario:
    """One value of the push axis: a name (the scenario file's stem, ``none`` for no push)
    and its pushes."""

    name: str
    pushes: tuple[Push, ...] = ()


NO_PUSH = PushScenario("none")


@dataclass(frozen=True)
class PlantChoice:
    """One value of the plant axis (``campaign --plant``): a preset's name and its
    ``sim_bridge`` parameter values (:data:`sim_bridge.plant.PLANT_PRESETS`); ``params`` with
    no values: the params file's own plant."""

    name: str
    values: tuple[tuple[str, float], ...] = ()

    @staticmethod
    def preset(name: str) -> PlantChoice:
        """The preset ``name``; CampaignError naming the presets otherwise."""
        from sim_bridge.plant import PLANT_PRESETS

        if name not in PLANT_PRESETS:
            raise CampaignError(f"--plant {name}: not a plant preset (one of "
                                f"{', '.join(PLANT_PRESETS)})")
        return PlantChoice(name, tuple(sorted(PLANT_PRESETS[name].items())))


PARAMS_PLANT = PlantChoice("params")


def _sha(data: bytes | str) -> str:
    return hashlib.sha256(data.encode() if isinstance(data, str) else data).hexdigest()


def robot_fingerprint(robot: str) -> str:
    """Hash of the robot's name, YAML content and model file content (a robot of the package
    or a YAML path; the robot must load: RobotDescriptionError otherwise)."""
    from cp_walking.description.robot import load_robot

    desc = load_robot(robot)
    return _sha(b"\0".join((robot.encode(), desc.path.read_bytes(),
                            desc.model_path.read_bytes())))


def code_fingerprint(top: Path | None = None) -> str:
    """Hash of the code a run executes: every ``*.py`` of the packages ``cp_walking`` and
    ``sim_bridge`` under ``top`` (default: where this package is; path and content;
    ``cp_walking/app/campaign`` excluded: it does not walk) and the versions of MuJoCo,
    pinocchio and numpy."""
    import mujoco
    import pinocchio

    top = Path(__file__).resolve().parents[3] if top is None else top
    own = top / "cp_walking" / "app" / "campaign"
    digest = hashlib.sha256()
    for root in _CODE_ROOTS:
        for path in sorted((top / root).rglob("*.py")):
            if own in path.parents:
                continue
            digest.update(str(path.relative_to(top)).encode() + b"\0" + path.read_bytes())
    for version in (mujoco.__version__, pinocchio.__version__, np.__version__):
        digest.update(b"\0" + version.encode())
    return digest.hexdigest()


def run_key(plan_sha: str, law: str, seed: int, model_error: ModelError | None,
            params_sha: str, robot_sha: str, pushes: Sequence[Push], code_sha: str,
            world_sha: str | None = None, plant: PlantChoice = PARAMS_PLANT) -> str:
    """The run's key: the SHA-256 of everything that determines it (module docstring), as
    canonical JSON (floats written exactly); ``world_sha`` None: the flat floor; ``plant``:
    its parameter values (none: the params file's, which its hash holds)."""
    doc = {"version": KEY_VERSION, "plan": plan_sha, "world": world_sha,
           "plant": dict(plant.values), "law": law, "seed": seed,
           "model_error": model_error_dict(model_error), "params": params_sha,
           "robot": robot_sha, "pushes": [dataclasses.asdict(p) for p in pushes],
           "code": code_sha}
    return _sha(json.dumps(doc, sort_keys=True, allow_nan=False))


@dataclass(frozen=True)
class RunSpec:
    """Everything one run needs, and its key (:func:`run_key`)."""

    plan_name: str
    plan_file: str
    plan: FootstepPlan  #: validated for the robot
    law: str
    seed: int
    model_error: ModelError | None
    push: PushScenario
    params_text: str
    robot: str
    key: str
    world_file: str | None = None  #: the world file's path where the campaign read it
    world_text: str | None = None  #: its content (None: the flat floor)
    plant: PlantChoice = PARAMS_PLANT

    def overrides(self) -> dict[str, dict[str, Any]]:
        """run_walk's overrides: the seed, the draw (none: the params file's model error),
        the world (:func:`materialise`) and the plant preset's values in the ``sim_bridge``
        section."""
        sim: dict[str, Any] = {"sensor_seed": self.seed, **dict(self.plant.values)}
        if self.world_text is not None:
            sim["world"] = str(materialise(self.world_text, "world"))
        if self.model_error is not None:
            sim.update(model_mass_scale=self.model_error.mass_scale,
                       model_com_offset=list(self.model_error.com_offset),
                       model_length_scale=self.model_error.length_scale)
        return {"sim_bridge": sim}

    def label(self) -> str:
        """``05_stride_30cm extended seed 7`` (plus the push scenario and the plant when the
        campaign has them)."""
        push = "" if self.push.name == NO_PUSH.name else f" push {self.push.name}"
        plant = "" if self.plant == PARAMS_PLANT else f" plant {self.plant.name}"
        return f"{self.plan_name} {self.law} seed {self.seed}{push}{plant}"


def make_specs(plans: Sequence[SuitePlan], laws: Sequence[str], seeds: Sequence[int],
               bounds: ModelErrorBounds | None, scenarios: Sequence[PushScenario],
               params_file: str | Path, robot: str,
               plants: Sequence[PlantChoice] = (PARAMS_PLANT,)) -> list[RunSpec]:
    """Every run, in table order: plan, push scenario, plant, law, seed. ``bounds`` None: no
    model error (the params file's own). Reads the plan, world and params files' content for
    the keys."""
    params_text = Path(params_file).read_text()
    params_sha, robot_sha = _sha(params_text), robot_fingerprint(robot)
    code_sha = code_fingerprint()
    draws = {s: None if bounds is None else draw_model_error(s, bounds) for s in seeds}
    specs = []
    for p in plans:
        plan_sha = _sha(p.path.read_bytes())
        world_text = None if p.world is None else p.world.read_text(encoding="utf-8")
        world_sha = None if world_text is None else _sha(world_text)
        for sc in scenarios:
            for plant in plants:
                for law in laws:
                    for seed in seeds:
                        key = run_key(plan_sha, law, seed, draws[seed], params_sha, robot_sha,
                                      sc.pushes, code_sha, world_sha, plant)
                        specs.append(RunSpec(
                            p.name, str(p.path), p.plan, law, seed, draws[seed], sc,
                            params_text, robot, key, None if p.world is None else str(p.world),
                            world_text, plant))
    return specs


def check_pushes(scenarios: Iterable[PushScenario], plans: Iterable[SuitePlan]) -> None:
    """CampaignError for a push at a step that a plan does not have (before any run)."""
    for p in plans:
        for sc in scenarios:
            for push in sc.pushes:
                if push.at_step is not None and push.at_step >= len(p.plan.steps):
                    raise CampaignError(f"push scenario {sc.name}: a push at step "
                                        f"{push.at_step}, but the plan {p.name} has "
                                        f"{len(p.plan.steps)} steps (0..{len(p.plan.steps) - 1})")


# ---------------------------------------------------------------- executing one run


def materialise(text: str, kind: str = "params") -> Path:
    """A file holding ``text`` (the campaign's params or world file, ``kind``), under the
    temporary folder and named by kind and hash; written atomically, so concurrent workers
    may share it."""
    folder = Path(tempfile.gettempdir()) / "cp_walking_campaign"
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{kind}-{_sha(text)[:20]}.yaml"
    if not path.is_file() or path.read_text() != text:
        fd, tmp = tempfile.mkstemp(dir=folder, suffix=".tmp")
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(tmp, path)
    return path


def strict_json(v: Any) -> Any:  # noqa: ANN401 - any metrics value
    """``v`` with non-finite floats as None, tuples as lists and numpy scalars as Python
    numbers (what strict JSON holds, and what reading it back gives)."""
    if isinstance(v, Mapping):
        return {str(k): strict_json(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [strict_json(x) for x in v]
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def fall_cause(metrics: Mapping[str, Any] | None, walked: bool,
               error: str | None) -> str | None:
    """Why a run did not walk: ``raised`` (run_walk raised a CpWalkingError), the
    controller's fall-detection criterion (capture_point, tilt, com_drop, no_contact),
    ``ground_truth`` (a fall only the simulator saw), ``stopped_short`` (no fall, steps
    missing); None when it walked."""
    if error is not None or metrics is None:
        return "raised"
    if walked:
        return None
    if metrics.get("fell"):
        detection = metrics.get("fall_detection")
        return str(detection["criterion"]) if detection else "ground_truth"
    return "stopped_short"


def run_record(spec: RunSpec, metrics: Mapping[str, Any] | None,
               error: str | None = None) -> dict[str, Any]:
    """The record of one run: plan, plan_file, world, law, seed, model_error, pushes, plant,
    key, walked, cause, error, fell, steps ("done/planned"), then every metric of ``simulate``
    (None after an error). Strict-JSON values, equal to the record read back from the store."""
    planned = len(spec.plan.steps)
    m: dict[str, Any] = dict(metrics) if metrics is not None else {
        **{k: None for k in METRIC_KEYS}, "fell": True, "steps_planned": planned}
    fell = bool(m["fell"])
    done = m.get("steps_completed")
    walked = error is None and not fell and done == m["steps_planned"]
    rec: dict[str, Any] = {
        "plan": spec.plan_name, "plan_file": spec.plan_file, "world": spec.world_file,
        "law": spec.law,
        "seed": spec.seed, "model_error": model_error_dict(spec.model_error),
        "pushes": spec.push.name, "plant": spec.plant.name, "key": spec.key,
        "walked": walked,
        "cause": fall_cause(metrics, walked, error), "error": error, "fell": fell,
        "steps": f"{'-' if done is None else done}/{m['steps_planned']}"}
    rec.update({k: v for k, v in m.items() if k not in rec})
    return json.loads(json.dumps(strict_json(rec), allow_nan=False))


def execute_run(spec: RunSpec) -> tuple[dict[str, Any], float]:
    """Walk one run; its record (:func:`run_record`) and the wall time [s]. A walk that raises
    a :class:`CpWalkingError` (an input or a state the stages refuse) is a record with cause
    ``raised`` and the message; any other exception (a bug, or the params file that cannot
    be written) propagates, and the run is not a result."""
    from cp_walking.app.runner import run_walk  # MuJoCo and pinocchio: in the worker only

    params_path = materialise(spec.params_text)
    t0 = time.perf_counter()
    try:
        res = run_walk(spec.plan, spec.law, params_path, pushes=spec.push.pushes,
                       overrides=spec.overrides(), robot=spec.robot)
        metrics: dict[str, Any] | None = {**res.metrics, "late_liftoffs": res.late_liftoffs}
        error = None
    except CpWalkingError as exc:  # refused by a stage: the run's result, not a crash
        metrics, error = None, f"{type(exc).__name__}: {exc}"
    return run_record(spec, metrics, error), time.perf_counter() - t0
