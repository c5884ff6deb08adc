"""RK4 with the bristle state advanced by its exact exponential solution over the step, the
velocity held: the stiff bristles of LuGre, eq. (68), then allow a much longer step than
plain RK4's (docs/performance.md, section 1). Run by the rk4 kernel, which branches on its
code."""

from fcomp.model.method._spec import Method

METHOD = Method("rk4_lugre_exp", 1, (), "RK4, the bristle state by its exact exponential step",
                kernel="rk4", exact_bristle=True, locates_events=False)
