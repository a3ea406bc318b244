"""The Drake simulation plant (drake_push.sim): object mesh, friction set-up, floor friction
against the analytic uniform-pressure limit surface, and the robots' velocity servos.

Layout of ``plant.get_generalized_contact_forces_output_port(object_instance)`` for the
object's free (quaternion floating) joint: ``[tau_W (3); f_W (3)]``, the contact torque
about the body origin Bo (= CoM) and the contact force, both in world coordinates. This
mirrors the free body's velocity layout ``[w_WB; v_WB]``; the tests below verify it
empirically (the reported wrench equals the momentum change over the step).
"""

import math
from pathlib import Path

import numpy as np
import pytest
from pydrake.math import RotationMatrix
from pydrake.multibody.math import SpatialVelocity

from drake_push.errors import ConfigError
from drake_push.model.limit_surface import footprint_mean_radius
from drake_push.model.shape_factory import make_shape
from drake_push.scenario import load_scenario, object_inertia, replace
from drake_push.sim.mesh import (
    bottom_face_cells,
    elliptic_prism_mesh,
    elliptic_prism_mesh_path,
    write_elliptic_prism_obj,
)
from drake_push.sim.plant import (
    GRAVITY,
    geometry_friction,
    object_pose_xyt,
    robot_positions,
    set_initial_state,
)

from .conftest import PlantRig

A, B, H = 0.25, 0.10, 0.05  # paper object, SPEC section 2 [m]


# ---------------------------------------------------------------------------------- mesh


def _read_obj(path: Path) -> tuple[np.ndarray, np.ndarray]:
    vertices, faces = [], []
    for line in path.read_text().splitlines():
        if line.startswith("v "):
            vertices.append([float(v) for v in line.split()[1:]])
        elif line.startswith("f "):
            faces.append([int(i) - 1 for i in line.split()[1:]])
    return np.array(vertices), np.array(faces)


@pytest.mark.parametrize(("rings", "sectors"), [(1, 12), (3, 48), (8, 48)])
def test_mesh_is_closed_outward_wound_with_an_even_bottom_face(tmp_path, rings, sectors):
    path = write_elliptic_prism_obj(tmp_path / "prism.obj", A, B, H, rings, sectors)
    v, f = _read_obj(path)
    # Closed and consistently wound: every directed edge appears once and its reverse once.
    directed = {}
    for tri in f:
        for i in range(3):
            edge = (tri[i], tri[(i + 1) % 3])
            directed[edge] = directed.get(edge, 0) + 1
    assert all(count == 1 for count in directed.values())
    assert all((j, i) in directed for i, j in directed)
    # Outward normals: the signed volume is positive and equals pi a b h (the inscribed
    # polygon loses (1 - sin(2 pi/S) S / (2 pi)), 0.29 % for S = 48).
    p0, p1, p2 = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    volume = np.einsum("ij,ij->i", p0, np.cross(p1, p2)).sum() / 6.0
    assert volume == pytest.approx(math.pi * A * B * H, rel=0.01 if sectors >= 48 else 0.05)
    # Body origin at the CoM: z spans [-h/2, h/2].
    assert v[:, 2].min() == pytest.approx(-H / 2) and v[:, 2].max() == pytest.approx(H / 2)
    # Bottom face: sectors (2 rings - 1) triangles, all facing -z.
    normals = np.cross(p1 - p0, p2 - p0)
    bottom = np.all(np.isclose(v[f][:, :, 2], -H / 2), axis=1)
    assert bottom.sum() == sectors * (2 * rings - 1)
    assert np.all(normals[bottom, 2] < 0)
    # Evenly spread: the bottom vertices sit on `rings` equally scaled ellipses.
    bv = v[np.isclose(v[:, 2], -H / 2)]
    scale = np.sqrt((bv[:, 0] / A) ** 2 + (bv[:, 1] / B) ** 2)
    np.testing.assert_allclose(np.unique(scale.round(12)), np.arange(rings + 1) / rings)


