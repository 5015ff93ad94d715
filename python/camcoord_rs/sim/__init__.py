"""The paper's simulated world (docs/method.md §8): object spawning and motion, visibility, metrics."""

from .metrics import METRIC_NAMES, step_metrics
from .world import PaperWorld

__all__ = ["METRIC_NAMES", "PaperWorld", "step_metrics"]
