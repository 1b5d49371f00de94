"""
The ``wheel-loader-kinematics`` command line (no ROS needed).

Subcommands:

* ``simulate li2015 --out DIR [--step 0.01]``: the paper's case study by the
  exact and the ODE method; writes ``DIR/li2015_case.csv`` and the figures
  ``fig8_inputs.png``, ``fig9_cylinders.png``, ``fig10_error.png`` and
  prints a summary;
* ``forward --mechanism NAME_OR_YAML --input IN.csv --output OUT.csv``:
  cylinder lengths ``t, r3, r8`` (optional ``r3_dot, r8_dot, r3_ddot,
  r8_ddot``) -> every angle, rate, loop error and the dead-point flag,
  following the assembly branch through dead points;
* ``inverse --mechanism NAME_OR_YAML --input IN.csv --output OUT.csv``:
  lift-arm and bucket angles ``t, theta2, theta14`` (optional ``omega2,
  omega14, alpha2, alpha14``) -> cylinder lengths and everything else;
* ``demo``, ``report``, ``loadcases``, ``cycle``, ``hydraulic``, ``replay``,
  ``reindex``, ``urdf``, ``optimize``, ``foxglove-layout``, ``weigh``,
  ``calibrate-weigh``, ``calibrate-kinematics``, ``estimate-material``, ``dig``,
  ``dig-sweep``: hand over
  to the ROS pipeline, the loader report, the load cases of the front end, the
  hydraulic cycle times, the valve-driven hydraulic simulation, the offline
  bag replay, the bag reindexer, the URDF generator, the hinge-point
  optimiser, the Foxglove layout under a namespace, the payload weighing and
  its calibration, the kinematic calibration, the material estimation
  from a digging run, the scripted dig of a pile and the sweep of loading
  simulations.

Exit status: 0 success, 1 unusable data (CSV content, a pose the mechanism
cannot take, an output that cannot be written), 2 unusable command line
(bad option, unknown or invalid mechanism, a part of the package that is
not installed).  Errors go to stderr as ``wheel-loader-kinematics: error:
...``, never as a traceback.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
import importlib
import math
from pathlib import Path
import sys
from typing import Any, TYPE_CHECKING

from wheel_loader_kinematics import names
from wheel_loader_kinematics.subcommand import ArgumentParser, flush_stdout, quiet_broken_pipe

if TYPE_CHECKING:
    import numpy as np
    from wheel_loader_kinematics.kinematics.compound import KinematicsError, State

__all__ = ['build_parser', 'main', 'PROG']

PROG = 'wheel-loader-kinematics'

#: Hand-over subcommands: name -> (module, function, help).
_PASSTHROUGH: dict[str, tuple[str, str, str]] = {
    'demo': ('wheel_loader_kinematics.pipeline', 'main',
             'run the node, play the case study into it, record a bag and make the figures '
             'from it'),
    'report': ('wheel_loader_kinematics.loader.report', 'main',
               'write the loader design report (hinge points, metrics, drawings)'),
    'loadcases': ('wheel_loader_kinematics.loader.loadcases', 'main',
                  'pin loads of the typical working conditions (insertion, breakout, both)'),
    'cycle': ('wheel_loader_kinematics.hydraulics.cycle', 'main',
              'ISO 7131 hydraulic cycle times (raise, dump, lower) from the hydraulic circuit'),
    'hydraulic': ('wheel_loader_kinematics.hydraulics.cycle', 'hydraulic_main',
                  'drive the hydraulic circuit with valve commands from a CSV'),
    'replay': ('wheel_loader_kinematics.bag', 'replay_main',
               "replay a recorded bag offline through the node's per-tick solver"),
    'reindex': ('wheel_loader_kinematics.bag.reindex', 'reindex_main',
                'turn an unfinished recording (killed recorder) into a complete bag'),
    'urdf': ('wheel_loader_kinematics.ros.urdf', 'main',
             'write the URDF robot model generated from the hinge points'),
    'optimize': ('wheel_loader_kinematics.optimize.command', 'main',
                 'optimise the hinge points to the targets of a SPEC (NSGA-II)'),
    'foxglove-layout': ('wheel_loader_kinematics.ros.foxglove_layout', 'main',
                        "write the Foxglove layout with the node's topics under a namespace"),
    'weigh': ('wheel_loader_kinematics.estimate', 'weigh_main',
              'weigh the payload of each lift from the cylinder pressures of a sensor CSV'),
    'calibrate-weigh': ('wheel_loader_kinematics.estimate', 'calibrate_main',
                        'calibrate payload weighing from lifts of known payloads'),
    'calibrate-kinematics': ('wheel_loader_kinematics.estimate',
                             'calibrate_kinematics_main',
                             "correct the hinge points and cylinders' zero lengths from "
                             'inclinometers'),
    'estimate-material': ('wheel_loader_kinematics.estimate', 'estimate_material_main',
                          "estimate the material's unit weight, friction and cohesion from a "
                          'dig'),
    'dig': ('wheel_loader_kinematics.dig', 'main',
            'dig a pile (scripted, quasi-static): time series, payload, fill, energy, figures'),
    'dig-sweep': ('wheel_loader_kinematics.dig_sweep', 'main',
                  'sweep the loading programme over materials on Dask: payload, cycle time, '
                  'energy, Pareto sets'),
}

#: The State field each KinematicsError reason is about, per direction.
_REASON_COLUMN = {'lift_out_of_stroke': 'r3', 'bucket_out_of_stroke': 'r8'}

_TRANSMISSIONS = (
    ('transmission_lift', 'lift (crank r2 / lift cylinder r3)'),
    ('transmission_bellcrank', 'bellcrank (bucket cylinder r8 / bellcrank r9)'),
    ('transmission_bucket', 'bucket (link r13 / bucket crank r14)'),
)


class CliError(Exception):
    """A failure to report on stderr with an exit status (1 data, 2 usage)."""

    def __init__(self, message: str, status: int = 1) -> None:
        """Keep the message and the exit status."""
        super().__init__(message)
        self.status = status


class _Parser(ArgumentParser):
    """The one-line-error parser, raising instead of exiting, for ``main(argv)``."""

    def exit(self, status: int = 0, message: str | None = None) -> Any:  # noqa: A003
        if message:
            sys.stderr.write(message)
        raise _Exit(status)


class _Exit(Exception):
    def __init__(self, status: int) -> None:
        super().__init__(status)
        self.status = status


def _positive_step(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a number') from None
    if not math.isfinite(value) or value <= 0.0:
        raise argparse.ArgumentTypeError(f'the step must be a positive number of seconds, '
                                         f'got {text!r}')
    return value


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of every subcommand."""
    parser = _Parser(
        prog=PROG,
        description='Kinematics of the wheel loader front-end mechanism '
                    '(Li, Liu & Frimpong 2015): forward and reverse kinematics of the '
                    "three-loop compound mechanism, and the paper's case study.",
        epilog='Exit status: 0 success, 1 bad data, 2 bad command line.')
    commands = parser.add_subparsers(dest='command', metavar='COMMAND', parser_class=_Parser)
    commands.required = True

    sim = commands.add_parser(
        'simulate', help="run the paper's case study (exact and ODE methods), write the CSV "
                         'and Figs. 8-10',
        description='Run the case study of the paper over 0-18 s by the exact method '
                    '(closed form at every sample) and the ODE method (integration from the '
                    'printed Table 1 values, as the paper did); write DIR/li2015_case.csv '
                    'and fig8_inputs.png, fig9_cylinders.png, fig10_error.png; print a '
                    'summary.')
    sim.add_argument('case', choices=['li2015'], help='the case study (li2015: Section 5)')
    sim.add_argument('--out', required=True, metavar='DIR', type=Path,
                     help='output directory (created if missing)')
    sim.add_argument('--step', type=_positive_step, default=0.01, metavar='SECONDS',
                     help='sample step in s; must divide 18 s (default 0.01)')
    sim.set_defaults(handler=_simulate)

    machines = ', '.join(names.BUILTIN_MACHINES)
    for name, required, optional, helptext in (
            ('forward', names.FORWARD_REQUIRED, names.FORWARD_OPTIONAL,
             'cylinder lengths -> every angle, rate, loop error and dead-point flag'),
            ('inverse', names.INVERSE_REQUIRED, names.INVERSE_OPTIONAL,
             'lift-arm and bucket angles -> cylinder lengths and every other variable')):
        sub = commands.add_parser(
            name, help=helptext,
            description=f'{helptext[0].upper()}{helptext[1:]}.  IN.csv has a header row with '
                        f'the columns {", ".join(required)} (optional: '
                        f'{", ".join(optional)}; default 0), SI units, angles in rad, '
                        f't strictly increasing.  OUT.csv has t and every State column.')
        sub.add_argument('--mechanism', default=names.PAPER_MECHANISM, metavar='NAME_OR_YAML',
                         help=f'built-in mechanism ({machines}) or a YAML description '
                              f'(default {names.PAPER_MECHANISM})')
        sub.add_argument('--input', required=True, type=Path, metavar='IN.csv',
                         help='input samples')
        sub.add_argument('--output', required=True, type=Path, metavar='OUT.csv',
                         help='output file (overwritten)')
        sub.set_defaults(handler=_forward if name == 'forward' else _inverse)

    for name, (_, _, helptext) in _PASSTHROUGH.items():
        sub = commands.add_parser(name, help=helptext, description=helptext, add_help=False)
        sub.add_argument('args', nargs=argparse.REMAINDER,
                         help='arguments passed through (try: --help)')
        sub.set_defaults(handler=_passthrough_handler(name))
    return parser


