"""Session 20: a planner variant against the defaults, paired by seed (docs/tracking-history.md, "A loop
bounded by work").

    python paired.py run TAG N SEEDS [--set section.key=value ...] [--patch FILE]
    python paired.py compare BASE[,BASE2...] VARIANT[,VARIANT2...]

``run`` simulates the improved mode (``--set planner.mode=paper`` for the paper mode; 1000 steps,
real-time settings, every cycle bounded by ``solver.work_limit`` = 80 look-search rounds unless
``--set solver.work_limit=...`` says otherwise, 0 for the wall clock) for N objects on each seed of SEEDS (``0-15`` or ``0,3,7``) and writes
``runs/TAG.json``: per seed the tracking metric (95th percentile over steps 200–1000 of max λ_max),
the share of steps with every object tracked, the share of object-steps tracked and the object-steps
seen (``visits``: every step an object is in some view), with the commit and the library versions
they were made with, after every seed: run again with the same settings, it goes on with the seeds
the file lacks. ``--patch FILE`` executes FILE first (a variant that is not an option); the
environment variables it reads are its settings and are stored with the rows (``patch_env``).
Work-bounded runs give the same rows under any load, so several can run side by side, and on any
machine with the same library versions (``versions``; ``compare`` says when its sides were made with
others).
``compare`` prints, for the seeds all the named runs share, the mean of each side (several runs
of one side, ``a,b``, are averaged per seed first; ``a+b`` pools runs made on disjoint seeds) and
the paired difference with its standard error and the seeds up, for the object-steps and the
steps all tracked, and how many seeds would resolve 3 points of the steps at two standard errors;
the median metric of each side (seeds tracked) with the mean paired log₁₀ ratio; and the sightings a run; for real-time rows (since session 33) the cycles' median wall time
and how many took longer than their budget.
"""

import json
import os
import platform
import re
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

# NumPy's OpenBLAS picks its kernels by the CPU when it loads, and the kernels round differently: on
# a CPU with AVX-512 (OpenBLAS's SkylakeX kernels) seed 0 of `d1` took another path than on the
# machines the stored rows were made on, and with the Haswell kernels (any x86-64 with AVX2) it
# reran to the digit (session 25). So every run here loads those unless OPENBLAS_CORETYPE says
# otherwise; it has to be set before NumPy is first imported, hence here, and scripts that import
# this module import it first.
if platform.machine().lower() in ("x86_64", "amd64"):
    os.environ.setdefault("OPENBLAS_CORETYPE", "Haswell")

import numpy as np  # noqa: E402

OUT = Path("runs")
RESOLVE = 3.0  # points of the steps all tracked (about what session 24's tour gains with the truth)
FIRST = 200
WORK_LIMIT = 80


def seeds_of(text):
    """``0-15`` or ``0,3,7`` → a list of ints."""
    if "-" in text:
        lo, hi = (int(x) for x in text.split("-"))
        return list(range(lo, hi + 1))
    return [int(x) for x in text.split(",")]


def code_version():
    """The checkout's commit (with "+changes" when files other than the rows in :data:`OUT` differ
    from it: a run writes those itself), None outside git: the rows hold only for the planner they
    were made with."""
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--", ":(top)",
                                f":(exclude){OUT}"], capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None
    return head + ("+changes" if dirty else "")


def library_versions():
    """Python's, NumPy's, HiGHS's and SciPy's versions, stored with the rows: a fresh install of
    the same commit reran stored rows to the digit (session 23), but a rounding apart, as another
    NumPy might make, the closed loop takes another path."""
    import platform
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": platform.python_version()}
    for name in ("numpy", "highspy", "scipy"):
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = None
    return out


def blas_core():
    """The OpenBLAS kernels NumPy loaded ("Haswell", "SkylakeX", ...; None when it cannot tell),
    stored with the rows: rows made with other kernels are other paths (see the top of this file)."""
    import ctypes
    import glob

    for lib in glob.glob(os.path.join(os.path.dirname(np.__path__[0]), "numpy.libs", "*openblas*")):
        for name in ("scipy_openblas_get_corename64_", "scipy_openblas_get_corename", "openblas_get_corename"):
            try:
                fn = getattr(ctypes.CDLL(lib), name)
            except (OSError, AttributeError):
                continue
            fn.restype = ctypes.c_char_p
            return fn().decode()
    return None


def patch_settings(patch):
    """The environment variables a patch reads (``os.environ.get("NAME", ...)`` in its text) and
    their values here: a patch's settings, stored with the rows and checked when a run goes on."""
    names = re.findall(r"""os\.environ\.get\(["'](\w+)["']""", Path(patch).read_text())
    return {name: os.environ.get(name) for name in sorted(set(names))}


def apply_patch(patch):
    """Execute the patch file ``patch`` (a variant that is not an option) before anything imports
    what it replaces."""
    exec(compile(Path(patch).read_text(), patch, "exec"), {"__name__": "patch"})


