"""The shipped experiment configs. This folder is installed as the package ``fcomp.configs``
(pyproject.toml maps it), so that ``fcomp sweep table3`` finds table3.toml outside the
checkout; fcomp.experiment.config.resolve looks names up here."""
