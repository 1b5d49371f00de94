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
Q_leak = c_l (p_a - p_b).  Friction (Coulomb plus viscous, smooth at
v = 0): F_f = F_c tanh(v / v_s) + c_v v.  End stops: a stiff contact of
Hunt-Crossley form, F = k d + lambda d d' on the penetration d beyond a
stroke end, elastic energy k d^2 / 2 and dissipated power lambda d v^2.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any

import numpy as np

__all__ = ['CAVITATION_BAND', 'Chambers', 'pressure_rate']

#: Pressure band (Pa) above the vapour pressure over which the floor acts.
CAVITATION_BAND = 1.0e4


@dataclass(frozen=True)
class Chambers:
    """
    Hydraulic data of one cylinder set (besides its areas and stroke).

    ``dead_volume_piston``, ``dead_volume_annulus`` (m^3, hoses included),
    ``leakage`` (m^3/(s Pa), across the piston), ``coulomb_friction`` (N),
    ``viscous_friction`` (N s/m), ``friction_velocity`` (m/s, the smoothing
    of the Coulomb term), ``stop_stiffness`` (N/m), ``stop_damping``
    (N s/m^2, Hunt-Crossley lambda).
    """

    dead_volume_piston: float
    dead_volume_annulus: float
    leakage: float = 0.0
    coulomb_friction: float = 0.0
    viscous_friction: float = 0.0
    friction_velocity: float = 1.0e-3
    stop_stiffness: float = 2.0e9
    stop_damping: float = 2.0e10

    def friction(self, v: Any) -> Any:
        """Friction force (N) opposing a length rate v (m/s); F_f v >= 0."""
        tanh = math.tanh if type(v) is float else np.tanh
        return self.coulomb_friction * tanh(v / self.friction_velocity) \
            + self.viscous_friction * v

    def stop(self, r: Any, v: Any, r_min: float, r_max: float) -> tuple[Any, Any, Any]:
        """
        End-stop force (N, + pushes the pins apart), elastic energy (J) and dissipation (W).

        Zero within the stroke; beyond an end, F = k d + lambda d d' pushing
        back (d the penetration, d' its rate).
        """
        if type(r) is float:
            over, under = max(r - r_max, 0.0), max(r_min - r, 0.0)
        else:
            over = np.maximum(r - r_max, 0.0)
            under = np.maximum(r_min - r, 0.0)
        k, lam = self.stop_stiffness, self.stop_damping
        force = -over * (k + lam * v) + under * (k - lam * v)
        elastic = 0.5 * k * (over * over + under * under)
        dissipation = lam * (over + under) * v * v
        return force, elastic, dissipation


def pressure_rate(p: Any, volume: Any, net_flow: Any, bulk_modulus: float,
                  vapour_pressure: float) -> Any:
    """dp/dt = beta / V Q_net, a falling pressure floored at the vapour pressure."""
    if type(p) is float and type(net_flow) is float:
        floor = min(max((p - vapour_pressure) / CAVITATION_BAND, 0.0), 1.0)
        return bulk_modulus / volume * net_flow * (floor if net_flow < 0.0 else 1.0)
    floor = np.clip((p - vapour_pressure) / CAVITATION_BAND, 0.0, 1.0)
    return bulk_modulus / volume * net_flow * np.where(net_flow < 0.0, floor, 1.0)
