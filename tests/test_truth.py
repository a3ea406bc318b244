"""The true plant (SPEC section 10): true mass, inertia, centre of mass and friction, a
patch floor, and the pose-sensing faults (delay, lower rate).

Floor forces are measured from the plant's contact results in a steady push (one robot
at the object's -x apex, commanded at 0.06 m/s, 5 ms steps), as in ``tests/test_plant.py``.
"""

import math

import numpy as np
import pytest
from pydrake.multibody.math import SpatialVelocity
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from drake_push.diagram import build_diagram
from drake_push.errors import ConfigError
from drake_push.planning.contact_optimizer import baseline_theta
from drake_push.scenario import FloorPatchesConfig, load_scenario, replace, true_parameters
from drake_push.sim.floor import (
    MAX_FLOOR_PATCHES,
    floor_friction_at,
    floor_patch_grid,
    patch_friction,
    patch_geometry_friction,
    patch_index,
)
from drake_push.sim.plant import (
    GRAVITY,
    floor_vertical_stiffness,
    geometry_friction,
    set_initial_state,
)
from drake_push.simulate import PushingSimulation
from drake_push.systems.estimator import ObjectStateEstimator
from drake_push.systems.sensor_faults import PoseSensorFaults, pose_fault_ticks

from .conftest import PlantRig

A, B, H, M, MU_F = 0.25, 0.10, 0.05, 0.3, 0.6  # the SPEC object [m, m, m, kg, -]
R = 0.05  # robot radius [m]

# One robot, the SPEC object, a 1 m straight task (it only sets the patch floor's extent).
ONE_ROBOT = f"""
name: truth_one_robot
object: {{semi_axis_a: {A}, semi_axis_b: {B}, height: {H}, mass: {M}, inertia: 0.0072}}
robots: {{count: 1, radius: {R}, max_speed: 0.13}}
friction: {{object_floor: {MU_F}, robot_object: 0.2}}
task: {{kind: piecewise_linear, duration: 10.0, points: [[0.0, 0.0], [1.0, 0.0]]}}
plant: {{time_step: 0.005, mesh_rings: 2}}
"""

# Three robots at fixed contact angles, for whole-diagram (sensing) tests.
THREE_ROBOTS = f"""
name: truth_three_robots
object: {{semi_axis_a: {A}, semi_axis_b: {B}, height: {H}, mass: {M}, inertia: 0.0072}}
robots: {{count: 3, radius: {R}, max_speed: 0.13}}
task: {{kind: piecewise_linear, duration: 10.0, points: [[0.0, 0.0], [0.3, 0.0]]}}
baseline_theta: [5.497787143782138, 4.71238898038469, 3.9269908169872414]
plant: {{time_step: 0.0078125, mesh_rings: 2}}
"""


def _one_robot(**sections):
    scenario = load_scenario(data=ONE_ROBOT)
    return replace(scenario, **sections) if sections else scenario


def _patches(**kwargs) -> FloorPatchesConfig:
    return FloorPatchesConfig(**kwargs)


class _Rig(PlantRig):
    """The plant alone in a diagram, with a simulator (cf. tests/test_plant.py)."""

    def place(self, pose, robots):
        """Object at rest at its equilibrium depth ``m_true g / (E A / slab)``, flat."""
        set_initial_state(self.plant, self.pc, self.h, pose, robots)
        self.settle(pose)
        self.sim.Initialize()

    def command(self, velocities):
        for instance, v in zip(self.h.robot_instances, velocities, strict=True):
            self.plant.get_desired_state_input_port(instance).FixValue(self.pc, [0.0, 0.0, *v])

    def floor_force(self) -> np.ndarray:
        """The floor's contact force on the object, W [N] (hydroelastic and point)."""
        results = self.plant.get_contact_results_output_port().Eval(self.pc)
        floor = set(self.h.floor_geometries)
        total = np.zeros(3)
        for k in range(results.num_hydroelastic_contacts()):
            info = results.hydroelastic_contact_info(k)
            f = info.F_Ac_W().translational()  # on the body of geometry M
            surface = info.contact_surface()
            if surface.id_M() in floor:
                total -= f
            elif surface.id_N() in floor:
                total += f
        for k in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(k)
            pair = info.point_pair()
            if pair.id_A in floor:  # force on body B (the object)
                total += info.contact_force()
            elif pair.id_B in floor:
                total -= info.contact_force()
        return total

    def floor_contacts(self) -> int:
        """The number of hydroelastic floor contact surfaces (one per patch touched)."""
        results = self.plant.get_contact_results_output_port().Eval(self.pc)
        floor = set(self.h.floor_geometries)
        surfaces = [
            results.hydroelastic_contact_info(k).contact_surface()
            for k in range(results.num_hydroelastic_contacts())
        ]
        return sum(s.id_M() in floor or s.id_N() in floor for s in surfaces)


