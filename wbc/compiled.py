"""The assembly of a stack of built-in tasks and constraints in one compiled call.

Each built-in task and constraint describes its tick as a :class:`Tick`: the
kernel calls of :mod:`wbc.kernels` it makes, with their arguments, and what
to do with their results (its *finish*). :class:`wbc.formulation.Formulation`
prepares the ticks of the whole stack, makes their calls and finishes them.
Their arguments are arrays that keep their identity from tick to tick (the
state's terms, the QP's buffers, each item's own arrays) and scalars of the
items' settings; only the state's ``q`` and ``v`` and the context's torque
map are new every tick. So the formulation binds the calls once into a
:class:`Plan`: one compiled function, generated for the sequence of calls
(:func:`fused`), that makes them one after the other, with no Python and no
Numba dispatch between them. The plan serves every tick until a setting of an
item changes (:class:`Versioned`: any attribute assigned), or the stack, the
grasp or the layout does; that tick is assembled from Python and binds a new
plan.

Generated functions are compiled by Numba once per machine and sequence of
calls, a few seconds, and loaded from its cache afterwards (:func:`cache_dir`).
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
import tempfile
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from numba import typeof

#: A kernel call: the kernel (a Numba dispatcher of :mod:`wbc.kernels`) and its arguments.
Call = tuple[Any, tuple]

#: Incremented by every assignment to an attribute of a :class:`Versioned` object.
_version = [0]


def version() -> int:
    """The count of assignments to attributes of :class:`Versioned` objects so far."""
    return _version[0]


class Versioned:
    """A mixin whose every attribute assignment counts as a change of settings.

    A :class:`Plan` binds the values of the settings it read; it is used
    only while :func:`version` is the one it was bound at. A tick's own
    bookkeeping (values that are outputs, not settings) is written with
    :func:`quietly`.
    """

    __slots__ = ()

    #: attributes whose new values the compiled calls read from arrays (not settings)
    _live: frozenset[str] = frozenset()

    def __setattr__(self, name: str, value: Any) -> None:
        object.__setattr__(self, name, value)
        if name not in self._live:
            _version[0] += 1


def quietly(owner: object, name: str, value: Any) -> None:
    """Assign ``owner.name = value`` without counting it as a change of settings."""
    object.__setattr__(owner, name, value)


@dataclass(slots=True)
class Tick:
    """One task's or constraint's share of an assembly.

    Attributes:
        calls: Its kernel calls, in order. Arguments other than the state's
            ``q``, ``v`` and the context's ``tau_matrix``, ``tau_offset``
            must be objects that serve every tick while the item's settings
            hold (arrays written in place, scalars of settings).
        finish: Called as ``finish(ctx, results)`` with the calls' results
            (a tuple, in order) once every call of the assembly has been
            made; it must read the tick from ``ctx``, not from the tick it was
            made in. ``None`` if there is nothing to do.
        bindable: False if an argument is made anew for this tick (the
            calls are then made from Python, and the stack is not bound).
    """

    calls: tuple[Call, ...] = ()
    finish: Callable[[Any, tuple], None] | None = None
    bindable: bool = True

    def run(self, ctx: Any) -> None:
        """Make the calls from Python, then finish."""
        run_ticks(ctx, (self,))


def run_ticks(ctx: Any, ticks: Sequence[Tick]) -> None:
    """Make every call of ``ticks`` from Python, in order, then finish each tick."""
    results = tuple([kernel(*args) for tick in ticks for kernel, args in tick.calls])
    _finish(ctx, ticks, results)


def _finish(ctx: Any, ticks: Sequence[Tick], results: tuple) -> None:
    start = 0
    for tick in ticks:
        end = start + len(tick.calls)
        if tick.finish is not None:
            tick.finish(ctx, results[start:end])
        start = end


class Plan:
    """The calls of a stack's ticks bound into one compiled call.

    Args:
        ticks: The ticks, as prepared at one tick ``ctx``.
        ctx: That tick: its ``state.q``, ``state.v``, ``tau_matrix`` and
            ``tau_offset`` are the arguments that :meth:`run` takes anew.
        key: What the plan is valid for (compared by the formulation).
    """

    def __init__(self, ticks: Sequence[Tick], ctx: Any, key: tuple) -> None:
        if not all(tick.bindable for tick in ticks):
            raise ValueError("a tick has an argument made anew for its tick")
        self.key = key
        self.runs = 0  #: ticks it served
        self.ticks = list(ticks)
        per_tick = {id(a): i for i, a in enumerate(_per_tick(ctx))}
        bound: list[Any] = []
        index: dict[int, int] = {}
        spec = []
        for tick in self.ticks:
            for kernel, args in tick.calls:
                refs = []
                for a in args:
                    if id(a) in per_tick:
                        refs.append(f"s{per_tick[id(a)]}")
                        continue
                    j = index.get(id(a))
                    if j is None:
                        j = index[id(a)] = len(bound)
                        bound.append(a)
                    refs.append(f"b{j}")
                reference = kernel_reference(kernel)
                if reference is None:
                    raise ValueError(f"{kernel!r} is not a kernel a generated module can import")
                spec.append((reference, tuple(refs)))
        self.bound = tuple(bound)
        #: (finish, first, last result) of each tick that has one
        self.finishes = []
        start = 0
        for tick in self.ticks:
            if tick.finish is not None:
                self.finishes.append((tick.finish, start, start + len(tick.calls)))
            start += len(tick.calls)
        self.function = fused(tuple(spec), len(bound))
        # compiled (or loaded from Numba's cache) now, not at the next tick
        self.function.compile(  # type: ignore[attr-defined]
            tuple(typeof(a) for a in (*_per_tick(ctx), *self.bound))
        )

    @classmethod
    def bind(cls, ticks: Sequence[Tick], ctx: Any, key: tuple) -> Plan | None:
        """The plan of ``ticks``; ``None`` if a tick is not bindable, or (with a
        warning) if they cannot be bound: a kernel a generated module cannot
        import, or arguments Numba cannot compile for."""
        if not all(tick.bindable for tick in ticks):
            return None
        try:
            return cls(ticks, ctx, key)
        except Exception as exc:  # noqa: BLE001 - any failure leaves the calls to Python
            warnings.warn(
                f"the stack's kernel calls are made one by one from Python: {exc}",
                RuntimeWarning,
                stacklevel=3,
            )
            return None

    def run(self, ctx: Any) -> None:
        """Make the calls on this tick's ``q``, ``v`` and torque map, then finish."""
        state = ctx.state
        results = self.function(state.q, state.v, ctx.tau_matrix, ctx.tau_offset, *self.bound)
        self.runs += 1
        for finish, start, end in self.finishes:
            finish(ctx, results[start:end])


