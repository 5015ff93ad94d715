import os
import sys

from hypothesis import settings

sys.path.insert(0, os.path.dirname(__file__))

from scenarios import FUZZ_SCALE  # noqa: E402

# The suite's property tests draw the same examples on every run, so a red `.ci/run` is always
# the change under test and reruns the same; the long runs (CAMCOORD_FUZZ_SCALE > 1,
# docs/robustness.md) draw new ones each time, to find what the fixed examples do not.
settings.register_profile("suite", derandomize=True, database=None)
settings.register_profile("explore")
settings.load_profile("suite" if FUZZ_SCALE == 1 else "explore")
