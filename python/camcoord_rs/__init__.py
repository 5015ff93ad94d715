"""camcoord_rs: coordinate pan/tilt cameras so that, together, they keep many moving objects observed.

One planning cycle: :class:`KalmanBank` forecasts the objects, :func:`paper_weights` turns
their uncertainty into weights, :func:`plan` builds the MILP (:func:`build_milp`, Rust-assembled)
and solves it with HiGHS, and :class:`RecedingHorizon` executes the first steps and repeats.
"""

from . import _core  # the compiled extension is required: a missing build is an ImportError here
from .belief import LostBeliefs
from .geometry import in_view, local_angles, unwrap_azimuth
from .horizon import RecedingHorizon
from .layout import MilpLayout
from .milp import MilpModel, build_milp, reachable_angles
from .rig import CameraRig, CameraState
from .solve import (Plan, Problem, braking_plan_accels, integrate, kinematic_violation, plan, plan_batch, plan_value,
                    solve_model)
from .tracking import KalmanBank, lambda_max, paper_weights, revisit_period

__version__ = "0.1.0"

__all__ = [
    "CameraRig",
    "CameraState",
    "KalmanBank",
    "LostBeliefs",
    "MilpLayout",
    "MilpModel",
    "Plan",
    "Problem",
    "RecedingHorizon",
    "braking_plan_accels",
    "build_milp",
    "in_view",
    "integrate",
    "kinematic_violation",
    "lambda_max",
    "local_angles",
    "paper_weights",
    "plan",
    "plan_batch",
    "plan_value",
    "reachable_angles",
    "revisit_period",
    "solve_model",
    "unwrap_azimuth",
]
