"""Session 33: a ``paired.py`` patch that runs the real-time look search as one search instead of
one per core (docs/tracking-history.md, "Plan stability, three ways (session 33)"): on two cores the two
searches' cycles were late more often than one search's on one core, and a late search thread
holds the cycle up.

    LOOK_THREADS=1 python paired.py run rt1t 20 0-15 --set solver.work_limit=0 --patch one_search.py

Work-bounded cycles (``solver.work_limit`` > 0) keep their two searches (``WORK_SEARCHES``).
Since the option ``solver.look_searches`` exists (this session) and real-time cycles run one search
by default, ``LOOK_THREADS=2`` with this patch gives the two searches of before, e.g. for
``cycle_times.py``, which takes no ``--set``.
"""

import os

if __name__ == "patch":  # run by paired.py --patch
    from camcoord_rs import solve

    _threads = int(os.environ.get("LOOK_THREADS", "1"))
    _reach_accels = solve.reach_accels

    def _reach_accels_with_threads(*args, **kwargs):
        if kwargs.get("max_seconds", 0.1) < float("inf"):  # a real-time call, not a work-bounded one
            kwargs["threads"] = _threads
        return _reach_accels(*args, **kwargs)

    solve.reach_accels = _reach_accels_with_threads