def _steady_push_floor_force(scenario, centre=(0.0, 0.0), steps=20):
    """Mean floor friction force (horizontal magnitude) [N] on the object pushed along +x
    by one robot at its -x apex, over ``steps`` steps after 1 s; and the rig. (The first
    ~0.5 s carry a transient: the push pitches the object and the robot's friction briefly
    carries some of its weight, up to 1 % at 0.3 s; at 1 s it is below 0.05 %.)"""
    rig = _Rig(scenario)
    x, y = centre
    rig.place([x, y, 0.0], [[x - A - R - 1e-4, y]])
    rig.command([[0.06, 0.0]])
    rig.sim.AdvanceTo(1.0)
    forces = []
    for _ in range(steps):
        rig.step()
        forces.append(np.hypot(*rig.floor_force()[:2]))
    return float(np.mean(forces)), rig


# ------------------------------------------------------------------- truth = nominal


def _plant_summary(scenario):
    rig = _Rig(scenario)
    inspector = rig.h.scene_graph.model_inspector()
    frictions = []
    for gid in inspector.GetAllGeometryIds():
        props = inspector.GetProximityProperties(gid)
        if props is not None:
            c = props.GetProperty("material", "coulomb_friction")
            frictions.append((inspector.GetName(gid), c.static_friction()))
    inertia = rig.h.object_body.default_spatial_inertia()
    rig.place([0.01, 0.02, 0.3], [[0.01 - A - R - 1e-4, 0.02]])
    rig.command([[0.08, 0.01]])
    rig.sim.AdvanceTo(0.25)
    return {
        "geometries": inspector.num_geometries(),
        "frictions": sorted(frictions),
        "mass": inertia.get_mass(),
        "com": inertia.get_com().tolist(),
        "inertia": inertia.CalcRotationalInertia().CopyToFullMatrix3().tolist(),
        "state": rig.plant.GetPositionsAndVelocities(rig.pc).tolist(),
    }


@pytest.mark.parametrize("contact_model", ["hydroelastic_with_fallback", "point"])
def test_truth_equal_to_nominal_builds_the_identical_plant(contact_model):
    nominal = _one_robot(
        plant={"time_step": 0.005, "mesh_rings": 2, "contact_model": contact_model}
    )
    explicit = replace(
        nominal,
        truth={"mass": M, "inertia": 0.0072, "object_floor": MU_F, "robot_object": 0.2},
    )
    a, b = _plant_summary(nominal), _plant_summary(explicit)
    assert a == b  # bit for bit, including 0.25 s of pushing
    assert a["geometries"] == (5 if contact_model != "point" else 5 + 2 * 16)
    assert a["mass"] == M and a["com"] == [0.0, 0.0, 0.0]
    heavier = _plant_summary(replace(nominal, truth={"mass": 1.2 * M}))
    assert heavier["mass"] == pytest.approx(1.2 * M) and heavier["state"] != a["state"]


# ----------------------------------------------------------------- mass and friction


def test_a_heavier_true_object_slides_with_proportionally_more_floor_friction():
    """Measured: nominal +0.030 %, 20 % heavier +0.036 % of mu_f m g."""
    nominal = _one_robot()
    heavier = replace(nominal, truth={"mass": 1.2 * M})
    f_nominal, _ = _steady_push_floor_force(nominal)
    f_heavier, _ = _steady_push_floor_force(heavier)
    assert f_nominal == pytest.approx(MU_F * M * GRAVITY, rel=3e-3)
    assert f_heavier == pytest.approx(MU_F * 1.2 * M * GRAVITY, rel=3e-3)
    assert heavier.object.mass == M  # what the controller believes is unchanged