def test_mesh_arrays_match_the_written_file_and_the_cache_is_keyed(tmp_path):
    v, f = elliptic_prism_mesh(A, B, H, 2, 16)
    v2, f2 = _read_obj(write_elliptic_prism_obj(tmp_path / "m.obj", A, B, H, 2, 16))
    np.testing.assert_allclose(v, v2, atol=1e-15)
    np.testing.assert_array_equal(f, f2)
    first = elliptic_prism_mesh_path(A, B, H, 2, 16)
    assert first.is_file() and elliptic_prism_mesh_path(A, B, H, 2, 16) == first
    assert elliptic_prism_mesh_path(A, B, H, 3, 16) != first
    with pytest.raises(ValueError, match="rings"):
        elliptic_prism_mesh(A, B, H, 0)


@pytest.mark.parametrize(
    "obj",
    [
        {"shape": "rectangle", "size": [0.6, 0.4]},
        {
            "shape": "polygon",
            "corner_radius": 0.02,
            "vertices": [[0.0, 0.0], [0.4, 0.05], [0.1, 0.3]],
        },
    ],
)
def test_polygon_prism_mesh_is_closed_with_the_shape_s_volume_and_corners(obj):
    from drake_push.scenario import ObjectConfig
    from drake_push.sim.mesh import footprint_cells, object_mesh_path

    shape = make_shape(ObjectConfig(**obj))
    v, f = _read_obj(object_mesh_path(shape, H, 3, 48))
    directed = {(t[i], t[(i + 1) % 3]) for t in f for i in range(3)}
    assert len(directed) == 3 * len(f) and all((j, i) in directed for i, j in directed)
    p0, p1, p2 = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    volume = np.einsum("ij,ij->i", p0, np.cross(p1, p2)).sum() / 6.0
    # exact for sharp corners; rounded, the chords of the 48-point rim cut 0.18 % here
    assert volume == pytest.approx(
        shape.area * H, rel=1e-12 if obj["shape"] == "rectangle" else 3e-3
    )
    if obj["shape"] == "rectangle":  # every corner is a rim vertex
        for corner in [[0.3, 0.2], [-0.3, 0.2], [-0.3, -0.2], [0.3, -0.2]]:
            assert np.min(np.linalg.norm(v[:, :2] - corner, axis=1)) < 1e-15
    centroids, areas = footprint_cells(shape, 3, 48)  # the bottom face of that mesh
    bottom = v[np.isclose(v[:, 2], -H / 2)]
    assert areas.min() > 0 and areas.sum() == pytest.approx(volume / H, rel=1e-9)
    np.testing.assert_allclose(areas @ centroids / areas.sum(), 0.0, atol=2e-4)
    assert len(bottom) == 1 + 3 * 48


def test_the_ellipse_mesh_from_its_shape_is_the_elliptic_prism():
    from drake_push.model.shapes import Ellipse
    from drake_push.sim.mesh import object_mesh_path

    v, f = _read_obj(object_mesh_path(Ellipse(A, B), H, 2, 48))
    v2, f2 = elliptic_prism_mesh(A, B, H, 2, 48)
    np.testing.assert_array_equal(v, v2)
    np.testing.assert_array_equal(f, f2)


def _mean_distance_over_ellipse(a: float, b: float) -> float:
    """Mean distance from the centre over the ellipse's area [m].

    With x = a s cos(phi), y = b s sin(phi): mean |r| = (2/3) mean_phi sqrt(a^2 cos^2 +
    b^2 sin^2) (= perimeter / (3 pi)); 0.12209 m for the paper's ellipse.
    """
    phi = np.linspace(0.0, 2.0 * np.pi, 100_000, endpoint=False)
    return 2.0 / 3.0 * np.mean(np.hypot(a * np.cos(phi), b * np.sin(phi)))


