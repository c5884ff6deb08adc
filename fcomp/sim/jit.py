"""The one place that decides how fcomp's kernel functions are compiled.

``njit`` is numba's ``njit(cache=True)``. Small block functions use ``inline=True``, which
numba inlines at the IR level so that a call costs nothing and passes no array references.
The kernels' entry points use ``nogil=True``: they touch no Python object, so they release
the interpreter while they run, and the thread of fcomp.sim.simulate.stoppable can set their
stop flag when Ctrl-C comes.
With NUMBA_DISABLE_JIT=1 numba returns the Python functions themselves, so the same source
runs under coverage and a debugger.

numba's cache on disk is used through :class:`RepairingCache`, whose key holds the text of
every kernel source (:func:`sources_digest`: numba's own key sees only the function's file,
not the blocks it calls), and which survives two faults of its surroundings with one line on
stderr each, once per process, instead of a traceback in every command:

- a damaged cache (an index or data file cut short or overwritten, in the package's
  ``__pycache__`` or numba's user cache): numba would raise the unpickling error on every
  call until someone deleted the files; here the damaged entry is dropped and the function
  compiled once more, and saved over it;
- no writable place for a cache (a read-only install and a read-only home): numba refuses
  to decorate the function at all ("cannot cache function"); here it is compiled without
  a cache, in every process that runs it.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import math
import os
import re
import sys
import time
from pathlib import Path

import numba
from numba import types
from numba.core import cgutils, sigutils
from numba.core.caching import FunctionCache, IndexDataCacheFile
from llvmlite import ir
from numba.extending import intrinsic, overload

#: Set in the environment once the no-cache line is said, so that worker processes started
#: afterwards do not say it again.
_SAID_NO_CACHE = "FCOMP_NO_CACHE_SAID"
_said: set[str] = set()
#: False once numba found no writable place for a cache in this process.
caching = True


def _say(key: str, message: str) -> None:
    """``message`` on stderr, once per process and ``key``."""
    if key not in _said:
        _said.add(key)
        print(f"fcomp: warning: {message}", file=sys.stderr, flush=True)


#: The modules a kernel compiles from (relative to fcomp/): the compile options, the
#: kernels, the blocks they inline and the state and log indices of packing.py, and the
#: codes and declarations they read as constants. Not the rest of fcomp/sim and fcomp/model
#: (simulate.py, params.py, ...), whose edits leave the compiled code as it is.
KERNEL_SOURCES = ("sim/jit.py", "sim/loop.py", "sim/kernel.py", "sim/events.py",
                  "sim/packing.py", "sim/blocks/*.py", "model/registry.py", "model/variants.py",
                  "model/friction/*.py", "model/observer_g/*.py", "model/sign/*.py",
                  "model/reference/*.py", "model/predictor/*.py", "model/method/*.py",
                  "model/declared.py")


@functools.lru_cache(maxsize=None)
def sources_digest(root: Path = Path(__file__).resolve().parents[1]) -> str:
    """SHA-256 of the text of the modules :data:`KERNEL_SOURCES` names under ``root``.

    numba keys a cached function by its own file's stamp and bytecode only, so a kernel
    compiled before a change to a block it calls (fcomp/sim/blocks/friction.py), or to a
    code it reads as a constant (fcomp/model/registry.py), would be loaded unchanged and
    run the old law. This digest joins the key (:class:`RepairingCache`), so that such a
    change compiles the kernels again."""
    h = hashlib.sha256()
    for pattern in KERNEL_SOURCES:
        for path in sorted(root.glob(pattern)):
            h.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes())
    return h.hexdigest()


#: Seconds after which a cache file that no index names is removed (KeyedDataFile): far
#: longer than a save takes, from its data to its index entry.
ORPHAN_AGE_S = 600.0
#: Seconds after its last use (written or loaded) at which an index entry of other kernel
#: sources is dropped (KeyedDataFile): a day's branch switches and bisections load their
#: kernels again, as before.
OTHER_SOURCES_AGE_S = 86400.0


class KeyedDataFile(IndexDataCacheFile):
    """numba's index and data files of one function, except that an entry's data file is
    named by a hash of its key instead of by the first number free in the index.

    With numbers, two processes that save different signatures of one function at once
    can both take the same name, and the index then holds one signature's code under the
    other's key (numba issue 4807): a later process would load it and run, say, a kernel
    specialised for other model choices (fcomp.sim.specialise) in place of the generic
    one, with nothing to tell. Named by its key, an entry's file holds that key's code
    only; a lost race loses an index entry, which the next process compiles again. The
    data are written before the index names them.

    When an entry is saved, the index drops the entries of keys that ``current`` says are
    of other sources (RepairingCache: kernel sources since changed, or a process still
    running sources from before an edit) once their file was last written or loaded
    :data:`OTHER_SOURCES_AGE_S` ago (a load touches it), and the files no index entry
    names are removed (:meth:`_remove_orphans`):
    otherwise every edit of the kernels' sources would leave their compiled code behind,
    a key holding the sources' digest, so that no later key takes that file's name as a
    number would."""

    def __init__(self, cache_path, filename_base, source_stamp, current=None):
        super().__init__(cache_path, filename_base, source_stamp)
        #: key -> whether it can still be asked for (None: every key can); the entries of
        #: other keys are dropped from the index when an entry is saved
        self._current = current

    def save(self, key, data):
        name = self._data_name_pattern.replace(
            "{number:d}", hashlib.sha256(repr(key).encode()).hexdigest()[:16])
        self._save_data(name, data)
        overloads = self._load_index()
        if self._current is not None:
            recent = time.time() - OTHER_SOURCES_AGE_S
            overloads = {k: v for k, v in overloads.items()
                         if self._current(k) or self._saved_after(v, recent)}
        overloads[key] = name
        self._save_index(overloads)
        self._remove_orphans(set(overloads.values()))

    def _load_data(self, name):
        """numba's load of the data file ``name``, which then counts as used now (its
        mtime; access times are not kept on every mount), so that an entry of other
        sources is dropped a day after its last use rather than its compile."""
        data = super()._load_data(name)
        with contextlib.suppress(OSError):
            os.utime(os.path.join(self._cache_path, name))
        return data

    def _saved_after(self, name: str, instant: float) -> bool:
        """Whether the data file ``name`` is there and was written (or loaded, which
        touches it) after ``instant``."""
        try:
            return os.stat(os.path.join(self._cache_path, name)).st_mtime > instant
        except OSError:
            return False

    def _remove_orphans(self, named: set[str]) -> None:
        """Delete this function's files that no process will read: its data files that
        the index does not name (``named``), and its index and data files at another line
        of its source file, and numba's temporary files of a write cut short. numba keys
        an index by the stamp of the source file (its time and size, or in recent numba a
        hash of its text), so these hold the code of a source since changed, or lost a
        race of two saves. A file younger than
        :data:`ORPHAN_AGE_S` is left: it may be another process's save in progress, its
        data written before its index entry."""
        function, _, place = self._index_name.rpartition("-")  # "kernel.simulate_kernel",
        python = place.removesuffix(".nbi").partition(".")[2]  # "127.py311.nbi" -> "py311"
        mine = re.compile(re.escape(function) + r"-\d+\." + re.escape(python)
                          + r"(\.[0-9a-f]+\.nbc|\.nbi)(\.tmp\.[0-9a-f]+)?")
        cutoff = time.time() - ORPHAN_AGE_S
        try:
            entries = list(os.scandir(self._cache_path))
        except OSError:
            return
        for entry in entries:
            if entry.name in named or entry.name == self._index_name:
                continue
            if mine.fullmatch(entry.name):
                with contextlib.suppress(OSError):
                    if entry.stat().st_mtime < cutoff:
                        os.unlink(entry.path)


class RepairingCache(FunctionCache):
    """numba's per-function cache, keyed besides by :func:`sources_digest`, its data files
    named by their keys (:class:`KeyedDataFile`), except that a cache entry that cannot be
    read is treated as missing: the function is compiled again and the entry rewritten."""

    def __init__(self, py_func, extra_key: str = ""):
        super().__init__(py_func)
        self._extra_key = extra_key
        self._cache_file = KeyedDataFile(self._cache_path, self._impl.filename_base,
                                         self._impl.locator.get_source_stamp(),
                                         current=self._of_these_sources)

    @staticmethod
    def _of_these_sources(key) -> bool:
        """Whether an index key (:meth:`_index_key`) is of the kernel sources as they are:
        a key of other sources is asked for again only if the sources return to that
        text, and its code is then compiled again."""
        return isinstance(key, tuple) and bool(key) and key[-1] == sources_digest()

    def _index_key(self, sig, codegen):
        return (*super()._index_key(sig, codegen), self._extra_key, sources_digest())

    def load_overload(self, sig, target_context):
        try:
            return super().load_overload(sig, target_context)
        except (KeyboardInterrupt, MemoryError):
            raise
        except Exception as exc:  # an unpickling error, EOFError, a bad code library, ...
            _say(self._cache_path, f"numba's cache in {self._cache_path} is damaged "
                 f"({self._py_func.__name__}: {type(exc).__name__}: {exc}); compiling "
                 "again (a minute or two, once)")
            try:
                self.flush()  # a fresh, empty index: the next save starts from it
            except OSError:
                pass
            return None

    def save_overload(self, sig, data):
        try:
            super().save_overload(sig, data)
        except (KeyboardInterrupt, MemoryError):
            raise
        except Exception:  # the index unreadable again, or the folder gone read-only
            try:
                self.flush()
                super().save_overload(sig, data)
            except (KeyboardInterrupt, MemoryError):
                raise
            except Exception:
                pass  # not cached: the next process compiles it again


def _cached(dispatcher):
    """``dispatcher`` with :class:`RepairingCache`, or with none (one line) when numba
    finds no writable place for a cache."""
    try:
        dispatcher._cache = RepairingCache(dispatcher.py_func)
    except RuntimeError as exc:
        if "cannot cache" not in str(exc):
            raise
        global caching
        caching = False
        if not os.environ.get(_SAID_NO_CACHE):
            _say("no cache", "no writable place for numba's cache (the package's "
                 "__pycache__, NUMBA_CACHE_DIR or ~/.cache/numba); compiling the kernels "
                 "without a cache, in every command (a minute or two each; set "
                 "NUMBA_CACHE_DIR to a writable folder to keep them)")
            os.environ[_SAID_NO_CACHE] = "1"
    return dispatcher


def in_cache(dispatcher, args: tuple, sig: tuple | None = None) -> bool:
    """Whether numba's cache on disk holds ``dispatcher`` compiled for the types of ``args``
    (or for ``sig``, numba types, when given) from the current source for this machine's
    CPU, so that a process loads it instead of compiling it.

    Looks the kernel up in the cache's index the way numba does (the index's stamp of the
    source file; a key of the argument types, the CPU and the hash of the function's code)
    and checks that the file it names reads (unpickles; a damaged one is compiled again,
    :class:`RepairingCache`). It goes through numba's internal cache objects: any surprise
    there answers False, which only costs a compile notice or a warm-up."""
    try:
        from numba import typeof
        from numba.core.typing.typeof import Purpose

        types = sig if sig is not None else tuple(typeof(a, Purpose.argument) for a in args)
        cache = dispatcher._cache
        name = cache._cache_file._load_index().get(
            cache._index_key(types, dispatcher.targetctx.codegen()))
        if name is None:
            return False
        cache._cache_file._load_data(name)  # cut short or overwritten: raises
        return True
    except Exception:
        return False


def njit(fn=None, *, inline: bool = False, nogil: bool = False, cache: bool = True):
    """Compile ``fn`` with numba in nopython mode, cached on disk (:class:`RepairingCache`).

    ``cache=False`` is for a function that is only ever inlined into cached ones and that
    numba cannot cache itself (a closure, :func:`branch`)."""
    opts = {"cache": False, "fastmath": False, "error_model": "numpy", "nogil": nogil}
    if inline:
        opts["inline"] = "always"

    def compiled(f):
        dispatcher = numba.njit(**opts)(f)
        if numba.config.DISABLE_JIT or not cache:  # the Python function itself
            return dispatcher
        return _cached(dispatcher)

    return compiled if fn is None else compiled(fn)


def compiled_law(fn):
    """Make the plain Python function ``fn`` callable from compiled code, and return it
    unchanged: numba compiles ``fn`` itself, once per signature, as its own implementation
    (``numba.extending.overload``), and calls it as it calls an ``@njit`` function. The
    friction models' functions stay plain Python in fcomp.model.friction, which imports no
    numba, and run as they are from Python."""

    @functools.wraps(fn)  # numba matches the implementation's signature to this one's
    def implementation(*args):
        return fn

    overload(fn)(implementation)
    return fn


def code_mask(codes) -> int:
    """``codes`` (model choices' kernel codes, 0-62) as the bits of one integer, a constant
    of the compiled code that :func:`in_mask` tests a code against."""
    codes = list(codes)
    assert all(0 <= c < 63 for c in codes), f"a code beyond a mask's bits: {codes}"
    return sum(1 << c for c in codes)


@njit(inline=True)
def in_mask(mask: int, code: int) -> bool:
    """Whether ``code`` (0-62, a code of a run) is among the bits of ``mask``
    (:func:`code_mask`)."""
    return ((mask >> code) & 1) == 1


def branch(name: str, args: str, cases: dict[int, tuple[object, str]], otherwise):
    """A compiled ``name(code, <args>)`` that returns ``law(<its arguments>)`` of the case
    ``code: (law, "its arguments")`` it is given, and for any other code
    ``otherwise(code, <args>)``, or ``otherwise`` itself if it is a constant (NaN, or a
    tuple of NaNs, say, so that a code of no declaration makes its run diverge): the
    ``if code == ...`` chain one
    would write by hand, one test per
    declaration (a friction model, fcomp.sim.blocks.friction; an observer function g,
    fcomp.sim.blocks.observer), written out here (its text is the function's ``source``)
    and inlined where it is called, each law inlined into its branch. A chain of nested
    functions compiles to the same code, but numba then inlines every level at every call
    site, and the kernels' cold compile grew by a third (65-74 s against 53 s)."""
    lines = [f"def {name}(code, {args}):"]
    namespace = {"otherwise": otherwise}
    for code, (law, law_args) in sorted(cases.items()):
        namespace[f"law_{code}"] = njit(law, inline=True, cache=False)
        lines += [f"    if code == {code}:", f"        return law_{code}({law_args})"]
    lines.append(f"    return otherwise(code, {args})" if callable(otherwise)
                 else "    return otherwise")
    source = "\n".join(lines) + "\n"
    exec(compile(source, f"<fcomp.sim.jit.branch {name}>", "exec"), namespace)
    dispatch = njit(namespace[name], inline=True, cache=False)
    dispatch.source = source
    return dispatch


def c_callback(fn, sig, key: str):
    """``fn`` compiled as a C callback of signature ``sig`` (``numba.cfunc``), cached on disk
    under ``key`` besides numba's own key: numba keys a closure by the names of what it
    closes over, not by their code, so ``key`` carries the text of that code (the module of
    a friction model of one's own, fcomp.sim.packing). Compiled code calls it at its
    address (:func:`callback_address`, :func:`call_law`), an integer whatever the callback,
    so that a kernel that takes one compiles once for all of them."""
    from numba.core.ccallback import CFunc

    if numba.config.DISABLE_JIT:  # the Python function itself
        return fn
    callback = CFunc(fn, sigutils.normalize_signature(sig), locals={}, options={})
    try:
        callback._cache = RepairingCache(fn, key)
    except RuntimeError:  # no writable place for a cache: compiled in this process
        pass
    callback.compile()
    return callback


def callback_address(callback):
    """The address of a :func:`c_callback`, for :func:`call_law`; in Python (JIT off), the
    function itself."""
    return getattr(callback, "address", callback)


@intrinsic
def _call_c(typingctx, address, what, Fc, d, v, u, z, at):
    """The C function at the integer ``address`` called with the other arguments, as a
    float64 function of them (compiled code only)."""

    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(ir.DoubleType(), [a.type for a in args[1:]])
        return builder.call(builder.inttoptr(args[0], fnty.as_pointer()), args[1:])

    return types.float64(address, what, Fc, d, v, u, z, at), codegen


def _call_law(law, what, Fc, d, v, u, z, p):
    """The C callback ``law`` (an address, :func:`callback_address`, of a callback of
    signature float64(int64, float64 x 5, uint64)) called with ``what, Fc, d, v, u, z`` and
    the address of a copy of the tuple ``p`` on this function's stack: a plain indirect
    call. ``law`` None is no callback: NaN, and numba prunes the indirect call away for an
    argument typed None. A kernel specialised for a ``p`` without a callback still calls
    this function in the branch of the codes of models from outside, which its runs never
    take; the step loop of a built-in run holds no indirect call."""
    if law is None:
        return math.nan
    return _call_c(law, what, Fc, d, v, u, z, _stack_slot(p))


def _call_law_python(law, what, Fc, d, v, u, z, p):
    """:func:`call_law` with the JIT off: ``law`` is the function, and gets ``p`` itself."""
    return math.nan if law is None else law(what, Fc, d, v, u, z, p)


@intrinsic
def _stack_slot(typingctx, value):
    """The address (uint64) of a copy of ``value`` on the calling function's stack, valid
    while it runs (compiled code only)."""

    def codegen(context, builder, signature, args):
        slot = cgutils.alloca_once_value(builder, args[0])
        return builder.ptrtoint(slot, context.get_value_type(types.uint64))

    return types.uint64(value), codegen


def loader(ty):
    """``load(address)``: the value of numba type ``ty`` that :func:`call_law` put at
    ``address``; in Python, ``address`` itself."""

    @intrinsic
    def slot_value(typingctx, address):
        def codegen(context, builder, signature, args):
            pointer = builder.inttoptr(args[0], context.get_value_type(ty).as_pointer())
            return builder.load(pointer)

        return ty(address), codegen

    def load(address):
        return address

    overload(load, inline="always")(lambda address: lambda address: slot_value(address))
    return load


# --- arrays without reference counts -------------------------------------------------------
# A compiled function that numba does not inline updates the reference count of every array
# it is passed, on entry and on exit, with an atomic instruction; in a loop of small pieces
# those updates cost more than the arithmetic (issue 23 measured half of the event kernel's
# time in them). The kernels therefore hand their work arrays to such pieces as an integer,
# the array's address (:func:`address`), and a piece looks at it through :func:`view`: an
# array over the same memory that owns none of it, so numba counts no references for it.
# The kernel that allocated the array keeps it alive while the pieces run. With the JIT
# off (NUMBA_DISABLE_JIT=1) the "address" is the array itself and the view is that array.


@intrinsic
def _float64_pointer(typingctx, addr):
    """The integer ``addr`` as a float64 pointer (compiled code only)."""
    sig = types.CPointer(types.float64)(addr)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(signature.return_type))

    return sig, codegen


def address(a):
    """The address of the float64 C-contiguous array ``a``'s data, for :func:`view`; in
    Python (JIT off), ``a`` itself."""
    return a


def view(handle, rows, cols):
    """The float64 array of shape (rows, cols) at the address ``handle`` (:func:`address`),
    which owns no memory and has no reference count; in Python, ``handle`` itself."""
    return handle


@overload(address, inline="always")
def _address(a):
    return lambda a: a.ctypes.data


@overload(view, inline="always")
def _view(handle, rows, cols):
    return lambda handle, rows, cols: numba.carray(_float64_pointer(handle), (rows, cols))


#: Calls a friction model's C callback from compiled code (:func:`_call_law`).
call_law = _call_law_python if numba.config.DISABLE_JIT else njit(_call_law)
