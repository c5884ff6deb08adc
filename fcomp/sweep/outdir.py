"""A results directory as a place to write: its lock, the claims of runs in progress, and
the checks made before a sweep writes into it.

- ``.lock`` is held while the merged tables are rewritten (:func:`locked`); ``.claims``
  holds one locked byte per run being computed (:class:`Claims`), so that two sweeps into
  one directory compute each run once, and one byte (:data:`IN_USE`) that every sweep
  holds shared from its first look at the directory to its merge and that ``fcomp clean``
  takes exclusive before it deletes: a clean never removes the runs a sweep has finished
  but not yet merged. Both are opened without following a link and
  without truncating: a lock file that links elsewhere would otherwise damage that file.
- :func:`check_links` refuses a directory whose run folders, or files in them, are links
  leading out of it; :func:`check_writable` refuses, before any run, a directory that
  cannot be created or written (a name too long, a folder that is a file, no permission).

Every refusal is an fcomp.errors.OutputError naming the path.
"""

from __future__ import annotations

import contextlib
import errno
import os
import tempfile
import time
from pathlib import Path
from typing import Iterator

from fcomp.errors import OutputError

LOCK = ".lock"
CLAIMS = ".claims"
#: The folders of a results directory, each with a file per run (fcomp.sweep.store).
RUN_FOLDERS = ("runs", "responses", "timeseries")
#: The byte of ``.claims`` that sweeps hold shared while they use the directory and
#: ``fcomp clean`` exclusive while it deletes; a run's claim is a byte below it (40 bits).
IN_USE = 1 << 40


def _open_lock(path: Path) -> int:
    """A lock file's descriptor: created if missing, never truncated, never through a link
    (a link there is refused: opening it for writing could damage the file it names)."""
    try:
        return os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o644)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise OutputError(f"{path}: a symbolic link; fcomp does not follow links in a "
                              "results directory (remove it)") from None
        raise OutputError.writing(path, exc) from None


@contextlib.contextmanager
def locked(out: Path) -> Iterator[None]:
    """An exclusive lock on a result directory while its merged tables are rewritten."""
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError.writing(out, exc) from None
    import fcntl  # POSIX only: imported where a lock is taken, so fcomp imports anywhere

    fd = _open_lock(out / LOCK)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # releases the lock


class Claims:
    """The runs of a results directory that this process is computing.

    A run is claimed by a POSIX record lock on one byte of ``OUT/<name>/.claims``, at an
    offset taken from its hash; a second sweep into the same directory cannot claim it, so
    it skips the run and later waits for it. The system drops the locks of a process that
    ends in any way, so a claim never outlives its sweep. Record locks belong to the
    process and are all dropped when any descriptor of the file closes: use one instance
    per directory and process, as a context manager.
    """

    def __init__(self, out: Path, poll: float = 0.1) -> None:
        self.path = Path(out) / CLAIMS
        self._opened: int | None = None
        self._poll = poll

    def __enter__(self) -> "Claims":
        return self

    def __exit__(self, *exc: object) -> None:
        if self._opened is not None:
            os.close(self._opened)  # drops every claim of this process
            self._opened = None

    @property
    def _fd(self) -> int:
        """The file, opened at the first claim (a sweep that stops before, for want of a
        scheduler say, creates nothing), with the directory's shared hold (:meth:`use`)."""
        if self._opened is None:
            try:
                self.path.parent.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise OutputError.writing(self.path.parent, exc) from None
            self._opened = _open_lock(self.path)
            import fcntl

            self._wait(fcntl.LOCK_SH, IN_USE)  # the directory is in use by a sweep
        return self._opened

    def use(self) -> None:
        """Hold the directory as a sweep does (shared with other sweeps; waits while a
        clean deletes): at once if it exists, else with the first claim, which creates it
        (a sweep that stops before its first run creates nothing)."""
        if self.path.parent.is_dir():
            self._fd  # noqa: B018 (opening takes the shared hold)

    def alone(self) -> bool:
        """Hold the directory alone, as ``fcomp clean`` does before it deletes: False while
        a sweep uses it (:meth:`use`). Released when the instance closes."""
        import fcntl

        if self._opened is None:
            self._opened = _open_lock(self.path)
        try:
            fcntl.lockf(self._opened, fcntl.LOCK_EX | fcntl.LOCK_NB, 1, IN_USE)
        except (BlockingIOError, PermissionError):
            return False
        return True

    def _wait(self, kind: int, offset: int) -> None:
        """A record lock of ``kind`` on the byte at ``offset``, polled (Ctrl-C is seen)."""
        import fcntl

        while True:
            try:
                fcntl.lockf(self._opened, kind | fcntl.LOCK_NB, 1, offset)
                return
            except (BlockingIOError, PermissionError):
                time.sleep(self._poll)

    @staticmethod
    def _offset(run_hash: str) -> int:
        return int(run_hash[:10], 16)  # 40 bits: far below any file system's offset limit

    def take(self, run_hash: str) -> bool:
        """Claim a run; False when another process holds it."""
        import fcntl

        try:
            fcntl.lockf(self._fd, fcntl.LOCK_EX | fcntl.LOCK_NB, 1, self._offset(run_hash))
        except (BlockingIOError, PermissionError):  # EAGAIN or EACCES, by platform
            return False
        return True

    def wait(self, run_hash: str, poll: float = 0.1) -> None:
        """Claim a run, waiting until the process that holds it lets it go (polled, so that
        Ctrl-C is seen at once whichever thread receives it)."""
        while not self.take(run_hash):
            time.sleep(poll)

    def release(self, run_hash: str) -> None:
        import fcntl

        fcntl.lockf(self._fd, fcntl.LOCK_UN, 1, self._offset(run_hash))