def test_bottom_face_cells_partition_the_ellipse():
    centroids, areas = bottom_face_cells(A, B, 8, 16)
    assert areas.sum() == pytest.approx(math.pi * A * B, rel=1e-12)
    np.testing.assert_allclose(areas @ centroids, 0.0, atol=1e-15)
    # Centroid distances under-state the area-mean distance by the sector's sin(x)/x.
    mean_r = areas @ np.linalg.norm(centroids, axis=1) / areas.sum()
    assert mean_r == pytest.approx(_mean_distance_over_ellipse(A, B), rel=0.01)


# ------------------------------------------------------------------------------ friction


def _combine(mu1: float, mu2: float) -> float:
    return 2 * mu1 * mu2 / (mu1 + mu2) if mu1 + mu2 > 0 else 0.0


@pytest.mark.parametrize(("mu_f", "mu"), [(0.6, 0.2), (0.6, 0.6), (0.3, 0.5), (1.0, 0.0)])
def test_geometry_friction_reproduces_the_pairs_under_drakes_rule(mu_f, mu):
    floor, obj, robot = geometry_friction(mu_f, mu)
    assert floor == obj == mu_f and robot >= 0
    assert _combine(floor, obj) == pytest.approx(mu_f)
    assert _combine(robot, obj) == pytest.approx(mu)
    assert geometry_friction(0.6, 0.2)[2] == pytest.approx(0.12)  # SPEC's example


@pytest.mark.parametrize(("mu_f", "mu"), [(0.2, 0.4), (0.2, 0.6), (0.05, 1.5), (0.3, 0.6)])
def test_every_pair_is_reachable_with_a_larger_object_coefficient(mu_f, mu):
    """A robot pair at or beyond twice the floor pair: the object's own coefficient is
    raised to the larger pair, and both pairs still combine to what was asked."""
    floor, obj, robot = geometry_friction(mu_f, mu)
    assert obj == max(mu_f, mu) and floor > 0 and robot > 0
    assert _combine(floor, obj) == pytest.approx(mu_f, rel=1e-12)
    assert _combine(robot, obj) == pytest.approx(mu, rel=1e-12)


def test_geometry_friction_rejects_impossible_values():
    with pytest.raises(ConfigError, match=r"friction\.robot_object") as info:
        geometry_friction(0.2, -0.4)
    assert isinstance(info.value, ValueError) and info.value.field == "friction.robot_object"
    with pytest.raises(ConfigError, match=r"friction\.object_floor"):
        geometry_friction(0.0, 0.1)


# ---------------------------------------------------------------- plant fixtures/helpers


def _scenario(**plant):
    # the half-size object these measured figures were taken on (issue 11 re-sized paper_*)
    return replace(load_scenario("small_bspline_3"), plant=plant)


class _Rig(PlantRig):
    """The plant alone in a diagram, with a simulator."""

    FAR = np.array([[1.0, 0.0], [2.0, 0.0], [3.0, 0.0]])  # robots well clear [m]

    def place(self, pose, robots=None, settled=False):
        set_initial_state(self.plant, self.pc, self.h, pose, self.FAR if robots is None else robots)
        if settled:  # start at the hydroelastic equilibrium depth m g / (E A / slab)
            self.settle(pose)
        self.sim.Initialize()

    def object_wrench(self):
        """[tau_W; f_W] of the last step's contact forces on the object."""
        port = self.plant.get_generalized_contact_forces_output_port(self.h.object_instance)
        return port.Eval(self.pc).copy()

    def set_planar_twist(self, yaw, v_body_xy, w_z):
        """Sets the object's planar velocity; keeps its vertical, roll and pitch rates."""
        V = self.plant.EvalBodySpatialVelocityInWorld(self.pc, self.h.object_body)
        w, v = V.rotational().copy(), V.translational().copy()
        c, s = math.cos(yaw), math.sin(yaw)
        v[:2] = [c * v_body_xy[0] - s * v_body_xy[1], s * v_body_xy[0] + c * v_body_xy[1]]
        w[2] = w_z
        self.plant.SetFreeBodySpatialVelocity(self.pc, self.h.object_body, SpatialVelocity(w, v))


