"""
The loader's valve block: metering orifices, spools and their dynamics.

Orifice (metering edge, sharp-edged turbulent flow with a laminar region
near dp = 0 so that the model stays smooth)::

    Q = Cd A sqrt(2 / rho) dp / (dp^2 + dp_l^2)^(1/4)

which is Cd A sqrt(2 abs(dp) / rho) sign(dp) for abs(dp) >> dp_l and linear in
dp (laminar) for abs(dp) << dp_l.

Spools: the position s is normalised to [-1, 1] (+1: the section's
cylinder extends, -1: it retracts; like a joystick command).  Second-order
dynamics, command force against a centring spring and viscous damping::

    s'' = omega^2 (u - s) - 2 zeta omega s'

The centring spring -omega^2 s is one linear law for both directions: the
spring force does not change (in particular it does not double) when the
spool moves back towards the centre, the error of earlier excavator valve
models that Ding et al. corrected; +u and -u give mirror-image responses.

Metering edges open linearly beyond an ``overlap``: A_PA = A_max clip((s -
s0) / (1 - s0), 0, 1) for the edges that open with s > 0 (P->A, B->T) and
the same in -s for P->B and A->T.  The open-centre passage (neutral flow
of the fixed-displacement pump to the next section) closes linearly:
A_c = A_c,max clip(1 - abs(s) / s_c, 0, 1).

Valve block: tilt priority (tandem).  The pump feeds the tilt (bucket)
section; the lift section is fed only through the tilt section's open
centre, so that a shifted tilt spool takes the pump's flow first and the
lift gets what the tilt leaves (nothing with the tilt spool fully open).
That is the arrangement of wheel-loader valves with a fixed-displacement
pump: bucket levelling and dumping must not stall when the lift is heavily
loaded, and the lift pressure cannot draw the flow away from the bucket.
Each supply edge has a load check valve (no back-flow from a loaded
cylinder into the supply); the cylinder ports have anti-cavitation (make-up)
valves from tank and port relief valves to tank (the characteristic of
:class:`~wheel_loader_kinematics.hydraulics.pump.Relief` at the port's
setting, above the main relief's).  A lift float position is not modelled.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ['check_valve', 'CRACKING_PRESSURE', 'orifice', 'section_flows', 'Spool',
           'spool_acceleration', 'spool_openings']

#: Pressure (Pa) over which a check valve (load check, make-up) opens fully.
CRACKING_PRESSURE = 2.0e4

# Each law below is written once, for a float, an array or numba's compiled
# code alike (numpy's ufuncs take all three, without branches on the values):
# the Python model (coupling) and the compiled one (kernel) call the same
# functions.


def orifice(area: Any, dp: Any, cd: float, density: float, laminar_pressure: float) -> Any:
    """Flow (m^3/s) through a metering edge of ``area`` (m^2) under ``dp`` (Pa)."""
    return cd * area * np.sqrt(2.0 / density) * dp / np.sqrt(
        np.sqrt(dp * dp + laminar_pressure * laminar_pressure))


def check_valve(area: Any, dp: Any, cd: float, density: float,
                laminar_pressure: float) -> Any:
    """
    Flow (m^3/s) through a check valve of full ``area``: only with dp > 0.

    The opening grows smoothly over :data:`CRACKING_PRESSURE`, a cubic
    smoothstep 3 x^2 - 2 x^3 of x = dp / dp_c, so that the flow and its
    slope are continuous at dp = 0 (nothing flows backwards, ever).
    """
    x = np.minimum(np.maximum(dp / CRACKING_PRESSURE, 0.0), 1.0)
    return orifice(area * x * x * (3.0 - 2.0 * x), np.maximum(dp, 0.0), cd, density,
                   laminar_pressure)


def spool_openings(s: Any, overlap: float, centre_closed: float) -> tuple[Any, Any, Any]:
    """
    Return a spool's opening fractions at position s: extend edges, retract edges, centre.

    The metering edges open linearly beyond the ``overlap``, the open centre
    closes linearly by ``centre_closed`` (the module's docstring).
    """
    span = 1.0 - overlap
    return (np.minimum(np.maximum((s - overlap) / span, 0.0), 1.0),
            np.minimum(np.maximum((-s - overlap) / span, 0.0), 1.0),
            np.minimum(np.maximum(1.0 - np.abs(s) / centre_closed, 0.0), 1.0))


def section_flows(areas: Any, s: Any, p_in: Any, pa: Any, pb: Any, p_next: Any,
                  pt: float, cd: float, density: float, laminar_pressure: float
                  ) -> tuple[Any, Any, Any, Any, Any]:
    """
    Return one valve section's flows (m^3/s): P->A, P->B, A->T, B->T and the open centre.

    ``areas``: the spool's (supply_a, supply_b, return_a, return_b, centre,
    overlap, centre_closed), :meth:`Spool.row`; the inlet ``p_in`` feeds A
    and B through load checks, A and B drain to the tank at ``pt``, and the
    open centre passes the inlet on to ``p_next``.
    """
    ext, ret, ctr = spool_openings(s, areas[5], areas[6])
    return (check_valve(areas[0] * ext, p_in - pa, cd, density, laminar_pressure),
            check_valve(areas[1] * ret, p_in - pb, cd, density, laminar_pressure),
            orifice(areas[2] * ret, pa - pt, cd, density, laminar_pressure),
            orifice(areas[3] * ext, pb - pt, cd, density, laminar_pressure),
            orifice(areas[4] * ctr, p_in - p_next, cd, density, laminar_pressure))


def spool_acceleration(command: Any, position: Any, velocity: Any, frequency: float,
                       damping: float) -> Any:
    """Spool acceleration s'' = omega^2 (u - s) - 2 zeta omega s' (omega = 2 pi f)."""
    omega = 2.0 * np.pi * frequency
    return omega * omega * (command - position) - 2.0 * damping * omega * velocity


@dataclass(frozen=True)
class Spool:
    """
    One section of the valve block: metering areas (m^2) at full stroke.

    ``supply_a`` (P->A, piston side, opens with s > 0), ``supply_b`` (P->B,
    annulus side, s < 0), ``return_a`` (A->T, s < 0), ``return_b`` (B->T,
    s > 0), ``centre`` (open-centre passage in neutral), ``overlap`` (the
    dead band of the metering edges, fraction of the stroke) and
    ``centre_closed`` (abs(s) at which the open centre is closed).
    """

    supply_a: float
    supply_b: float
    return_a: float
    return_b: float
    centre: float
    overlap: float = 0.15
    centre_closed: float = 0.6

    def row(self) -> tuple[float, ...]:
        """Return the areas and edges in the order :func:`section_flows` reads them."""
        return (self.supply_a, self.supply_b, self.return_a, self.return_b, self.centre,
                self.overlap, self.centre_closed)
