"""Optimising the six tooth variables (GA, DE, NSGA-II), fanning evaluations out, and the
single-parameter sensitivity study."""

from hd_cad.optimize.optimizers import OptimizationResult, optimize

__all__ = ["OptimizationResult", "optimize"]
