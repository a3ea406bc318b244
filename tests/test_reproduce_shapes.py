"""reproduce's figure of the box and polygon runs (synthetic logs: no simulation)."""

from types import SimpleNamespace

import numpy as np

from drake_push.reproduce import SHAPES, _experiments, _shapes_figure
from drake_push.scenario import load_scenario


def test_reproduce_runs_the_shape_scenarios_and_draws_them(tmp_path):
    keys = [r.key for r in _experiments()]
    assert {name for name, _ in SHAPES} <= set(keys)
    t = np.linspace(0, 1, 5)
    pose = np.column_stack([t, t, 0.1 * t])
    runs = {
        name: SimpleNamespace(
            scenario=load_scenario(name),
            result=SimpleNamespace(
                logs={"true_pose": pose, "desired_pose": pose},
                metrics={"rms_position_error_m": 0.001},
            ),
        )
        for name, _ in SHAPES
    }
    assert _shapes_figure(runs, tmp_path) == "shapes.png"
    assert (tmp_path / "shapes.png").stat().st_size > 10_000