def _friction(rig, geometry) -> float:
    """A geometry's own (per-geometry) Coulomb coefficient in the rig's scene graph."""
    properties = rig.h.scene_graph.model_inspector().GetProximityProperties(geometry)
    return properties.GetProperty("material", "coulomb_friction").static_friction()


def test_true_friction_sets_the_floor_and_robot_pairs():
    scenario = _one_robot(truth={"object_floor": 0.45, "robot_object": 0.3})
    force, rig = _steady_push_floor_force(scenario)
    assert force == pytest.approx(0.45 * M * GRAVITY, rel=3e-3)
    assert scenario.friction.object_floor == MU_F  # nominal unchanged
    # Drake's pairs: the robot-object pair gets the true 0.3.
    m_r, m_o = _friction(rig, rig.h.robot_geometries[0]), _friction(rig, rig.h.object_geometry)
    assert 2 * m_r * m_o / (m_r + m_o) == pytest.approx(0.3)
    assert geometry_friction(0.45, 0.3) == pytest.approx((0.45, 0.45, m_r))


@pytest.mark.parametrize("patches", [False, True])
def test_a_robot_pair_beyond_twice_the_floor_pair_is_reached(patches):
    """robot-object 0.5 on an object-floor 0.2 (past twice it), uniform or on a patch
    floor: every pair the plant makes combines to the scenario's coefficient."""
    truth = {"object_floor": 0.2, "robot_object": 0.5}
    if patches:
        truth["floor_patches"] = _patches(size=0.5, spread=0.25, seed=3)
    scenario = _one_robot(truth=truth)
    rig = _Rig(scenario)

    def pair(g1, g2):
        mu1, mu2 = _friction(rig, g1), _friction(rig, g2)
        return 2 * mu1 * mu2 / (mu1 + mu2)

    obj = rig.h.object_geometry
    assert pair(rig.h.robot_geometries[0], obj) == pytest.approx(0.5, rel=1e-12)
    for gid in rig.h.floor_geometries:
        want = rig.h.floor_patch_friction.get(gid, 0.2)
        assert pair(gid, obj) == pytest.approx(want, rel=1e-12)
    if patches:
        assert len(rig.h.floor_patch_friction) > 1


# ------------------------------------------------------------------------ CoM offset


@pytest.mark.parametrize("contact_model", ["hydroelastic_with_fallback", "point"])
def test_a_com_offset_moves_the_floor_centre_of_pressure_to_it(contact_model):
    """At rest the floor's normal force acts through the CoM: from the floor wrench about
    Bo (the geometric centre), the centre of pressure is (-tau_y, tau_x) / f_z, which
    must be R(yaw) com_offset; 0 for the nominal object."""
    yaw = 0.5
    offsets = {}
    for com in ([0.0, 0.0], [0.04, -0.02]):
        scenario = _one_robot(
            plant={"time_step": 0.005, "mesh_rings": 2, "contact_model": contact_model},
            truth={"com_offset": com},
        )
        rig = _Rig(scenario)
        rig.place([0.3, 0.1, yaw], [[2.0, 0.0]])
        rig.sim.AdvanceTo(0.5)
        port = rig.plant.get_generalized_contact_forces_output_port(rig.h.object_instance)
        tau, f = port.Eval(rig.pc)[:3], port.Eval(rig.pc)[3:]
        assert f[2] == pytest.approx(M * GRAVITY, rel=1e-3)
        offsets[tuple(com)] = np.array([-tau[1], tau[0]]) / f[2]
        # the pose sensor's frame stays at the geometric centre
        X = rig.plant.EvalBodyPoseInWorld(rig.pc, rig.h.object_body)
        np.testing.assert_allclose(X.translation()[:2], [0.3, 0.1], atol=1e-4)
    np.testing.assert_allclose(offsets[(0.0, 0.0)], 0.0, atol=2e-4)
    c, s = math.cos(yaw), math.sin(yaw)
    expected = np.array([c * 0.04 + s * 0.02, s * 0.04 - c * 0.02])
    np.testing.assert_allclose(offsets[(0.04, -0.02)], expected, atol=1e-3)