def _passthrough_handler(name: str) -> Callable[[argparse.Namespace], int]:
    def handler(args: argparse.Namespace) -> int:
        return _passthrough(name, list(args.args))

    return handler


def _passthrough(name: str, argv: list[str]) -> int:
    """Import the subcommand's module lazily and run its main with ``argv``."""
    module_name, function, _ = _PASSTHROUGH[name]
    try:
        module = importlib.import_module(module_name)
        entry = getattr(module, function)
    except ImportError as exc:
        missing = getattr(exc, 'name', None)
        if missing and module_name.startswith(missing):
            detail = f'{module_name} is not installed in this build'
        else:
            detail = f'{module_name} cannot be imported: {exc}'
        raise CliError(f'the {name!r} subcommand is not available: {detail}', 2) from None
    except AttributeError:
        raise CliError(f'the {name!r} subcommand is not available: {module_name} has no '
                       f'{function}()', 2) from None
    status = entry(argv)
    return 0 if status is None else int(status)


# --------------------------------------------------------------------------
# simulate


def _simulate(args: argparse.Namespace) -> int:
    from wheel_loader_kinematics import csvio, plots
    from wheel_loader_kinematics.kinematics.mechanism import li2015
    from wheel_loader_kinematics.kinematics.motion import LI2015_CASE
    from wheel_loader_kinematics.kinematics.simulate import (
        case_times,
        simulate_exact,
        simulate_ode,
    )

    duration = LI2015_CASE.duration
    samples = duration / args.step
    if args.step > duration or abs(samples - round(samples)) > 1e-6 * max(1.0, samples):
        raise CliError(f'--step {args.step:g} s must divide the {duration:g} s case study', 2)
    if round(samples) > 2_000_000:
        raise CliError(f'--step {args.step:g} s gives too many samples (at most 2e6)', 2)
    out = args.out
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CliError(f'cannot create output directory {out}: {exc.strerror or exc}') from None

    mech = li2015()
    t = case_times(args.step)
    exact = simulate_exact(mech, t)
    ode = simulate_ode(mech, t)
    csv_path = out / 'li2015_case.csv'
    try:
        csvio.write_state(csv_path, t, exact.state, {
            'ode_r3': ode.state.r3, 'ode_r8': ode.state.r8, 'ode_e_total': ode.state.e_total})
        figures = plots.write_case_figures([exact, ode], out)
    except OSError as exc:
        raise CliError(f'cannot write into {out}: {exc.strerror or exc}') from None
    print(format_summary([exact, ode], args.step))
    for path in (csv_path, *figures):
        print(f'wrote {path}')
    return 0


