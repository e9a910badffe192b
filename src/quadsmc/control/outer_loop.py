"""Stages shared by every controller with a cascaded position loop: desired
accelerations -> collective thrust and desired roll/pitch (with thrust and
tilt limits), and the second-order command filter that gives the attitude
loop its reference rates and accelerations.

:func:`appendix_b_references` is the other reading of the thesis's outer loop
(Husen 2023, Appendix B; docs/thesis-notes.md row 10), an option of the
sliding-mode family: virtual controls Ux, Uy of ``x'' = U1 Ux / m``,
``y'' = U1 Uy / m`` and the measured x, y as the roll and pitch references.
"""

from __future__ import annotations

import math

from ..jit import jitable_inline


@jitable_inline
def thrust_and_attitude(ax, ay, az, phi, theta, psi, m_hat, g, tilt_max, thrust_tilt,
                        b, w_max):
    """Collective thrust and desired roll/pitch for the desired world
    accelerations (ax, ay, az) at the measured attitude.

    U1 = m_hat (g + az) / (cos phi cos theta) (4.21, with b_z = cos phi cos
    theta / m); the desired roll and pitch turn the thrust vector towards
    (ax, ay, g + az) at the measured yaw (erratum 10).  With ``thrust_tilt``
    the rotors' limits are respected: the vertical demand is bounded below by
    -0.9 g (thrust >= 0.1 m g) and the horizontal demand is capped to what
    90 % of full thrust leaves.

    Returns (U1, phi_d, theta_d, az, capped, z_floor): ``az`` as bounded,
    ``capped`` whether the horizontal demand was cut, ``z_floor`` whether the
    vertical one was.
    """
    # rotors cannot pull down: with thrust_tilt the vertical demand is bounded
    # below by -0.9 g (thrust >= 0.1 m g), and the thrust law, its mass
    # regressor and the tilt all see the bounded demand
    z_floor = thrust_tilt > 0.0 and az < -0.9 * g
    if z_floor:
        az = -0.9 * g
    # U1 (4.21) with b_z = cos(phi) cos(theta) / m
    tilt = math.cos(phi) * math.cos(theta)
    if tilt < 0.05:
        tilt = 0.05
    U1 = m_hat * (g + az) / tilt
    # desired roll and pitch: thrust direction along (ax, ay, g + az) at yaw psi
    # (an ideal actuator may demand U1 < 0: the body z axis then points
    # against (ax, ay, g + az), so the horizontal demand flips sign)
    # (rotors cannot: with thrust_tilt the demand never flips, the vertical
    # demand is bounded below by 0.1 g instead)
    gz = g + az
    sg = 1.0 if (gz >= 0.0 or thrust_tilt > 0.0) else -1.0
    gz = abs(gz) if sg > 0.0 or thrust_tilt <= 0.0 else 0.0
    if gz < 0.1 * g:
        gz = 0.1 * g
    if thrust_tilt > 0.0 and gz < 0.5 * g:
        # a small vertical demand (descending, or a light vehicle whose thrust
        # the controller overestimates) must not turn a small horizontal
        # demand into a large tilt: the direction is taken at g/2
        gz = 0.5 * g
    hx, hy = sg * ax, sg * ay
    tmax = tilt_max
    capped = False
    if thrust_tilt > 0.0:
        # keep the horizontal demand within what 90 % of full thrust leaves
        t_max = 4.0 * b * w_max * w_max / m_hat
        h_avail = math.sqrt(max(0.0, (0.9 * t_max) ** 2 - gz * gz))
        h_cap = min(h_avail, gz * math.tan(tmax))
        h = math.sqrt(hx * hx + hy * hy)
        if h > h_cap:
            hx, hy = hx * h_cap / h, hy * h_cap / h
            capped = True
    norm = math.sqrt(hx * hx + hy * hy + gz * gz)
    cpsi, spsi = math.cos(psi), math.sin(psi)
    sphi_d = min(1.0, max(-1.0, (spsi * hx - cpsi * hy) / norm))
    phi_d = min(tmax, max(-tmax, math.asin(sphi_d)))
    theta_d = min(tmax, max(-tmax, math.atan2(cpsi * hx + spsi * hy, gz)))
    return U1, phi_d, theta_d, az, capped, z_floor


@jitable_inline
def appendix_b_references(ax, ay, az, phi, theta, m_hat, g, x, dx, y, dy):
    """Collective thrust and roll/pitch references as Appendix B's code computes
    them (the literal reading of docs/thesis-notes.md row 10).

    U1 = m_hat (g + az) / (cos phi cos theta) (Appendix B's altitude law in
    z up, erratum 1; the tilt floor 0.05 of :func:`thrust_and_attitude`).
    The x/y laws' desired accelerations become Appendix B's virtual controls
    through its translational model x'' = U1 Ux / m, y'' = U1 Uy / m:
    Ux = m_hat ax / U1, Uy = m_hat ay / U1, both 0 when U1 = 0.  The roll
    law's reference, rate and acceleration are Appendix B's ``X``,
    ``X_dot``, ``X_dot_dot`` (e1 = X - phi): the measured x, x' and the x
    acceleration of that model, U1 Ux / m_hat; pitch's are y, y' and
    U1 Uy / m_hat.  No scaling, no sign change, no tilt limit, no command
    filter (Appendix B has none).

    Returns (U1, phi_r, dphi_r, ddphi_r, theta_r, dtheta_r, ddtheta_r).
    """
    tilt = max(math.cos(phi) * math.cos(theta), 0.05)
    U1 = m_hat * (g + az) / tilt
    Ux, Uy = 0.0, 0.0
    if U1 != 0.0:
        Ux, Uy = m_hat * ax / U1, m_hat * ay / U1
    return U1, x, dx, U1 * Ux / m_hat, y, dy, U1 * Uy / m_hat


@jitable_inline
def filter_accel(wn, zeta, target, x, dx):
    """The command filter's acceleration x'' = wn^2 (target - x) - 2 zeta wn x'."""
    return wn * wn * (target - x) - 2.0 * zeta * wn * dx


@jitable_inline
def filter_advance(x, dx, ddx, dtc):
    """One control period of the command filter with its acceleration held
    over the period (as the plant's is): the new (x, x')."""
    return x + dtc * dx + 0.5 * dtc * dtc * ddx, dx + dtc * ddx
