"""The ``fcomp`` console script: a Ctrl-C while fcomp's modules load ends in one line.

Importing fcomp (numba, pydantic, typer) takes about a second before the command line can
handle an interrupt, and it starts with the package's ``__init__``; this module lives
outside the package so that nothing is imported before it. Until a command takes over
(fcomp.cli._interrupts, for the commands that write files), SIGINT prints one line and
ends the process with exit code 130: nothing has been written yet that needs cleaning up.
"""

from __future__ import annotations

import os
import signal

#: What the shell reports for a process ended by Ctrl-C (128 + SIGINT).
EXIT_INTERRUPTED = 130


def _interrupted(signum, frame) -> None:
    os.write(2, b"fcomp: interrupted\n")
    os._exit(EXIT_INTERRUPTED)


def main() -> None:
    signal.signal(signal.SIGINT, _interrupted)
    from fcomp import cli

    cli.EXIT_AT_ONCE = True  # the program itself: an interrupt ends it at once
    cli.app()


if __name__ == "__main__":  # pragma: no cover
    main()