def apply_leading_patch(args):
    """``args`` (a script's arguments after its positional ones) without a leading ``--patch FILE``,
    whose patch is applied first (:func:`apply_patch`): for the scripts that take one."""
    if args[:1] != ["--patch"]:
        return list(args)
    if len(args) < 2:
        raise SystemExit("--patch: expected a file")
    apply_patch(args[1])
    return list(args[2:])


def row_of(trajectory, cycles=None, budget=None):
    """The row stored per seed: the tracking metric (95th percentile over steps FIRST… of max
    λ_max), the shares of steps with every object tracked and of object-steps tracked, and the
    object-steps seen (``visits``), from a simulation's ``trajectory``; for a real-time run
    (``budget``, seconds a cycle, given; since session 33) also its planning ``cycles``' median
    and worst wall time and how many took longer than the budget (``late``)."""
    from camcoord_rs.sim.metrics import TRACKED

    lam = np.asarray(trajectory["lambda_max"])[FIRST - 1:]
    worst = lam.max(axis=1)
    row = dict(metric=float(np.percentile(worst, 95)), steps=float((worst <= TRACKED).mean()),
               objsteps=float((lam <= TRACKED).mean()),
               visits=int(np.asarray(trajectory["observed"])[FIRST - 1:].sum()))
    if budget is not None:
        wall = np.array([c.wall_time for c in cycles])
        row.update(cycle_median=float(np.median(wall)), cycle_worst=float(wall.max()), late=int((wall > budget).sum()))
    return row


def median_metric(log10s):
    """The median tracking metric from the log10s of its values (one per seed), as every row and
    comparison quotes it: for an even count the geometric mean of the middle two."""
    return 10 ** np.median(log10s)


def with_work_limit(overrides):
    """``overrides`` with ``solver.work_limit`` = :data:`WORK_LIMIT` first unless they set it."""
    if any(o.startswith("solver.work_limit=") for o in overrides):
        return list(overrides)
    return [f"solver.work_limit={WORK_LIMIT}", *overrides]


def improved_scenario(overrides):
    """The paper scenario with ``overrides`` (:func:`with_work_limit`), improved mode unless they
    set ``planner.mode`` (session 32 ran the paper mode so), real-time settings, 1000 steps: what
    every session-20 run simulates."""
    from camcoord_rs.scenario import apply_overrides, load_scenario, paper_scenario_path

    s = apply_overrides(load_scenario(paper_scenario_path()), with_work_limit(overrides))
    mode = s.mode if any(o.startswith("planner.mode=") for o in overrides) else "improved"
    return replace(s, realtime=True, mode=mode, steps=1000)


def run(tag, n, seeds, overrides, patch=None):
    """Simulate ``seeds`` and store their rows in ``runs/TAG.json`` after every seed, so a run cut
    off keeps what it did; rerun with the same settings, it goes on with the seeds it lacks."""
    if patch:
        apply_patch(patch)
    from camcoord_rs.experiment import simulate
    from camcoord_rs.sim.metrics import TRACKED

    overrides = with_work_limit(overrides)
    s = improved_scenario(overrides)
    head = dict(n=n, overrides=overrides, patch=patch, code=code_version(), versions=library_versions(),
                blas=blas_core())
    settings = patch_settings(patch) if patch else {}
    if settings:
        head["patch_env"] = settings
    path = OUT / f"{tag}.json"
    rows = {}
    if path.exists():
        stored = json.loads(path.read_text())
        # rows stored before session 25 do not say their kernels: they were the Haswell ones or others
        # that round alike (Zen), and d1's seed 0 reruns with them, so such a file goes on with any
        differ = [k for k, v in head.items() if stored.get(k, v if k == "blas" else None) != v]
        if differ:
            raise SystemExit(f"{path} holds a run with other {', '.join(differ)}: "
                             f"{ {k: stored.get(k) for k in differ} }; pick another tag or delete it")
        rows = {int(k): v for k, v in stored["runs"].items()}
        print(f"{path}: going on from {len(rows)} stored seeds", flush=True)
    OUT.mkdir(exist_ok=True)
    for seed in seeds:
        if seed in rows:
            continue
        t0 = time.perf_counter()
        sim = simulate(s, n, seed)
        rows[seed] = row_of(sim.trajectory, sim.cycles, s.cycle_execute * s.dt if s.work_limit == 0 else None)
        print(seed, {k: round(v, 4) for k, v in rows[seed].items()}, f"{time.perf_counter() - t0:.0f} s", flush=True)
        partial = path.with_suffix(".part")  # written whole, then renamed: a cut-off write loses nothing
        partial.write_text(json.dumps(dict(head, runs=dict(sorted(rows.items()))), indent=0))
        partial.replace(path)
    rows = {seed: rows[seed] for seed in seeds}
    metrics = [v["metric"] for v in rows.values()]
    print(f"{tag}: median metric {median_metric(np.log10(metrics)):.3g}, tracked {sum(m <= TRACKED for m in metrics)}/{len(metrics)}, "
          f"steps {100 * np.mean([v['steps'] for v in rows.values()]):.2f} %, "
          f"object-steps {100 * np.mean([v['objsteps'] for v in rows.values()]):.2f} %")


