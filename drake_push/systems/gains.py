"""Scale-free controller gains: the PD of paper eq. 10 in terms of the robot team.

The robots are velocity servos: robot i pushes with ``k_d (u_i - v_i)``, and eq. 15
feeds forward its contact point's desired velocity plus ``K_VR f_ci`` with
``K_VR = 1 / k_d``. A team in sticking contact therefore acts on the object like a
damper of matrix

    D = (1 / K_VR) sum_i J_i^T J_i,      J_i = [[1, 0, -y_i], [0, 1, x_i]]      (B frame)

([N s/m] on x, y; [N m s/rad] on theta; ``(x_i, y_i) = p_BC,i`` the contact points),
pulling it towards the twist that the robots' velocity commands describe. A wrench
correction ``D Omega e`` then makes the object move at ``v_d + Omega e``: the position
and orientation errors decay at the *bandwidths* ``Omega = diag(omega_p, omega_p,
omega_theta)`` [1/s], whatever the object's mass, friction, size or the number of
robots. So the gains of eq. 10 are

    K_P = D Omega,       K_D = zeta D,                                   (B frame)

with ``omega_p = controller.position_bandwidth``, ``omega_theta =
controller.orientation_bandwidth`` and ``zeta = controller.velocity_feedback`` (extra
damping from the estimated velocity; 0 leaves the damping to the servos). Absolute
gains tuned on one object lose the larger ones: at paper_bspline_3's optimal contacts
the earlier K_P,theta = 2 N m/rad gave the 0.5 x 0.2 m object an orientation bandwidth
of 0.12 1/s against 0.47 1/s on the half-size one (``D_theta`` = 16.7 against 4.3 N m
s/rad: it grows with the square of the size), and K_P = 40 N/m a position bandwidth of
0.27 1/s on both.

The contact preload (the allocator's lower bound on each normal force) is a share of
the friction load: ``f_min = controller.preload x mu_f m g / n``: a robot in contact
then presses with at least that force, which it keeps while the object moves up to
``K_VR f_min`` faster than planned along its normal.
"""

from dataclasses import dataclass

import numpy as np

from drake_push.model.shapes import ContactGeometry
from drake_push.scenario import Scenario, contact_preload


def velocity_gain(scenario: Scenario) -> float:
    """``K_VR`` [m/(N s)]: ``controller.kv_robot``, or ``1 / plant.robot_damping`` if 0."""
    c = scenario.controller
    return c.kv_robot if c.kv_robot > 0 else 1.0 / scenario.plant.robot_damping


def team_damping(p_BC: np.ndarray, kv: float) -> np.ndarray:
    """``D = (1 / K_VR) sum_i J_i^T J_i`` (3 x 3, B frame) for contact points ``p_BC``."""
    p = np.asarray(p_BC, dtype=float).reshape(-1, 2)
    D = np.zeros((3, 3))
    for x, y in p:
        J = np.array([[1.0, 0.0, -y], [0.0, 1.0, x]])
        D += J.T @ J
    return D / kv


def allocation_weight(D: np.ndarray, reach: float) -> np.ndarray:
    """The allocation QP's residual weight ``W = diag(1, 1, w_theta)`` for residuals
    measured in the object's motion (``controller.allocator_weight: motion``):

        w_theta = reach D_xx / D_theta,    D_theta = 1 / (D^-1)_theta,theta.

    A torque residual ``tau`` that the robots do not apply leaves the object turning
    off the commanded twist by ``tau / D_theta``, ``D_theta`` the team's rotational
    damping with the object free to translate (the Schur complement of ``D``'s
    translational block, :func:`team_damping`), and a force residual ``f`` leaves it
    translating off by about ``f / D_xx`` (``D_xx = n / K_VR``). Counting the turn at the
    object's far end, ``reach`` [m] (the largest distance of the outline from the
    centroid, as the planner's orientation weight ``q_position a^2``), a torque residual
    weighs ``w_theta`` times a force residual. The paper's QP (``wrench``, ``W = I``)
    weighs N m like N: for a 2-robot grasp of the 0.25 x 0.1 m ellipse ``w_theta`` is
    about 14, for the paper's 0.5 x 0.2 m one 4-7."""
    D = np.asarray(D, dtype=float)
    return np.diag([1.0, 1.0, reach * D[0, 0] * np.linalg.inv(D)[2, 2]])


@dataclass(frozen=True)
class ControllerGains:
    """The gains one closed loop uses (all derived from the scenario)."""

    kp: np.ndarray  # K_P, 3 x 3 in B [N/m, N/m, N m/rad (and couplings)]
    kd: np.ndarray  # K_D, 3 x 3 in B [N s/m, ...]
    kv: float  # K_VR of eq. 15 [m/(N s)]
    min_normal_force: float  # contact preload per robot [N]
    damping: np.ndarray  # the team's D [N s/m, ...]


def derive_gains(scenario: Scenario, contacts: ContactGeometry) -> ControllerGains:
    """The controller gains for ``scenario`` with its robots at ``contacts``."""
    c = scenario.controller
    kv = velocity_gain(scenario)
    D = team_damping(contacts.p_BC, kv)
    omega = np.diag([c.position_bandwidth, c.position_bandwidth, c.orientation_bandwidth])
    return ControllerGains(
        kp=D @ omega,
        kd=c.velocity_feedback * D,
        kv=kv,
        min_normal_force=contact_preload(scenario),
        damping=D,
    )
