"""Shared pytest fixtures (keep minimal)."""

import pytest

from hd_cad.io.design_file import load_default_design
from hd_cad.design import Design


@pytest.fixture
def paper_design() -> Design:
    """The packaged paper-case design (templates/designs/paper_case.toml)."""
    return load_default_design()
