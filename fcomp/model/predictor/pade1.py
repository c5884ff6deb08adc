"""The inverse first-order Pade predictor, eq. (28) with n = 1:
v_hat = v_o + (T_d/2) D v_o."""

from fcomp.model.predictor._spec import Predictor


def coefficients(T_d, coeffs):
    """c_1 = T_d/2."""
    return (T_d / 2.0,)


P = Predictor("pade1", 3, ("N",), "inverse 1st-order Pade, eq. (28) n = 1: c1 = T_d/2",
              coefficients)