def test_a_centred_push_turns_an_object_with_its_com_off_the_push_line():
    """CoM at +y: the floor friction, concentrated on the +y side, gives a +z torque
    about the push line through the centre, so the object turns counter-clockwise."""
    yaw_rate = {}
    for cy in (0.0, 0.04):
        scenario = _one_robot(truth={"com_offset": [0.0, cy]})
        rig = _Rig(scenario)
        rig.place([0.0, 0.0, 0.0], [[-A - R - 1e-4, 0.0]])
        rig.command([[0.06, 0.0]])
        rig.sim.AdvanceTo(0.5)
        yaw_rate[cy] = rig.plant.GetVelocities(rig.pc, rig.h.object_instance)[2]
    assert abs(yaw_rate[0.0]) < 1e-4
    assert yaw_rate[0.04] > 1e-3


# --------------------------------------------------------------------- patch floor


def test_patch_friction_is_a_pure_function_of_seed_and_index():
    patches = _patches(size=0.2, spread=0.3, seed=7)
    values = np.array(
        [[patch_friction(MU_F, patches, i, j) for j in range(-5, 5)] for i in range(-5, 5)]
    )
    assert np.all(np.abs(values / MU_F - 1) <= 0.3) and np.std(values) > 0.05 * MU_F
    assert len(np.unique(values)) == values.size  # every patch its own draw
    # the size and the floor's extent do not enter; the seed does
    assert patch_friction(MU_F, _patches(size=1.0, spread=0.3, seed=7), 2, -3) == values[7, 2]
    assert patch_friction(MU_F, _patches(size=0.2, spread=0.3, seed=8), 2, -3) != values[7, 2]
    assert patch_friction(MU_F, _patches(size=0.2, spread=0.0, seed=7), 2, -3) == MU_F
    # the plant uses the same values on a grid that depends on the task's extent
    short = _one_robot(truth={"floor_patches": patches})
    long = replace(short, task={"points": [[-1.0, 0.0], [2.0, 0.5]]})
    grids = []
    for scenario in (short, long):
        rig = _Rig(scenario)
        grids.append(
            {rig.h.floor_patch_index[g]: mu for g, mu in rig.h.floor_patch_friction.items()}
        )
    common = set(grids[0]) & set(grids[1])
    assert len(grids[1]) > len(grids[0]) and common == set(grids[0])
    for i, j in common:
        assert grids[0][i, j] == grids[1][i, j] == patch_friction(MU_F, patches, i, j)
    with pytest.raises(ConfigError, match="seed"):
        patch_friction(MU_F, _patches(size=0.2, seed=-1), 0, 0)


def test_patch_index_and_geometry_friction():
    patches = _patches(size=0.25)
    assert patch_index(patches, [0.1, 0.1]) == (0, 0)
    assert patch_index(patches, [-0.01, 0.26]) == (-1, 1)
    assert patch_index(patches, [0.74, -0.5, 0.0]) == (2, -2)
    for mu_pair in (0.3, 0.6, 1.1):
        mu = patch_geometry_friction(mu_pair, MU_F)
        assert 2 * mu * MU_F / (mu + MU_F) == pytest.approx(mu_pair)
    with pytest.raises(ConfigError, match="floor_patches"):
        patch_geometry_friction(1.2, MU_F)


