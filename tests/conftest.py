"""Shared fixtures."""

import signal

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


class PlantRig:
    """The plant alone in a diagram, with a simulator (tests/test_plant.py, test_truth.py)."""

    def __init__(self, scenario, approximation="lagged"):
        from pydrake.systems.analysis import Simulator
        from pydrake.systems.framework import DiagramBuilder

        from drake_push.sim.plant import add_pushing_plant

        self.scenario = scenario
        builder = DiagramBuilder()
        self.h = add_pushing_plant(builder, scenario, discrete_contact_approximation=approximation)
        self.plant = self.h.plant
        self.diagram = builder.Build()
        self.sim = Simulator(self.diagram)
        self.ctx = self.sim.get_mutable_context()
        self.pc = self.plant.GetMyMutableContextFromRoot(self.ctx)
        self.dt = scenario.plant.time_step

    def settle(self, pose):
        """Sets the object flat at its hydroelastic equilibrium depth ``m g / (E A / slab)``
        (the true mass: the nominal one unless the scenario's truth says otherwise)."""
        from pydrake.math import RigidTransform, RotationMatrix

        from drake_push.scenario import true_parameters
        from drake_push.sim.plant import GRAVITY, floor_vertical_stiffness

        depth = true_parameters(self.scenario).mass * GRAVITY
        depth /= floor_vertical_stiffness(self.scenario)
        z = self.scenario.object.height / 2 - depth
        X = RigidTransform(RotationMatrix.MakeZRotation(pose[2]), [*pose[:2], z])
        self.plant.SetFreeBodyPose(self.pc, self.h.object_body, X)

    def step(self, n=1):
        self.sim.AdvanceTo(self.ctx.get_time() + n * self.dt)


def differential_controller(law, theta, *, kv=0.02, control_point=0.01, places="shared"):
    """A RobotController for differential robots on the paper's ellipse (0.5 x 0.2 m,
    5 cm robots) at contact angles ``theta`` [rad] under ``law`` (and law twist's
    ``places``), and its contacts."""
    from drake_push.systems.robot_controller import RobotController

    shape = Ellipse(0.5, 0.2)
    contacts = shape.contact(np.asarray(theta, dtype=float), 0.05)
    controller = RobotController(
        contacts,
        period=1 / 128,
        kp=0.5,
        kv=kv,
        max_speed=10.0,
        standoff=0.1,
        headings=True,
        law=law,
        control_point=control_point,
        friction=0.2,
        object_shape=shape,
        places=places,
    )
    return controller, contacts


def default_sigint():
    """``preexec_fn`` for a child that must take Ctrl-C: SIGINT back to its default, so
    that Python installs its handler even where pytest runs with SIGINT ignored (a
    shell's background job inherits that, and the child then ignores the test's SIGINT)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
