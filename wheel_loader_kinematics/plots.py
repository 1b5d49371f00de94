"""
Figures of a case-study run, after Figs. 8-10 of Li, Liu & Frimpong (2015).

Each function takes :class:`~wheel_loader_kinematics.simulate.CaseRun`
objects (one per method, e.g. exact and ODE) and writes one PNG.  Figures
are drawn on the Agg canvas directly (no pyplot, no display, no global
backend state), so they work in tests, nodes and headless machines.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from wheel_loader_kinematics.simulate import CaseRun

__all__ = ['ERROR_FLOOR', 'fig8_figure', 'fig8_inputs', 'fig9_cylinders', 'fig10_error',
           'write_case_figures']

#: Errors below this (m) are drawn at it on the log scale: the exact
#: method's Eq. 23 error is round-off, sometimes exactly zero.
ERROR_FLOOR = 1e-17

_STYLE = {'exact': {'color': 'tab:blue', 'linestyle': '-'},
          'ode': {'color': 'tab:red', 'linestyle': '--'}}
_LABEL = {'exact': 'exact (closed form)', 'ode': 'ODE (solve_ivp, printed start)'}


def _figure(rows: int = 1, cols: int = 1, size: tuple[float, float] = (8.0, 5.0)) -> Any:
    """Make a figure on the Agg canvas and its axes."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, dpi=100, layout='constrained')
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, squeeze=False)
    return fig, axes


def _style(run: CaseRun) -> dict[str, Any]:
    return _STYLE.get(run.method, {'linestyle': ':'})


def _label(run: CaseRun) -> str:
    return _LABEL.get(run.method, run.method)


def _dead_point_times(run: CaseRun) -> list[float]:
    """Return the time of the smallest transmission angle in each flagged stretch."""
    flags = np.asarray(run.state.dead_point, dtype=bool)
    mu = np.asarray(run.state.min_transmission)
    times = []
    edges = np.flatnonzero(np.diff(np.concatenate(([0], flags.astype(int), [0]))))
    for start, stop in zip(edges[::2], edges[1::2], strict=True):
        times.append(float(run.t[start + int(np.argmin(mu[start:stop]))]))
    return times


def _save(fig: Any, path: str | Path) -> Path:
    path = Path(path)
    fig.savefig(path, format='png')
    return path


def _input_source(run: CaseRun, topic: str = 'joint_accelerations') -> str:
    """Say where a run's inputs come from, for the legend (``topic`` of a recorded run)."""
    if run.method in ('exact', 'ode'):
        return 'input as printed (Fig. 8)'
    if run.method.startswith('kinematics_node'):
        return f'sampled by kinematics_node ({topic}, bag)'
    return f'{run.method}: input'


def fig8_figure(run: CaseRun, printed: CaseRun | None = None) -> Any:
    """
    Return the Fig. 8 figure: input angular accelerations and their velocities.

    Top: the lift-arm acceleration alpha2 and the bucket acceleration alpha14
    (relative to the lift arm), rad/s^2; bottom: the velocities they
    integrate to, rad/s (the lift arm keeps a small velocity after 9 s
    because the printed ramp does not integrate to zero).  Every curve's
    label says what it is: the printed input (an ``exact`` or ``ode`` run),
    or the inputs the node sampled from its trajectory (a recorded run);
    ``printed`` (e.g. the exact run) is drawn thin and dashed as the
    reference of a recorded run.
    """
    fig, axes = _figure(2, 1, (12.0, 6.5))
    s = run.state
    top, bottom = axes[0, 0], axes[1, 0]
    source = _input_source(run)
    marker = {} if run.method in ('exact', 'ode') else {'marker': '.', 'markersize': 3}
    top.plot(run.t, s.alpha2, color='tab:blue', label=rf'lift arm $\alpha_2$, {source}',
             **marker)
    top.plot(run.t, s.alpha14, color='tab:green',
             label=rf'bucket $\alpha_{{14}}$ (rel. lift arm), {source}', **marker)
    source = _input_source(run, 'loop_state')
    bottom.plot(run.t, s.omega2, color='tab:blue', label=rf'lift arm $\omega_2$, {source}',
                **marker)
    bottom.plot(run.t, s.omega14, color='tab:green', label=rf'bucket $\omega_{{14}}$, {source}',
                **marker)
    if printed is not None:
        ref = {'color': 'black', 'linestyle': '--', 'linewidth': 0.9}
        label = _input_source(printed)
        top.plot(printed.t, printed.state.alpha2, label=rf'$\alpha_2$, {label}', **ref)
        top.plot(printed.t, printed.state.alpha14, label=rf'$\alpha_{{14}}$, {label}',
                 **{**ref, 'linestyle': ':'})
        bottom.plot(printed.t, printed.state.omega2, label=rf'$\omega_2$, {label}', **ref)
        bottom.plot(printed.t, printed.state.omega14, label=rf'$\omega_{{14}}$, {label}',
                    **{**ref, 'linestyle': ':'})
    top.axhline(0.0, color='0.6', linewidth=0.8)
    top.set_ylabel(r'angular acceleration (rad/s$^2$)')
    top.set_title('Fig. 8: input angular accelerations of the case study')
    top.legend(loc='upper left', bbox_to_anchor=(1.01, 1.0), fontsize=7)
    top.grid(True, alpha=0.3)
    bottom.axhline(0.0, color='0.6', linewidth=0.8)
    bottom.set_xlabel('time t from the start of the case study (s)')
    bottom.set_ylabel('angular velocity (rad/s)')
    bottom.legend(loc='upper left', bbox_to_anchor=(1.01, 1.0), fontsize=7)
    bottom.grid(True, alpha=0.3)
    return fig


