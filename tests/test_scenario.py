import math

import pytest

from drake_push.errors import ConfigError
from drake_push.scenario import dump_scenario, load_scenario, replace, scenario_names
from drake_push.tasks import make_task

from .conftest import PAPER_SCENARIOS


def test_shipped_scenarios_load_and_round_trip():
    assert set(PAPER_SCENARIOS) <= set(scenario_names())
    for name in PAPER_SCENARIOS:
        s = load_scenario(name)
        assert s.name == name
        again = load_scenario(data=dump_scenario(s))
        assert again == s


def test_unknown_key_is_named():
    with pytest.raises(ConfigError, match="bogus"):
        load_scenario(data="object: {bogus: 1.0}")


def test_wrong_type_is_named():
    with pytest.raises(ConfigError, match="mass"):
        load_scenario(data="object: {mass: heavy}")


@pytest.mark.parametrize(
    "section,values,field",
    [
        ("object", {"semi_axis_a": 0.0}, "object.semi_axis_a"),
        ("object", {"semi_axis_b": -0.1}, "object.semi_axis_b"),
        ("object", {"mass": 0.0}, "object.mass"),
        ("object", {"inertia": -1.0}, "object.inertia"),
        ("robots", {"radius": 0.0}, "robots.radius"),
        ("robots", {"count": 0}, "robots.count"),
        ("friction", {"robot_object": -0.2}, "friction.robot_object"),
        ("friction", {"object_floor": -0.6}, "friction.object_floor"),
        ("task", {"points": []}, "task.points"),
        ("task", {"points": [[0.0, 0.0], [math.nan, 1.0]]}, "task.points[1]"),
        ("task", {"duration": 0.0}, "task.duration"),
        ("optimizer", {"solver": "cplex"}, "optimizer.solver"),
        ("optimizer", {"knots": 1}, "optimizer.knots"),
        ("optimizer", {"gap_constraint": "none"}, "optimizer.gap_constraint"),
        ("controller", {"differential_law": "magic"}, "controller.differential_law"),
        ("controller", {"robot_feedforward": "model"}, "controller.robot_feedforward"),
        ("controller", {"allocator_weight": "torque"}, "controller.allocator_weight"),
        ("controller", {"holonomic_places": "rolling"}, "controller.holonomic_places"),
        (
            "controller",
            {"differential_approach_tolerance": 0.0},
            "controller.differential_approach_tolerance",
        ),
        ("plant", {"wheel_turn_damping": -1.0}, "plant.wheel_turn_damping"),
    ],
)
def test_out_of_range_values_name_the_field(section, values, field):
    s = load_scenario("paper_bspline_3")
    with pytest.raises(ConfigError) as info:
        replace(s, **{section: values})
    assert info.value.field == field
    assert "must" in str(info.value) or "needs" in str(info.value)


def test_nan_in_yaml_is_rejected():
    with pytest.raises(ConfigError, match=r"task\.points"):
        load_scenario(data="task: {kind: bspline, points: [[0, 0], [.nan, 1]]}")


def test_unknown_scenario_name_lists_known_ones():
    with pytest.raises(ConfigError, match="paper_bspline_3"):
        load_scenario("no_such_scenario")


@pytest.mark.parametrize("name", PAPER_SCENARIOS)
def test_tasks_are_finite_and_start_along_plus_y(name):
    task = make_task(load_scenario(name).task)
    _, V = task.sample([0.0, 0.01 * task.duration, task.duration])
    assert abs(V[1, 0]) < 0.3 * abs(V[1, 1]) and V[1, 1] > 0  # leaves along +y
    assert 0.02 < task.mean_speed() < 0.06  # well below the e-puck's 0.13 m/s
    assert task.path_length() > 1.0


def test_an_empty_scenario_file_says_so(tmp_path):
    path = tmp_path / "empty.yaml"
    path.write_text("")
    with pytest.raises(ConfigError, match="is empty") as info:
        load_scenario(str(path))
    assert info.value.field == "scenario"


