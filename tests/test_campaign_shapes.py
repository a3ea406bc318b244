"""The campaign generator's outlines: random boxes and convex polygons (generator.shapes)."""

import math

import numpy as np
import pytest

from drake_push.campaign.config import load_campaign
from drake_push.campaign.generator import make_trial, random_polygon
from drake_push.errors import ConfigError
from drake_push.model.polygon import Polygon
from drake_push.model.shape_factory import make_shape
from drake_push.scenario import load_scenario


@pytest.mark.parametrize("corners", range(3, 9))
def test_random_polygons_are_convex_counter_clockwise_and_without_slivers(corners):
    rng = np.random.default_rng(corners)
    for _ in range(20):
        v = np.asarray(random_polygon(0.3, 0.15, rng, corners))
        shape = Polygon(v)  # raises unless convex, counter-clockwise, simple
        assert len(shape.vertices) == corners
        np.testing.assert_allclose((v[:, 0] / 0.3) ** 2 + (v[:, 1] / 0.15) ** 2, 1.0)
        phi = np.unwrap(np.arctan2(v[:, 1] / 0.15, v[:, 0] / 0.3))
        gaps = np.diff(np.append(phi, phi[0] + 2 * math.pi))
        even = 2 * math.pi / corners
        assert gaps.min() >= 0.5 * even - 1e-12 and gaps.max() <= 1.6 * even + 1e-12


def test_random_shapes_differential_draws_random_shapes_trials_for_e_puck_robots():
    """The same task, outline, friction and team size as random_shapes' trial i; only
    the robots (the base scenario's e-puck drive) differ."""
    holo, diff = load_campaign("random_shapes"), load_campaign("random_shapes_differential")
    assert (diff.seed, diff.trials) == (holo.seed, holo.trials)
    base_h, base_d = load_scenario(holo.base_scenario), load_scenario(diff.base_scenario)
    assert base_d.robots.drive == "differential" and base_h.robots.drive == "holonomic"
    for i in range(12):
        s_h, drawn_h = make_trial(holo, base_h, i)
        s_d, drawn_d = make_trial(diff, base_d, i)
        assert drawn_d == drawn_h
        assert (s_d.object, s_d.task, s_d.friction) == (s_h.object, s_h.task, s_h.friction)
        assert s_d.robots.count == s_h.robots.count and s_d.robots.drive == "differential"


def test_random_shapes_draws_all_three_outlines_with_their_lamina_inertia():
    c = load_campaign("random_shapes")
    assert c.trials >= 100
    base = load_scenario(c.base_scenario)
    kinds = set()
    for i in range(30):
        s, drawn = make_trial(c, base, i)
        o = s.object
        kinds.add(o.shape)
        assert drawn["shape"] == o.shape
        a, b = drawn["semi_axis_a_m"], drawn["semi_axis_b_m"]
        assert 0.15 <= b <= a <= 0.30
        if o.shape == "rectangle":
            assert o.size == [2 * a, 2 * b]
        if o.shape == "polygon":
            assert 3 <= len(o.vertices) <= 8 and drawn["polygon_corners"] == len(o.vertices)
        if o.shape != "ellipse":
            assert o.inertia == pytest.approx(make_shape(o).lamina_inertia(o.mass), rel=1e-14)
        else:
            assert o.inertia == pytest.approx(o.mass * (a**2 + b**2) / 4, rel=1e-14)
    assert kinds == {"ellipse", "rectangle", "polygon"}


def test_an_ellipse_campaign_draws_what_it_always_drew():
    """random_tasks trial 0 as drawn before outlines existed (measured at the commit
    before them; the shapes draw comes last)."""
    c = load_campaign("random_tasks")
    s, drawn = make_trial(c, load_scenario(c.base_scenario), 0)
    assert s.object.shape == "ellipse" and "shape" not in drawn
    assert drawn["semi_axis_a_m"] == 0.1950249427366838
    assert drawn["semi_axis_b_m"] == 0.18378107849858877


def test_unknown_generator_shapes_are_refused():
    text = "name: x\nbase_scenario: paper_bspline_3\ngenerator: {enabled: true, shapes: [disc]}\n"
    with pytest.raises(ConfigError, match=r"generator\.shapes"):
        load_campaign(data=text)


def test_the_report_breaks_the_results_down_by_outline():
    from drake_push.campaign.report import _markdown, summarise

    def record(i, shape, rms, success):
        return {
            "trial": i,
            "failure": None if success else "diverged",
            "success": success,
            "trackable": True,
            "drawn": {"shape": shape},
            "metrics": {"rms_position_error_m": rms, "sim_time_s": 10.0},
        }

    records = [
        record(0, "rectangle", 0.001, True),
        record(1, "rectangle", 0.003, True),
        record(2, "polygon", 0.05, False),
        record(3, "ellipse", 0.002, True),
    ]
    c = load_campaign("random_shapes")
    s = summarise(c, records, wall_time_s=1.0, workers=1, engine="local", ran_now={0, 1, 2, 3})
    assert s["by_shape"]["rectangle"] == {
        "run": 2,
        "succeeded": 2,
        "success_rate": 1.0,
        "rms_median_m": pytest.approx(0.002),
        "rms_p90_m": pytest.approx(0.0028),
    }
    assert s["by_shape"]["polygon"]["success_rate"] == 0.0
    text = _markdown(s, records, c, [])
    assert "| rectangle | 2 | 2 | 100.0 % | 0.20 / 0.28 |" in text
    # a campaign without outlines keeps its summary
    for r in records:
        r["drawn"] = {}
    assert "by_shape" not in summarise(
        c, records, wall_time_s=1.0, workers=1, engine="local", ran_now=set()
    )
