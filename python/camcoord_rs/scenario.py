"""Scenario files: everything one experiment needs, as TOML, validated on load.

A scenario names the run (object counts, steps, seeds, Δt, horizon), the cameras and their
limits, the objects' spawn model, the filters' noise, the planner's mode and the improved
mode's settings, and how each cycle is solved. ``scenarios/paper.toml`` (shipped inside the
package, :func:`paper_scenario_path`) is the paper's experiment (docs/method.md §8). Unknown
keys and out-of-range values are :class:`ScenarioError`\\ s (a ``ValueError``) that name the key;
:func:`scenario_schema` is the JSON Schema editors check scenario files with.
"""

from __future__ import annotations

import json
import math
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any, ClassVar, Literal

from pydantic import Field, StrictBool, ValidationError, field_validator, model_validator

from ._validate import DT_RANGE
from .options import Float, ImprovedPolicy, Int, Options, OptionsError, SolverOptions, describe
from .policy import MODES, PAPER_EXECUTE, executed_steps


class ScenarioError(OptionsError):
    """A scenario file or override is malformed; the message names the key."""


class RunSettings(Options):
    """``[run]``: what is simulated."""

    objects: tuple[Int, ...] = Field((5, 10, 15, 20), min_length=1)
    """Object counts, one simulation each."""
    steps: Int = Field(500, gt=0)
    """Simulated steps."""
    seeds: tuple[Int, ...] = Field((0,), min_length=1)
    """Seeds, one simulation each; a seed fixes the camera placement and the objects."""
    dt: Float = Field(0.02, ge=DT_RANGE[0], le=DT_RANGE[1], allow_inf_nan=False)
    """Step length Δt (the paper's dimensionless time)."""
    horizon: Int = Field(30, ge=2)
    """Planning steps p (step 0 = the current state)."""
    execute: Int = Field(PAPER_EXECUTE, gt=0)
    """Steps e executed per plan in the paper mode (the improved mode's is ``improved.execute``)."""

    @field_validator("objects")
    @classmethod
    def _positive_counts(cls, v):
        if any(x <= 0 for x in v):
            raise ValueError("every object count must be > 0")
        return v

    @field_validator("seeds")
    @classmethod
    def _nonnegative_seeds(cls, v):
        if any(x < 0 for x in v):
            raise ValueError("every seed must be >= 0")
        return v

    @model_validator(mode="after")
    def _execute_in_horizon(self) -> RunSettings:
        if self.execute >= self.horizon:
            raise ValueError(f"execute: must be < run.horizon ({self.horizon}), got {self.execute}")
        return self


class CameraSettings(Options):
    """``[cameras]``: where the cameras stand and what they can do."""

    count: Int = Field(2, gt=0)
    """Number of cameras."""
    height: Float = Field(100.0, allow_inf_nan=False)
    """y of every camera (y is up)."""
    xz_variance: Float = Field(30.0, ge=0, allow_inf_nan=False)
    """Camera (x, z) ~ Normal(0, xz_variance), drawn per seed ..."""
    positions: tuple[tuple[Float, Float], ...] = ()
    """... unless fixed here: one [x, z] per camera (the seed's objects stay the same)."""
    mount: tuple[Float, Float] = (-math.pi / 2, 0.0)
    """(c_phi, c_theta) in rad: the orientation the offsets are measured from (looking straight down)."""
    fov: tuple[Float, Float] = (math.pi / 12, math.pi / 12)
    """Full field-of-view angles (ν_phi, ν_theta) in rad, in (0, 2π]."""
    angle_limit: Float = Field(5 * math.pi, gt=0, allow_inf_nan=False)
    """Offsets stay within [−angle_limit, angle_limit] (rad)."""
    rate_limit: Float = Field(10.0, gt=0, allow_inf_nan=False)
    """Rates within [−rate_limit, rate_limit] (rad per time unit)."""
    accel_limit: Float = Field(100.0, gt=0, allow_inf_nan=False)
    """Accelerations within [−accel_limit, accel_limit] (rad per time unit²)."""

    @field_validator("positions", "mount")
    @classmethod
    def _finite_pairs(cls, v):
        flat = [x for pair in v for x in pair] if v and isinstance(v[0], tuple) else list(v)
        if not all(math.isfinite(x) for x in flat):
            raise ValueError("every value must be finite")
        return v

    @field_validator("fov")
    @classmethod
    def _fov_range(cls, v):
        if not all(0 < x <= 2 * math.pi for x in v):
            raise ValueError("full angles must lie in (0, 2π] rad")
        return v

    @model_validator(mode="after")
    def _one_position_per_camera(self) -> CameraSettings:
        if self.positions and len(self.positions) != self.count:
            raise ValueError(
                f"positions: must give one [x, z] per camera (cameras.count = {self.count}), got {len(self.positions)}"
            )
        return self


