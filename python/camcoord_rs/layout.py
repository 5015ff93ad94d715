"""Where every variable and row of the MILP lives (mirrors ``rust/src/milp.rs``'s ``Layout``).

Columns: 6mp continuous ``cont(i, axis, q, k)`` (axis 0 = phi, 1 = theta; q 0 = angle,
1 = rate, 2 = accel), then mnp binaries ``b(i, j, k)``, then np binaries ``bt(j, k)``.
Rows: 4mnp field-of-view rows ``fov(i, j, k, axis, side)``, np coupling rows (27), n
once-per-cycle rows (40), 4m(p-1) dynamics rows ``dyn(i, axis, k, eq)``.
All index functions accept NumPy integer arrays and broadcast.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class MilpLayout:
    m: int
    n: int
    p: int

    @property
    def num_cont(self) -> int:
        return 6 * self.m * self.p

    @property
    def num_col(self) -> int:
        return 6 * self.m * self.p + (self.m + 1) * self.n * self.p

    @property
    def num_row(self) -> int:
        m, n, p = self.m, self.n, self.p
        return 4 * m * n * p + n * p + n + 4 * m * max(p - 1, 0)

    @property
    def num_nz(self) -> int:
        m, n, p = self.m, self.n, self.p
        return 9 * m * n * p + 14 * m * max(p - 1, 0) + 2 * n * p

    def cont(self, i, axis, q, k):
        return ((i * 2 + axis) * 3 + q) * self.p + k

    def b(self, i, j, k):
        return self.num_cont + (i * self.n + j) * self.p + k

    @property
    def b_all(self) -> np.ndarray:
        """(m, n, p) column indices of every b(i, j, k)."""
        return self.b(*np.ix_(np.arange(self.m), np.arange(self.n), np.arange(self.p)))

    def bt(self, j, k):
        return self.num_cont + self.m * self.n * self.p + j * self.p + k

    def fov_row(self, i, j, k, axis, side):
        return (((i * self.n + j) * self.p + k) * 2 + axis) * 2 + side

    def couple_row(self, j, k):
        return 4 * self.m * self.n * self.p + j * self.p + k

    def once_row(self, j):
        return 4 * self.m * self.n * self.p + self.n * self.p + j

    def dyn_row(self, i, axis, k, eq):
        m, n, p = self.m, self.n, self.p
        return 4 * m * n * p + n * p + n + ((i * 2 + axis) * (p - 1) + k) * 2 + eq