def dead_points(t: np.ndarray, state: State) -> list[tuple[float, str, float]]:
    """
    List the dead points a run passes: (time, loop, transmission angle in rad).

    One entry per stretch of samples flagged ``dead_point``, at the sample of
    the smallest transmission angle in it.
    """
    import numpy as np

    flags = np.asarray(state.dead_point, dtype=bool)
    edges = np.flatnonzero(np.diff(np.concatenate(([0], flags.astype(int), [0]))))
    found = []
    angles = np.stack([np.asarray(getattr(state, field)) for field, _ in _TRANSMISSIONS])
    for start, stop in zip(edges[::2], edges[1::2], strict=True):
        window = angles[:, start:stop]
        loop, offset = np.unravel_index(int(np.argmin(window)), window.shape)
        found.append((float(t[start + offset]), _TRANSMISSIONS[loop][1],
                      float(window[loop, offset])))
    return found


def format_summary(runs: Sequence[Any], step: float) -> str:
    """Format the figures the paper reports, one column per method."""
    from wheel_loader_kinematics.kinematics.simulate import summarize

    summaries = [summarize(run) for run in runs]
    t = runs[0].t
    lines = [f'li2015 case study: 0-{t[-1]:g} s, step {step:g} s ({t.size} samples)',
             f'{"":28s}' + ''.join(f'{run.method:>14s}' for run in runs)]
    rows = [('r3 at 0 s (m)', 'r3_at_0s', '.5f'), ('r3 at 9 s (m)', 'r3_at_9s', '.5f'),
            ('r3 at 18 s (m)', 'r3_at_18s', '.5f'), ('r8 at 0 s (m)', 'r8_at_0s', '.5f'),
            ('r8 at 9 s (m)', 'r8_at_9s', '.5f'), ('r8 at 18 s (m)', 'r8_at_18s', '.5f'),
            ('r8 minimum (m)', 'r8_min', '.5f'), ('r8 minimum at (s)', 'r8_min_time', '.2f'),
            ('max Eq. 23 error (m)', 'e_total_max', '.3e')]
    for label, key, fmt in rows:
        lines.append(f'{label:28s}' + ''.join(f'{s[key]:>14{fmt}}' for s in summaries))
    for run in runs:
        passed = dead_points(run.t, run.state)
        if not passed:
            lines.append(f'dead points passed ({run.method}): none')
        for when, loop, angle in passed:
            lines.append(f'dead point passed ({run.method}): t = {when:.2f} s, {loop} '
                         f'transmission angle {math.degrees(angle):.4f} deg')
    return '\n'.join(lines)


