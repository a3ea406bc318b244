"""The lean: a no-slip robot's normal force sensed from its own drive and regulated by
its heading (law "twist", ``controller.differential_lean``).

A differential robot pressed against the object makes its normal force ``f_n`` with two
things: its motors' force ``F`` along its heading ``h`` and its tyres' sideways force
``L`` across it (``h_perp``). With ``z`` the object's inward normal and the robot's
inertia neglected, its balance is

    f_n = (F h + L) . z.

Where its contact moves along the object (the heading near the side, ``h . z`` near 0),
the motors cannot press: ``f_n`` is the tyres' alone, and a heading error of a
milliradian at 5 cm/s changes it by ``k_lat`` x 0.05 mm/s = 0.1 N/s (measured in the
loop: a robot at the 0.1 N preload, its heading within 0.1 deg of its place's motion,
lost its force in 2.5 s and drove beside its side). No law that sets only the wheels'
speeds holds a force there (the bench's force band).

Both forces are known to the robot, from its commands and its odometry, in the plant's
wheel model (:mod:`drake_push.sim.wheels`: motors ``k_d (v_cmd - h . p')`` along ``h``,
tyres a spring ``k_lat`` to the no-slip line plus the servo's damping ``k_d`` across):

- the tyres' deflection from the no-slip line, ``e = (p - A) . h_perp``, grows at the
  robot's sideways speed, ``e' = p' . h_perp`` (the line's anchor moves only along
  ``h``), so the robot integrates it (:func:`deflection_update`);
- ``F h + L = k_d ((h . u) h - p') - k_lat e h_perp`` with ``h . u`` the commanded
  forward speed (:func:`drive_forces`): along ``z`` the normal force, along the tangent
  the friction the contact must carry.

The lean is a contact keeper for no-slip robots: where a robot's drive presses less than
the preload ``f_k`` (the allocator's floor, what the holonomic keeper keeps), it turns
the robot into the object: its place's velocity gains an inward part across the heading,

    w = max(0, rate (f_k - f_n_hat) / k_lat + I),     v_c <- v_c + w (h_perp . z) h_perp,

with ``I >= 0`` its integral part and, where the drive senses no force, a term that
closes the robot's gap to its side (:func:`lean_speeds`, :func:`lean_velocities`),
which the heading servo turns into a tilt of ``w / |v_c|``; a robot in contact so moves
its no-slip line into the object at ``w (h_perp . z)^2`` and its force rises at ``rate
(h_perp . z)^2`` [1/s]. Along the normal (``h`` along ``z``) the lean vanishes and the
motors press as before. It never turns a robot away: a robot pressing more than the
preload is left to its motors, as the holonomic keeper leaves it. (Holding every robot
at its allocated force instead, both ways, met the bench's force marks at 60-100 deg
from the normal but lost more trials in the loop: docs/differential_drive.md.) Where
the lean runs, the contact keeper (which reads only the motors' force) is off.
"""

from __future__ import annotations

import numpy as np


def lean_settings(controller, plant, *, law: str, differential: bool) -> tuple[float, float]:
    """``RobotController``'s ``lean = (rate [1/s], k_lat [N/m])`` from a scenario's
    ``controller`` and ``plant`` configs: ``controller.differential_lean`` and the tyres'
    ``plant.wheel_lateral_stiffness`` for differential robots under law "twist", off
    ``(0, 0)`` otherwise (the loop and the one-robot bench build it alike)."""
    if differential and law == "twist":
        return float(controller.differential_lean), float(plant.wheel_lateral_stiffness)
    return 0.0, 0.0


def _headings(headings) -> tuple[np.ndarray, np.ndarray]:
    phi = np.asarray(headings, dtype=float)
    h = np.stack([np.cos(phi), np.sin(phi)], axis=1)
    return h, np.stack([-h[:, 1], h[:, 0]], axis=1)