def _probe_floor_friction(rig, yaw, v_body_xy, w_z, duration):
    """Starts the object with the given planar twist (body frame) and lets it decelerate
    freely for ``duration``. Returns the body-frame floor wrench ``[f_x, f_y, tau_z]`` of
    the first step, its mean over the steps, and the object's height range [m] (relative to
    resting flush on the floor). Restores the state afterwards."""
    start = rig.ctx.Clone()
    o = rig.scenario.object
    R = RotationMatrix.MakeZRotation(yaw).matrix()
    rig.set_planar_twist(yaw, v_body_xy, w_z)
    wrenches, heights = [], []
    for k in range(max(1, round(duration / rig.dt))):
        v0 = rig.plant.GetVelocities(rig.pc, rig.h.object_instance).copy()
        rig.step()
        v1 = rig.plant.GetVelocities(rig.pc, rig.h.object_instance)
        w = rig.object_wrench()
        if k == 0:  # free body: v = [w_WB; v_WB]; I dw/dt = tau, m dv/dt = f - m g
            inertia = object_inertia(o)
            expected = np.array([inertia, o.mass, o.mass, o.mass]) * (v1 - v0)[2:] / rig.dt
            expected[3] += o.mass * GRAVITY
            np.testing.assert_allclose(w[2:], expected, rtol=2e-3, atol=2e-3)
        f_B = R.T @ w[3:]
        wrenches.append([f_B[0], f_B[1], w[2]])
        heights.append(rig.plant.EvalBodyPoseInWorld(rig.pc, rig.h.object_body).translation()[2])
    rig.ctx.SetTimeStateAndParametersFrom(start)
    rig.sim.Initialize()
    wrenches = np.array(wrenches)
    return wrenches[0], wrenches.mean(axis=0), np.array(heights) - H / 2


def _floor_friction_errors(rig, mean_radius=None):
    """Relative errors of the floor friction for a pure translation along body x, along
    body y (0.15 m/s, 15 ms of free sliding: it slows to 0.06 m/s) and a pure spin
    (1.5 rad/s, 30 ms: it slows to 0.6 rad/s), first step and averaged, against the
    uniform-pressure values mu_f m g and mu_f m g mean|r| (``mean_radius`` [m], by default
    the ellipse's)."""
    o, mu_f = rig.scenario.object, rig.scenario.friction.object_floor
    force = mu_f * o.mass * GRAVITY
    if mean_radius is None:
        mean_radius = _mean_distance_over_ellipse(o.semi_axis_a, o.semi_axis_b)
    torque = force * mean_radius
    yaw = 0.3
    rig.place([0.1, 0.2, yaw], settled=True)
    rig.step(round(0.05 / rig.dt))
    first_x, mean_x, z_x = _probe_floor_friction(rig, yaw, [0.15, 0.0], 0.0, 0.015)
    first_y, mean_y, z_y = _probe_floor_friction(rig, yaw, [0.0, 0.15], 0.0, 0.015)
    first_w, mean_w, z_w = _probe_floor_friction(rig, yaw, [0.0, 0.0], 1.5, 0.03)
    errors = {
        "first": np.array([-first_x[0] / force, -first_y[1] / force, -first_w[2] / torque]) - 1,
        "mean": np.array([-mean_x[0] / force, -mean_y[1] / force, -mean_w[2] / torque]) - 1,
        "max_height": max(z_x.max(), z_y.max(), z_w.max()),
        # a pure translation gives no spin torque, a pure spin no net force (symmetry)
        "cross": max(abs(mean_x[2]) / torque, abs(mean_w[0]) / force, abs(mean_w[1]) / force),
    }
    return errors


# --------------------------------------------------------------- floor friction validation


