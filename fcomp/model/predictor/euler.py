"""Euler's predictor, eq. (23): v_hat = v_o + T_d D v_o."""

from fcomp.model.predictor._spec import Predictor


def coefficients(T_d, coeffs):
    """c_1 = T_d."""
    return (T_d,)


P = Predictor("euler", 2, ("N",), "eq. (23): c1 = T_d", coefficients)
