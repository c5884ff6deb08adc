"""Smith-predictor-based hierarchical controllers in the time domain, eqs. (49)-(66).

Velocity loop (Figure 4). The gain M is moved into the controller so that the model is
P_0(s) = 1/s (eq. 48). The internal controller C_0v acts on

    e_v = v_ref - v_o - (v_m - v_m(t - T_d))

where v_m = u_0/s is the model velocity and v_m(t - T_d) its delayed copy. With
C_0v = K_v (eq. 55) this is C_v of eq. (56); with C_0v = 2K_v + K_v^2/s (eq. 58), eq. (59).

Position loop (Figure 5). Eq. (62) writes C_p = C_0p / (1 + C_0p (1 - T_0v e^{-T_d s})/s):
the internal controller C_0p acts on

    e_p = r_f - x_o - (x_m1 - x_m2(t - T_d))

where x_m1 = v_ref/s and x_m2 = T_0v(s) v_ref/s is the delay-free model of the velocity loop
followed by an integrator. C_0p = K_p gives eq. (63), C_0p = 2K_p + K_p^2/s gives eq. (66).
With a perfect model and no friction, x(t) is the delay-free response and x_o = x(t - T_d).
"""

from __future__ import annotations

from fcomp.sim.jit import njit
from fcomp.model.registry import CONTROLLER

STEP_FORM = CONTROLLER["step"]


@njit
def internal_controller(form: int, K: float, e: float, integral: float) -> float:
    """C_0(s) applied to e: K*e (eqs. 55, 61) or 2K*e + K^2*integral(e) (eqs. 58, 64)."""
    if form == STEP_FORM:
        return K * e
    return 2.0 * K * e + K * K * integral


@njit
def smith_position(form: int, Kp: float, r_f: float, x_o: float, x_m1: float,
                   x_m2_delayed: float, integral: float):
    """Position controller, eq. (62)/(65): returns (v_ref, e_p); d x_m1/dt = v_ref and
    d integral/dt = e_p."""
    e_p = r_f - x_o - (x_m1 - x_m2_delayed)
    return internal_controller(form, Kp, e_p, integral), e_p


@njit
def velocity_model_rate(form: int, Kv: float, v_ref: float, v_mp: float, integral: float):
    """The delay-free velocity loop T_0v(s) inside the position model, eq. (57)/(60):
    returns (d v_mp/dt, d integral/dt)."""
    e = v_ref - v_mp
    return internal_controller(form, Kv, e, integral), e


@njit
def smith_velocity(form: int, Kv: float, v_ref: float, v_o: float, v_m: float,
                   v_m_delayed: float, integral: float):
    """Velocity controller, eq. (56)/(59), before the gain M: returns (u_0, e_v);
    d v_m/dt = u_0 and d integral/dt = e_v. The force command is u_c = M*u_0."""
    e_v = v_ref - v_o - (v_m - v_m_delayed)
    return internal_controller(form, Kv, e_v, integral), e_v
