"""fcomp.sim.jit's arrays without reference counts, and the event kernel's use of them."""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

import numpy as np

from fcomp.sim import events
from fcomp.sim.jit import address, njit, view


@njit
def _double_through_view(handle, rows, cols):
    a = view(handle, rows, cols)
    for i in range(rows):
        for j in range(cols):
            a[i, j] = 2.0 * a[i, j]
    return a[rows - 1, cols - 1]


@njit
def _owner(a):
    return _double_through_view(address(a), a.shape[0], a.shape[1])


def test_a_view_reads_and_writes_the_arrays_own_memory():
    a = np.arange(12.0).reshape(3, 4)
    assert _owner(a) == 22.0
    np.testing.assert_array_equal(a, 2.0 * np.arange(12.0).reshape(3, 4))


#: The calls of the event kernel's step loop that may take its arrays: the kernel's own
#: allocation (make_room), the address handed to the pieces, and the log row, which is
#: inlined at the IR level (fcomp.sim.loop.log_row), so that it makes no call.
ARRAY_TAKERS = {"address", "make_room", "log_row"}


def test_the_event_kernels_step_loop_passes_no_array_to_a_piece():
    """Inside the event kernel's step loop, no compiled piece is passed one of the kernel's
    arrays (the delay line, the breakpoint queue, the log, y0): they reach the pieces as
    addresses (fcomp.sim.jit.view), so that no call updates a reference count (issue 23)."""
    tree = ast.parse(inspect.getsource(events))
    kernel = next(n for n in tree.body if isinstance(n, ast.FunctionDef)
                  and n.name == "simulate_events_kernel")
    arrays = {"hist", "bq", "log", "stop", "y0"}
    loop = next(n for n in kernel.body if isinstance(n, ast.For))
    calls = [n for n in ast.walk(loop) if isinstance(n, ast.Call)]
    assert any(isinstance(c.func, ast.Name) and c.func.id == "advance" for c in calls)
    for call in calls:
        passed = {a.id for a in call.args if isinstance(a, ast.Name)} & arrays
        name = call.func.id if isinstance(call.func, ast.Name) else ast.unparse(call.func)
        assert not passed or name in ARRAY_TAKERS, (name, passed)
    for fn in tree.body:  # and no piece names an array parameter after the kernel's arrays
        if isinstance(fn, ast.FunctionDef) and fn.name not in ("simulate_events_kernel",
                                                               "make_room", "start"):
            assert not {a.arg for a in fn.args.args} & arrays, fn.name


def test_no_compiled_function_is_longer_than_80_lines():
    """The kernels are built from pieces a reader can hold (issue 20): no function compiled
    by fcomp.sim.jit.njit, docstring included, is longer than 80 lines."""
    sim = Path(events.__file__).parent
    long = []
    for path in sorted(sim.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.FunctionDef) and any(
                    "njit" in ast.unparse(d) for d in node.decorator_list):
                if node.end_lineno - node.lineno + 1 > 80:
                    long.append(f"{path.name}:{node.name}")
    assert sim.name == "sim" and not long, long


def test_a_saved_cache_entry_removes_the_files_no_index_will_name(tmp_path):
    """numba keys a function's index by its source file's stamp: after an edit the index
    starts afresh, and the code of the source before (data files the index no longer
    names, the index and data files of the function at another line) is removed at the
    next save, once older than ORPHAN_AGE_S; young files (another process's save in
    progress) and other functions' files stay."""
    import os
    import time

    from fcomp.sim.jit import ORPHAN_AGE_S, KeyedDataFile

    old = time.time() - 2 * ORPHAN_AGE_S
    names = {
        "orphan": "kernel.simulate_kernel-127.py311.0ef45d52d8fee3c2.nbc",
        "numbered": "kernel.simulate_kernel-127.py311.3.nbc",
        "moved_index": "kernel.simulate_kernel-99.py311.nbi",
        "moved_data": "kernel.simulate_kernel-99.py311.20cf792af3b42e18.nbc",
        "young": "kernel.simulate_kernel-127.py311.aaaaaaaaaaaaaaaa.nbc",
        "other_function": "kernel.simulate_kernel_other-127.py311.1.nbc",
        "other_index": "kernel.push-110.py311.nbi",
        "other_python": "kernel.simulate_kernel-127.py312.3.nbc",
        "cut_short": "kernel.simulate_kernel-127.py311.nbi.tmp.0123456789abcdef",
    }
    for what, name in names.items():
        (tmp_path / name).write_bytes(b"code")
        if what != "young":
            os.utime(tmp_path / name, (old, old))
    f = KeyedDataFile(str(tmp_path), "kernel.simulate_kernel-127.py311", "stamp after the edit")
    f.save("generic", "code of generic")
    f.save("specialised", "code of specialised")
    left = {p.name for p in tmp_path.iterdir()}
    gone = {"orphan", "numbered", "moved_index", "moved_data", "cut_short"}
    assert left & {names[w] for w in gone} == set()
    assert {names[w] for w in names.keys() - gone} <= left
    assert len(list(tmp_path.glob("kernel.simulate_kernel-127.py311.*.nbc"))) == 3
    # the files the index names stay, however old
    for path in tmp_path.iterdir():
        os.utime(path, (old, old))
    f.save("third", "code of third")
    assert [f.load(k) for k in ("generic", "specialised", "third")] == [
        "code of generic", "code of specialised", "code of third"]


def test_a_saved_cache_entry_drops_the_entries_of_kernel_sources_since_changed(tmp_path):
    """RepairingCache's keys end with the digest of the kernel sources: an entry saved
    after an edit of a block (the kernel's own file, and so numba's stamp, unchanged) drops
    the entries of other digests from the index a day after their last use, written or
    loaded (younger ones load again after a switch of branches), and their code once
    unnamed."""
    import os
    import time

    from fcomp.sim.jit import OTHER_SOURCES_AGE_S, KeyedDataFile, RepairingCache, sources_digest

    f = KeyedDataFile(str(tmp_path), "kernel.simulate_kernel-127.py311", "stamp",
                      current=RepairingCache._of_these_sources)
    f.save(("sig", "a day before"), "old code")
    f.save(("sig", "compiled a day before, loaded since"), "used code")
    old = time.time() - 2 * OTHER_SOURCES_AGE_S
    for path in tmp_path.iterdir():
        os.utime(path, (old, old))
    assert f.load(("sig", "compiled a day before, loaded since")) == "used code"
    f.save(("sig", "this morning"), "other branch's code")
    f.save(("sig", sources_digest()), "new code")
    assert f.load(("sig", sources_digest())) == "new code"
    assert f.load(("sig", "this morning")) == "other branch's code"
    assert f.load(("sig", "compiled a day before, loaded since")) == "used code"
    assert set(f._load_index()) == {("sig", sources_digest()), ("sig", "this morning"),
                                    ("sig", "compiled a day before, loaded since")}
    assert len(list(tmp_path.glob("*.nbc"))) == 3
