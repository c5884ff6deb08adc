"""The blocks of the paper's Figure 1, each a small compiled function of scalars.

Each module owns one block: friction on the mass, the reference, the Smith-predictor
controllers, the friction observer, the velocity predictor and the delay line. The kernel
(fcomp.sim.kernel) wires them into the closed loop. Every function here runs compiled (numba)
and, with NUMBA_DISABLE_JIT=1, as plain Python.
"""
