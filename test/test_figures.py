"""
Every figure the package saves, read back from its matplotlib objects.

Each command's figures are made through the functions the command calls
(small inputs), and every ``Figure.savefig`` (GIF frames included: the
``PillowWriter`` saves each frame) is intercepted: after the figure is
drawn, its axes are read back.  Each axes has a title (or the figure a
suptitle); both axis labels end with a unit in brackets or parentheses (one
of :data:`UNITS`), with no offset or scale factor on a linear axis (a
prefix such as kN or MPa instead); every colour drawn is in the legend,
every legend entry looks like an artist of its axes, no two entries look
alike, and no line hides under another one drawn on top of it.
"""

from collections.abc import Iterator
import contextlib
import inspect
import math
from pathlib import Path
import re

from manual import section
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
import numpy as np
import pytest

TOP = Path(__file__).resolve().parents[1]
PACKAGE = TOP / 'wheel_loader_kinematics'
CASE_BAG = TOP / 'test' / 'data' / 'li2015_case.mcap'

#: Units an axis label may end with (SI, with prefixes that keep ticks readable).
UNITS = {'-', 'deg', 'm', 'mm', 's', 'm/s', 'rad/s', r'rad/s$^2$', 'kN', 'MPa', 'L/min', 'kW',
         'kJ', 'kJ/t', 'kg', 't', r'm$^3$', r'm$^2$'}
_UNIT = re.compile(r'[(\[]([^()\[\]]+)[)\]]\s*$')


def _grey(rgb: tuple[float, float, float]) -> bool:
    return max(rgb) - min(rgb) < 1e-3


def _rgb(colour) -> tuple[float, float, float]:
    return tuple(round(c, 3) for c in to_rgb(colour))


def _look(artist) -> tuple:
    """Colour, line style and marker of a line; face and edge colour and hatch of a patch."""
    if isinstance(artist, Line2D):
        style = artist.get_linestyle()
        return ('line', _rgb(artist.get_color()), 'None' if style in ('', ' ', 'none') else style,
                str(artist.get_marker()))
    if isinstance(artist, Patch):
        return ('patch', _rgb(artist.get_facecolor()), artist.get_hatch())
    faces = artist.get_facecolor()
    colour = faces[0] if len(faces) else artist.get_edgecolor()[0]
    return ('patch', _rgb(colour), None)


def _colour(artist) -> tuple[float, float, float] | None:
    if isinstance(artist, Line2D):
        return _rgb(artist.get_color())
    if isinstance(artist, Patch):
        face = artist.get_facecolor()
        return _rgb(face if face[3] > 0 else artist.get_edgecolor())
    faces = artist.get_facecolor()
    return _rgb(faces[0]) if len(faces) else None


def _drawn(ax) -> list:
    out = []
    for artist in (*ax.lines, *ax.patches, *ax.collections):
        if not artist.get_visible():
            continue
        if isinstance(artist, Line2D) and len(np.atleast_1d(artist.get_xdata())) == 0:
            continue
        out.append(artist)
    return out


def _labelled(artist) -> bool:
    label = artist.get_label()
    return bool(label) and not label.startswith('_')


def _hidden_lines(ax) -> list[str]:
    """Lines without markers under a later solid line as wide, within 1.5 px (time series)."""
    lines = [a for a in ax.lines if a.get_visible() and _labelled(a)
             and a.get_linestyle() not in ('None', '', ' ')]
    found = []
    for i, lower in enumerate(lines):
        if str(lower.get_marker()) not in ('None', '', ' '):
            continue
        x0, y0 = (np.asarray(v, dtype=float) for v in lower.get_data())
        for upper in lines[i + 1:]:
            if upper.get_linestyle() != '-' or upper.get_linewidth() < lower.get_linewidth():
                continue  # the lower line shows through the gaps or beside it
            x1, y1 = (np.asarray(v, dtype=float) for v in upper.get_data())
            if len(x1) < 2 or len(x0) < 2 or np.any(np.diff(x1) <= 0):
                continue
            inside = (x0 >= x1[0]) & (x0 <= x1[-1])
            if inside.sum() < 0.5 * len(x0):
                continue
            a = ax.transData.transform(np.column_stack([x0[inside], y0[inside]]))
            b = ax.transData.transform(np.column_stack([x0[inside],
                                                        np.interp(x0[inside], x1, y1)]))
            if np.nanmax(np.abs(a[:, 1] - b[:, 1])) < 1.5:
                found.append(f'{lower.get_label()!r} hidden under {upper.get_label()!r}')
    return found


