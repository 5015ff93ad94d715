"""Session 27: a ``paired.py`` patch that plans with another build's extension module, to compare
two builds of the look search side by side in real time (docs/tracking-history.md, "A faster look
search").

    OLD_CORE=/path/to/_core.cpython-311-x86_64-linux-gnu.so python paired.py run TAG N SEEDS \
        --set solver.work_limit=0 --patch old_core.py

``OLD_CORE`` is the ``camcoord_rs/_core*.so`` of the other build (e.g. unpacked from
``maturin build --release`` of commit 1b6dfb1, the search before session 27). Only the planner's
calls (``solve._core``: the greedy, the look search) go to it; both builds' other kernels are the
same code.
"""

import importlib.util
import os


def load_core(path):
    """The extension module at ``path`` (another build's ``camcoord_rs/_core*.so``)."""
    spec = importlib.util.spec_from_file_location("camcoord_rs._core", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


if __name__ == "patch":  # run by paired.py --patch; reach_speed.py imports load_core only
    from camcoord_rs import solve

    _path = os.environ.get("OLD_CORE", "")
    if not _path:
        raise SystemExit("old_core.py: set OLD_CORE to the path of the other build's _core extension module")
    solve._core = load_core(_path)
