"""Rust kernels against their NumPy twins (and filterpy, and a plain memory copy), same inputs,
same run: ``pytest benches/ --benchmark-only``. Groups are named ``<kernel>-<m>x<n>x<p>``.

``--benchmark-json out.json`` then ``camcoord bench --from-json out.json`` prints the table
of medians and ratios that ``docs/performance.md`` records.
"""

import pytest

from camcoord_rs import bench

CASES = {size: bench.cases(*size) for size in bench.SIZES}
PARAMS = [(size, group, impl) for size in bench.SIZES for group, impls in CASES[size].items() for impl in impls]


@pytest.mark.parametrize("size,group,impl", PARAMS, ids=[f"{g}-{'x'.join(map(str, s))}-{i}" for s, g, i in PARAMS])
def test_kernel(benchmark, size, group, impl):
    benchmark.group = f"{group}-{'x'.join(map(str, size))}"
    benchmark.extra_info.update(group=group, impl=impl)
    fn = CASES[size][group][impl]
    if impl == "filterpy" and size == bench.SIZES[-1]:
        benchmark.pedantic(fn, rounds=3, iterations=1, warmup_rounds=0)  # ~1 s a call
    else:
        benchmark(fn)