def check_links(out: Path) -> None:
    """Refuse (OutputError) a results directory whose lock files are links, or whose run
    folders, or files in them, are links leading out of it: writing through them would
    change files elsewhere, reading them would take another directory's runs for ours."""
    if not out.is_dir():
        return
    root = out.resolve()

    def refuse(path: Path) -> None:
        raise OutputError(f"{path}: a symbolic link to {path.resolve()}, outside the results "
                          f"directory {out}; fcomp does not follow links out of it (remove it)")

    for name in (LOCK, CLAIMS):
        if (out / name).is_symlink():
            raise OutputError(f"{out / name}: a symbolic link; fcomp does not follow links "
                              "in a results directory (remove it)")
    for name in RUN_FOLDERS:
        folder = out / name
        if folder.is_symlink() and not folder.resolve().is_relative_to(root):
            refuse(folder)
        if folder.is_dir():
            with os.scandir(folder) as entries:
                for e in entries:
                    if e.is_symlink() and not Path(e.path).resolve().is_relative_to(root):
                        refuse(Path(e.path))


def printable(path: Path | str) -> str:
    """A path as it can be printed: bytes that are not UTF-8 as \\xNN escapes."""
    return os.fsencode(path).decode("utf-8", "backslashreplace")


def check_utf8(path: Path | str) -> None:
    """Refuse (OutputError) a path that is not valid UTF-8 (a byte such as 0xff that the
    system hands over undecoded): pyarrow, which reads and writes the result files, takes
    UTF-8 names only, and the path is recorded in every table's metadata."""
    try:
        str(path).encode("utf-8")
    except UnicodeEncodeError:
        raise OutputError(f"{printable(path)}: not a valid UTF-8 name; fcomp's result files "
                          "(pyarrow) take UTF-8 names only: choose another") from None


def check_writable(out: Path, folders: tuple[str, ...] = ("runs", "responses")) -> None:
    """Raise OutputError, naming the path, when ``out`` cannot hold results: a name longer
    than its file system allows, a folder that is a file, a folder not writable (probed).
    Creates nothing: it probes the deepest directory that exists and the run ``folders``
    that exist, and the first file written makes the rest, so a sweep that stops before its
    first run (no scheduler, say) leaves no directory behind."""
    out = Path(out)
    base, new = out, []
    while not os.path.exists(base):  # False also for a name too long to look up
        new.append(base.name)
        base = base.parent
    if not base.is_dir():
        raise OutputError(f"{out}: not writable ({base} is a file, not a folder)")
    try:
        limit = os.pathconf(base, "PC_NAME_MAX")
    except (OSError, ValueError):
        limit = 255
    for name in new:
        if len(os.fsencode(name)) > limit:
            raise OutputError(
                f"{out}: cannot be created: the folder name '{name[:24]}...' is "
                f"{len(os.fsencode(name))} bytes long, above the file system's limit of "
                f"{limit} bytes per name (shorten the config's name)")
    for d in [base, *(out / f for f in folders)]:
        if not d.exists():
            continue
        if not d.is_dir():
            raise OutputError(f"{d}: not writable (a file, not a folder)")
        try:
            tempfile.NamedTemporaryFile(dir=d, prefix=".probe", delete=True).close()
        except OSError as exc:
            raise OutputError(f"{d}: not writable ({exc.strerror})") from None