def _label_problem(ax, axis: str) -> str | None:
    label = getattr(ax, f'get_{axis}label')()
    if not label:
        shared = getattr(ax, f'get_shared_{axis}_axes')()
        if any(getattr(other, f'get_{axis}label')() for other in ax.figure.axes
               if other is not ax and shared.joined(ax, other)):
            return None
        return f'no {axis} label'
    match = _UNIT.search(label)
    if not match or match.group(1).strip() not in UNITS:
        return f'{axis} label {label!r} does not end with a unit of {sorted(UNITS)}'
    scale = getattr(ax, f'get_{axis}scale')()
    offset = getattr(ax, f'{axis}axis').get_offset_text().get_text()
    if scale == 'linear' and offset:
        return f'{axis} axis {label!r} has an offset or factor {offset!r}: use a prefix'
    return None


def figure_problems(fig: Figure) -> list[str]:
    """Return what a drawn figure lacks, one line per problem."""
    problems = []
    suptitle = fig._suptitle.get_text() if fig._suptitle is not None else ''
    for ax in fig.axes:
        if not ax.get_visible() or not ax.axison:
            continue
        name = ax.get_title() or suptitle
        where = name or f'axes {fig.axes.index(ax)}'
        if not name:
            problems.append(f'{where}: no title')
        for axis in ('x', 'y'):
            problem = _label_problem(ax, axis)
            if problem:
                problems.append(f'{where}: {problem}')
        drawn = _drawn(ax)
        legend = ax.get_legend()
        handles = [] if legend is None else list(legend.legend_handles)
        labels = [] if legend is None else [t.get_text() for t in legend.get_texts()]
        colours = {c for c in map(_colour, drawn) if c is not None and not _grey(c)}
        series = [a for a in drawn if _labelled(a)]
        if legend is None and (len(series) > 1 or colours):
            problems.append(f'{where}: {len(series)} series, colours {sorted(colours)} and no '
                            'legend')
            continue
        shown = {_colour(h) for h in handles}
        for c in sorted(colours - shown):
            problems.append(f'{where}: colour {c} drawn but not in the legend')
        looks = {_look(a) for a in drawn}
        seen: dict[tuple, str] = {}
        for handle, label in zip(handles, labels, strict=True):
            look = _look(handle)
            if look not in looks:
                problems.append(f'{where}: legend entry {label!r} {look} matches no artist')
            if look in seen:
                problems.append(f'{where}: legend entries {seen[look]!r} and {label!r} look the '
                                f'same {look}')
            seen.setdefault(look, label)
        problems += [f'{where}: {text}' for text in _hidden_lines(ax)]
    return problems


def _site() -> tuple[str, int]:
    """Return the package file and line whose call led to this savefig."""
    for frame in inspect.stack()[2:]:
        path = Path(frame.filename).resolve()
        if PACKAGE in path.parents:
            return str(path.relative_to(TOP)), frame.lineno
    return '?', 0


class Saved:
    """Every figure saved while active: (site, file name, problems)."""

    def __init__(self) -> None:
        self.figures: list[tuple[tuple[str, int], str, list[str], Figure]] = []

    def names(self) -> set[str]:
        return {name for _, name, _, _ in self.figures if name}

    def problems(self) -> list[str]:
        return [f'{name or site}: {p}' for site, name, problems, _ in self.figures
                for p in problems]


