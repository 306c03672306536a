"""The Python API: one function per step, each returning frozen dataclasses.

    design = load_design("my.toml")          # or default_design()
    geometry = profile(design)               # ToothGeometry (raises NotAToothError)
    points = conjugate(design)               # ConjugatePoints, branches 1-6, real/inside
    m = metrics(design, points)              # Metrics: T, T_ave and the others
    best = optimize(design, seed=1)          # OptimizationResult
    sens = sensitivity(design.with_tooth(design.tooth.with_vector(best.x)))
"""

from __future__ import annotations

from hd_cad.io.design_file import load_default_design, load_design
from hd_cad.model.conjugate import ConjugatePoints, solve
from hd_cad.design import Design
from hd_cad.model.metrics import Metrics, dual_conjugate_metrics
from hd_cad.optimize.optimizers import OptimizationResult, optimize
from hd_cad.model.profile import ToothGeometry, tooth_geometry
from hd_cad.optimize.sensitivity import SensitivityResult, sensitivity

__all__ = ["load_design", "default_design", "profile", "conjugate", "metrics", "optimize",
           "sensitivity", "optimized_design", "Design", "ToothGeometry", "ConjugatePoints",
           "Metrics", "OptimizationResult", "SensitivityResult"]


def default_design() -> Design:
    """The built-in paper design (templates/designs/paper_case.toml)."""
    return load_default_design()


def profile(design: Design) -> ToothGeometry:
    """The derived DCA tooth geometry of the design's six variables."""
    return tooth_geometry(design.gear, design.tooth)


def conjugate(design: Design) -> ConjugatePoints:
    """Every conjugate point of the design's flank, numbered and classified."""
    return solve(design)


def branch_arrays(points: ConjugatePoints, branch: int) -> dict:
    """One branch as arrays ``x, y`` (mm), ``phi`` (rad), ``real`` ordered by s."""
    b = points.select(branch)
    return dict(x=b.x2_mm, y=b.y2_mm, phi=b.phi_rad, real=b.real)


def metrics(design: Design, points: ConjugatePoints | None = None) -> Metrics:
    """T, T_ave and the polynomial-free metrics of profiles 2 and 5."""
    points = conjugate(design) if points is None else points
    o = design.objective
    return dual_conjugate_metrics(branch_arrays(points, 2), branch_arrays(points, 5),
                                  degree=o.degree, n_points=o.n_points,
                                  gap_tolerance_mm=o.gap_tolerance_mm)


def optimized_design(design: Design, result: OptimizationResult) -> Design:
    """The input design with the optimum's tooth."""
    return design.with_tooth(design.tooth.with_vector(result.x))
