"""
Fixed-displacement pump and main relief valve.

The pump turns with the engine (no gearbox ratio: pump speed = engine
speed) and delivers Q = D n / 60 eta_v (D displacement per revolution,
n engine speed in rev/min, eta_v volumetric efficiency), whatever the
pressure.  The main relief valve opens above its setting with a linear
override: Q_relief = (p - p_set - delta / 2) / R above p_set + delta, so
that the pressure at full pump flow through the relief is p_set + delta / 2
+ R Q_pump (the pressure-flow characteristic of a direct-acting relief,
ISO 4411); over the cracking band p_set .. p_set + delta (delta = 0.1 MPa)
the flow grows as (p - p_set)^2 / (2 delta R), so the characteristic is
smooth (continuous slope) for the implicit integrator.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any

import numpy as np

__all__ = ['CRACKING_BAND', 'Pump', 'Relief', 'relief_flow']

#: Cracking band (Pa) of the relief valve over which it opens smoothly.
CRACKING_BAND = 1.0e5


def relief_flow(p: Any, pressure: float, override: float) -> Any:
    """
    Flow (m^3/s) through a relief valve set at ``pressure`` at an inlet pressure p (Pa).

    Nothing below the setting; over :data:`CRACKING_BAND` d the opening
    grows as x^2 / (2 d) (x = p - p_set), then Q = (x - d / 2) / override: one
    law for a float, an array and the compiled model (numpy's ufuncs, no
    branch on the value: with y = min(x, d), y^2 / (2 d) + (x - y) is both).
    """
    x = np.maximum(p - pressure, 0.0)
    y = np.minimum(x, CRACKING_BAND)
    return (y * y / (2.0 * CRACKING_BAND) + (x - y)) / override


@dataclass(frozen=True)
class Pump:
    """
    Fixed-displacement pump driven by the engine.

    ``displacement`` (m^3/rev), ``engine_speed_rpm`` (rev/min),
    ``volumetric_efficiency`` (0 < eta_v <= 1).
    """

    displacement: float
    engine_speed_rpm: float
    volumetric_efficiency: float

    @property
    def flow(self) -> float:
        """Return the delivered flow in m^3/s: D n / 60 eta_v."""
        return self.displacement * self.engine_speed_rpm / 60.0 * self.volumetric_efficiency


@dataclass(frozen=True)
class Relief:
    """
    Main relief valve: ``pressure`` setting (Pa), ``override`` gradient (Pa s/m^3).

    The valve passes nothing below the setting, opens smoothly over
    :data:`CRACKING_BAND` and passes Q = (p - p_set - delta / 2) / override
    beyond.
    """

    pressure: float
    override: float

    def flow(self, p: Any) -> Any:
        """Flow (m^3/s) through the valve at an inlet pressure p (Pa, tank at 0)."""
        return relief_flow(p, self.pressure, self.override)

    def full_flow_pressure(self, flow: float) -> float:
        """Pressure (Pa) at which the open valve passes ``flow`` (m^3/s): p_set + d/2 + R Q."""
        if flow * self.override < 0.5 * CRACKING_BAND:
            return self.pressure + math.sqrt(2.0 * CRACKING_BAND * self.override * flow)
        return self.pressure + 0.5 * CRACKING_BAND + self.override * flow
