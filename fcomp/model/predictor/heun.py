"""Heun's predictor, eqs. (24)-(25): the Euler prediction v^j = v_o + T_d D v_o is
differentiated through its own L(s), and v_hat = v_o + T_d/2 (D v_o + D v^j). The kernels
wire it literally (fcomp.sim.blocks.predictor); its one coefficient only sets its order,
the kernel reads T_d itself."""

from fcomp.model.predictor._spec import Predictor


def coefficients(T_d, coeffs):
    """One filter of the general structure (D v_o); its value is not used."""
    return (T_d,)


P = Predictor("heun", 4, ("N",), "eqs. (24)-(25): the Euler prediction's derivative "
                                 "through its own L(s)", coefficients)