def _per_tick(ctx: Any) -> tuple:
    return (ctx.state.q, ctx.state.v, ctx.tau_matrix, ctx.tau_offset)


def kernel_reference(kernel: Any) -> str | None:
    """``module.name`` of a compiled kernel (a Numba dispatcher, or a wrapper of one
    that names it as ``__wrapped__``) that a generated module can import, else ``None``."""
    if not hasattr(kernel, "py_func"):  # (a dispatcher's own __wrapped__ is its Python function)
        kernel = getattr(kernel, "__wrapped__", kernel)
    py_func = getattr(kernel, "py_func", None)
    if py_func is None:
        return None
    module = sys.modules.get(py_func.__module__)
    if module is None or module.__name__ == "__main__":
        return None
    if getattr(module, py_func.__name__, None) is not kernel:
        return None
    return f"{module.__name__}.{py_func.__name__}"


_uses: dict[tuple, bool] = {}


def uses_tick(cls: type, tick: str, others: tuple[str, ...]) -> bool:
    """Whether instances of ``cls`` are assembled through its method ``tick``.

    True if the class that defines ``tick`` is ``cls`` or a subclass of every
    class that defines one of ``others`` (the methods a tick stands for,
    such as ``add_to``): a subclass that overrides one of them below it is
    assembled through that override. Cached per class.
    """
    key = (cls, tick, others)
    found = _uses.get(key)
    if found is None:
        mro = cls.__mro__

        def owner(name: str) -> int:
            return next(i for i, c in enumerate(mro) if name in vars(c))

        found = _uses[key] = all(owner(tick) <= owner(name) for name in others)
    return found