def test_patch_floor_covers_the_task_and_refuses_too_many_patches():
    scenario = _one_robot(truth={"floor_patches": _patches(size=0.2, spread=0.3)})
    i_range, j_range = floor_patch_grid(scenario)
    # path x in [0, 1], y = 0, grown by 0.25 + 0.1 + 0.15 + 0.25 = 0.75 m
    assert (i_range.start, i_range.stop, j_range.start, j_range.stop) == (-4, 9, -4, 4)
    rig = _Rig(scenario)
    assert len(rig.h.floor_geometries) == 13 * 8 and rig.h.floor_geometry in rig.h.floor_geometries
    fine = replace(scenario, truth={"floor_patches": _patches(size=0.02)})
    assert len(range(-38, 88)) * len(range(-38, 38)) > MAX_FLOOR_PATCHES
    with pytest.raises(ConfigError, match="more than 2500") as info:
        _Rig(fine)
    assert info.value.field == "truth.floor_patches.size"


@pytest.mark.parametrize("contact_model", ["hydroelastic_with_fallback", "hydroelastic", "point"])
def test_robots_never_touch_any_floor_patch(contact_model):
    scenario = _one_robot(
        plant={"time_step": 0.005, "mesh_rings": 2, "contact_model": contact_model},
        truth={"floor_patches": _patches(size=0.4, spread=0.3)},
    )
    rig = _Rig(scenario)
    inspector = rig.h.scene_graph.model_inspector()
    for floor in rig.h.floor_geometries:
        assert all(inspector.CollisionFiltered(r, floor) for r in rig.h.robot_geometries)
        for g in rig.h.object_floor_geometries:
            assert not inspector.CollisionFiltered(g, floor)
        if contact_model == "point":  # only the contact spheres touch the floor
            assert inspector.CollisionFiltered(rig.h.object_geometry, floor)


def test_patch_floor_supports_the_object_like_the_half_space():
    """Same pressure gradient: the object settles to the half space's depth m g / (E A /
    slab) (37.5 um), also straddling four patches at a corner (the body origin, a mesh
    vertex, exactly on the corner)."""
    depths = {}
    cases = [("half", 0.0, (0.4, 0.4)), ("inside", 0.8, (0.4, 0.4)), ("corner", 0.8, (0.0, 0.0))]
    for name, size, centre in cases:
        scenario = _one_robot(truth={"floor_patches": _patches(size=size, spread=0.3)})
        rig = _Rig(scenario)
        rig.place([*centre, 0.2], [[2.0, 0.0]])
        rig.sim.AdvanceTo(0.4)
        z = rig.plant.EvalBodyPoseInWorld(rig.pc, rig.h.object_body).translation()[2]
        depths[name] = H / 2 - z
        if name == "corner":
            assert rig.floor_contacts() == 4
    expected = M * GRAVITY / floor_vertical_stiffness(_one_robot())
    assert depths["half"] == pytest.approx(expected, rel=0.01)
    assert depths["inside"] == pytest.approx(depths["half"], rel=2e-3)
    assert depths["corner"] == pytest.approx(depths["half"], rel=5e-3)


@pytest.mark.parametrize("contact_model", ["hydroelastic_with_fallback", "hydroelastic", "point"])
def test_the_floor_friction_on_a_patch_is_that_patchs_coefficient(contact_model):
    """Object inside patch (0, 0) of 0.8 m patches, pushed along +x: the floor friction
    is patch_friction(0, 0) m g (0.656 m g, 9 % above the nominal). Measured: +0.03 %
    (hydroelastic_with_fallback; the half space gives the same +0.03 %), +0.06 % (strict
    hydroelastic), +0.01 % (point)."""
    patches = _patches(size=0.8, spread=0.5, seed=3)
    scenario = _one_robot(
        plant={"time_step": 0.005, "mesh_rings": 2, "contact_model": contact_model},
        truth={"floor_patches": patches},
    )
    mu = patch_friction(MU_F, patches, 0, 0)
    assert abs(mu / MU_F - 1) > 0.05  # a patch clearly different from the nominal
    assert floor_friction_at(scenario, [0.4, 0.4]) == mu
    force, rig = _steady_push_floor_force(scenario, centre=(0.4, 0.4))
    assert force == pytest.approx(mu * M * GRAVITY, rel=3e-3)
    if contact_model != "point":
        assert rig.floor_contacts() == 1