@contextlib.contextmanager
def saved_figures(monkeypatch) -> Iterator[Saved]:
    saved = Saved()
    original = Figure.savefig

    def savefig(self, fname, *args, **kwargs):
        result = original(self, fname, *args, **kwargs)  # draws the figure
        # A figure rendered to memory (dig writes its files at once) carries its file name
        # as its label.
        name = Path(fname).name if isinstance(fname, (str, Path)) else self.get_label()
        saved.figures.append((_site(), name, figure_problems(self), self))
        return result

    with monkeypatch.context() as patch:
        patch.setattr(Figure, 'savefig', savefig)
        yield saved


# --------------------------------------------------------------------------
# The commands' figures.

def _simulate(tmp_path) -> None:
    from wheel_loader_kinematics.cli import main
    with contextlib.redirect_stdout(None):
        assert main(['simulate', 'li2015', '--out', str(tmp_path / 'simulate'),
                     '--step', '0.1']) == 0


def _demo(tmp_path) -> None:
    from wheel_loader_kinematics import pipeline
    from wheel_loader_kinematics.kinematics.mechanism import li2015
    from wheel_loader_kinematics.kinematics.motion import LI2015_CASE
    run = pipeline.read_run(CASE_BAG, li2015(), 6.0)
    (tmp_path / 'demo').mkdir()
    pipeline._figures(run, li2015(), tmp_path / 'demo', LI2015_CASE.duration)


def _cycle(tmp_path) -> None:
    from wheel_loader_kinematics.hydraulics.cycle import main
    with contextlib.redirect_stdout(None):
        assert main(['loader_5t', '--out', str(tmp_path / 'cycle')]) == 0


def _report(tmp_path) -> None:
    from wheel_loader_kinematics.loader.report import main
    with contextlib.redirect_stdout(None):
        assert main(['loader_5t', '--figures', str(tmp_path / 'report'), '--gif',
                     str(tmp_path / 'cycle.gif')]) == 0


def _optimize(tmp_path) -> None:
    from wheel_loader_kinematics.optimize import command
    from wheel_loader_kinematics.optimize.spec import spec_from_dict
    rng = np.random.default_rng(0)
    n = 40
    # Figures of the size the search finds: holding pressure (Pa), breakout force (N).
    f = np.column_stack([rng.uniform(6e6, 9e6, n), -rng.uniform(1.5e5, 2.0e5, n)])
    feasible = rng.uniform(size=n) < 0.6
    front = np.flatnonzero(feasible)[:5]
    for objectives, name in (([{'minimize': 'statics.hold_lift_pressure_max'},
                               {'maximize': 'statics.breakout_effective'}], 'pareto.png'),
                             ([{'maximize': 'dump.reach_45'}], 'pareto_one.png')):
        spec = spec_from_dict({'start': 'loader_5t',
                               'free': {'D': {'x': [-0.45, 0.05], 'z': [1.5, 2.1]}},
                               'objectives': objectives}, source='spec.yaml')
        values = f[:, :len(objectives)] if len(objectives) > 1 else rng.uniform(1.0, 1.4, (n, 1))
        command._pareto_figure(tmp_path / name, spec, values * np.array(
            [o.sense for o in spec.objectives]), feasible, front, int(front[0]))


def _dig(tmp_path) -> None:
    from wheel_loader_kinematics.dig import main
    with contextlib.redirect_stdout(None):
        assert main(['loader_5t', '--material', 'gravel', '--out', str(tmp_path / 'dig')]) == 0


def _dig_sweep(tmp_path) -> None:
    from wheel_loader_kinematics.dig_sweep import main
    with contextlib.redirect_stdout(None):
        assert main(['--points', '2', '--material', 'gravel', '--material', 'dry_sand',
                     '--jobs', '1', '--out', str(tmp_path / 'sweep')]) == 0


PRODUCERS = {'simulate': _simulate, 'demo': _demo, 'cycle': _cycle, 'report': _report,
             'optimize': _optimize, 'dig': _dig, 'dig-sweep': _dig_sweep}


@pytest.fixture(scope='module')
def figures(tmp_path_factory) -> dict[str, Saved]:
    out = {}
    with pytest.MonkeyPatch.context() as monkeypatch:
        for name, produce in PRODUCERS.items():
            with saved_figures(monkeypatch) as saved:
                produce(tmp_path_factory.mktemp(name))
            out[name] = saved
    return out


