"""Classical RK4 over the whole state, the paper's Simulink ode4: the friction laws and the
signs are integrated as they are, their switches inside a step."""

from fcomp.model.method._spec import Method

METHOD = Method("rk4", 0, (), "classical RK4 over the whole state (Simulink's ode4)",
                kernel="rk4", exact_bristle=False, locates_events=False)
