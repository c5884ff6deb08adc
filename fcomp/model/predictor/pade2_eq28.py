"""The inverse second-order Pade predictor, eq. (28) with n = 2:
v_hat = v_o + (T_d/2) D v_o + (T_d^2/12) D^2 v_o."""

from fcomp.model.predictor._spec import Predictor


def coefficients(T_d, coeffs):
    """c = [T_d/2, T_d^2/12]."""
    return (T_d / 2.0, T_d**2 / 12.0)


P = Predictor("pade2_eq28", 6, ("N",), "eq. (28) n = 2: c = [T_d/2, T_d^2/12]", coefficients)
