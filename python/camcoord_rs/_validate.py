"""Argument checks shared by every public function.

Each check raises ``ValueError`` whose message starts with the argument's name and says
what was wrong, so a user can fix the call without reading the source.
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np

BACKENDS = ("rust", "numpy")

#: Largest index of the model's CSC arrays (int32, what HiGHS takes).
INDEX_MAX = 2**31 - 1
#: Share of the machine's physical memory one request may take before it is refused.
MEMORY_SHARE = 0.5


def physical_memory() -> int:
    """Bytes of physical memory of this machine (16 GiB where the platform does not say)."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return 16 << 30


def check_request(what: str, sizes: str, estimate_bytes: float, largest_index: float = 0) -> None:
    """Refuse a request before anything large is allocated: a ``ValueError`` when an index would
    overflow the int32 CSC arrays, a ``MemoryError`` when ``estimate_bytes`` exceeds
    :data:`MEMORY_SHARE` of the machine's memory; both say the sizes (``sizes``) and the estimate."""
    if largest_index > INDEX_MAX:
        raise ValueError(
            f"{what}: {sizes} needs {largest_index:.3g} entries, more than the {INDEX_MAX} the "
            "model's int32 indices can number; plan fewer objects, cameras or steps at once"
        )
    limit = MEMORY_SHARE * physical_memory()
    if estimate_bytes > limit:
        raise MemoryError(
            f"{what}: {sizes} needs about {estimate_bytes / 2**30:.3g} GiB, more than "
            f"{MEMORY_SHARE:.0%} of this machine's {physical_memory() / 2**30:.3g} GiB"
        )


def finite_array(name: str, value, shape: Sequence[int | None] | None = None, dtype=np.float64) -> np.ndarray:
    """``value`` as an array of ``dtype`` with the given shape (``None`` = any extent), all finite."""
    try:
        arr = np.asarray(value, dtype=dtype)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: cannot be read as an array of {np.dtype(dtype).name}: {exc}") from None
    if shape is not None:
        ok = arr.ndim == len(shape) and all(w is None or g == w for g, w in zip(arr.shape, shape))
        if not ok:
            want = ", ".join("*" if w is None else str(w) for w in shape)
            raise ValueError(f"{name}: expected shape ({want}), got {arr.shape}")
    if arr.dtype.kind == "f" and not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise ValueError(f"{name}: contains NaN or infinite values (first at index {tuple(int(b) for b in bad)})")
    return arr


def positive_scalar(name: str, value) -> float:
    """``value`` as a float that is finite and > 0."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: must be a number, got {value!r}") from None
    if not np.isfinite(v) or v <= 0:
        raise ValueError(f"{name}: must be finite and > 0, got {v}")
    return v


#: The step durations the planner and the filters take, in seconds: a microsecond to an hour. Past
#: them the kinematics' and the covariances' powers of dt overflow or vanish in float64.
DT_RANGE = (1e-6, 3600.0)


def step_duration(value, name: str = "dt") -> float:
    """``value`` as a step duration in seconds, within :data:`DT_RANGE`."""
    v = positive_scalar(name, value)
    if not DT_RANGE[0] <= v <= DT_RANGE[1]:
        raise ValueError(f"{name}: must be a step of {DT_RANGE[0]:g} s to {DT_RANGE[1]:g} s, got {v:g}")
    return v


def nonnegative_scalar(name: str, value, zero: str = "") -> float:
    """``value`` as a float that is finite and >= 0; ``zero`` says what 0 means (e.g. "off")."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: must be a number, got {value!r}") from None
    if not np.isfinite(v) or v < 0:
        raise ValueError(f"{name}: must be finite and >= 0{f' (0 = {zero})' if zero else ''}, got {v}")
    return v


def positive_int(name: str, value, minimum: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name}: must be an integer, got {value!r}")
    if value < minimum:
        raise ValueError(f"{name}: must be >= {minimum}, got {value}")
    return int(value)


def backend_name(backend: str) -> str:
    if not isinstance(backend, str) or backend not in BACKENDS:
        raise ValueError(f"backend: must be one of {BACKENDS}, got {backend!r}")
    return backend


def positive_weights(weights, n: int, p: int) -> np.ndarray:
    w = finite_array("weights", weights, (n, p))
    if w.size and np.any(w <= 0):
        bad = np.argwhere(w <= 0)[0]
        raise ValueError(f"weights: must be > 0 (weights{tuple(int(b) for b in bad)} = {w[tuple(bad)]})")
    return w


def look_margins(look_margin, m: int, n: int, p: int) -> np.ndarray | None:
    """Per-look margins as a contiguous (m, n, p, 2) array (one per axis, phi then theta).

    ``look_margin`` may be (m, n, p) (the same margin on both axes) or (m, n, p, 2); every
    value must be finite and >= 0. ``None`` stays ``None``.
    """
    if look_margin is None:
        return None
    lm = finite_array("look_margin", look_margin)
    if lm.shape == (m, n, p):
        lm = np.repeat(lm[..., None], 2, axis=-1)
    elif lm.shape != (m, n, p, 2):
        raise ValueError(f"look_margin: expected shape ({m}, {n}, {p}) or ({m}, {n}, {p}, 2), got {lm.shape}")
    if np.any(lm < 0):
        bad = np.argwhere(lm < 0)[0]
        raise ValueError(f"look_margin: must be >= 0 (look_margin{tuple(int(b) for b in bad)} = {lm[tuple(bad)]})")
    return np.ascontiguousarray(lm)