_fused: dict[tuple, Callable[..., tuple]] = {}


def fused(spec: tuple[tuple[str, tuple[str, ...]], ...], n_bound: int) -> Callable[..., tuple]:
    """The compiled function of a sequence of kernel calls.

    ``spec`` lists each call as ``(module.kernel, argument references)``:
    ``"s0"`` … ``"s3"`` for the per-tick arguments (``q``, ``v``,
    ``tau_matrix``, ``tau_offset``), ``"bj"`` for the ``j``-th of the
    ``n_bound`` bound ones. The function takes ``(s0, s1, s2, s3, b0, …)``
    and returns the tuple of the calls' results. Generated once per spec and
    process, compiled once per spec, argument types and machine.
    """
    key = (spec, n_bound)
    function = _fused.get(key)
    if function is None:
        function = _fused[key] = _load(_source(spec, n_bound))
    return function


def _source(spec: tuple[tuple[str, tuple[str, ...]], ...], n_bound: int) -> str:
    """The source of the module defining the fused function of ``spec``."""
    parameters = ["s0", "s1", "s2", "s3"] + [f"b{j}" for j in range(n_bound)]
    modules = sorted({reference.rsplit(".", 1)[0] for reference, _ in spec})
    lines = [
        f"# generated by wbc.compiled; kernels: {_digest_of(modules)}",
        "from numba import njit",
        "",
        *[f"import {module}" for module in modules],
        "",
        "",
        "@njit(cache=True)",
        f"def fused({', '.join(parameters)}):",
    ]
    for k, (reference, refs) in enumerate(spec):
        lines.append(f"    r{k} = {reference}({', '.join(refs)})")
    lines.append(f"    return ({''.join(f'r{k}, ' for k in range(len(spec)))})")
    return "\n".join(lines) + "\n"


def _load(source: str) -> Callable[..., tuple]:
    """Write ``source`` into the cache directory, named by its hash, and import it."""
    digest = hashlib.sha256(source.encode()).hexdigest()[:20]
    module_name = f"wbc_fused_{digest}"
    path = cache_dir() / f"{module_name}.py"
    if not path.exists():
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(source)
        tmp.replace(path)  # atomic: a concurrent process reads all or nothing
    spec = importlib.util.spec_from_file_location(module_name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[module_name] = module
    spec.loader.exec_module(module)
    return module.fused


def cache_dir() -> Path:
    """Where the generated modules (and Numba's compiled code of them) are kept.

    ``$WBC_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/wbc`` or ``~/.cache/wbc``,
    else (not writable) a directory under the system's temporary directory.
    """
    for candidate in (
        os.environ.get("WBC_CACHE_DIR"),
        os.path.join(os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "wbc"),
        os.path.join(tempfile.gettempdir(), f"wbc-{os.getuid()}"),
    ):
        if not candidate:
            continue
        path = Path(candidate) / "fused"
        try:
            path.mkdir(parents=True, exist_ok=True)
        except OSError:
            continue
        if os.access(path, os.W_OK):
            return path
    raise OSError("no writable directory for wbc's compiled code (set WBC_CACHE_DIR)")


def _digest_of(modules: list[str]) -> str:
    """Hash of the kernels' source files: a function generated against other
    kernels gets another name, so Numba does not reuse its cached code."""
    digest = hashlib.sha256()
    for name in modules:
        digest.update(Path(sys.modules[name].__file__ or name).read_bytes())
    return digest.hexdigest()[:16]
