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
