r"""Compiled kernels: the one decorator they share, and their warm-up.

A control cycle is paid in Python calls: a NumPy or LAPACK call on these
matrix sizes (6 to 50) costs 1 to 3 µs, nearly all of it call overhead, and a
cycle written in NumPy makes a few hundred of them. So each chain of such
calls that runs every tick is one compiled kernel (Numba), beside the concept
it computes: the object impedance's law in :mod:`wbc.tasks.object_impedance`,
the tank's books in :mod:`wbc.constraints.energy_tank`, the rigid-body terms
in :mod:`wbc.terms`, the small linear algebra in :mod:`wbc.linalg`, SE(3) in
:mod:`wbc.se3`, the solvers' in :mod:`wbc.solvers`. A call costs about a
microsecond of dispatch plus about 0.3 µs per argument, then the arithmetic.

Every kernel is decorated with :data:`kernel`: it takes and returns float64
arrays and does no input checking (its callers validate what users pass); a
matrix that should be positive definite and is not raises
:class:`numpy.linalg.LinAlgError`, as NumPy would. Kernels may reorder sums
and fuse multiply-adds (Numba's ``fastmath`` flags ``reassoc`` and
``contract`` only, so that LLVM can vectorise the reductions): results differ
from a strict left-to-right evaluation by round-off, while NaN and inf keep
their IEEE meaning, on which the finiteness checks and the Cholesky pivot
tests rely. They keep the GIL (no ``nogil``): each runs for microseconds,
and releasing and taking the GIL back would add about 40 ns to every call.
Slice assignments from arrays are written as loops
(:func:`wbc.linalg.copy_vector`): Numba compiles a formatted error message
for each, seconds of compile time.

Compiled code is cached on disk (``cache=True``, in ``__pycache__`` beside
each module), so only the first run on a machine pays the compilation.
Numba keys a kernel's cache on its own file, but a kernel compiles the
kernels it calls from other modules into itself; so the cache of every wbc
kernel is keyed instead on the sources of all of wbc's kernel modules
together (:func:`sources_digest`): an edit of any kernel recompiles them
all, and never leaves a caller with an old callee.
Numba compiles a kernel at its first call with new argument types, so each
module that defines kernels registers a warm-up (:func:`warms`) that calls
them with the argument types of the control cycle; :func:`warm_up` runs
those of every imported module once, and the state, the controller and the
world call it when they are built, so that no control cycle pays the load (tens of ms a kernel) or
the compilation. The kernels that only some objects call (an OSQP solver, a
frame pose task, a collision model) are warmed up when such an object is
built (:func:`used`), so a run that has none does not compile them. When
that takes long (the first run on a machine) it says so on stderr, module by
module.
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import importlib.util
import os
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from numba import njit
from numba.core import caching

#: The packages whose modules define kernels (wbc.tasks and wbc.constraints may
#: live in folders of their own in a checkout).
PACKAGES = ("wbc", "wbc.tasks", "wbc.constraints")


@functools.cache
def _package_folders() -> tuple[Path, ...]:
    folders = []
    for name in PACKAGES:
        spec = importlib.util.find_spec(name)
        if spec is not None and spec.submodule_search_locations:
            folders += [Path(p).resolve() for p in spec.submodule_search_locations]
    return tuple(folders)


@functools.cache
def sources_digest() -> bytes:
    """SHA-256 of the ``.py`` files of :data:`PACKAGES` that define kernels (those
    that use ``@kernel``) and of this one (read once per process): editing a
    module without kernels (the command line, say) recompiles nothing."""
    digest = hashlib.sha256()
    for folder in _package_folders():
        for path in sorted(folder.rglob("*.py")):
            source = path.read_bytes()
            if b"@kernel" in source or path == Path(__file__).resolve():
                digest.update(str(path.relative_to(folder)).encode())
                digest.update(source)
    return digest.digest()


def _ours(py_file: str) -> bool:
    path = Path(py_file).resolve()
    return any(folder in path.parents for folder in _package_folders())


class _WholeSourceStamp:
    """A Numba cache locator whose source stamp is :func:`sources_digest`
    (only for wbc's own files; other code keeps Numba's own locators)."""

    def get_source_stamp(self) -> bytes:
        return sources_digest()

    @classmethod
    def from_function(cls, py_func, py_file):  # noqa: ANN001, ANN206 - Numba's signature
        if not _ours(py_file):
            return None
        return super().from_function(py_func, py_file)  # type: ignore[misc]


class _UserProvided(_WholeSourceStamp, caching.UserProvidedCacheLocator):
    pass


class _InTree(_WholeSourceStamp, caching.InTreeCacheLocator):
    pass


class _UserWide(_WholeSourceStamp, caching.UserWideCacheLocator):
    pass


# ahead of Numba's own, in Numba's order of preference
caching.CacheImpl._locator_classes[:0] = [_UserProvided, _InTree, _UserWide]

#: The decorator of every kernel: compiled once per machine, cached beside its module.
kernel = njit(cache=True, fastmath={"reassoc", "contract"})


def read_only(array: np.ndarray) -> np.ndarray:
    """``array`` itself if it is read-only, else a read-only view of it.

    Whether an array may be written is part of its Numba type, so a kernel
    called with both kinds compiles twice (over a second for the monitor's).
    A caller that may receive either kind hands its kernel this one, and its
    module's warm-up compiles that kind alone.
    """
    if not array.flags.writeable:
        return array
    view = array.view()
    view.flags.writeable = False
    return view


#: Warm-ups registered by the modules that define kernels, in import order.
_warm_ups: list[Callable[[], None]] = []
#: Those already run in this process.
_done: set[Callable[[], None]] = set()
#: A warm-up longer than this [s] is compiling, not loading: it is reported.
SLOW = 1.0


def warms(function: Callable[[], None]) -> Callable[[], None]:
    """Register ``function`` (a module's calls of its kernels) for :func:`warm_up`."""
    _warm_ups.append(function)
    return function


def used(function: Callable[[], None]) -> None:
    """Register the warm-up ``function`` of kernels that only some objects call
    (an OSQP solver, a frame pose task, a collision model) for :func:`warm_up`.

    Those objects' constructors call it (their modules register no
    :func:`warms`), so that a run compiles (on a fresh machine) or loads
    only the kernels it calls. If a warm-up already ran in this process,
    ``function`` runs now: no control cycle is the first to call its kernels.
    """
    if function in _warm_ups:
        return
    _warm_ups.append(function)
    if _done:
        warm_up()


#: Seconds of CPU each module's warm-up takes to compile, measured here on an
#: empty cache (the others take well under a second): the first run hands the
#: heaviest to a second process, so both cores compile (:func:`warm_up`).
COMPILE_COST = {
    "wbc.tasks.object_impedance": 10.5,  # with the SE(3) and linear algebra it calls
    "wbc.terms": 6.3,
    "wbc.pad_load": 2.9,
    "wbc.linalg": 2.9,
    "wbc.solvers.base": 2.3,
    "wbc.solvers.shortcut": 2.1,
    "wbc.contact_readout": 2.1,
    "wbc.estimation": 1.7,
    "wbc.se3": 1.5,
    "wbc.monitor": 1.4,
    "wbc.constraints.energy_tank": 1.1,
    "wbc.conversions": 1.0,
}


def _ready_stamp() -> Path:
    """The file that says every kernel of :func:`sources_digest` was compiled once."""
    from numba import config

    name = f"wbc-kernels-{sources_digest().hex()[:16]}.ready"
    if config.CACHE_DIR:
        return Path(config.CACHE_DIR) / name
    return Path(__file__).resolve().parent / "__pycache__" / name


def _split(pending: list[Callable[[], None]]) -> tuple[list, list]:
    """``(here, there)``: the warm-ups in two shares of about equal compile time."""
    here: list = []
    there: list = []
    cost = {"here": 0.0, "there": 0.0}
    for function in sorted(pending, key=lambda f: -COMPILE_COST.get(f.__module__, 0.3)):
        side = "here" if cost["here"] <= cost["there"] else "there"
        (here if side == "here" else there).append(function)
        cost[side] += COMPILE_COST.get(function.__module__, 0.3)
    return here, there


def run_warm_ups(names: list[str]) -> None:
    """Run the warm-ups named ``module:function`` (the second process of :func:`warm_up`)."""
    for name in names:
        module, function = name.split(":")
        getattr(importlib.import_module(module), function)()


def warm_up() -> None:
    """Load (or, the first time on a machine, compile) every registered kernel.

    Runs each registered warm-up once per process; later calls return at
    once. A compilation (a warm-up over :data:`SLOW` seconds) is reported on
    stderr with its module and time, so the first run on a fresh machine says
    what it is doing instead of hanging silently. On that first run (no
    ready stamp for these sources) and with two or more cores, a second
    Python process compiles about half of the kernels into the shared cache
    while this one compiles the rest, then this one loads them.
    """
    pending = [w for w in _warm_ups if w not in _done]
    if not pending:
        return
    notice = threading.Timer(
        SLOW,
        lambda: print(
            "wbc: compiling the control kernels for this machine "
            "(once; later runs load them from Numba's cache)",
            file=sys.stderr,
            flush=True,
        ),
    )
    notice.daemon = True
    notice.start()
    start = time.perf_counter()
    helper = None
    stamp = _ready_stamp()
    first = not stamp.exists()
    if first and (os.cpu_count() or 1) >= 2 and len(pending) > 2:
        here, there = _split(pending)
        names = [f"{f.__module__}:{f.__qualname__}" for f in there]
        helper = subprocess.Popen(
            [sys.executable, "-c", f"import wbc.jit; wbc.jit.run_warm_ups({names!r})"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        pending = here + there  # there's are loaded once the helper has compiled them
    try:
        for function in pending:
            if helper is not None and function is pending[len(pending) - len(there)]:
                helper.wait()  # its kernels are in the cache now (or compiled below if it failed)
            t0 = time.perf_counter()
            function()
            _done.add(function)
            seconds = time.perf_counter() - t0
            if seconds > SLOW:
                print(
                    f"wbc: compiled the kernels of {function.__module__} in {seconds:.1f} s",
                    file=sys.stderr,
                    flush=True,
                )
    finally:
        notice.cancel()
        if helper is not None and helper.poll() is None:
            helper.kill()
    total = time.perf_counter() - start
    if total > SLOW and len(pending) > 1:
        print(f"wbc: kernels ready in {total:.1f} s", file=sys.stderr, flush=True)
    if first and not any(w not in _done for w in _warm_ups):
        try:
            stamp.parent.mkdir(parents=True, exist_ok=True)
            stamp.touch()
        except OSError:
            pass  # a read-only cache: the next run splits the work again, no harm