# --------------------------------------------------------------------------
# forward and inverse


def _load(name: str) -> Any:
    from wheel_loader_kinematics.descriptions import load_mechanism
    from wheel_loader_kinematics.kinematics.mechanism import MechanismError

    try:
        return load_mechanism(name)
    except MechanismError as exc:
        raise CliError(f'mechanism: {exc}', 2) from None


def _read(path: Path, required: Sequence[str], optional: Sequence[str]) -> dict[str, Any]:
    from wheel_loader_kinematics import csvio

    try:
        return csvio.read_inputs(path, required, optional)
    except csvio.CsvError as exc:
        raise CliError(str(exc)) from None


def _kinematics_error(path: Path, exc: KinematicsError, column: str | None) -> CliError:
    """Map a KinematicsError's sample index to the input file's data row."""
    from wheel_loader_kinematics import csvio

    message = str(exc)
    if exc.index is None:
        return CliError(f'{path}: {message}')
    suffix = f' (sample {exc.index})'
    if message.endswith(suffix):
        message = message[:-len(suffix)]
    where = csvio.describe_row(exc.index + 1)
    if column:
        where += f', column {column!r}'
    return CliError(f'{path}: {where}: {message} [{exc.reason}]')


def _write(path: Path, t: np.ndarray, state: State) -> None:
    from wheel_loader_kinematics import csvio

    try:
        csvio.write_state(path, t, state)
    except OSError as exc:
        raise CliError(f'cannot write {path}: {exc.strerror or exc}') from None


def _forward(args: argparse.Namespace) -> int:
    from wheel_loader_kinematics.kinematics.compound import KinematicsError, track_forward

    mech = _load(args.mechanism)
    data = _read(args.input, names.FORWARD_REQUIRED, names.FORWARD_OPTIONAL)
    rates = {name: data.get(name, 0.0) for name in names.FORWARD_OPTIONAL}
    try:
        state = track_forward(mech, data['r3'], data['r8'], **rates)
    except KinematicsError as exc:
        raise _kinematics_error(args.input, exc, _REASON_COLUMN.get(exc.reason)) from None
    _write(args.output, data['t'], state)
    _summary('forward', args, data['t'], state)
    return 0


