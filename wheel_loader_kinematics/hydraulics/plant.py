"""
The circuit and linkage stepped in fixed time steps: the node's hydraulic plant.

The state is that of :mod:`~wheel_loader_kinematics.hydraulics.coupling`
(:data:`~wheel_loader_kinematics.hydraulics.coupling.STATE`: q = th2, th14,
q', the spools, the six pressures) with its energy accumulators, and the
right-hand side is the same function (``coupling._eval``), so the plant and
the variable-step reference (:func:`~wheel_loader_kinematics.hydraulics.
coupling.simulate`, BDF) integrate one model.  Positions and rates of every
body come from the closed-form kinematics at every evaluation and at every
output (:func:`~wheel_loader_kinematics.compound.inverse`).

Scheme: the two-stage singly diagonally implicit Runge-Kutta method of
Alexander (1977), gamma = 1 - 1/sqrt(2): L-stable and stiffly accurate,
of order 2, so that the fast modes (oil springs of small volumes, stiff
end stops, the smoothed friction at v = 0) are damped in one step whatever
the step::

    Y1 = y_n + h gamma f(t_n + gamma h, Y1)
    Y2 = y_n + h (1 - gamma) f(Y1) + h gamma f(t_n + h, Y2),    y_n+1 = Y2

Each stage is solved by simplified Newton, (I - h gamma J) dY = -G(Y), J
the Jacobian of f by forward differences taken in one vectorised call of
the right-hand side (all 15 columns at once); J is kept from step to step
and rebuilt only when Newton converges slowly or fails (then the step is
repeated; a step that fails with a fresh J is halved, at most
:data:`MAX_HALVINGS` times).  The energy accumulators take the same
weights: E_n+1 = E_n + h ((1 - gamma) P(Y1) + gamma P(Y2)), so the balance
of the coupling module holds to the scheme's truncation error (the
reference integrator closes it to 1e-6 of the pump work).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
import math

import numpy as np
from wheel_loader_kinematics.compound import inverse, State
from wheel_loader_kinematics.hydraulics import coupling
from wheel_loader_kinematics.hydraulics.circuit import Circuit
from wheel_loader_kinematics.loader.dynamics import require_bodies
from wheel_loader_kinematics.loader.hinge import gravity, Linkage

__all__ = ['GAMMA', 'MAX_HALVINGS', 'Plant', 'PlantError', 'PlantOutput']

#: The SDIRK coefficient gamma = 1 - 1/sqrt(2) (L-stable, order 2).
GAMMA = 1.0 - math.sqrt(0.5)
#: Most halvings of a step whose Newton iteration fails.
MAX_HALVINGS = 6
#: Most Newton iterations per stage.
MAX_ITERATIONS = 12

_N = len(coupling.STATE)
_E = len(coupling.ENERGY_TERMS)
# Newton tolerances per state variable (rad, rad/s, spool, spool/s, Pa).
_ATOL = np.array([1e-9, 1e-9, 1e-6, 1e-6, 1e-8, 1e-6, 1e-8, 1e-6] + [1e2] * 6)
_RTOL = 1e-7
# Forward-difference increments of the Jacobian (the same units).
_DELTA = np.array([1e-7, 1e-7, 1e-6, 1e-6, 1e-6, 1e-4, 1e-6, 1e-4] + [1e2] * 6)

Commands = Callable[[float], tuple[float, float]]


class PlantError(RuntimeError):
    """The implicit step did not converge, or the state it reached is not finite."""


@dataclass(frozen=True)
class PlantOutput:
    """
    The plant at one instant.

    ``state``: the closed-form State at q, q' with the accelerations of
    the equations of motion; ``forces`` (lift, bucket) cylinder forces (N,
    + pushing: p_a A_a - p_b A_b - friction + end stop); ``pressures``
    name -> Pa (the six of :data:`~wheel_loader_kinematics.hydraulics.
    coupling.PRESSURES`); ``spools`` (bucket, lift) positions in [-1, 1];
    ``commands`` (bucket, lift) the commands of the last step; ``flows``
    name -> m^3/s; ``friction``, ``stop_forces`` (lift, bucket) in N.
    """

    state: State
    forces: tuple[float, float]
    pressures: dict[str, float]
    spools: tuple[float, float]
    commands: tuple[float, float]
    flows: dict[str, float]
    friction: tuple[float, float]
    stop_forces: tuple[float, float]


class Plant:
    """
    One loader's circuit and linkage, stepped by the L-stable SDIRK scheme.

    ``q`` (th2, th14; rad) and ``qd`` (rad/s) start the linkage; without
    ``pressures`` the chambers start at the holding pressures of q
    (:func:`~wheel_loader_kinematics.hydraulics.coupling.holding_pressures`)
    and the spools centred.  ``max_step`` (s) bounds the step:
    :meth:`advance` takes equal steps no longer than it.
    """

    def __init__(self, linkage: Linkage, circuit: Circuit, q: tuple[float, float],
                 qd: tuple[float, float] = (0.0, 0.0), *, payload: float = 0.0,
                 g: float | None = None, max_step: float = 0.01,
                 pressures: tuple[float, ...] | None = None,
                 spools: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)) -> None:
        """Start at q, qd (see the class docstring)."""
        require_bodies(linkage)
        if not (math.isfinite(max_step) and max_step > 0.0):
            raise ValueError(f'max_step must be a positive number of s, got {max_step!r}')
        self.linkage = linkage
        self.circuit = circuit
        self.payload = float(payload)
        self.g = gravity() if g is None else float(g)
        self.max_step = float(max_step)
        self.time = 0.0
        self.commands = (0.0, 0.0)
        self.energies = np.zeros(_E)
        self.steps = 0
        self.evaluations = 0
        self.jacobians = 0
        self._jac: np.ndarray | None = None
        self._iteration: tuple[float, np.ndarray] | None = None  # (h gamma, inverse matrix)
        self._rate: tuple[np.ndarray, np.ndarray] | None = None  # f, P at self.y
        if pressures is None:
            pressures = coupling.holding_pressures(linkage, circuit, q, self.payload, self.g)
        self.y = np.array([q[0], q[1], qd[0], qd[1], *spools, *pressures], dtype=float)
        if self.y.shape != (_N,) or not np.all(np.isfinite(self.y)):
            raise ValueError(f'plant state must be {_N} finite numbers, got {self.y!r}')

    # ------------------------------------------------------------------
    # Settings.

    def set_circuit(self, circuit: Circuit) -> None:
        """Replace the circuit (e.g. another engine speed); the state carries on."""
        if circuit != self.circuit:
            self.circuit = circuit
            self._forget()

    def set_payload(self, payload: float) -> None:
        """Replace the payload (kg at the load centre); the state carries on."""
        if float(payload) != self.payload:
            self.payload = float(payload)
            self._forget()

    def hold(self) -> None:
        """
        Bring the machine to rest where it is: spools centred, rates zero.

        The cylinder chambers take the holding pressures of the pose (the
        gallery and the carry-over passage tank pressure): the closed ports
        of the centred spools hold the load, and stepping on with centred
        commands keeps it there (moved only by the modelled leakage).
        """
        q = (float(self.y[0]), float(self.y[1]))
        pressures = coupling.holding_pressures(self.linkage, self.circuit, q, self.payload,
                                               self.g)
        self.y = np.array([q[0], q[1], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, *pressures])
        self.commands = (0.0, 0.0)
        self._rate = None

    def _forget(self) -> None:
        self._jac = None
        self._iteration = None
        self._rate = None

    # ------------------------------------------------------------------
    # The right-hand side.

    def _f(self, y: np.ndarray, u: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
        """Rates (14,) and powers (9,) at one state (the scalar path of the kinematics)."""
        self.evaluations += 1
        res = coupling._eval(self.linkage, self.circuit, [float(v) for v in y], u,
                             self.payload, self.g)
        return (np.array([float(v) for v in res['rates']]),
                np.array([float(v) for v in res['powers']]))

    def _jacobian(self, y: np.ndarray, u: tuple[float, float]) -> np.ndarray:
        """df/dy (14, 14) by forward differences, all columns in one vectorised call."""
        self.jacobians += 1
        columns = np.repeat(y[:, None], _N + 1, axis=1)
        columns[np.arange(_N), np.arange(1, _N + 1)] += _DELTA
        res = coupling._eval(self.linkage, self.circuit, columns, u, self.payload, self.g)
        rates = np.stack(np.broadcast_arrays(*res['rates']), 0).reshape(_N, _N + 1)
        return (rates[:, 1:] - rates[:, :1]) / _DELTA

    def _matrix(self, hg: float) -> np.ndarray:
        """Return the inverse of I - h gamma J (J kept; rebuilt when h changes)."""
        if self._iteration is None or self._iteration[0] != hg:
            assert self._jac is not None
            self._iteration = (hg, np.linalg.inv(np.eye(_N) - hg * self._jac))
        return self._iteration[1]

    def _stage(self, base: np.ndarray, hg: float, guess: np.ndarray, u: tuple[float, float]
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """
        Solve Y = base + h gamma f(Y) by Newton; None if it does not converge.

        The Jacobian is kept while the corrections shrink fast (by 3 or more
        per iteration); otherwise it is rebuilt at the current iterate (at
        most twice per stage), e.g. when an orifice leaves its laminar region.
        """
        inv = self._matrix(hg)
        y = guess.copy()
        previous = math.inf
        rebuilt = 0
        for _ in range(MAX_ITERATIONS):
            f, _p = self._f(y, u)
            if not np.all(np.isfinite(f)):
                return None
            dy = inv @ (base + hg * f - y)
            y = y + dy
            norm = float(np.max(np.abs(dy) / (_ATOL + _RTOL * np.abs(y))))
            if not math.isfinite(norm):
                return None
            if norm <= 1.0:
                f, p = self._f(y, u)
                if not (np.all(np.isfinite(f)) and np.all(np.isfinite(p))):
                    return None
                return y, f, p
            if norm > 0.5 * previous:
                if rebuilt == 2:
                    return None
                rebuilt += 1
                self._jac = self._jacobian(y, u)
                self._iteration = None
                inv = self._matrix(hg)
                previous = math.inf
            else:
                previous = norm
        return None

    # ------------------------------------------------------------------
    # Stepping.

    def _try_step(self, h: float, u: tuple[float, float]) -> bool:
        y0 = self.y
        if self._rate is None:
            self._rate = self._f(y0, u)
            if not np.all(np.isfinite(self._rate[0])):
                raise PlantError('hydraulic plant: the rates at the current state are not '
                                 'finite')
        if self._jac is None:
            self._jac = self._jacobian(y0, u)
            self._iteration = None
        hg = h * GAMMA
        f0 = self._rate[0]
        first = self._stage(y0, hg, y0 + hg * f0, u)
        if first is None:
            return False
        y1, f1, p1 = first
        base = y0 + h * (1.0 - GAMMA) * f1
        second = self._stage(base, hg, y1 + h * (1.0 - 2.0 * GAMMA) * f1, u)
        if second is None:
            return False
        y2, f2, p2 = second
        self.y = y2
        self._rate = (f2, p2)
        self.energies = self.energies + h * ((1.0 - GAMMA) * p1 + GAMMA * p2)
        self.time += h
        self.steps += 1
        return True

    def step(self, h: float, commands: tuple[float, float]) -> None:
        """
        One step of ``h`` s with the spool commands (bucket, lift) held over it.

        Rebuilds the Jacobian and repeats the step when Newton fails; halves
        the step when it fails with a fresh Jacobian.  Raises
        :class:`PlantError` if it cannot converge or reaches a non-finite state.
        """
        u = (float(commands[0]), float(commands[1]))
        if u != self.commands:
            self.commands = u
            self._rate = None
        self._advance(h, u, 0)

    def _advance(self, h: float, u: tuple[float, float], depth: int) -> None:
        if self._try_step(h, u):
            return
        self._jac = None
        self._iteration = None
        if self._try_step(h, u):
            return
        if depth >= MAX_HALVINGS:
            raise PlantError(f'hydraulic plant: the implicit step did not converge at '
                             f't = {self.time:.6f} s (step {h:.3g} s)')
        self._advance(0.5 * h, u, depth + 1)
        self._advance(0.5 * h, u, depth + 1)

    def advance(self, duration: float, commands: tuple[float, float]) -> None:
        """Step over ``duration`` s in equal steps of at most ``max_step``."""
        if not (math.isfinite(duration) and duration >= 0.0):
            raise PlantError(f'hydraulic plant: cannot step over {duration!r} s')
        if duration == 0.0:
            return
        n = max(1, math.ceil(duration / self.max_step - 1e-9))
        for _ in range(n):
            self.step(duration / n, commands)

    def run(self, commands: Commands, t_end: float, step: float | None = None
            ) -> tuple[np.ndarray, np.ndarray]:
        """
        Step from the current time to ``t_end`` with ``commands(t)`` sampled per step.

        Returns the times (n,) and the states with energies (n, 14 + 9),
        the first row the current state (for :func:`coupling.record`).
        """
        h = self.max_step if step is None else float(step)
        times, rows = [self.time], [np.concatenate([self.y, self.energies])]
        n = max(1, math.ceil((t_end - self.time) / h - 1e-9))
        h = (t_end - self.time) / n
        for _ in range(n):
            self.step(h, commands(self.time + h))
            times.append(self.time)
            rows.append(np.concatenate([self.y, self.energies]))
        return np.array(times), np.array(rows)

    # ------------------------------------------------------------------
    # Output.

    def output(self) -> PlantOutput:
        """Return the plant now: closed-form State with its accelerations, forces, pressures."""
        y = self.y
        res = coupling._eval(self.linkage, self.circuit, [float(v) for v in y], self.commands,
                             self.payload, self.g)
        rates = [float(v) for v in res['rates']]
        if not all(math.isfinite(v) for v in rates):
            raise PlantError('hydraulic plant: the rates of the state are not finite')
        state = inverse(self.linkage.mechanism, float(y[0]), float(y[1]), float(y[2]),
                        float(y[3]), rates[2], rates[3], check_stroke=False)
        return PlantOutput(
            state=state,
            forces=(float(res['forces'][0]), float(res['forces'][1])),
            pressures={name: float(v) for name, v in
                       zip(coupling.PRESSURES, y[8:_N], strict=True)},
            spools=(float(y[4]), float(y[6])), commands=self.commands,
            flows={k: float(v) for k, v in res['flows'].items()},
            friction=(float(res['friction'][0]), float(res['friction'][1])),
            stop_forces=(float(res['stop_forces'][0]), float(res['stop_forces'][1])))


def record_run(plant: Plant, times: np.ndarray, rows: np.ndarray,
               commands: Commands) -> coupling.HydraulicRun:
    """Return the :class:`~.coupling.HydraulicRun` of :meth:`Plant.run`'s samples."""
    return coupling.record(plant.linkage, plant.circuit, times, rows.T, commands,
                           plant.payload, (), plant.g)

