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

The same binding serves other fixed sequences of calls: the state's
``state_terms`` (:class:`wbc.state.State`) and the energy tank's booking
after the step (:class:`wbc.constraints.EnergyTank`), each one call.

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

import numpy as np
from numba import typeof, types
from numba.core import cgutils
from numba.extending import intrinsic

#: A kernel call: the kernel (a Numba dispatcher of :mod:`wbc.kernels`) and its arguments.
Call = tuple[Any, tuple]

#: Incremented by every assignment to an attribute of a :class:`Versioned` object.
_version = [0]


def version() -> int:
    """The count of assignments to attributes of :class:`Versioned` objects so far."""
    return _version[0]


class Versioned:
    """A mixin whose every attribute assignment counts as a change of settings,
    once the object is an item of a bound plan.

    A :class:`Plan` binds the values of the settings it read; it is used
    only while :func:`version` is the one it was bound at. The formulation
    marks the items of the stacks it binds (:func:`mark_bound`): before that,
    no plan holds an object's settings, so constructing and configuring new
    tasks leaves the plans of other stacks alone. A tick's own bookkeeping
    (values that are outputs, not settings) is written with :func:`quietly`.
    """

    __slots__ = ()

    #: attributes whose new values the compiled calls read from arrays (not settings)
    _live: frozenset[str] = frozenset()
    #: whether a plan was bound with this object in its stack (:func:`mark_bound`)
    _in_plan: bool = False

    def __setattr__(self, name: str, value: Any) -> None:
        object.__setattr__(self, name, value)
        if self._in_plan and name not in self._live:
            _version[0] += 1


def mark_bound(items: Sequence[object]) -> None:
    """Mark ``items`` as items of a bound plan: from now on their
    :class:`Versioned` settings count as changes."""
    for item in items:
        if isinstance(item, Versioned) and not item._in_plan:
            object.__setattr__(item, "_in_plan", True)


def quietly(owner: object, name: str, value: Any) -> None:
    """Assign ``owner.name = value`` without counting it as a change of settings."""
    object.__setattr__(owner, name, value)


