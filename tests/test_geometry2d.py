"""Reversing primitives and loops: the same curve traced backwards."""

from __future__ import annotations

import numpy as np
import pytest

from hd_cad.design import Design
from hd_cad.sections.primitives import Arc, BSpline, Line, Loop


def test_each_primitive_reversed_samples_backwards():
    prims = [Line((0.0, 0.0), (1.0, 2.0)), Arc((0.5, -1.0), 2.0, 0.3, -1.1),
             BSpline(((0, 0), (1, 2), (2, -1), (3, 1), (4, 0)),
                     (0, 0, 0, 0, 0.4, 1, 1, 1, 1), 3)]
    for p in prims:
        np.testing.assert_allclose(p.reversed().sample(50), p.sample(50)[::-1], atol=1e-12)
        assert p.reversed().green_x_dy() == pytest.approx(-p.green_x_dy(), abs=1e-12)


def test_reversed_loop_is_closed_with_negated_area():
    from hd_cad.sections.cam import cam_outline

    loop = cam_outline(Design(), 8.0).section.outer
    back = loop.reversed()
    assert isinstance(back, Loop) and back.max_gap() < 1e-9
    assert back.signed_area() == pytest.approx(-loop.signed_area(), rel=1e-12)
