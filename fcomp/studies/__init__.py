"""Studies built on sweeps: tuning a parameter per table cell (tune) and the files that hold
tuning results (tuned). Imports fcomp.sweep and below."""