@pytest.mark.parametrize("time_step", [1e-3, 5e-3])
@pytest.mark.parametrize("rings", [2, 4, 8])
def test_hydroelastic_floor_friction_matches_the_uniform_pressure_limit_surface(rings, time_step):
    """Rigid mesh on the compliant floor, default ``lagged`` approximation.

    Measured (pydrake 1.51.1), the same for rings 1, 2, 4, 8 and time steps 1 ms, 5 ms:
    translation force error 0.0 % (first step and mean, within 0.1 %), spin torque
    -0.2 % (the inscribed 48-gon). The ring count does not matter for a flat face under
    uniform pressure: a face's centroid distance equals its mean distance to first order.
    The object stays at its -37.5 um equilibrium depth.
    """
    rig = _Rig(_scenario(mesh_rings=rings, time_step=time_step))
    e = _floor_friction_errors(rig)
    np.testing.assert_allclose(e["first"][:2], 0.0, atol=0.003)
    np.testing.assert_allclose(e["mean"][:2], 0.0, atol=0.003)
    assert e["first"][2] == pytest.approx(-0.002, abs=0.003)
    assert e["mean"][2] == pytest.approx(-0.002, abs=0.003)
    assert e["cross"] < 0.01
    assert e["max_height"] < 0.0


@pytest.mark.parametrize("time_step", [1e-3, 5e-3])
def test_point_contact_floor_friction_with_area_weighted_spheres(time_step):
    """``contact_model = "point"``: 8 x 16 area-weighted contact spheres under the object.

    Measured: translation 0.0 %, spin torque -0.6 % (the 16-sector cells' sin(x)/x
    centroid factor), first step and mean, 1 ms and 5 ms. (Point contact of the mesh itself,
    i.e. of its convex hull, is a single rim point: the object rocks, sinks by millimetres
    and the friction is wrong by factors; that is why the spheres exist.)
    """
    rig = _Rig(_scenario(contact_model="point", time_step=time_step))
    e = _floor_friction_errors(rig)
    np.testing.assert_allclose(e["first"][:2], 0.0, atol=0.003)
    np.testing.assert_allclose(e["mean"][:2], 0.0, atol=0.003)
    assert e["first"][2] == pytest.approx(-0.006, abs=0.003)
    assert e["mean"][2] == pytest.approx(-0.006, abs=0.003)
    assert e["cross"] < 0.01
    assert e["max_height"] < 0.0


# a 0.6 x 0.4 m box: mean distance from the centre of a 2a x 2b rectangle, closed form
_A, _B = 0.3, 0.2
_D = math.hypot(_A, _B)
BOX_MEAN_RADIUS = (
    (2 / 3)
    * (2 * _A * _B * _D + _A**3 * math.log((_B + _D) / _A) + _B**3 * math.log((_A + _D) / _B))
) / (4 * _A * _B)
BOX = {"shape": "rectangle", "size": [0.6, 0.4], "mass": 0.4, "inertia": None}
HEXAGON = {
    "shape": "polygon",
    "vertices": [
        [0.25 * math.cos(k * math.pi / 3), 0.25 * math.sin(k * math.pi / 3)] for k in range(6)
    ],
    "corner_radius": 0.03,
    "inertia": None,
}


@pytest.mark.parametrize(
    "obj,contact_model,expected_spin",
    [
        (BOX, "hydroelastic_with_fallback", -0.0004),
        (HEXAGON, "hydroelastic_with_fallback", -0.0011),
        (BOX, "point", -0.0064),
    ],
)
def test_polygon_floor_friction_matches_the_uniform_pressure_limit_surface(
    obj, contact_model, expected_spin
):
    """The prism mesh generated from a box's and a rounded hexagon's outline on the
    hydroelastic floor (and the box's area-weighted spheres in ``point`` mode): translation
    force ``mu_f m g`` and spin torque ``mu_f m g c``, ``c`` the box's closed form (the
    hexagon's from :func:`footprint_mean_radius`).

    Measured (pydrake 1.51.1, 1/128 s step, 2 rings; point: 2 x 16 cells): translation
    within 0.01 %, spin torque -0.04 % (box: its corners are on the mesh's rim), -0.11 %
    (rounded hexagon: the rim's chords cut the arcs), -0.64 % (point mode: the cells'
    centroids), first step and mean; the object sinks 16-18 um (equilibrium)."""
    s = replace(
        load_scenario("small_bspline_3"),
        object=obj,
        plant={"contact_model": contact_model, "time_step": 1 / 128},
    )
    shape = make_shape(s.object)
    c = BOX_MEAN_RADIUS if obj is BOX else footprint_mean_radius(shape)
    if obj is BOX:
        assert footprint_mean_radius(shape) == pytest.approx(BOX_MEAN_RADIUS, rel=1e-12)
    e = _floor_friction_errors(_Rig(s), mean_radius=c)
    np.testing.assert_allclose(e["first"][:2], 0.0, atol=0.003)
    np.testing.assert_allclose(e["mean"][:2], 0.0, atol=0.003)
    assert e["mean"][2] == pytest.approx(expected_spin, abs=0.002)
    assert e["cross"] < 0.01
    assert e["max_height"] < 0.0


