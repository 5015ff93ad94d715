"""Typed settings shared by :func:`~camcoord_rs.plan`, :class:`~camcoord_rs.RecedingHorizon` and
scenario files: one place for every default and every check.

:class:`SolverOptions` says how one planning cycle is solved (the ``[solver]`` table of a
scenario file), :class:`ImprovedPolicy` what the improved mode asks the planner for (the
``[improved]`` table). Both are frozen pydantic models: build them with keywords, change them
with :meth:`Options.replace`; a bad value is an :class:`OptionsError` (a ``ValueError``) whose
message starts with the key. The method behind each setting is in docs/method.md.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated, Any, ClassVar, Literal, cast

import numpy as np
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, StrictBool, ValidationError, model_validator

from .solvers import MAX_HIGHS_THREADS, highs_thread_count


class OptionsError(ValueError):
    """A setting is malformed; the message names the key and what was wrong."""


def _integer(value):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ValueError("expected an integer")
    return int(value)


def _number(value):
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError("expected a number")
    return float(value)


#: An integer (not a bool, not a float with a zero fraction: a scenario file says what it means).
Int = Annotated[int, BeforeValidator(_integer)]
#: A real number (ints are taken as floats; bools and strings are not numbers).
Float = Annotated[float, BeforeValidator(_number)]

_BOUND_WORDS = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<", "less_than_equal": "<="}


def _known_keys(model: type[BaseModel] | None, loc: tuple) -> list[str]:
    """The keys of the table at ``loc[:-1]`` in ``model`` (for "unknown key" messages)."""
    for part in loc[:-1]:
        field = model.model_fields.get(str(part)) if model is not None else None
        annotation = getattr(field, "annotation", None)
        model = annotation if isinstance(annotation, type) and issubclass(annotation, BaseModel) else None
    return sorted(model.model_fields) if model is not None else []


def describe(exc: ValidationError, model: type[BaseModel] | None = None, prefix: str = "") -> str:
    """One line per error of ``exc``: ``key: what was wrong, got value``; ``model`` lists the
    known keys of a table that has an unknown one; ``prefix`` goes before every key."""
    lines = []
    for err in exc.errors(include_url=False):
        loc = tuple(err["loc"])
        key = prefix + ".".join(str(p) for p in loc)
        kind, ctx = err["type"], err.get("ctx") or {}
        if kind == "extra_forbidden":
            known = _known_keys(model, loc)
            lines.append(f"{key}: unknown key" + (f" (known: {', '.join(known)})" if known else ""))
            continue
        if kind in _BOUND_WORDS:
            text = f"must be {_BOUND_WORDS[kind]} {next(iter(ctx.values()))}"
        elif kind == "finite_number":
            text = "must be finite"
        elif kind == "literal_error":
            text = f"must be one of {ctx.get('expected', '')}"
        elif kind in ("bool_type", "bool_parsing"):
            text = "expected true or false"
        elif kind in ("model_type", "model_attributes_type", "dict_type"):
            text = "expected a table"
        elif kind in ("tuple_type", "list_type"):
            text = "expected a list"
        else:
            text = err["msg"].removeprefix("Value error, ")
        if kind == "value_error" and ": " in text and text.split(": ", 1)[0].isidentifier():
            # a check across fields names its own key, relative to the table at ``loc``
            lines.append(f"{key}.{text}" if key else text)
            continue
        got = err.get("input")
        lines.append(f"{key}: {text}" if kind == "missing" else f"{key}: {text}, got {got!r}")
    return "; ".join(lines)


if TYPE_CHECKING:
    from pydantic._internal._model_construction import ModelMetaclass
else:
    ModelMetaclass = type(BaseModel)


class _OptionsMeta(ModelMetaclass):
    """Building a settings object by hand turns pydantic's ValidationError into the class's own
    error type with one ``key: what was wrong`` line per error. (Not an ``__init__`` override:
    pydantic would then call it for nested tables too, and the keys would be lost.)"""

    def __call__(cls, *args: Any, **kwargs: Any):
        try:
            return super().__call__(*args, **kwargs)
        except ValidationError as exc:
            model = cast("type[Options]", cls)
            raise model._error_type(describe(exc, model)) from None


class Options(BaseModel, metaclass=_OptionsMeta):
    """Base of the settings objects: frozen, unknown keys refused, errors that name the key."""

    model_config = ConfigDict(frozen=True, extra="forbid", use_attribute_docstrings=True)
    _error_type: ClassVar[type[ValueError]] = OptionsError

    def replace(self, **changes: Any):
        """A copy with ``changes`` applied, validated again."""
        return type(self)(**{**dict(self), **changes})


class SolverOptions(Options):
    """How each planning cycle is solved: its budget, the solver, and the starting plans it gets.

    The ``[solver]`` table of a scenario file; :func:`~camcoord_rs.plan` and
    :class:`~camcoord_rs.RecedingHorizon` take one as ``options`` (or its fields as keywords).
    """

    name: Literal["highs", "glpk"] = "highs"
    """MILP solver: HiGHS, or GLPK, the paper's (``pip install "camcoord_rs[glpk]"``)."""
    time_limit: Float = Field(10.0, gt=0, allow_inf_nan=False)
    """Wall-time budget of one cycle in seconds, preprocessing included (the paper's 10 s)."""
    mip_rel_gap: Float = Field(1e-4, ge=0, lt=1)
    """Relative optimality gap at which the solver stops."""
    threads: Int = Field(0, ge=0, le=MAX_HIGHS_THREADS)
    """HiGHS threads; 0 = HiGHS's choice (at most 256: HiGHS aborts the process when the system
    refuses it a thread)."""
    work_limit: Int = Field(0, ge=0)
    """> 0: bound each cycle by work instead of wall time: the look search runs this many rounds
    in each of its searches and no solver runs, so a run is the same on any machine under any
    load. 0: bounded by ``time_limit`` (or, in real time, by the executed steps' duration)."""
    look_searches: Int = Field(0, ge=0, le=256)
    """Independent searches of each cycle's look search, one thread each; 0 = one in a real-time
    cycle, two with a work limit, else one per core."""
    tighten: StrictBool = True
    """Solve the stronger model: reachable-angle bounds, big-M from them, and the last step kept in
    the braking set (the paper's optimum among the plans that leave the next cycle a valid one);
    false: the paper's model exactly as written."""
    greedy: StrictBool = True
    """Start every solve from the fast greedy plan (changes no optimum)."""
    reach: StrictBool = True
    """Start every solve from the look search on exact reachable sets (changes no optimum)."""
    neighbourhood: Literal["auto", "on", "off"] = "auto"
    """Search neighbourhoods of the best start instead of the whole model: "auto" does so for a
    single plan with a HiGHS budget up to 1 s, and never in the receding horizon, whose
    centred looks track better."""
    highs: dict[str, str | int | float | bool] = Field(default_factory=dict)
    """Further HiGHS options by name (``[solver.highs]`` in a scenario file)."""

    @model_validator(mode="after")
    def _consistent(self) -> SolverOptions:
        if self.neighbourhood == "on" and self.name != "highs":
            raise ValueError(f'neighbourhood: "on" needs name = "highs", got name = {self.name!r}')
        if self.neighbourhood == "on" and self.work_limit:
            raise ValueError(
                "neighbourhood: a work limit runs no solver, so no neighbourhood search either; "
                'set neighbourhood = "auto" or "off", or work_limit = 0'
            )
        if self.highs and self.name != "highs":
            raise ValueError(f'highs: HiGHS options need name = "highs", got name = {self.name!r}')
        highs_thread_count(self.threads, self.highs)
        return self


