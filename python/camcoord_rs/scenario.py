"""Scenario files: everything one experiment needs, as TOML, validated on load.

A scenario names the cameras and their limits, the object spawn model, Δt, the horizon p,
the executed steps e, how many steps to simulate, the solver and its time limit, and the
seed. ``scenarios/paper.toml`` (shipped inside the package, :func:`paper_scenario_path`) is
SPEC §8. Unknown keys and out-of-range values are errors that name the key
(``ScenarioError``, a ``ValueError``).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, fields, replace
from importlib import resources
from pathlib import Path
from typing import Any

from .policy import MODES, PAPER_EXECUTE, ImprovedPolicy, executed_steps

SOLVERS = ("highs", "glpk")


class ScenarioError(ValueError):
    """A scenario file or override is malformed; the message names the key."""


def _positive(v):
    return v > 0


def _non_negative(v):
    return v >= 0


def _is_xz(v) -> bool:
    return (isinstance(v, (list, tuple)) and len(v) == 2
            and all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in v))


# key in the file -> (field, type, check, what the check means)
_SCHEMA: dict[str, tuple[str, type, Any, str]] = {
    "run.objects": ("objects", list, lambda v: len(v) > 0 and all(isinstance(x, int) and x > 0 for x in v),
                    "a non-empty list of positive integers"),
    "run.steps": ("steps", int, _positive, "> 0"),
    "run.seeds": ("seeds", list, lambda v: len(v) > 0 and all(isinstance(x, int) and x >= 0 for x in v),
                  "a non-empty list of integers >= 0"),
    "run.dt": ("dt", float, _positive, "> 0"),
    "run.horizon": ("horizon", int, lambda v: v >= 2, ">= 2"),
    "run.execute": ("execute", int, _positive, "> 0 (and < run.horizon)"),
    "cameras.count": ("cameras", int, _positive, "> 0"),
    "cameras.height": ("camera_height", float, lambda v: math.isfinite(v), "finite"),
    "cameras.xz_variance": ("camera_xz_variance", float, _non_negative, ">= 0"),
    "cameras.positions": ("camera_positions", list, lambda v: all(_is_xz(x) for x in v),
                          "[] (drawn from cameras.xz_variance) or one [x, z] of finite numbers per camera"),
    "cameras.mount": ("mount", list, lambda v: len(v) == 2 and all(math.isfinite(x) for x in v),
                      "[c_phi, c_theta] in rad"),
    "cameras.fov": ("fov", list, lambda v: len(v) == 2 and all(0 < x <= 2 * math.pi for x in v),
                    "[nu_phi, nu_theta], full angles in (0, 2π] rad"),
    "cameras.angle_limit": ("angle_limit", float, _positive, "> 0 (rad; bounds are [-s, s])"),
    "cameras.rate_limit": ("rate_limit", float, _positive, "> 0 (rad per time unit)"),
    "cameras.accel_limit": ("accel_limit", float, _positive, "> 0 (rad per time unit²)"),
    "objects.spawn_xz_variance": ("spawn_xz_variance", float, _non_negative, ">= 0"),
    "objects.spawn_vxz_variance": ("spawn_vxz_variance", float, _non_negative, ">= 0"),
    "objects.spawn_vy_min": ("spawn_vy_min", float, _positive, "> 0"),
    "objects.spawn_vy_max": ("spawn_vy_max", float, _positive, "> 0 (and >= objects.spawn_vy_min)"),
    "objects.gravity": ("gravity", float, _non_negative, ">= 0"),
    "objects.accel_noise_var": ("accel_noise_var", float, _positive, "> 0"),
    "tracking.meas_var": ("meas_var", float, _positive, "> 0"),
    "tracking.initial_var": ("initial_var", float, _positive, "> 0 (P0 = initial_var · I9)"),
    "planner.mode": ("mode", str, lambda v: v in MODES, f"one of {MODES}"),
    "planner.realtime": ("realtime", bool, lambda v: isinstance(v, bool), "true or false"),
    "planner.tighten": ("tighten", bool, lambda v: isinstance(v, bool), "true or false"),
    "planner.greedy": ("greedy", bool, lambda v: isinstance(v, bool), "true or false"),
    "planner.neighbourhood": ("neighbourhood", str, lambda v: v in ("auto", "on", "off"), '"auto", "on" or "off"'),
    "planner.reach": ("reach", bool, lambda v: isinstance(v, bool), "true or false"),
    "planner.look_start": ("look_start", bool, lambda v: isinstance(v, bool), "true or false"),
    "planner.clairvoyant": ("clairvoyant", bool, lambda v: isinstance(v, bool), "true or false"),
    "planner.pair_gap": ("pair_gap", int, lambda v: v >= -1, ">= -1 (-1 = no pair rows; d: pairs of looks up to d steps apart)"),
    "solver.name": ("solver", str, lambda v: v in SOLVERS, f"one of {SOLVERS}"),
    "solver.time_limit": ("time_limit", float, _positive, "> 0 (seconds per planning cycle)"),
    "solver.mip_rel_gap": ("mip_rel_gap", float, lambda v: 0 <= v < 1, "in [0, 1)"),
    "solver.threads": ("threads", int, _non_negative, ">= 0 (0 = the solver's choice)"),
    "solver.work_limit": ("work_limit", int, _non_negative, ">= 0 (0 = bound cycles by wall time)"),
    "solver.look_searches": ("look_searches", int, _non_negative,
                             ">= 0 (0 = one in real time, else one per core; two with solver.work_limit)"),
}
# The improved mode's keys are ImprovedPolicy's fields, under [planner]: it declares them, holds
# their defaults and checks their values (its errors are re-keyed to planner.KEY).
_SCHEMA.update({f"planner.{f.name}": (f"policy.{f.name}", type(f.default), None, "") for f in fields(ImprovedPolicy)})


@dataclass(frozen=True)
class Scenario:
    """One experiment (SPEC §8 by default). Lengths in world units, angles in rad, time in the
    paper's units; "variance" fields are variances (std = sqrt), SPEC §8 **decision**.
    ``policy`` holds the improved mode's ``[planner]`` keys: they are the fields of
    :class:`~camcoord_rs.policy.ImprovedPolicy`, which checks them."""

    objects: tuple[int, ...] = (5, 10, 15, 20)
    steps: int = 500
    seeds: tuple[int, ...] = (0,)
    dt: float = 0.02
    horizon: int = 30
    execute: int = PAPER_EXECUTE
    cameras: int = 2
    camera_height: float = 100.0
    camera_xz_variance: float = 30.0
    camera_positions: tuple[tuple[float, float], ...] = ()  # (m, 2) fixed (x, z); () = drawn
    mount: tuple[float, float] = (-math.pi / 2, 0.0)
    fov: tuple[float, float] = (math.pi / 12, math.pi / 12)
    angle_limit: float = 5 * math.pi
    rate_limit: float = 10.0
    accel_limit: float = 100.0
    spawn_xz_variance: float = 20.0
    spawn_vxz_variance: float = 15.0
    spawn_vy_min: float = 30.0
    spawn_vy_max: float = 60.0
    gravity: float = 9.8
    accel_noise_var: float = 0.1
    meas_var: float = 1e-3
    initial_var: float = 1.0
    mode: str = "paper"
    realtime: bool = False
    tighten: bool = True
    greedy: bool = True
    neighbourhood: str = "off"
    reach: bool = True
    look_start: bool = True
    pair_gap: int = -1
    clairvoyant: bool = False
    policy: ImprovedPolicy = ImprovedPolicy()  # the improved mode's [planner] keys
    solver: str = "highs"
    time_limit: float = 10.0
    mip_rel_gap: float = 1e-4
    threads: int = 0
    work_limit: int = 0
    look_searches: int = 0

    def __post_init__(self):
        if not isinstance(self.policy, ImprovedPolicy):
            raise ScenarioError(f"policy: expected an ImprovedPolicy, got {type(self.policy).__name__}")
        for key, (name, _, check, meaning) in _SCHEMA.items():
            if check is None:  # ImprovedPolicy checked it when it was built
                continue
            value = getattr(self, name)
            if isinstance(value, tuple):
                value = list(value)
            if not check(value):
                raise ScenarioError(f"{key}: must be {meaning}, got {value!r}")
        if self.camera_positions and len(self.camera_positions) != self.cameras:
            raise ScenarioError(f"cameras.positions: must give one [x, z] per camera (cameras.count = {self.cameras}), "
                                f"got {len(self.camera_positions)}")
        if self.execute >= self.horizon:
            raise ScenarioError(f"run.execute: must be < run.horizon ({self.horizon}), got {self.execute}")
        if self.mode == "improved" and self.policy.execute >= self.horizon:  # the paper mode never uses it
            raise ScenarioError(f"planner.execute: must be < run.horizon ({self.horizon}), got {self.policy.execute}")
        if self.neighbourhood == "on" and self.solver != "highs":
            raise ScenarioError(f'planner.neighbourhood: "on" needs solver.name = "highs", got {self.solver!r}')
        if self.spawn_vy_max < self.spawn_vy_min:
            raise ScenarioError(f"objects.spawn_vy_max: must be >= objects.spawn_vy_min ({self.spawn_vy_min}), "
                                f"got {self.spawn_vy_max}")

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """The scenario as nested TOML tables (every key, resolved)."""
        out: dict[str, dict[str, Any]] = {}
        for key, (name, _, _, _) in _SCHEMA.items():
            section, leaf = key.split(".")
            value = _field_value(self, name)
            out.setdefault(section, {})[leaf] = _plain(value)
        return out

    def to_toml(self) -> str:
        import tomli_w

        return tomli_w.dumps(self.to_dict())

    @property
    def cycle_execute(self) -> int:
        """Steps executed per planning cycle in this scenario's mode: ``run.execute`` in the paper
        mode, ``planner.execute`` in the improved one (whose real-time budget is that many Δt)."""
        return executed_steps(self.mode, self.policy, self.execute)

    @property
    def neighbourhood_search(self) -> bool | None:
        """``planner.neighbourhood`` as :func:`~camcoord_rs.plan` takes it (None = auto)."""
        return {"auto": None, "on": True, "off": False}[self.neighbourhood]

    def override(self, **changes) -> "Scenario":
        """A copy with fields replaced (validated again)."""
        return replace(self, **changes)


def _field_value(scenario: Scenario, name: str):
    """The value behind a schema field name ("policy.x" is the policy's field x)."""
    owner, _, leaf = name.rpartition(".")
    return getattr(scenario.policy if owner == "policy" else scenario, leaf)


def _plain(value):
    """Tuples (nested too) as lists, as TOML writes them."""
    return [_plain(x) for x in value] if isinstance(value, (tuple, list)) else value


def _coerce(key: str, kind: type, value):
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if key == "cameras.positions" and isinstance(value, list):
        # checked here, not only in Scenario: tuple() of a malformed row must not hide what was wrong
        for row in value:
            if not _is_xz(row):
                raise ScenarioError(f"cameras.positions: every entry must be [x, z] of finite numbers, got {row!r}")
        return tuple((float(x), float(z)) for x, z in value)
    if kind is list and isinstance(value, list):
        return tuple(float(x) if isinstance(x, int) and key in ("cameras.mount", "cameras.fov") else x for x in value)
    if not isinstance(value, kind) or (isinstance(value, bool) and kind is not bool):
        raise ScenarioError(f"{key}: expected {kind.__name__}, got {type(value).__name__} {value!r}")
    return value


def from_dict(data: dict[str, Any], base: Scenario | None = None) -> Scenario:
    """Scenario from nested tables; keys not given keep ``base``'s (default: SPEC §8) values."""
    changes, policy_changes = {}, {}
    for section, table in data.items():
        if not isinstance(table, dict):
            raise ScenarioError(f"{section}: expected a table [{section}], got {type(table).__name__}")
        for leaf, value in table.items():
            key = f"{section}.{leaf}"
            if key not in _SCHEMA:
                known = sorted(k for k in _SCHEMA if k.startswith(section + ".")) or sorted(_SCHEMA)
                raise ScenarioError(f"{key}: unknown key (known: {', '.join(known)})")
            name, kind, _, _ = _SCHEMA[key]
            if name.startswith("policy."):
                policy_changes[name.removeprefix("policy.")] = _coerce(key, kind, value)
            else:
                changes[name] = _coerce(key, kind, value)
    base = base or Scenario()
    if policy_changes:
        try:
            changes["policy"] = replace(base.policy, **policy_changes)
        except ValueError as exc:  # ImprovedPolicy names the field: make it the key
            raise ScenarioError(f"planner.{exc}") from None
    return replace(base, **changes)


def load_scenario(path) -> Scenario:
    """Read and validate a scenario file."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ScenarioError(f"scenario: no such file {str(path)!r}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"scenario: {path} is not valid TOML: {exc}") from None
    return from_dict(data)


def parse_override(text: str) -> tuple[str, Any]:
    """``"section.key=value"`` with a TOML value (``solver.time_limit=2``, ``run.objects=[5, 10]``)."""
    if "=" not in text:
        raise ScenarioError(f"--set {text!r}: expected section.key=value")
    key, raw = (s.strip() for s in text.split("=", 1))
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw  # a bare word is a string: solver.name=glpk
    if "." not in key:
        raise ScenarioError(f"--set {text!r}: the key must be section.key, e.g. solver.time_limit")
    return key, value


def apply_overrides(scenario: Scenario, overrides: list[str]) -> Scenario:
    tables: dict[str, dict[str, Any]] = {}
    for text in overrides:
        key, value = parse_override(text)
        section, leaf = key.split(".", 1)
        tables.setdefault(section, {})[leaf] = value
    return from_dict(tables, base=scenario)


def paper_scenario_path() -> Path:
    """Path of the shipped ``scenarios/paper.toml``."""
    return Path(str(resources.files("camcoord_rs") / "scenarios" / "paper.toml"))