def _inverse(args: argparse.Namespace) -> int:
    import numpy as np
    from wheel_loader_kinematics.kinematics.compound import inverse, KinematicsError

    mech = _load(args.mechanism)
    data = _read(args.input, names.INVERSE_REQUIRED, names.INVERSE_OPTIONAL)
    rates = {name: data.get(name, 0.0) for name in names.INVERSE_OPTIONAL}
    try:
        state = inverse(mech, data['theta2'], data['theta14'], **rates)
    except KinematicsError as exc:
        column = {'loop3_open': 'theta14', 'lift_out_of_stroke': 'theta2',
                  'bucket_out_of_stroke': 'theta14'}.get(exc.reason)
        error = _kinematics_error(args.input, exc, column)
        if exc.index is not None and exc.reason in ('lift_out_of_stroke',
                                                    'bucket_out_of_stroke', 'loop3_open'):
            theta2 = float(np.atleast_1d(data['theta2'])[exc.index])
            error = CliError(f'{error}; {reachable_angles(mech, theta2, exc.reason)}')
        raise error from None
    _write(args.output, data['t'], state)
    _summary('inverse', args, data['t'], state)
    return 0


def reachable_angles(mech: Any, theta2: float, reason: str = 'bucket_out_of_stroke') -> str:
    """
    Say which angles the strokes reach, for the error of an unreachable pose.

    The lift-arm angle theta2 depends on r3 alone: its range is that of
    ``forward`` at the ends of r3's stroke.  For any other reason the
    bucket angle theta14 at ``theta2`` ranges over ``forward`` at that r3 and
    r8 over its stroke (ends included; where loop 3 closes).
    """
    import numpy as np
    from wheel_loader_kinematics.kinematics.compound import forward, inverse, KinematicsError

    lift = sorted(float(forward(mech, r3, mech.initial.r8).theta2)
                  for r3 in (mech.r3_min, mech.r3_max))
    text = (f'reachable: theta2 from {lift[0]:.6f} to {lift[1]:.6f} rad '
            f'(r3 stroke {mech.r3_min:g}..{mech.r3_max:g} m)')
    if reason == 'lift_out_of_stroke':
        return text
    r3 = float(inverse(mech, theta2, mech.initial.theta14, check_stroke=False).r3)
    bucket = []
    for r8 in np.linspace(mech.r8_min, mech.r8_max, _BUCKET_SAMPLES):
        try:
            bucket.append(float(forward(mech, r3, float(r8)).theta14))
        except KinematicsError:
            continue
    if not bucket:
        return f'{text}; at theta2 = {theta2:.6f} rad no bucket cylinder length closes loop 3'
    where = '' if len(bucket) == _BUCKET_SAMPLES else ', where loop 3 closes'
    return (f'{text}; at theta2 = {theta2:.6f} rad, theta14 from {min(bucket):.6f} to '
            f'{max(bucket):.6f} rad (r8 stroke {mech.r8_min:g}..{mech.r8_max:g} m{where})')


#: Bucket cylinder lengths sampled over the stroke (ends included) for the reachable range.
_BUCKET_SAMPLES = 201


def _summary(command: str, args: argparse.Namespace, t: np.ndarray, state: State) -> None:
    """Print one line on what was written, and the dead points met, on stderr."""
    import numpy as np

    t = np.atleast_1d(t)
    passed = dead_points(t, state)
    print(f'{PROG} {command}: wrote {t.size} row(s), t = {t[0]:g}..{t[-1]:g} s, to '
          f'{args.output} (mechanism {args.mechanism}; max Eq. 23 error '
          f'{float(np.max(state.e_total)):.3g} m; {len(passed)} dead point(s))',
          file=sys.stderr)
    for when, loop, angle in passed:
        print(f'dead point at t = {when:g} s: {loop} transmission angle '
              f'{math.degrees(angle):.4f} deg', file=sys.stderr)


# --------------------------------------------------------------------------


def _error(message: str) -> None:
    sys.stderr.write(f'{PROG}: error: {message}\n')


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit status (never raises, no traceback)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        # Hand-over subcommands get their arguments verbatim (options included).
        if argv and argv[0] in _PASSTHROUGH:
            status = _passthrough(argv[0], argv[1:])
        else:
            try:
                args = build_parser().parse_args(argv)
                status = int(args.handler(args))
            except _Exit as done:  # raised by the parser alone (--help, a bad command line)
                status = int(done.status)
        flush_stdout()  # inside the try: a reader that went away ends it quietly
        return status
    except BrokenPipeError:
        return quiet_broken_pipe()
    except CliError as exc:
        _error(str(exc))
        return exc.status
    except KeyboardInterrupt:
        _error('interrupted')
        return 130
    except Exception as exc:  # noqa: BLE001 - the command line never shows a traceback
        _error(f'unexpected failure: {type(exc).__name__}: {exc}')
        return 1


if __name__ == '__main__':
    sys.exit(main())