def test_an_object_straddling_two_patches_meets_their_mean_friction():
    """Centred on the edge x = 0.8 m between patches (0, 0) and (1, 0), sliding freely
    along +y at 0.2 m/s (1 ms steps, no robot): half its area on each, uniform pressure,
    so the floor friction is the mean of the two coefficients times m g. Measured: 0.000 %
    on the first step, then up to +0.16 % as the unequal friction turns the object (5
    steps); the ~40 um low-pressure band along the edge does not show."""
    patches = _patches(size=0.8, spread=0.5, seed=3)
    scenario = _one_robot(
        plant={"time_step": 0.001, "mesh_rings": 2}, truth={"floor_patches": patches}
    )
    mu = [patch_friction(MU_F, patches, i, 0) for i in (0, 1)]
    assert abs(mu[0] - mu[1]) > 0.05
    rig = _Rig(scenario)
    rig.place([0.8, 0.4, 0.0], [[2.0, 0.0]])
    rig.sim.AdvanceTo(0.05)
    rig.plant.SetFreeBodySpatialVelocity(
        rig.pc, rig.h.object_body, SpatialVelocity(np.zeros(3), [0.0, 0.2, 0.0])
    )
    forces = []
    for _ in range(5):
        rig.step()
        forces.append(rig.floor_force()[:2])
    assert rig.floor_contacts() == 2
    forces = np.array(forces)
    assert np.all(forces[:, 1] < 0)
    np.testing.assert_allclose(
        np.hypot(forces[:, 0], forces[:, 1]), np.mean(mu) * M * GRAVITY, rtol=2e-3
    )


# --------------------------------------------------------------------- sensing faults


def test_pose_fault_ticks_round_to_whole_control_ticks():
    c = load_scenario(data=THREE_ROBOTS).controller  # period 1/128 s
    assert pose_fault_ticks(c) == (1, 0)
    assert pose_fault_ticks(replace_controller(c, pose_delay=0.05)) == (1, 6)  # 6.4 ticks
    assert pose_fault_ticks(replace_controller(c, pose_delay=3 / 256)) == (1, 2)  # 1.5: up
    assert pose_fault_ticks(replace_controller(c, pose_delay=0.003)) == (1, 0)
    assert pose_fault_ticks(replace_controller(c, pose_rate=30.0)) == (4, 0)  # 4.27
    assert pose_fault_ticks(replace_controller(c, pose_rate=128.0)) == (1, 0)
    assert pose_fault_ticks(replace_controller(c, pose_rate=10.0, pose_delay=0.1)) == (13, 13)


def replace_controller(controller, **values):
    import dataclasses

    return dataclasses.replace(controller, **values)


@pytest.mark.parametrize(("every", "delay"), [(1, 3), (4, 0), (3, 2)])
def test_pose_sensor_faults_timing(every, delay):
    """Input = [t, 2t, 3t]: the output on tick k is the input of tick k - delay if that
    tick sampled (k - delay multiple of every, k >= delay), else NaN."""
    h = 1 / 128
    builder = DiagramBuilder()
    ramp = builder.AddSystem(
        TrajectorySource(
            PiecewisePolynomial.FirstOrderHold([0.0, 1.0], np.array([[0, 1], [0, 2], [0, 3.0]]))
        )
    )
    faults = builder.AddSystem(PoseSensorFaults(h, every=every, delay=delay))
    builder.Connect(ramp.get_output_port(), faults.get_measured_pose_input_port())
    diagram = builder.Build()
    sim = Simulator(diagram)
    context = faults.GetMyContextFromRoot(sim.get_context())
    sim.Initialize()
    delivered = 0
    for k in range(20):
        sim.AdvanceTo(k * h)
        y = faults.get_delivered_pose_output_port().Eval(context)
        j = k - delay
        if j >= 0 and j % every == 0:
            np.testing.assert_allclose(y, [j * h, 2 * j * h, 3 * j * h], rtol=1e-12)
            delivered += 1
        else:
            assert np.all(np.isnan(y)), (k, y)
    assert delivered == len([k for k in range(20) if k >= delay and (k - delay) % every == 0])


