"""Session 33: a ``paired.py`` patch for three variants of how the look search uses the last
plan's looks (docs/tracking-history.md, "Plan stability, three ways (session 33)"), none of them an
option: they live in ``start_variants.diff``, applied to a checkout of commit 9b27b17, whose build
this patch plans with (as ``old_core.py`` does).

    git worktree add /tmp/wt_sv 9b27b17 && (cd /tmp/wt_sv && git apply /work/main/docs/experiments/start_variants.diff \
        && maturin build --release -o /tmp/whl_sv)
    mkdir -p /tmp/so_sv && unzip -o -j /tmp/whl_sv/*.whl 'camcoord_rs/_core*.so' -d /tmp/so_sv
    OLD_CORE=/tmp/so_sv/_core.cpython-311-x86_64-linux-gnu.so CC_START_ALL=1 \
        python paired.py run sa1a 20 0-11 --patch start_variants.py

The variant is named by the environment (the build reads it), each unset by default:

- ``CC_START_ALL=1``: both searches start from the last plan's looks, not only the first;
- ``CC_START_RESTART=1``: the first search's restarts also begin from them;
- ``CC_START_TOL=share``: a fresh search's plan replaces the started one's only when it earns more
  than (1 + share) times as much.
"""

import os

from old_core import load_core

if __name__ == "patch":  # run by paired.py --patch
    from camcoord_rs import solve

    # read here so that paired.py stores them with the rows (patch_env)
    _variant = {"CC_START_ALL": os.environ.get("CC_START_ALL", ""),
                "CC_START_RESTART": os.environ.get("CC_START_RESTART", ""),
                "CC_START_TOL": os.environ.get("CC_START_TOL", "")}
    _path = os.environ.get("OLD_CORE", "")
    if not _path:
        raise SystemExit("start_variants.py: set OLD_CORE to the build of start_variants.diff's _core extension module")
    for _name, _value in _variant.items():
        if not _value:
            os.environ.pop(_name, None)  # the build tests CC_START_ALL and CC_START_RESTART for being set at all
    solve._core = load_core(_path)
