"""The oracle predictor: v_hat = v, the velocity known exactly (the tables' rows with v(t)
exactly known)."""

from fcomp.model.predictor._spec import Predictor

P = Predictor("exact", 0, (), "oracle: v_hat = v (the rows with v(t) exactly known)")
