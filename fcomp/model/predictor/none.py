"""No prediction: v_hat = v_o, the delayed measurement itself (the tables' rows without
prediction)."""

from fcomp.model.predictor._spec import Predictor

P = Predictor("none", 1, (), "v_hat = v_o (the rows without prediction)")
