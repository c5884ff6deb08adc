"""``python -m fcomp``: the same command line as the ``fcomp`` script."""

from fcomp.cli import app

app(prog_name="fcomp")
