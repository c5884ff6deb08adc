"""Running an experiment's runs and keeping their results: the sweep (runner), one run in a
worker (task), the parallel backends and their workers (backends, workers), the run files
and merged tables on disk (store, outdir), provenance and the terminal's progress
(console). Imports fcomp.experiment and below."""