def fig8_inputs(run: CaseRun, path: str | Path, printed: CaseRun | None = None) -> Path:
    """Plot the input angular accelerations (Fig. 8, :func:`fig8_figure`) into a PNG."""
    return _save(fig8_figure(run, printed), path)


def fig9_cylinders(runs: Sequence[CaseRun], path: str | Path) -> Path:
    """
    Plot the cylinder lengths r3 and r8 against time (Fig. 9) and write a PNG.

    One line per run and cylinder; the dead points passed by the first run
    are marked with a dotted vertical line.
    """
    fig, axes = _figure(1, 1, (8.0, 5.0))
    ax = axes[0, 0]
    for run in runs:
        style = _style(run)
        ax.plot(run.t, run.state.r3, label=f'lift cylinder $r_3$, {_label(run)}', **style,
                linewidth=1.6)
        ax.plot(run.t, run.state.r8, label=f'bucket cylinder $r_8$, {_label(run)}',
                **{**style, 'color': 'tab:orange' if run.method == 'exact' else 'tab:purple'},
                linewidth=1.6)
    for when in _dead_point_times(runs[0]) if runs else []:
        ax.axvline(when, color='0.3', linestyle=':', linewidth=1.0)
        ax.annotate(f'dead point\n{when:.2f} s', (when, ax.get_ylim()[0]),
                    xytext=(4, 8), textcoords='offset points', fontsize=8)
    ax.set_xlabel('time t (s)')
    ax.set_ylabel('cylinder length (m)')
    ax.set_title('Fig. 9: cylinder lengths of the case study (reverse kinematics)')
    ax.legend(loc='center left', fontsize=8)
    ax.grid(True, alpha=0.3)
    return _save(fig, path)


def fig10_error(runs: Sequence[CaseRun], path: str | Path, tolerance: float = 1e-2) -> Path:
    """
    Plot the Eq. 23 consistency error (Fig. 10) on a log scale and write a PNG.

    Left: against time; right: against the cylinder lengths r3 (circles) and
    r8 (crosses).  The paper's acceptance tolerance is drawn dashed.
    """
    fig, axes = _figure(1, 2, (12.0, 5.0))
    left, right = axes[0, 0], axes[0, 1]
    for run in runs:
        style = _style(run)
        error = np.maximum(np.asarray(run.state.e_total, dtype=float), ERROR_FLOOR)
        left.semilogy(run.t, error, label=_label(run), **style)
        right.semilogy(run.state.r3, error, label=rf'{_label(run)} vs $r_3$', marker='o',
                       markersize=2, linestyle='none', color=style.get('color'))
        right.semilogy(run.state.r8, error, label=rf'{_label(run)} vs $r_8$', marker='x',
                       markersize=2, linestyle='none', color=style.get('color'), alpha=0.5)
    for ax in (left, right):
        ax.axhline(tolerance, color='k', linestyle='--', linewidth=1.0,
                   label=f'tolerance {tolerance:g} m')
        ax.set_ylabel('Eq. 23 error (m)')
        ax.grid(True, which='both', alpha=0.3)
        ax.legend(fontsize=8, loc='center right')
    left.set_xlabel('time t (s)')
    left.set_title('Fig. 10a: consistency error vs time')
    right.set_xlabel('cylinder length (m)')
    right.set_title('Fig. 10b: consistency error vs cylinder lengths')
    return _save(fig, path)


def write_case_figures(runs: Sequence[CaseRun], directory: str | Path,
                       printed: CaseRun | None = None) -> list[Path]:
    """
    Write fig8_inputs.png, fig9_cylinders.png and fig10_error.png into ``directory``.

    Fig. 8 shows the inputs of the first run, with ``printed`` as reference.
    """
    directory = Path(directory)
    return [fig8_inputs(runs[0], directory / 'fig8_inputs.png', printed),
            fig9_cylinders(runs, directory / 'fig9_cylinders.png'),
            fig10_error(runs, directory / 'fig10_error.png')]
