"""The README's tables stay true to the code: joints, parameters, diagnostics keys."""

import importlib
from pathlib import Path
import re

from wheel_loader_kinematics.compound import State
from wheel_loader_kinematics.mechanism import li2015
from wheel_loader_kinematics.messages import JOINT_FIELDS, Solver, SolverParams
from wheel_loader_kinematics.node import PARAMETERS
import yaml

TOP = Path(__file__).resolve().parents[1]
README = (TOP / 'README.md').read_text(encoding='utf-8')


def _section(title: str) -> str:
    """Return the README text from a heading to the next heading of the same level."""
    match = re.search(rf'^(#+) {re.escape(title)}\s*$', README, flags=re.M)
    assert match, f'README has no section {title!r}'
    level = len(match.group(1))
    rest = README[match.end():]
    end = re.search(rf'^#{{1,{level}}} ', rest, flags=re.M)
    return rest[:end.start()] if end else rest


def _rows(text: str) -> list[list[str]]:
    """Return the cells of every table row (header and separator excluded)."""
    rows = []
    for line in text.splitlines():
        if line.startswith('|') and not set(line) <= set('|-: '):
            rows.append([cell.strip() for cell in line.strip('|').split('|')])
    return rows[1:] if rows else rows


def _ticked(cell: str) -> list[str]:
    return re.findall(r'`([^`]+)`', cell)


def test_joint_table_matches_the_published_joints():
    rows = _rows(_section('Joints, variables and conventions'))
    published = [(_ticked(row[2])[0], _ticked(row[1])[0]) for row in rows
                 if _ticked(row[2]) and row[2] != 'diagnostics']
    assert published == [(name, position) for name, position, _, _ in JOINT_FIELDS]
    state_fields = set(State.__dataclass_fields__)
    for row in rows:
        for name in _ticked(row[1]):
            if not name.startswith('Mechanism.'):
                assert name in state_fields, f'README names {name!r}, not a State field'


def test_parameter_table_matches_the_node_and_the_config():
    rows = _rows(_section('Parameters'))
    names = [_ticked(row[0])[0] for row in rows]
    assert names == list(PARAMETERS)
    config = yaml.safe_load((TOP / 'config' / 'kinematics.yaml').read_text())
    params = config['wheel_loader_kinematics']['ros__parameters']
    assert list(params) == list(PARAMETERS)
    for row in rows:
        name = _ticked(row[0])[0]
        default = PARAMETERS[name][0]
        assert params[name] == default
        shown = _ticked(row[2])[0] if _ticked(row[2]) else row[2]
        assert yaml.safe_load(shown or "''") == default, (name, row[2])


def test_diagnostics_table_lists_every_key_the_node_publishes():
    rows = _rows(_section('Diagnostics'))
    documented = {key for row in rows for key in _ticked(row[0])}
    solver = Solver(li2015(), SolverParams())
    output = solver.tick(1_000_000_000)
    keys = {kv.key for status in output.diagnostics.status for kv in status.values}
    assert keys, 'the solver published no diagnostics keys'
    for key in keys:
        pattern = re.sub(r'\..*', '.<key>', key)
        assert key in documented or pattern in documented, f'{key!r} is not in the README'


def _options(parser) -> set[str]:
    """Return every option string and positional name (upper case) of a parser."""
    names = set()
    for action in parser._actions:
        if action.dest == 'help':
            continue
        if action.option_strings:
            names.update(action.option_strings)
        else:
            names.add((action.metavar or action.dest).upper())
    return names


def _documented(title: str) -> set[str]:
    """Return the options named in the first column of a section's option table."""
    names = set()
    for row in _rows(_section(title)):
        for ticked in _ticked(row[0]):
            names.add(ticked.split()[0])
    return names


def test_bag_command_option_tables_match_their_parsers():
    for title, name in (('Recording: `bag_recorder`', 'recorder'),
                        ('Recovering a recording: `wheel-loader-kinematics reindex`', 'reindex'),
                        ('Offline replay: `wheel-loader-kinematics replay`', 'replay')):
        module = importlib.import_module(f'wheel_loader_kinematics.bag.{name}')
        assert _documented(title) == _options(module._parser()), title
