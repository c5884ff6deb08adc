"""The model as the paper states it: the registered names of every block and method
(registry), the validated parameters with Table 1's defaults (params), which parameters
act in which configuration (relevance), the published tables (paper) and the parameters as
a user reads them (catalog). Imports nothing of fcomp but fcomp.errors."""