def test_sap_glides_which_is_why_the_plant_uses_lagged():
    """Characterises Drake 1.51's SAP "gliding" artefact on this plant (1 ms, 2 rings).

    Measured: first-step sliding force +639 % and spin torque +1765 % at 0.15 m/s and
    1.5 rad/s (+108 % / +381 % at 5 ms): a spurious separation velocity ~ mu_f |v_t|
    throws the object ~0.5 mm off the floor; over 15 ms the mean force is +23 % (1 ms) or
    -31 % (5 ms), the mean spin torque +64 %. If this test fails, SAP may have improved
    and could be reconsidered.
    """
    rig = _Rig(_scenario(mesh_rings=2, time_step=1e-3), approximation="sap")
    e = _floor_friction_errors(rig)
    assert np.all(e["first"] > 1.0)
    assert e["mean"][2] > 0.3
    assert e["max_height"] > 1e-4  # the object left the floor


def test_a_pushed_object_slides_with_steady_coulomb_friction():
    """One robot pushes the object's -x apex, commanded at 0.06 m/s (lagged, 1 ms).

    The servo force is kd (v_d - v): at steady state the robot pushes with mu_f m g and the
    pair moves at ``v_d - mu_f m g / kd`` (0.0247 m/s for kd = 50 N s/m). Measured: floor
    friction and robot-object force within 0.1 % of mu_f m g on every step, speed within
    0.1 % of the prediction, no yaw.
    """
    scenario = _scenario(mesh_rings=2)
    rig = _Rig(scenario)
    rig.place([0.0, 0.0, 0.0], robots=[[-0.3 - 1e-4, 0.0], [0.0, 1.0], [0.0, 2.0]], settled=True)
    for instance, v in zip(rig.h.robot_instances, [[0.06, 0], [0, 0], [0, 0]], strict=True):
        rig.plant.get_desired_state_input_port(instance).FixValue(rig.pc, [0.0, 0.0, *v])
    force = scenario.friction.object_floor * scenario.object.mass * GRAVITY
    rig.sim.AdvanceTo(0.5)
    floor, robot = [], []
    for _ in range(100):
        rig.step()
        results = rig.plant.get_contact_results_output_port().Eval(rig.pc)
        assert results.num_hydroelastic_contacts() == 1
        floor.append(
            np.linalg.norm(results.hydroelastic_contact_info(0).F_Ac_W().translational()[:2])
        )
        (info,) = [
            results.point_pair_contact_info(i) for i in range(results.num_point_pair_contacts())
        ]
        robot.append(np.linalg.norm(info.contact_force()))
    np.testing.assert_allclose(floor, force, rtol=2e-3)
    np.testing.assert_allclose(robot, force, rtol=2e-3)
    v = rig.plant.GetVelocities(rig.pc, rig.h.object_instance)
    assert v[3] == pytest.approx(0.06 - force / scenario.plant.robot_damping, rel=2e-3)
    assert abs(v[2]) < 1e-4 and abs(v[4]) < 1e-4


# ------------------------------------------------------------------------- robots, smoke