def deflection_update(deflection, velocities, headings, dt: float) -> np.ndarray:
    """The tyres' sideways deflections (n,) [m] one tick of ``dt`` [s] on: ``e + dt p' .
    h_perp`` for the robots' velocities (n, 2, W) [m/s] and headings (n,) [rad]."""
    _, h_perp = _headings(headings)
    v = np.reshape(velocities, (-1, 2))
    return np.asarray(deflection, dtype=float) + dt * np.sum(v * h_perp, axis=1)


def drive_forces(
    deflection, commands, velocities, headings, *, damping: float, stiffness: float
) -> np.ndarray:
    """Each robot's force on the object (n, 2, W) [N] from its drive, ``k_d ((h . u) h -
    p') - k_lat e h_perp``, for the deflections ``e`` (n,) [m], the commands ``u`` (n, 2)
    whose part along the heading is the forward speed [m/s], the velocities ``p'`` (n, 2)
    [m/s] and the headings (n,) [rad]; ``damping`` k_d [N s/m] and ``stiffness`` k_lat
    [N/m] are the plant's. Along the inward normal it is the normal force ``f_n``, along
    the tangent the friction the contact carries."""
    h, h_perp = _headings(headings)
    u, v = np.reshape(commands, (-1, 2)), np.reshape(velocities, (-1, 2))
    forward = np.sum(h * u, axis=1)
    e = np.asarray(deflection, dtype=float)
    return damping * (forward[:, None] * h - v) - stiffness * e[:, None] * h_perp


def lean_speeds(
    integral,
    desired,
    estimate,
    gap,
    active,
    moving,
    *,
    rate: float,
    stiffness: float,
    max_speed: float,
    dt: float,
):
    """The lean's speeds ``w`` (n,) [m/s] and their integral part one tick of ``dt`` [s]
    on, for the forces to keep ``f_k`` and the estimated normal forces ``f_n_hat`` (n,) [N]
    and the gaps (n,) [m] by which the robots stand out from their places, where
    ``active`` (n,), else 0: a one-sided PI law on the deficit ``D = f_k - f_n_hat``
    (critically damped at ``rate`` [1/s] while it acts), and the gap closed at ``rate``
    where the drive senses no force:

        I <- clip(I + dt m (rate^2 / 4) D / k_lat, 0, max_speed),
        w = clip(rate D / k_lat + I + rate max(gap, 0) clip(D / f_k, 0, 1), 0, max_speed).

    The integral holds the steady lean that a heading servo's lag needs (the proportional
    part alone left 0.1 N of the 0.53 N asked for on the bench). It integrates only as the
    robot moves, ``m = moving`` (n,) in [0, 1]: a robot at rest cannot lean (its heading
    turns it, not its motion). The gap term is the one the force cannot give: out of
    contact the deficit is ``f_k`` whatever the gap (0.1 N is 0.05 mm of the tyres'
    deflection), and a robot a millimetre off its side at a corner took 1.6 s to close it
    without it."""
    active = np.asarray(active, dtype=bool)
    f_k = np.asarray(desired, dtype=float)
    deficit = f_k - np.asarray(estimate, dtype=float)
    d = deficit / stiffness
    m = np.clip(np.asarray(moving, dtype=float), 0.0, 1.0)
    i = np.clip(np.asarray(integral, dtype=float) + dt * m * 0.25 * rate**2 * d, 0.0, max_speed)
    i = np.where(active, i, 0.0)
    untouched = np.clip(deficit / np.maximum(f_k, 1e-9), 0.0, 1.0)
    closing = rate * np.maximum(np.asarray(gap, dtype=float), 0.0) * untouched
    return np.where(active, np.clip(rate * d + i + closing, 0.0, max_speed), 0.0), i


def lean_velocities(speeds, headings, inward) -> np.ndarray:
    """The lean (n, 2, W) [m/s] of the speeds ``w`` (n,) [m/s]: ``w (h_perp . z) h_perp``,
    across each heading (n,) [rad], inwards along ``z`` (n, 2)."""
    _, h_perp = _headings(headings)
    across = np.sum(h_perp * np.reshape(inward, (-1, 2)), axis=1)
    return (np.asarray(speeds, dtype=float) * across)[:, None] * h_perp
