"""Threads of the numba kernels: one place to set how many, and the serial/parallel pair of
every parallel kernel.

A parallel kernel is written once with ``prange`` and compiled twice (:func:`kernel`): with
one thread the serial variant runs (no fork/join cost, ≈ 1 µs per parallel loop otherwise);
with more, the ``parallel=True`` variant. Both do the same arithmetic in the same order: every
loop body writes only its own row or pair, and reductions go through per-row partial arrays
summed in a fixed order, so results do not depend on the thread count (tests/physics/
test_threads.py). Threading layer: OpenMP first (workqueue costs ≈ 30 µs per parallel loop
here, OpenMP ≈ 1 µs; docs/benchmarks.md), then TBB, then workqueue; OpenMP threads wait
passively (below).
"""
from __future__ import annotations

import os
import types

import numba
from numba import njit

numba.config.THREADING_LAYER_PRIORITY = ["omp", "tbb", "workqueue"]
# idle OpenMP threads sleep at once instead of spinning: on a machine shared with other jobs a
# spinning thread holds the core the other one needs (measured here at load ≈ 16 on 2 cores:
# 22 µs per parallel loop passive against 0.4–19 ms with the default spin); read by libgomp at
# its first parallel loop, so it is set before any
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")


def available_threads() -> int:
    """The cores this process may use (``os.sched_getaffinity``), capped by NUMBA_NUM_THREADS
    (the sweep sets it to 1 in every point process)."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        cores = os.cpu_count() or 1
    return max(1, min(cores, numba.config.NUMBA_NUM_THREADS))


#: Below this many particles one thread is faster: a predictor–corrector step at N = 500 runs
#: ≈ 220 parallel loops of ≈ 40 µs work each, and waking the second thread costs about as much
#: as it saves (docs/benchmarks.md §1b, quiet machine: 2 threads 0.81–0.93× at N = 500, 0.98× at
#: 1000, 1.39× at 2000, 1.6–1.9× at 4000). An explicit ``[run] threads`` / ``--threads`` is
#: honoured at every N.
PARALLEL_MIN_N = 2000


def auto_threads(n_particles: int) -> int:
    """Threads for a run of ``n_particles`` when none are asked for: every core the process may
    use from :data:`PARALLEL_MIN_N` particles on, else one."""
    return available_threads() if n_particles >= PARALLEL_MIN_N else 1


def set_threads(n: int | None = None) -> int:
    """Use ``n`` threads in the parallel kernels (None: :func:`available_threads`); returns it."""
    from .errors import ConfigError

    limit = available_threads()
    if n is None:
        n = limit
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ConfigError(f"threads must be a positive integer, got {n!r}")
    if n > numba.config.NUMBA_NUM_THREADS:
        raise ConfigError(f"threads = {n} exceeds the {numba.config.NUMBA_NUM_THREADS} threads numba was started "
                          "with (NUMBA_NUM_THREADS)")
    numba.set_num_threads(n)
    return n


def get_threads() -> int:
    return numba.get_num_threads()


def _variant(fn, suffix: str):
    """A copy of ``fn`` under its own name, so the two compilations get separate cache files."""
    g = types.FunctionType(fn.__code__, fn.__globals__, fn.__name__ + suffix, fn.__defaults__, fn.__closure__)
    g.__qualname__ = fn.__qualname__ + suffix
    g.__module__ = fn.__module__
    g.__doc__ = fn.__doc__
    return g


def kernel(fn):
    """Compile ``fn`` (a loop nest using ``prange``) serially and in parallel; the returned
    callable runs the parallel variant when more than one thread is set."""
    serial = njit(cache=True)(_variant(fn, "_serial"))
    par = njit(cache=True, parallel=True)(_variant(fn, "_parallel"))

    def call(*args):
        return (par if numba.get_num_threads() > 1 else serial)(*args)

    call.__name__, call.__qualname__, call.__doc__ = fn.__name__, fn.__qualname__, fn.__doc__
    call.__module__ = fn.__module__
    call.serial, call.parallel = serial, par
    return call
