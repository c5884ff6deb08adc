"""An experiment as a config file describes it: TOML with its overrides (overrides,
config), sweep axes and sampled draws (sampling, multirun), the selection of runs
(selection), the table layout and the tables built from metrics rows (layout, table,
robust), and the step and conditioning checks that decide whether a cell has one value
(stepcheck, conditioning). Imports fcomp.sim and fcomp.model, never above."""