class ObjectSettings(Options):
    """``[objects]``: how objects are thrown up from the ground and move."""

    spawn_xz_variance: Float = Field(20.0, ge=0, allow_inf_nan=False)
    """Spawn (x, z) ~ Normal(0, variance), y = 0."""
    spawn_vxz_variance: Float = Field(15.0, ge=0, allow_inf_nan=False)
    """Initial v_x, v_z ~ Normal(0, variance)."""
    spawn_vy_min: Float = Field(30.0, gt=0, allow_inf_nan=False)
    """Initial v_y ~ Uniform(min, max) ..."""
    spawn_vy_max: Float = Field(60.0, gt=0, allow_inf_nan=False)
    """... (max >= min)."""
    gravity: Float = Field(9.8, ge=0, allow_inf_nan=False)
    """Initial acceleration (0, −gravity, 0)."""
    accel_noise_var: Float = Field(0.1, gt=0, allow_inf_nan=False)
    """Variance of the random acceleration increments per step and axis, eqs. (43)-(47)."""

    @model_validator(mode="after")
    def _ordered_speeds(self) -> ObjectSettings:
        if self.spawn_vy_max < self.spawn_vy_min:
            raise ValueError(
                f"spawn_vy_max: must be >= objects.spawn_vy_min ({self.spawn_vy_min}), got {self.spawn_vy_max}"
            )
        return self


class TrackingSettings(Options):
    """``[tracking]``: the filters' measurement model and start."""

    meas_var: Float = Field(1e-3, gt=0, allow_inf_nan=False)
    """Position measurement noise variance per axis."""
    initial_var: Float = Field(1.0, gt=0, allow_inf_nan=False)
    """A new object's filter starts at its true state with P0 = initial_var · I9."""


class PlannerSettings(Options):
    """``[planner]``: which policy plans, and on what budget."""

    mode: Literal[MODES] = "paper"  # type: ignore[valid-type]
    """"paper": the paper's formulation with weights (41); "improved": ``[improved]``."""
    realtime: StrictBool = False
    """Each cycle's wall budget is e·Δt seconds (0.3 s in the paper mode, 0.1 s in the improved
    one), and every solve is warm-started from the previous plan."""
    clairvoyant: StrictBool = False
    """Diagnostic: plan on the true future positions, not the filters' means (what better
    estimates alone could give on this rig)."""