@dataclass(slots=True)
class Tick:
    """One task's or constraint's share of an assembly.

    Attributes:
        calls: Its kernel calls, in order. Arguments other than a plan's
            slots (in an assembly: the state's ``q``, ``v`` and the context's
            ``tau_matrix``, ``tau_offset``) must be objects that serve every
            tick while the item's settings hold (arrays written in place,
            scalars of settings).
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
    """The calls of a sequence of ticks bound into one compiled call.

    The bound arguments (all but the per-tick ``slots``) are packed once: each
    contiguous array (or tuple of them) as its address and shape in one
    integer array, each number in one array of floats or integers, and the
    generated function (:func:`fused`) rebuilds them (:func:`_pointer`). So
    a call passes a handful of arguments, whatever the number of arrays
    bound: Numba's dispatch costs about 0.1 µs per argument it unboxes, 5 µs
    on the 65 arguments of the grasp stack. The plan holds the bound arrays
    (:attr:`bound`), so the addresses stay valid while it lives. Arguments of
    any other kind are passed as they are.

    Args:
        ticks: The ticks, as prepared at one tick.
        slots: The arguments that :meth:`run` takes anew each tick (such as
            the state's ``q`` and ``v``), by identity, as they are in ``ticks``.
        key: What the plan is valid for (compared by its owner).
    """

    def __init__(self, ticks: Sequence[Tick], slots: tuple, key: tuple | None) -> None:
        if not all(tick.bindable for tick in ticks):
            raise ValueError("a tick has an argument made anew for its tick")
        self.key = key
        self.runs = 0  #: ticks it served
        self.ticks = list(ticks)
        per_tick = {id(a): i for i, a in enumerate(slots)}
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
        self.bound = tuple(bound)  #: the bound arguments, kept alive
        packing, self.arguments = _pack(self.bound)
        #: (finish, first, last result) of each tick that has one
        self.finishes = []
        start = 0
        for tick in self.ticks:
            if tick.finish is not None:
                self.finishes.append((tick.finish, start, start + len(tick.calls)))
            start += len(tick.calls)
        self.function = fused(tuple(spec), packing, len(slots))
        # compiled (or loaded from Numba's cache) now, not at the next tick
        self.function.compile(  # type: ignore[attr-defined]
            tuple(typeof(a) for a in (*slots, *self.arguments))
        )

    @classmethod
    def bind(cls, ticks: Sequence[Tick], slots: tuple, key: tuple | None) -> Plan | None:
        """The plan of ``ticks``; ``None`` if a tick is not bindable, or (with a
        warning) if they cannot be bound: a kernel a generated module cannot
        import, or arguments Numba cannot compile for."""
        if not all(tick.bindable for tick in ticks):
            return None
        try:
            return cls(ticks, slots, key)
        except Exception as exc:  # noqa: BLE001 - any failure leaves the calls to Python
            warnings.warn(
                f"the kernel calls are made one by one from Python: {exc}",
                RuntimeWarning,
                stacklevel=3,
            )
            return None

    def __call__(self, *slots: Any) -> tuple:
        """Make the calls on this tick's ``slots``; the tuple of their results."""
        self.runs += 1
        return self.function(*slots, *self.arguments)

    def run(self, ctx: Any, *slots: Any) -> None:
        """Make the calls on this tick's ``slots``, then finish the ticks with ``ctx``."""
        results = self.function(*slots, *self.arguments)  # (as __call__, one call fewer)
        self.runs += 1
        for finish, start, end in self.finishes:
            finish(ctx, results[start:end])


#: dtypes of the arrays a plan packs, by name (as the generated code spells them)
_DTYPES = {"float64": "np.float64", "int64": "np.int64", "int8": "np.int8", "bool": "np.bool_"}


def _array_packing(a: Any) -> tuple | None:
    """``("array", dtype, ndim, order)`` of an array a plan packs, else ``None``."""
    if not isinstance(a, np.ndarray) or a.ndim == 0 or a.dtype.name not in _DTYPES:
        return None
    if a.flags.c_contiguous:
        return ("array", a.dtype.name, a.ndim, "C")
    if a.flags.f_contiguous:
        return ("array", a.dtype.name, a.ndim, "F")
    return None


def _pack(bound: tuple) -> tuple[tuple, tuple]:
    """How each bound argument is passed, and the arguments that pass them.

    Returns ``(packing, arguments)``: per bound argument one of
    ``("array", dtype, ndim, order)``, ``("tuple", (array packings…))``,
    ``("float",)``, ``("int",)``, ``("bool",)`` or ``("object",)`` (passed
    as it is); and ``(addresses and shapes, floats, integers, *objects)``.
    """
    packing: list[tuple] = []
    words: list[int] = []  # per array: its address, then its shape
    floats: list[float] = []
    ints: list[int] = []
    objects: list[Any] = []

    def add_array(a: np.ndarray) -> None:
        words.append(a.ctypes.data)
        words.extend(a.shape)

    for a in bound:
        kind = _array_packing(a)
        if kind is not None:
            packing.append(kind)
            add_array(a)
        elif isinstance(a, tuple) and a and all(_array_packing(e) for e in a):
            packing.append(("tuple", tuple(_array_packing(e) for e in a)))
            for e in a:
                add_array(e)
        elif isinstance(a, (bool, np.bool_)):
            packing.append(("bool",))
            ints.append(int(a))
        elif isinstance(a, (int, np.integer)):
            packing.append(("int",))
            ints.append(int(a))
        elif isinstance(a, (float, np.floating)):
            packing.append(("float",))
            floats.append(float(a))
        else:
            packing.append(("object",))
            objects.append(a)
    arguments = (
        np.array(words, dtype=np.int64),
        np.array(floats, dtype=np.float64),
        np.array(ints, dtype=np.int64),
        *objects,
    )
    return tuple(packing), arguments


@intrinsic
def _pointer(typingctx: Any, address: Any) -> Any:  # noqa: ARG001 - Numba's signature
    """The ``void *`` at an integer address (for ``numba.carray`` in generated code)."""
    signature = types.voidptr(address)

    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:  # noqa: ARG001
        return builder.inttoptr(args[0], cgutils.voidptr_t)

    return signature, codegen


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


def fused(
    spec: tuple[tuple[str, tuple[str, ...]], ...], packing: tuple, n_slots: int
) -> Callable[..., tuple]:
    """The compiled function of a sequence of kernel calls.

    ``spec`` lists each call as ``(module.kernel, argument references)``:
    ``"s0"`` … for the ``n_slots`` per-tick arguments, ``"bj"`` for the
    ``j``-th bound one, passed as ``packing[j]`` says (:func:`_pack`). The
    function takes ``(s0, …, words, floats, ints, *objects)`` and returns
    the tuple of the calls' results. Generated once per spec and process,
    compiled once per spec, argument types and machine (not per shape: the
    shapes are data).
    """
    key = (spec, packing, n_slots)
    function = _fused.get(key)
    if function is None:
        function = _fused[key] = _load(_source(spec, packing, n_slots))
    return function


def _source(spec: tuple[tuple[str, tuple[str, ...]], ...], packing: tuple, n_slots: int) -> str:
    """The source of the module defining the fused function of ``spec``."""
    objects = [f"o{j}" for j, kind in enumerate(packing) if kind[0] == "object"]
    parameters = [f"s{i}" for i in range(n_slots)] + ["words", "floats", "ints", *objects]
    modules = sorted({reference.rsplit(".", 1)[0] for reference, _ in spec})
    body = []
    offset, n_float, n_int = 0, 0, 0

    def array(kind: tuple) -> str:
        nonlocal offset
        _, dtype, ndim, order = kind
        shape = "".join(f"words[{offset + 1 + d}], " for d in range(ndim))
        make = "carray" if order == "C" else "farray"
        offset += 1 + ndim
        return f"{make}(_pointer(words[{offset - 1 - ndim}]), ({shape}), {_DTYPES[dtype]})"

    for j, kind in enumerate(packing):
        if kind[0] == "array":
            value = array(kind)
        elif kind[0] == "tuple":
            value = "(" + "".join(f"{array(e)}, " for e in kind[1]) + ")"
        elif kind[0] == "float":
            value, n_float = f"floats[{n_float}]", n_float + 1
        elif kind[0] == "int":
            value, n_int = f"ints[{n_int}]", n_int + 1
        elif kind[0] == "bool":
            value, n_int = f"ints[{n_int}] != 0", n_int + 1
        else:
            value = f"o{j}"
        body.append(f"    b{j} = {value}")
    lines = [
        f"# generated by wbc.compiled; kernels: {_digest_of([*modules, __name__])}",
        "import numpy as np",
        "from numba import carray, farray, njit",
        "",
        "from wbc.compiled import _pointer",
        *[f"import {module}" for module in modules],
        "",
        "",
        "@njit(cache=True)",
        f"def fused({', '.join(parameters)}):",
        *body,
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
