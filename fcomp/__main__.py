"""``python -m fcomp``: the same command line as the ``fcomp`` script."""

from fcomp import cli

cli.EXIT_AT_ONCE = True  # the program itself: an interrupt ends it at once (fcomp.cli)
cli.app(prog_name="fcomp")
