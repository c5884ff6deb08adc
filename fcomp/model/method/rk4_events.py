"""RK4 between switching instants that are located and stepped to: sticking as a mode, the
compensation's sign and the projection's bounds as modes, the delayed signals' kinks as
breakpoints, the bristle state as in rk4_lugre_exp (fcomp/sim/events.py). Both paper tables
use it."""

from fcomp.model.method._spec import Method

METHOD = Method("rk4_events", 2, (), "RK4 between located switching instants (fcomp.sim.events)",
                kernel="rk4_events", exact_bristle=True, locates_events=True)