def _side_runs(tags, stored):
    """The runs of one side of ``compare``: ``a,b`` are two runs of the side (averaged per seed),
    ``a+b`` one run pooled from runs on disjoint seeds (e.g. two halves run side by side)."""
    out = []
    for item in tags.split(","):
        pooled = {}
        for t in item.split("+"):
            clash = set(pooled) & set(stored[t]["runs"])
            if clash:
                raise SystemExit(f"{item}: {t} repeats seeds {sorted(clash, key=int)}; pool runs on disjoint seeds with +")
            pooled.update(stored[t]["runs"])
        out.append(pooled)
    return out


def compare(base, variant):
    names = {t for tags in (base, variant) for item in tags.split(",") for t in item.split("+")}
    stored = {t: json.loads((OUT / f"{t}.json").read_text()) for t in names}
    sides = [_side_runs(tags, stored) for tags in (base, variant)]
    made = {t: json.dumps(d["versions"]) for t, d in stored.items() if d.get("versions")}  # none before session 23
    if len(set(made.values())) > 1:  # still a fair comparison, but no longer of the same paths up to the change
        print("note: the runs were made with other libraries:", "; ".join(f"{t} {v}" for t, v in made.items()))
    kernels = {t: d["blas"] for t, d in stored.items() if d.get("blas")}  # none before session 25
    if len(set(kernels.values())) > 1:
        print("note: the runs were made with other BLAS kernels:", "; ".join(f"{t} {v}" for t, v in kernels.items()))
    seeds = sorted(set.intersection(*(set(r) for side in sides for r in side)), key=int)
    if len(seeds) < 2:
        raise SystemExit(f"the runs share {len(seeds)} seed(s); need at least 2")

    def per_seed(side, q, f=lambda x: x):
        return np.array([np.mean([f(r[s][q]) for r in side]) for s in seeds])

    for q in ("objsteps", "steps"):
        b, v = (per_seed(side, q) for side in sides)
        d = 100 * (v - b)
        spread = d.std(ddof=1)
        print(f"{q}: {base} {100 * b.mean():.2f}  {variant} {100 * v.mean():.2f}  paired {d.mean():+.2f} "
              f"(se {spread / np.sqrt(d.size):.2f}), up {int((d > 0).sum())}/{d.size}")
        if q == "steps":
            # what the rows can resolve (session 38): with the filters one seed's steps move by ~20
            # points with any change, so two standard errors of RESOLVE points take (2 · spread / RESOLVE)² seeds
            print(f"steps: per-seed spread {spread:.1f} points; two standard errors within ±{RESOLVE:g} points "
                  f"take {int(np.ceil((2 * spread / RESOLVE) ** 2))} seeds")
    # the tracking metric is chaotic and spans orders of magnitude: medians, and log ratios paired
    # (several runs of a side: the geometric mean per seed)
    from camcoord_rs.sim.metrics import TRACKED

    logs = [per_seed(side, "metric", np.log10) for side in sides]
    medians = []
    for tags, log, side in zip((base, variant), logs, sides):
        tracked = sum(r[s]["metric"] <= TRACKED for r in side for s in seeds)
        medians.append(f"{tags} {median_metric(log):.3g} (tracked {tracked}/{len(side) * len(seeds)})")
    d = logs[1] - logs[0]
    print(f"metric: median {'  '.join(medians)}; mean log10 ratio {d.mean():+.2f} "
          f"(se {d.std(ddof=1) / np.sqrt(d.size):.2f}), lower on {int((d < 0).sum())}/{d.size}")
    if all("visits" in r[s] for side in sides for r in side for s in seeds):  # none before session 23
        b, v = (per_seed(side, "visits") for side in sides)
        d = v - b
        print(f"sightings a run: {base} {b.mean():.0f}  {variant} {v.mean():.0f}  paired {d.mean():+.0f} "
              f"(se {d.std(ddof=1) / np.sqrt(d.size):.0f})")
    if all("late" in r[s] for side in sides for r in side for s in seeds):  # real-time rows since session 33
        cells = []
        for tags, side in zip((base, variant), sides):
            late = sum(r[s]["late"] for r in side for s in seeds) / len(side)
            worst = max(r[s]["cycle_worst"] for r in side for s in seeds)
            median = np.median([r[s]["cycle_median"] for r in side for s in seeds])
            cells.append(f"{tags} median {median:.4f} s, {late:.0f} late in all, worst {worst:.4f} s")
        print("cycles over the budget: " + ";  ".join(cells))


if __name__ == "__main__":
    args = sys.argv[1:]
    if args[:1] == ["compare"] and len(args) == 3:
        compare(args[1], args[2])
    elif args[:1] == ["run"] and len(args) >= 4:
        rest, overrides, patch = args[4:], [], None
        while rest:
            flag, value, rest = rest[0], rest[1], rest[2:]
            if flag == "--set":
                overrides.append(value)
            elif flag == "--patch":
                patch = value
            else:
                raise SystemExit(f"unknown option {flag}")
        run(args[1], int(args[2]), seeds_of(args[3]), overrides, patch)
    else:
        raise SystemExit(__doc__)
