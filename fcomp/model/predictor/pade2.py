"""The second-order predictor of eq. (31) with n = 2 (the Maclaurin series of e^{s T_d}):
v_hat = v_o + T_d D v_o + (T_d^2/2) D^2 v_o."""

from fcomp.model.predictor._spec import Predictor


def coefficients(T_d, coeffs):
    """c = [T_d, T_d^2/2]."""
    return (T_d, T_d**2 / 2.0)


P = Predictor("pade2", 5, ("N",), "eq. (31) n = 2 (Maclaurin): c = [T_d, T_d^2/2]",
              coefficients)