def test_the_estimator_predicts_between_sparse_measurements():
    """Measurements every 4 ticks, NaN between: the estimate tracks a constant velocity
    (its gains are those of the 4-tick measurement interval), the skipped ticks are not
    counted as dropouts, a NaN on a due tick is."""
    h = 1 / 128
    sparse = ObjectStateEstimator(h, measurement_noise=(1e-4, 1e-4), measurement_every=4)
    dense = ObjectStateEstimator(h, measurement_noise=(1e-4, 1e-4))
    assert np.all(sparse.gains[:, 0] > dense.gains[:, 0])  # fewer samples, each trusted more
    ctx = sparse.CreateDefaultContext()
    v, x0 = np.array([0.04, -0.02, 0.1]), np.array([0.1, 0.2, 0.3])
    port = sparse.get_measured_pose_input_port()
    for k in range(400):
        ctx.SetTime(k * h)
        port.FixValue(ctx, x0 + v * k * h if k % 4 == 0 else np.full(3, np.nan))
        state = ctx.get_discrete_state().Clone()
        sparse.CalcForcedDiscreteVariableUpdate(ctx, state)
        ctx.SetDiscreteState(state)
        if k > 200 and k % 4 == 3:  # predicted through the gap, once converged
            np.testing.assert_allclose(
                sparse.get_estimated_pose_output_port().Eval(ctx), x0 + v * k * h, atol=2e-5
            )
    np.testing.assert_allclose(sparse.get_estimated_velocity_output_port().Eval(ctx), v, atol=1e-4)
    assert sparse.get_rejected_measurements_output_port().Eval(ctx)[0] == 0
    ctx.SetTime(400 * h)  # a due tick without a measurement
    port.FixValue(ctx, np.full(3, np.nan))
    state = ctx.get_discrete_state().Clone()
    sparse.CalcForcedDiscreteVariableUpdate(ctx, state)
    ctx.SetDiscreteState(state)
    assert sparse.get_rejected_measurements_output_port().Eval(ctx)[0] == 1


def _three_robot_sim(pose_dropout=None, **controller):
    scenario = load_scenario(data=THREE_ROBOTS)
    if controller:
        scenario = replace(scenario, controller=controller)
    return PushingSimulation(scenario, baseline_theta(scenario), pose_dropout=pose_dropout)


def _estimator_input(sim, ticks):
    """What the estimator reads on ticks 0 .. ticks-1, and the sensor's measured pose
    there: read before tick k's discrete updates (which all see these values), i.e. after
    Initialize for k = 0 and after AdvanceTo(k period) for k > 0 (AdvanceTo(0) would
    already process tick 0's events)."""
    period = sim.scenario.controller.period
    sensor = sim.built.systems["object_pose_sensor"]
    estimator = sim.built.systems["object_state_estimator"]
    read, measured = [], []
    assert sim.time == 0.0
    for k in range(ticks):
        if k > 0:
            sim.advance_to(k * period)
        port = estimator.get_measured_pose_input_port()
        read.append(port.Eval(estimator.GetMyContextFromRoot(sim.context)))
        port = sensor.get_measured_pose_output_port()
        measured.append(port.Eval(sensor.GetMyContextFromRoot(sim.context)))
    return np.array(read), np.array(measured)


def _nan_ticks(values) -> list[int]:
    return [k for k, v in enumerate(values) if np.all(np.isnan(v))]


def test_the_default_diagram_has_no_sensor_fault_system():
    sim = _three_robot_sim(pose_dropout=(0.25, 0.25 + 4 / 128))
    assert "pose_sensor_faults" not in sim.built.systems
    read, measured = _estimator_input(sim, 40)
    assert _nan_ticks(read) == _nan_ticks(measured) == [32, 33, 34, 35]
    np.testing.assert_array_equal(read, measured)


