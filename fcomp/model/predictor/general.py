"""The general structure of Figure 3 with the user's coefficients c_1..c_n
(predictor.coeffs): v_hat = v_o + sum_j c_j D^j v_o."""

from fcomp.model.predictor._spec import Predictor


def coefficients(T_d, coeffs):
    """predictor.coeffs, as given."""
    return tuple(coeffs)


P = Predictor("general", 7, ("N", "coeffs"), "user coefficients c_1..c_n (Figure 3)",
              coefficients)
