"""Shared fixtures."""

import numpy as np
import pytest

from drake_push.model.shapes import Ellipse
from drake_push.scenario import load_scenario, replace

PAPER_SCENARIOS = ["paper_bspline_3", "paper_bspline_2", "paper_polynomial_3", "paper_diagonal_2"]


@pytest.fixture
def ellipse():
    return Ellipse(0.25, 0.10)


@pytest.fixture
def rng():
    return np.random.default_rng(1234)


@pytest.fixture
def small_scenario():
    """paper_bspline_3 on a coarse grid (fast to optimise), with the paper's orientation
    weight 1 (with the default q_position a^2, SNOPT from the baseline was measured to end
    in a local optimum 8 % above the plain transcription's at N = 20)."""
    return replace(load_scenario("paper_bspline_3"), optimizer={"knots": 20, "q_orientation": 1.0})