@pytest.mark.parametrize('command', list(PRODUCERS))
def test_every_saved_figure_is_titled_labelled_with_units_and_legended(figures, command):
    saved = figures[command]
    assert saved.figures, f'{command} saved no figure'
    assert saved.problems() == []


def test_every_savefig_of_the_package_is_exercised(figures):
    sites = set()
    for path in sorted(PACKAGE.rglob('*.py')):
        for number, line in enumerate(path.read_text(encoding='utf-8').splitlines(), 1):
            if re.search(r'\.(savefig|grab_frame)\(', line) and not line.lstrip().startswith('#'):
                sites.add((str(path.relative_to(TOP)), number))
    reached = {site for saved in figures.values() for site, _, _, _ in saved.figures}
    assert sites - reached == set()


@pytest.mark.parametrize('command', ['report', 'dig'])
def test_the_gif_frames_are_checked(figures, command):
    frames = [f for f in figures[command].figures if not f[1]]
    assert len(frames) >= 30


def test_every_figure_file_is_in_the_figure_table(figures):
    table = section('Figures')
    documented = set(re.findall(r'^\| `([\w.]+\.png)`', table, flags=re.M))
    written = {name for saved in figures.values() for name in saved.names()} - {'pareto_one.png'}
    assert documented == written


def test_the_cycle_time_plots_shade_and_name_the_three_phases(figures):
    timed = [(name, fig) for _, name, _, fig in figures['cycle'].figures
             if name != 'energy.png']
    assert len(timed) == 5
    for name, fig in timed:
        ax = fig.axes[0]
        spans = [p for p in ax.patches if 'phase' in p.get_label()]
        assert [p.get_label().split()[0] for p in spans] == ['raise', 'dump', 'lower'], name
        labels = [t.get_text() for t in ax.get_legend().get_texts()]
        assert all(p.get_label() in labels for p in spans), name
        starts = [p.get_x() for p in spans]
        ends = [p.get_x() + p.get_width() for p in spans]
        t = ax.lines[0].get_xdata()
        assert starts[0] == t[0] and ends[-1] == t[-1]
        # Each phase starts where the one before ended (the CSV's time runs on).
        assert np.allclose(starts[1:], ends[:-1], atol=0.05), name


def test_the_demo_summary_names_one_smallest_transmission_angle_and_why():
    from wheel_loader_kinematics import pipeline
    from wheel_loader_kinematics.kinematics.mechanism import li2015
    from wheel_loader_kinematics.kinematics.motion import LI2015_CASE
    run = pipeline.read_run(CASE_BAG, li2015(), 6.0)
    text = '\n'.join(pipeline.summarize_run(run, LI2015_CASE.duration, li2015()))
    # The ticks' smallest angle is the smallest of every recorded instant: the
    # diagnostics sample a subset of the ticks, so theirs is never smaller.
    during = pipeline.case_ticks(run, LI2015_CASE.duration)
    mu = np.degrees(np.asarray(run.state.min_transmission)[during])
    smallest = re.findall(r'smallest transmission angle (\S+) deg at t = (\S+) s', text)
    assert len(smallest) == 1, text
    assert float(smallest[0][0]) == pytest.approx(mu.min(), abs=0.006)
    assert float(smallest[0][1]) == pytest.approx(run.t[during][np.argmin(mu)], abs=0.006)
    diag = [math.degrees(float(d['min_transmission_angle'])) for d in run.diag
            if d.get('dead_point') == 'true']
    seen = re.search(r'the diagnostics \((\d+) on their own slower timer, against (\d+) '
                     r'ticks; \d+ flagged\) saw at least (\S+) deg', text)
    assert seen, text
    assert float(seen.group(3)) == pytest.approx(min(diag), abs=0.006)
    assert float(seen.group(3)) >= float(smallest[0][0])
    assert int(seen.group(1)) == len(run.diag) < int(seen.group(2)) == len(run.t)