@pytest.mark.parametrize(("text", "fix"), [("1.0e7", "1.0e+7"), ("1e7", "1.0e+7"), ("2.5E-3", "")])
def test_an_unsigned_exponent_is_explained(text, fix):
    """YAML 1.1 reads 1.0e7 as text; the message says what to type. 2.5E-3 is a number."""
    data = f"task: {{kind: piecewise_linear, duration: {text}, points: [[0, 0], [0, 1]]}}"
    if not fix:
        assert load_scenario(data=data).task.duration == pytest.approx(2.5e-3)
        return
    with pytest.raises(ConfigError, match=r"task\.duration") as info:
        load_scenario(data=data)
    assert f"write {fix}" in str(info.value)


TASK = "task: {kind: piecewise_linear, duration: 30, points: [[0, 0], [0, 1]]}\n"
BOX = TASK + "object: {shape: rectangle, size: [0.6, 0.4], mass: 0.4, inertia: null}\n"


def test_shapes_load_and_the_lamina_inertia_is_the_default_of_null():
    from drake_push.model.shape_factory import make_shape
    from drake_push.scenario import object_inertia

    s = load_scenario(data=BOX)
    assert object_inertia(s.object) == pytest.approx(0.4 * (0.6**2 + 0.4**2) / 12, rel=1e-14)
    assert load_scenario(data=dump_scenario(s)) == s
    tri = load_scenario(
        data=TASK + "object: {shape: polygon, vertices: [[0, 0], [0.4, 0.05], [0.1, 0.3]], "
        "corner_radius: 0.02}"
    )
    assert make_shape(tri.object).corner_radius == 0.02
    # every ellipse file is unchanged: the default shape is the ellipse, inertia 0.0072
    assert load_scenario(data=TASK + "object: {semi_axis_a: 0.3}").object.shape == "ellipse"
    assert object_inertia(load_scenario("paper_bspline_3").object) == 0.0072


@pytest.mark.parametrize(
    "text,field,words",
    [
        ("{shape: disc}", "object.shape", "ellipse, rectangle, polygon"),
        ("{shape: rectangle}", "object.size", "[length, width] > 0"),
        ("{shape: rectangle, size: [0.6, -0.4]}", "object.size", "> 0"),
        (
            "{shape: rectangle, size: [0.6, 0.4], corner_radius: 0.25}",
            "object.corner_radius",
            "[0, 0.2)",
        ),
        (
            "{shape: rectangle, size: [0.6, 0.4], corner_radius: -0.01}",
            "object.corner_radius",
            ">= 0",
        ),
        (
            "{shape: polygon, vertices: [[0, 0], [0.1, 0.3], [0.4, 0.05]]}",
            "object.vertices",
            "counter-clockwise",
        ),
        (
            "{shape: polygon, vertices: [[0, 0], [0.4, 0], [0.1, 0.1], [0.4, 0.4], [0, 0.4]]}",
            "object.vertices",
            "convex",
        ),
        ("{shape: polygon, vertices: [[0, 0], [0.4, 0]]}", "object.vertices", "at least 3"),
        ("{shape: polygon, vertices: [[0, 0], [0.4], [0, 0.4]]}", "object.vertices[1]", "[x, y]"),
        (
            "{shape: polygon, vertices: [[0, 0], [0.4, 0], [0, 0.4]], corner_radius: 0.2}",
            "object.corner_radius",
            "must be in [0,",
        ),
    ],
)
def test_bad_shapes_name_the_field_and_range(text, field, words):
    with pytest.raises(ConfigError) as info:
        load_scenario(data=TASK + f"object: {text}\n")
    assert info.value.field == field
    assert words in str(info.value)


def test_robots_that_cannot_fit_round_a_small_box_are_refused():
    from drake_push.feasibility import check_feasible

    s = load_scenario(
        data=TASK + "object: {shape: rectangle, size: [0.04, 0.03]}\nrobots: {count: 6}\n"
    )
    with pytest.raises(ConfigError) as info:
        check_feasible(s)
    assert info.value.field == "robots.count"