class ImprovedPolicy(Options):
    """What the improved mode asks the planner for (``mode="improved"``; docs/method.md §9).
    The ``[improved]`` table of a scenario file."""

    execute: Int = Field(5, ge=1)
    """Steps executed per plan (the paper mode executes ``run.execute``, 15); in real time each
    cycle's budget is execute · Δt."""
    late_weight: Float = Field(0.6, gt=0, le=1)
    """Weight of looks after the executed steps, relative to the executed ones."""
    weight_scale: Float = Field(0.1, gt=0, allow_inf_nan=False)
    """A look weighs log(1 + λ_max / weight_scale) (length²)."""
    weight_decay: Float = Field(0.9, ge=0, lt=1)
    """Step k of p also weighs 1 − weight_decay · k / (p − 1): earlier looks pay more."""
    margin_sigmas: Float = Field(2.0, ge=0, allow_inf_nan=False)
    """Planned looks keep the object this many predicted angular standard deviations inside the
    view (per axis, at most 0.6 of the half view)."""
    near_distance: Float = Field(50.0, ge=0, allow_inf_nan=False)
    """Objects horizontally nearer than this to every camera weigh as if λ_max were
    (near_distance / distance)² larger (world units; 0 = off)."""
    search_threshold: Float = Field(0.5, gt=0, allow_inf_nan=False)
    """An object is searched for when its angular standard deviation exceeds this fraction of the
    half view ..."""
    max_searched: Int = Field(2, ge=0)
    """... at most this many per cycle, the most uncertain first (0 = no search)."""
    search_boost: Float = Field(3.0, gt=0, allow_inf_nan=False)
    """A searched object's targets weigh this many times their share in cycles that search one
    object (1 = off)."""
    sweep_step: Float = Field(0.15, ge=0, allow_inf_nan=False)
    """Objects whose azimuth one look would miss get targets turned by ± multiples of this (rad)
    about the camera's vertical axis, to sweep across (0 = off)."""
    tour_boost: Float = Field(2.0, gt=0, allow_inf_nan=False)
    """Objects a tour of the cameras across cycles reaches within the horizon, shortly before
    they fall due, weigh this many times more (1 = no tour)."""
