"""Session 32: what starting the look search from the previous plan's looks changes in single
cycles (docs/tracking-history.md, "The look search started from the last plan").

    python look_start.py value N SEED [STEPS]
    python look_start.py kept N SEED [STEPS]
    python look_start.py cycles N SEED [STEPS]
    python look_start.py deadline N SEED [STEPS]

``value``, e.g. ``python look_start.py value 20 0 400``: one work-bounded run of the improved mode
with the defaults (80 rounds a search, the look search started from the last plan). At every
cycle that has a start, the same search inputs are searched again without it, with 80, 160 and
320 rounds a search, and the value of each look set is recorded (the run goes on with the
default's plan, so it is the defaults' run). Prints the median ratio of each to the value found
from the start, and how often each reaches it.

``kept``: two work-bounded runs, the look search started from the last plan and afresh
(``planner.look_start = false``). Per cycle, the looks at objects the previous plan had planned in
the steps the new plan covers, and the share of them the new plan makes too (the same camera,
object and step), of those within its executed steps, and of the (camera, object) pairs at any
step. (A plan's ``looks`` are one step per object of the steps its trajectory holds the object in
view, so the same-step share undercounts looks made a step or two apart.)

``cycles`` (real time, alone on the machine): four runs, the two starts alternating; per run the
median, 99th percentile and worst cycle wall time and the cycles over 0.105 s (budget 0.1 s).

``deadline`` (alone): the look-search inputs of 40 cycles of a work-bounded run, replayed with a
0.075 s limit (about what a real-time cycle leaves the search), from the start and afresh, one
after the other: how far before (negative) or after its limit each call returned.
"""

import sys
from dataclasses import replace

import numpy as np

import paired  # noqa: F401  (the Haswell OpenBLAS kernels, as the stored runs)
from camcoord_rs import horizon, solve
from camcoord_rs.experiment import simulate
from camcoord_rs.horizon import shifted_looks
from camcoord_rs.scenario import load_scenario, paper_scenario_path

what, n, seed = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
steps = int(sys.argv[4]) if len(sys.argv) > 4 else 400
scenario = replace(load_scenario(paper_scenario_path()), realtime=True, mode="improved", steps=steps, work_limit=80)
ROUNDS = (80, 160, 320)
ROUNDS_AT, START_AT = 11, 15  # reach_plan's max_rounds and start arguments
_plain_core = solve._core


def values():
    rows = []  # per cycle: value from the start, then afresh at each of ROUNDS

    class ComparingCore:
        """``_core`` whose ``reach_plan``, given a start, also searches without it."""

        def __getattr__(self, name):
            return getattr(_plain_core, name)

        def reach_plan(self, *args):
            out = _plain_core.reach_plan(*args)
            if out is not None and len(args) > START_AT and args[START_AT] is not None:
                fresh = []
                for rounds in ROUNDS:
                    again = list(args[:START_AT])
                    again[ROUNDS_AT] = rounds
                    other = _plain_core.reach_plan(*again)
                    fresh.append(np.nan if other is None else other[1])
                rows.append([out[1], *fresh])
            return out

    solve._core = ComparingCore()
    simulate(scenario, n, seed)
    solve._core = _plain_core
    v = np.array(rows)
    print(f"{n} objects, seed {seed}, {steps} steps: {len(v)} cycles with a start")
    for c, rounds in enumerate(ROUNDS):
        ratio = v[:, 1 + c] / v[:, 0]
        print(f"  afresh, {rounds} rounds a search: median {np.median(ratio):.4f} of the value from the start "
              f"(10th-90th percentile {np.percentile(ratio, 10):.4f}-{np.percentile(ratio, 90):.4f}), "
              f"at least as much in {np.mean(ratio >= 1 - 1e-9):.0%} of the cycles")


def kept():
    plain_plan = horizon.plan
    for look_start in (True, False):
        plans = []

        def recording_plan(*args, **kwargs):
            plans.append(plain_plan(*args, **kwargs))
            return plans[-1]

        horizon.plan = recording_plan
        simulate(replace(scenario, look_start=look_start), n, seed)
        horizon.plan = plain_plan
        e = scenario.policy.execute
        planned = made = early = pairs = pairs_kept = 0
        for before, after in zip(plans, plans[1:]):
            old = shifted_looks(before, e, n, after.looks.shape)[:, :n]
            new = after.looks[:, :n]
            planned += old.sum()
            made += (old & new).sum()
            early += (old & new)[:, :, :e].sum()
            # by camera and object, whatever the step
            pairs += old.any(axis=2).sum()
            pairs_kept += (old.any(axis=2) & new.any(axis=2)).sum()
        print(f"look_start {look_start}: {len(plans) - 1} cycles, {planned / (len(plans) - 1):.2f} looks at objects "
              f"planned ahead a cycle, {made / planned:.1%} of them made by the next plan at the same step, "
              f"{early / planned:.1%} within its executed steps; {pairs_kept / pairs:.1%} of the (camera, object) "
              f"pairs planned ahead looked at by the next plan at some step")


def cycles():
    for look_start in (True, False, True, False):
        run = simulate(replace(scenario, work_limit=0, look_start=look_start), n, seed)
        w = np.array([c.wall_time for c in run.cycles])
        print(f"look_start {look_start}: median {np.median(w):.4f} s, 99th percentile {np.percentile(w, 99):.4f} s, "
              f"worst {w.max():.4f} s, {(w > 0.105).sum()} of {w.size} cycles over 0.105 s", flush=True)


def deadline():
    import time

    limit, saved = 0.075, []

    class RecordingCore:
        def __getattr__(self, name):
            return getattr(_plain_core, name)

        def reach_plan(self, *args):
            if len(args) > START_AT and args[START_AT] is not None and len(saved) < 40:
                saved.append(args)
            return _plain_core.reach_plan(*args)

    solve._core = RecordingCore()
    simulate(scenario, n, seed)
    solve._core = _plain_core
    late = {True: [], False: []}
    for args in saved:
        args = list(args)
        args[9], args[11] = limit, 2**64 - 1  # max_seconds; no round limit
        for with_start in (True, False):
            t0 = time.perf_counter()
            _plain_core.reach_plan(*(args if with_start else args[:START_AT]))
            late[with_start].append(time.perf_counter() - t0 - limit)
    for with_start, v in late.items():
        print(f"{'from the start' if with_start else 'afresh'}: {len(v)} searches, returned a median "
              f"{1e3 * np.median(v):+.1f} ms after the {limit} s limit, worst {1e3 * max(v):+.1f} ms")


{"value": values, "kept": kept, "cycles": cycles, "deadline": deadline}[what]()
