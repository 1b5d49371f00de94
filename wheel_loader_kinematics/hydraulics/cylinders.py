"""
Double-acting cylinders: chambers, friction and end stops.

Each cylinder (or set of equal cylinders in parallel) has a piston chamber
a and an annulus chamber b with the areas of
:class:`~wheel_loader_kinematics.loader.hinge.Cylinder`; with the pin-to-pin
length r in [r_min, r_max] the chamber volumes are V_a = V_a0 + A_a (r -
r_min) and V_b = V_b0 + A_b (r_max - r) (V_0: dead volumes, hoses
included).  Pressure build-up (constant effective bulk modulus beta, mass
conservation of the oil)::

    dp/dt = beta / V (Q_in - A v - Q_leak)

with a cavitation floor: below the vapour pressure (within a band of 10
kPa above it) a falling pressure stops falling; the chamber's missing oil
volume is then vapour.  Internal leakage across the piston is laminar,
Q_leak = c_l (p_a - p_b).

Seal friction: the steady-state (Stribeck) friction curve of Tran,
Hafizah and Yanada (2012, "Modeling of dynamic friction behaviors of
hydraulic cylinders", Mechatronics 22(1), 65-75: the sliding-regime
characteristic of their LuGre-based model, static friction F_s falling to
the Coulomb level F_c over the Stribeck velocity v_st, plus the viscous
term sigma_2 v of the oil film under the seals), with the sign smoothed at
v = 0 over v_w (an implicit integrator needs a continuous force)::

    F_f = tanh(v / v_w) (F_c + (F_s - F_c) exp(-(v / v_st)^2)) + sigma_2 v

``coulomb_friction`` F_c, ``stribeck_friction`` F_s - F_c (>= 0),
``stribeck_velocity`` v_st, ``viscous_friction`` sigma_2 and
``friction_velocity`` v_w; F_f v >= 0 at every v.

Line losses between the valve block and each cylinder port (a hose or
pipe of length L and bore d on each port; the state's chamber pressure is
the pressure of the lumped oil volume, hoses included, and the line's
friction lies between it and the piston).  Laminar flow, Hagen-Poiseuille
(Darcy friction factor f = 64 / Re)::

    dp_lam = 128 mu L Q / (pi d^4)

turbulent flow in a smooth pipe, Darcy-Weisbach with Blasius' friction
factor f = 0.3164 Re^(-1/4) (H. Blasius, "Das Aehnlichkeitsgesetz bei
Reibungsvorgaengen in Fluessigkeiten", Forschungsheft 131, VDI, 1913;
valid for smooth pipes up to Re = 1e5)::

    dp_turb = f (L / d) rho u abs(u) / 2,   u = 4 Q / (pi d^2),  Re = abs(u) d / nu

(both in White, *Fluid Mechanics*, ch. 6, "Viscous flow in ducts":
laminar pipe flow and the smooth-pipe friction factor), with the
fittings' losses K rho u abs(u) / 2 added to the turbulent drop (K summed
over the line's fittings: Crane Co., *Flow of Fluids Through Valves,
Fittings and Pipe*, Technical Paper 410, its resistance coefficients: a
standard 90 deg elbow 30 f_T, a tee through its branch 60 f_T, with f_T =
0.023 at 1", the entrance 0.5 and the exit 1.0; two elbows, a tee, the
entrance and the exit: K = 4.3, taken as 4), blended by their
quadrature sum, dp = sign(Q) sqrt(dp_lam^2 + dp_turb^2): the laminar law
at small flows, Blasius' at large (the two are equal at Re = 1191, where
the sum is 41 % above either).  Flow into the piston chamber, Q_a = A_a v,
comes through its line; the annulus's, Q_b = A_b v, leaves through its
own: the piston's force is (p_a - dp(Q_a)) A_a - (p_b + dp(Q_b)) A_b, and
the lines dissipate dp(Q_a) Q_a + dp(Q_b) Q_b >= 0 (``W_lines``).  Each
port has ``line_count`` equal lines in parallel, each passing 1 / n of the
set's flow (one line from the valve's port, or one to each cylinder).
A line of ``line_length`` 0 and ``line_fittings`` 0 is none.

End stops: a stiff contact of Hunt-Crossley form, F = k d + lambda d d'
on the penetration d beyond a stroke end, elastic energy k d^2 / 2 and
dissipated power lambda d v^2.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ['BLASIUS', 'CAVITATION_BAND', 'chamber_volumes', 'Chambers', 'end_stop',
           'line_force', 'line_loss', 'pressure_rate', 'seal_friction']

#: Pressure band (Pa) above the vapour pressure over which the floor acts.
CAVITATION_BAND = 1.0e4
#: Blasius' smooth-pipe friction factor f = BLASIUS Re^(-1/4).
BLASIUS = 0.3164

# Each law below is written once, for a float, an array or numba's compiled
# code alike (numpy's ufuncs take all three, without branches on the values):
# the Python model (coupling) and the compiled one (kernel) call the same
# functions; :class:`Chambers` gives them its fields.


def chamber_volumes(r: Any, r_min: float, r_max: float, piston_area: float,
                    annulus_area: float, dead_piston: float, dead_annulus: float
                    ) -> tuple[Any, Any]:
    """
    Return the oil volumes (m^3) of the piston and annulus chambers at length r (m).

    V_a = V_a0 + A_a (r - r_min), V_b = V_b0 + A_b (r_max - r) (the module's
    docstring; the dead volumes with the hoses).
    """
    return dead_piston + piston_area * (r - r_min), dead_annulus + annulus_area * (r_max - r)


def seal_friction(v: Any, coulomb: float, stribeck: float, stribeck_velocity: float,
                  viscous: float, friction_velocity: float) -> Any:
    """
    Return the seals' force (N) opposing a length rate v (m/s): the Stribeck curve.

    F_f = tanh(v / v_w) (F_c + (F_s - F_c) exp(-(v / v_st)^2)) + sigma_2 v
    (Tran, Hafizah and Yanada 2012: the module's docstring), with
    ``stribeck`` = F_s - F_c.
    """
    s = v / stribeck_velocity
    return np.tanh(v / friction_velocity) * (coulomb + stribeck * np.exp(-s * s)) + viscous * v


def end_stop(r: Any, v: Any, r_min: float, r_max: float, stiffness: float,
             damping: float) -> tuple[Any, Any, Any]:
    """
    End-stop force (N, + pushes the pins apart), elastic energy (J) and dissipation (W).

    Zero within the stroke; beyond an end, the Hunt-Crossley contact F = k d
    + lambda d d' pushing back (d the penetration, d' its rate).
    """
    over, under = np.maximum(r - r_max, 0.0), np.maximum(r_min - r, 0.0)
    force = -over * (stiffness + damping * v) + under * (stiffness - damping * v)
    return (force, 0.5 * stiffness * (over * over + under * under),
            damping * (over + under) * v * v)


def line_loss(q: Any, length: float, bore: float, fittings: float, density: float,
              viscosity: float) -> Any:
    """
    Pressure drop (Pa, the sign of q) of flow q (m^3/s) through a line of length and bore (m).

    sign(q) sqrt(dp_lam^2 + dp_turb^2): Hagen-Poiseuille dp_lam = 128 mu L
    Q / (pi d^4) and Darcy-Weisbach with Blasius' f = 0.3164 Re^(-1/4)
    and the fittings' resistance coefficients K, dp_turb = (f L / d + K)
    rho u abs(u) / 2 (the module's docstring); ``viscosity`` nu is
    kinematic (m^2/s, mu = rho nu).
    """
    u = q / (0.25 * np.pi * bore * bore)
    laminar = 32.0 * density * viscosity * length / (bore * bore) * u
    k = 0.5 * BLASIUS * (viscosity / bore) ** 0.25 * density * length / bore
    fit = 0.5 * fittings * density
    speed = np.abs(u)
    turbulent = (k * speed ** 0.75 + fit * speed) * u
    return np.copysign(np.sqrt(laminar * laminar + turbulent * turbulent), u)


def line_force(v: Any, piston_area: float, annulus_area: float, length: float, bore: float,
               fittings: float, count: float, density: float, viscosity: float
               ) -> tuple[Any, Any]:
    """
    Return the lines' force on the pistons (N, opposing v) and their dissipation (W).

    ``count`` equal lines in parallel on each port, each passing 1 / n of
    the set's flow: dp(A_a v / n) A_a + dp(A_b v / n) A_b of
    :func:`line_loss` (``viscosity`` kinematic, m^2/s; the areas the
    set's), and its power, that force times v (>= 0).
    """
    dpa = line_loss(piston_area * v / count, length, bore, fittings, density, viscosity)
    dpb = line_loss(annulus_area * v / count, length, bore, fittings, density, viscosity)
    force = dpa * piston_area + dpb * annulus_area
    return force, force * v


def pressure_rate(p: Any, volume: Any, net_flow: Any, bulk_modulus: float,
                  vapour_pressure: float) -> Any:
    """dp/dt = beta / V Q_net, a falling pressure floored at the vapour pressure."""
    floor = np.minimum(np.maximum((p - vapour_pressure) / CAVITATION_BAND, 0.0), 1.0)
    # floor where the flow is negative, 1 where it is not (0 <= floor <= 1)
    return bulk_modulus / volume * net_flow * np.maximum(floor, 1.0 * (net_flow >= 0.0))


@dataclass(frozen=True)
class Chambers:
    """
    Hydraulic data of one cylinder set (besides its areas and stroke).

    ``dead_volume_piston``, ``dead_volume_annulus`` (m^3, hoses included),
    ``leakage`` (m^3/(s Pa), across the piston), ``coulomb_friction`` (N),
    ``viscous_friction`` (N s/m), ``friction_velocity`` (m/s, the smoothing
    of the sign at v = 0), ``stribeck_friction`` (N, static above Coulomb
    friction), ``stribeck_velocity`` (m/s), ``stop_stiffness`` (N/m),
    ``stop_damping`` (N s/m^2, Hunt-Crossley lambda), ``line_length`` (m,
    of the line on each port), ``line_bore`` (m), ``line_fittings`` (the
    summed resistance coefficients K of its fittings) and ``line_count``
    (equal lines in parallel on each port); length and fittings 0: no line.
    The line defaults are a 5-t class circuit's: 3.5 m of 25 mm hose (1",
    SAE 100R2 size -16) from the valve block along the frame to each port,
    with two elbows, a tee, the entrance and the exit (K = 4: the module's
    docstring).
    """

    dead_volume_piston: float
    dead_volume_annulus: float
    leakage: float = 0.0
    coulomb_friction: float = 0.0
    viscous_friction: float = 0.0
    friction_velocity: float = 1.0e-3
    stop_stiffness: float = 2.0e9
    stop_damping: float = 2.0e10
    stribeck_friction: float = 0.0
    stribeck_velocity: float = 1.0e-2
    line_length: float = 3.5
    line_bore: float = 0.025
    line_fittings: float = 4.0
    line_count: float = 1.0

    def friction(self, v: Any) -> Any:
        """Return the seals' force (N) opposing a length rate v (m/s): :func:`seal_friction`."""
        return seal_friction(v, self.coulomb_friction, self.stribeck_friction,
                             self.stribeck_velocity, self.viscous_friction,
                             self.friction_velocity)

    def line_force(self, v: Any, piston_area: float, annulus_area: float, density: float,
                   viscosity: float) -> tuple[Any, Any]:
        """Return the lines' force (N, opposing v) and dissipation (W): :func:`line_force`."""
        return line_force(v, piston_area, annulus_area, self.line_length, self.line_bore,
                          self.line_fittings, self.line_count, density, viscosity)

    def stop(self, r: Any, v: Any, r_min: float, r_max: float) -> tuple[Any, Any, Any]:
        """Return the end stop's force (N), elastic energy (J) and dissipation (W)."""
        return end_stop(r, v, r_min, r_max, self.stop_stiffness, self.stop_damping)
