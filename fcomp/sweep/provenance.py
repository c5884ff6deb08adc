"""Provenance: what made a result file, stored in the schema metadata of every Parquet file
fcomp writes (metrics.parquet, table.parquet, time series) beside the config's text.

The record (:data:`KEYS`) names the fcomp version, the git commit of the fcomp source tree
(when fcomp runs from a git checkout; ``+dirty`` when the package's code has uncommitted
changes), the date (UTC), the host, its operating system and CPU, the versions of Python
and of the libraries that compute or store the numbers (numba, llvmlite, NumPy, SciPy,
pandas, pyarrow) and the command line (the program by its name only, not its path).
Versions are read from the installed distributions' metadata, so that no heavy module is
imported for them. ``fcomp info FILE`` prints the record of a file (fcomp.report.info).
"""

from __future__ import annotations

import datetime
import os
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
    pkg = source or Path(__file__).resolve().parents[1]  # fcomp/, above fcomp/sweep/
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


def cpu_name() -> str:
    """The processor's model as the operating system names it ("AMD EPYC 7B13"; Linux:
    /proc/cpuinfo, macOS: sysctl, Windows: platform.processor()), else the machine type
    (x86_64, arm64)."""
    name = ""
    try:
        if sys.platform.startswith("linux"):
            with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as fh:
                for line in fh:
                    key, _, value = line.partition(":")
                    # x86: "model name"; some ARM kernels: "Hardware" or "Processor"
                    if key.strip() in ("model name", "Hardware", "Processor") and value.strip():
                        name = value.strip()
                        break
        elif sys.platform == "darwin":
            name = subprocess.run(["sysctl", "-n", "machdep.cpu.brand_string"],
                                  capture_output=True, text=True, timeout=10).stdout.strip()
        else:
            name = platform.processor()
    except (OSError, subprocess.SubprocessError):
        name = ""
    return " ".join(name.split()) or platform.machine() or "unknown"


#: The libraries whose versions the record holds, by distribution name.
LIBRARIES = ("numba", "llvmlite", "numpy", "scipy", "pandas", "pyarrow")
#: The keys of a provenance record, in the order :func:`provenance` gives them.
KEYS = ("fcomp", "git_commit", "host", "os", "cpu", "cpus", "python", *LIBRARIES, "date",
        "command")


@lru_cache(maxsize=None)
def _fixed() -> dict[str, Any]:
    """The parts that do not change while a process runs."""
    return {
        "fcomp": _version("fcomp"),
        "git_commit": git_commit(),
        "host": platform.node(),
        "os": platform.platform(),  # Linux-6.1.0-18-amd64-x86_64-with-glibc2.36
        "cpu": cpu_name(),
        "cpus": os.cpu_count(),  # logical processors
        "python": platform.python_version(),
        **{lib: _version(lib) for lib in LIBRARIES},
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


def config_record(text: str) -> str:
    """A config's text as the tables' metadata keeps it: whole up to MAX_CONFIG_TEXT bytes
    (fcomp.model.params), else a TOML comment with its size and SHA-256, so that every table of a
    huge config does not carry a copy of it (the runs' own parameters are in the table)."""
    import hashlib

    from fcomp.model.params import MAX_CONFIG_TEXT

    data = text.encode("utf-8", "surrogatepass")
    if len(data) <= MAX_CONFIG_TEXT:
        return text
    return (f"# the config's text, {len(data)} bytes, is not stored: above "
            f"{MAX_CONFIG_TEXT} bytes (fcomp.model.params.MAX_CONFIG_TEXT)\n"
            f"# sha256 {hashlib.sha256(data).hexdigest()}\n")
