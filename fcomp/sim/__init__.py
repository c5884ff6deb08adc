"""One closed-loop simulation of Figure 1: the paper's blocks (blocks/), the compiled
kernels of the plain and event-located methods (kernel, events), the packing of parameters
into the kernels' arrays (packing), the Python entry point (simulate), step-response
metrics (metrics) and the compile-once warm-up (warm). Imports fcomp.model, never above."""
