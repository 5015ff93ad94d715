"""camcoord_rs: coordinate pan/tilt cameras so that, together, they keep many moving objects observed.

One planning cycle (docs/method.md): :class:`KalmanBank` forecasts the objects,
:func:`paper_weights` (or the improved mode's policy) turns their uncertainty into weights,
:func:`plan` builds the MILP (:func:`build_milp`, Rust-assembled), starts it from the best valid
trajectory known and solves it with HiGHS, and :class:`RecedingHorizon` executes the first steps
and repeats. :class:`SolverOptions` and :class:`ImprovedPolicy` hold the settings.
"""

from . import _core  # noqa: F401 - the compiled extension is required: a missing build is an ImportError here
from .batch import Problem, plan_batch
from .belief import LostBeliefs
from .candidates import plan_value
from .geometry import in_view, local_angles, unwrap_azimuth
from .horizon import RecedingHorizon
from .kinematics import braking_plan_accels, integrate, kinematic_violation
from .layout import MilpLayout
from .milp import MilpModel, build_milp, reachable_angles
from .options import ImprovedPolicy, OptionsError, SolverOptions
from .planner import Plan, plan
from .rig import CameraRig, CameraState
from .scenario import Scenario, ScenarioError, load_scenario
from .solvers import solve_model
from .tracking import KalmanBank, lambda_max, paper_weights, revisit_period

__version__ = "0.1.0"

__all__ = [
    "CameraRig",
    "CameraState",
    "ImprovedPolicy",
    "KalmanBank",
    "LostBeliefs",
    "MilpLayout",
    "MilpModel",
    "OptionsError",
    "Plan",
    "Problem",
    "RecedingHorizon",
    "Scenario",
    "ScenarioError",
    "SolverOptions",
    "braking_plan_accels",
    "build_milp",
    "in_view",
    "integrate",
    "kinematic_violation",
    "lambda_max",
    "load_scenario",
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
