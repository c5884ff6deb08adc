"""Provenance: what made a result file, stored in the schema metadata of every Parquet file
fcomp writes (metrics.parquet, table.parquet, time series) beside the config's text.

The record names the fcomp version, the git commit of the fcomp source tree (when fcomp
runs from a git checkout; ``+dirty`` when the package's code has uncommitted changes),
the date (UTC), the host, the Python, numba and NumPy versions and the command line (the
program by its name only, not its path). Versions are read from the installed distributions' metadata, so
that no heavy module is imported for them.
"""

from __future__ import annotations

import datetime
import platform
import shlex
import subprocess
import sys
from functools import lru_cache
from importlib import metadata
from pathlib import Path
from typing import Any


def _version(dist: str) -> str | None:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def git_commit(source: Path | None = None) -> str | None:
    """The commit of the git work tree that holds the fcomp package (``+dirty`` when it
    has uncommitted changes), or None when fcomp is not run from a checkout of its own."""
    pkg = source or Path(__file__).resolve().parent
    try:
        top = subprocess.run(["git", "-C", str(pkg), "rev-parse", "--show-toplevel", "HEAD"],
                             capture_output=True, text=True, timeout=10)
        if top.returncode != 0:
            return None
        root, commit = top.stdout.split()
        if Path(root).resolve() != pkg.parent:  # a repository that merely contains fcomp
            return None
        # changes to the package's code, not to results or docs beside it (a sweep that
        # rewrites committed results would otherwise call its own checkout dirty)
        dirty = subprocess.run(["git", "-C", root, "status", "--porcelain",
                                "--untracked-files=no", "--", pkg.name],
                               capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError, ValueError):
        return None
    return commit + ("+dirty" if dirty.stdout.strip() else "")


@lru_cache(maxsize=None)
def _fixed() -> dict[str, Any]:
    """The parts that do not change while a process runs."""
    return {
        "fcomp": _version("fcomp"),
        "git_commit": git_commit(),
        "host": platform.node(),
        "python": platform.python_version(),
        "numba": _version("numba"),
        "numpy": _version("numpy"),
    }


def command_line(argv: list[str] | None = None) -> str:
    """The command that runs, its program by name (``fcomp sweep table2 ...``)."""
    argv = list(sys.argv if argv is None else argv)
    if argv:
        argv[0] = Path(argv[0]).name
        if argv[0] == "__main__.py":  # python -m fcomp
            argv[0] = "python -m fcomp"
            return " ".join([argv[0], shlex.join(argv[1:])]).strip()
    return shlex.join(argv)


def provenance() -> dict[str, Any]:
    """The provenance record of a file written now."""
    now = datetime.datetime.now(datetime.timezone.utc).replace(microsecond=0)
    return {**_fixed(), "date": now.isoformat(), "command": command_line()}