class Scenario(Options):
    """One experiment (the paper's by default). Lengths in world units, angles in rad, time in
    the paper's units; "variance" fields are variances. Each table of a scenario file is one
    attribute: ``scenario.run.steps``, ``scenario.improved.late_weight``, ``scenario.solver``
    (a :class:`~camcoord_rs.options.SolverOptions`)."""

    run: RunSettings = RunSettings()
    cameras: CameraSettings = CameraSettings()
    objects: ObjectSettings = ObjectSettings()
    tracking: TrackingSettings = TrackingSettings()
    planner: PlannerSettings = PlannerSettings()
    improved: ImprovedPolicy = ImprovedPolicy()
    solver: SolverOptions = SolverOptions()

    _error_type: ClassVar[type[ValueError]] = ScenarioError

    @model_validator(mode="after")
    def _improved_execute_in_horizon(self) -> Scenario:
        if (
            self.planner.mode == "improved" and self.improved.execute >= self.run.horizon
        ):  # the paper mode never uses it
            raise ValueError(
                f"improved.execute: must be < run.horizon ({self.run.horizon}), got {self.improved.execute}"
            )
        return self

    @property
    def cycle_execute(self) -> int:
        """Steps executed per planning cycle in this scenario's mode: ``run.execute`` in the paper
        mode, ``improved.execute`` in the improved one (whose real-time budget is that many Δt)."""
        return executed_steps(self.planner.mode, self.improved, self.run.execute)

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """The scenario as nested TOML tables (every key, resolved)."""
        return json.loads(self.model_dump_json())

    def to_toml(self) -> str:
        import tomli_w

        return tomli_w.dumps(self.to_dict())

    def with_changes(self, changes: dict[str, dict[str, Any]]) -> Scenario:
        """A copy with the keys of ``changes`` (nested tables, as in a file) replaced, validated
        again; :class:`ScenarioError` names a bad key."""
        return from_dict(changes, base=self)


def _merge(base: dict, changes: dict) -> dict:
    out = dict(base)
    for key, value in changes.items():
        out[key] = _merge(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
    return out


def from_dict(data: dict[str, Any], base: Scenario | None = None) -> Scenario:
    """Scenario from nested tables; keys not given keep ``base``'s (default: the paper's) values."""
    for section, table in data.items():
        if section in Scenario.model_fields and not isinstance(table, dict):
            raise ScenarioError(f"{section}: expected a table [{section}], got {type(table).__name__}")
    merged = _merge((base or Scenario()).to_dict(), data)
    try:
        return Scenario.model_validate(merged)
    except ValidationError as exc:
        raise ScenarioError(describe(exc, Scenario)) from None


def load_scenario(path) -> Scenario:
    """Read and validate a scenario file."""
    from .files import read_toml

    return from_dict(read_toml(path, "scenario", ScenarioError))


def split_override(text: str, form: str = "section.key=value") -> tuple[str, str]:
    """The key and the unparsed value of ``--set`` ``text`` (of the ``form`` the error names)."""
    if "=" not in text:
        raise ScenarioError(f"--set {text!r}: expected {form}")
    key, raw = (s.strip() for s in text.split("=", 1))
    if "." not in key:
        raise ScenarioError(f"--set {text!r}: the key must be section.key, e.g. solver.time_limit")
    return key, raw


def parse_override(text: str) -> tuple[str, Any]:
    """``"section.key=value"`` with a TOML value (``solver.time_limit=2``, ``run.objects=[5, 10]``)."""
    key, raw = split_override(text)
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw  # a bare word is a string: solver.name=glpk
    return key, value


def overrides_to_tables(overrides: list[str]) -> dict[str, dict[str, Any]]:
    """``["section.key=value", ...]`` as nested tables (``solver.highs.presolve=off`` too)."""
    tables: dict[str, Any] = {}
    for text in overrides:
        key, value = parse_override(text)
        *path, leaf = key.split(".")
        table = tables
        for part in path:
            table = table.setdefault(part, {})
            if not isinstance(table, dict):
                raise ScenarioError(f"--set {text!r}: {part} is a value, not a table")
        table[leaf] = value
    return tables


def apply_overrides(scenario: Scenario, overrides: list[str]) -> Scenario:
    """``scenario`` with ``--set section.key=value`` overrides applied."""
    return from_dict(overrides_to_tables(overrides), base=scenario)


def paper_scenario_path() -> Path:
    """Path of the shipped ``scenarios/paper.toml``."""
    return Path(str(resources.files("camcoord_rs") / "scenarios" / "paper.toml"))


def scenario_schema() -> dict:
    """The JSON Schema of scenario files (every table and key, its type, range and meaning)."""
    schema = Scenario.model_json_schema()
    schema["title"] = "camcoord_rs scenario"
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    return schema