def test_robots_are_velocity_servos_and_an_object_at_rest_stays_at_rest():
    rig = _Rig(_scenario())
    start = np.array([[0.6, 0.0], [0.0, 0.5], [-0.6, 0.0]])
    rig.place([0.0, 0.0, 0.4], robots=start)
    command = np.array([[0.05, 0.02], [-0.03, 0.08], [-0.1, -0.1]])  # [m/s], world
    for instance, v in zip(rig.h.robot_instances, command, strict=True):
        rig.plant.get_desired_state_input_port(instance).FixValue(rig.pc, [0.0, 0.0, *v])
    pose0 = object_pose_xyt(rig.plant, rig.pc, rig.h)
    np.testing.assert_allclose(pose0, [0.0, 0.0, 0.4], atol=1e-12)
    np.testing.assert_allclose(robot_positions(rig.plant, rig.pc, rig.h), start, atol=1e-12)
    rig.sim.AdvanceTo(0.5)
    moved = robot_positions(rig.plant, rig.pc, rig.h) - start
    np.testing.assert_allclose(moved, 0.5 * command, rtol=0.02)
    velocities = np.array([rig.plant.GetVelocities(rig.pc, i) for i in rig.h.robot_instances])
    np.testing.assert_allclose(velocities, command, rtol=1e-3)
    # The robots stay at the object's mid-height, cylinder axis vertical.
    for body in rig.h.robot_bodies:
        X = rig.plant.EvalBodyPoseInWorld(rig.pc, body)
        assert X.translation()[2] == pytest.approx(H / 2)
    rig.sim.AdvanceTo(1.0)
    drift = object_pose_xyt(rig.plant, rig.pc, rig.h) - pose0
    assert np.hypot(*drift[:2]) < 1e-3 and abs(drift[2]) < 1e-3


@pytest.mark.parametrize(
    ("contact_model", "hydro_pairs", "point_pairs"),
    [
        (
            "hydroelastic_with_fallback",
            {("floor", "object")},
            {("object", "robot_0"), ("r1", "r2")},
        ),
        ("hydroelastic", {("floor", "object"), ("object", "robot_0"), ("r1", "r2")}, set()),
        ("point", set(), {("floor", "object"), ("object", "robot_0"), ("r1", "r2")}),
    ],
)
def test_contact_pairs_use_the_intended_model(contact_model, hydro_pairs, point_pairs):
    """Robots carry point-contact properties only: under ``hydroelastic_with_fallback``
    robot-object and robot-robot are point contacts, object-floor is hydroelastic."""
    rig = _Rig(_scenario(contact_model=contact_model))
    # robot_0 touching the object's -x apex, robots 1 and 2 driving into each other.
    rig.place([0.0, 0.0, 0.0], robots=[[-0.3 - 1e-4, 0.0], [0.0, 0.5], [0.0, 0.602]])
    for instance, v in zip(rig.h.robot_instances, [[0.04, 0], [0, 0.05], [0, -0.05]], strict=True):
        rig.plant.get_desired_state_input_port(instance).FixValue(rig.pc, [0.0, 0.0, *v])
    rig.sim.AdvanceTo(0.05)
    results = rig.plant.get_contact_results_output_port().Eval(rig.pc)
    names = {rig.h.floor_geometry: "floor", rig.h.object_geometry: "object"}
    names.update(dict.fromkeys(rig.h.object_floor_geometries, "object"))
    names.update(zip(rig.h.robot_geometries, ["robot_0", "r1", "r2"], strict=True))
    hydro = set()
    for i in range(results.num_hydroelastic_contacts()):
        surface = results.hydroelastic_contact_info(i).contact_surface()
        hydro.add(tuple(sorted((names[surface.id_M()], names[surface.id_N()]))))
    point = set()
    for i in range(results.num_point_pair_contacts()):
        pair = results.point_pair_contact_info(i).point_pair()
        point.add(tuple(sorted((names[pair.id_A], names[pair.id_B]))))
    assert hydro == hydro_pairs
    assert point == point_pairs