def test_pose_delay_delays_the_estimators_input_by_whole_ticks():
    """A sensor dropout over ticks [64, 72) reaches the estimator 3 ticks later; the
    first 3 ticks have no measurement yet. The object is at rest (the robots approach),
    so the delivered poses equal the measured ones; the NaN pattern shows the delay (the
    exact sample-by-sample timing is tested on PoseSensorFaults alone, above)."""
    sim = _three_robot_sim(pose_delay=0.025, pose_dropout=(0.5, 0.5 + 8 / 128))  # 3.2 -> 3
    assert sim.built.systems["pose_sensor_faults"].delay == 3
    read, measured = _estimator_input(sim, 90)
    assert _nan_ticks(measured) == list(range(64, 72))
    assert _nan_ticks(read) == [0, 1, 2, *range(67, 75)]
    finite = [k for k in range(3, 90) if k not in range(64, 75)]
    np.testing.assert_allclose(read[finite], measured[finite], atol=1e-8)  # at rest
    sim.advance_to(1.5)
    logs = sim.logs()
    assert logs["rejected_measurements"][-1, 0] == 8  # the dropout; not the start-up ticks
    assert np.all(np.isfinite(logs["estimated_pose"]))


def test_pose_rate_delivers_every_nth_tick_and_the_estimate_stays_finite():
    sim = _three_robot_sim(pose_rate=32.0, pose_noise_position=1e-3)  # every 4 ticks
    assert sim.built.systems["pose_sensor_faults"].every == 4
    read, _ = _estimator_input(sim, 24)
    assert _nan_ticks(read) == [k for k in range(24) if k % 4]
    assert np.all(np.isfinite(read[::4]))
    sim.advance_to(3.0)
    logs = sim.logs()
    assert logs["rejected_measurements"][-1, 0] == 0  # skipped ticks are not dropouts
    assert np.all(np.isfinite(logs["estimated_pose"]))
    error = logs["estimated_pose"][-20:] - logs["true_pose"][-20:]
    assert np.max(np.abs(error[:, :2])) < 3e-3  # 1 mm noise


def test_dropouts_count_only_the_ticks_a_measurement_was_due():
    """Rate 32 Hz (every 4 ticks) and a 2-tick delay: a dropout over ticks [128, 160) of
    the sensor loses the 8 samples taken there; each is counted once, when due."""
    sim = _three_robot_sim(pose_rate=32.0, pose_delay=2 / 128, pose_dropout=(1.0, 1.25))
    sim.advance_to(2.0)
    logs = sim.logs()
    assert logs["rejected_measurements"][-1, 0] == 8
    assert np.all(np.isfinite(logs["estimated_pose"]))


def test_faulty_sensing_builds_with_the_extra_system_only_when_configured():
    scenario = load_scenario(data=THREE_ROBOTS)
    theta = baseline_theta(scenario)
    plain = build_diagram(scenario, theta)
    delayed = build_diagram(replace(scenario, controller={"pose_delay": 0.05}), theta)
    tiny = build_diagram(replace(scenario, controller={"pose_delay": 0.003}), theta)  # 0 ticks
    assert set(delayed.systems) - set(plain.systems) == {"pose_sensor_faults"}
    assert set(tiny.systems) == set(plain.systems)


# --------------------------------------------------------------------- validation


@pytest.mark.parametrize(
    ("truth", "field"),
    [
        ({"mass": -0.1}, "truth.mass"),
        ({"inertia": 0.0}, "truth.inertia"),
        ({"object_floor": float("nan")}, "truth.object_floor"),
        ({"com_offset": [0.2, 0.0]}, "truth.com_offset"),
        ({"com_offset": [0.01]}, "truth.com_offset"),
        ({"robot_object": -0.2}, "truth.robot_object"),
        ({"floor_patches": _patches(size=0.2, spread=1.0)}, "truth.floor_patches.spread"),
        ({"floor_patches": _patches(size=0.01)}, "truth.floor_patches.size"),
    ],
)
def test_bad_truth_values_name_their_field(truth, field):
    with pytest.raises(ConfigError) as info:
        _one_robot(truth=truth)
    assert info.value.field == field


def test_true_parameters_resolve_against_the_nominal():
    scenario = _one_robot(truth={"mass": 0.4, "com_offset": [0.01, 0.02]})
    true = true_parameters(scenario)
    assert (true.mass, true.inertia, true.object_floor, true.robot_object) == (
        0.4,
        0.0072,
        0.6,
        0.2,
    )
    assert true.com_offset == (0.01, 0.02)
