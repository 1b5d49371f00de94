"""
launch/loader.launch.py, rviz/loader.rviz and foxglove/loader.json name things that exist.

``launch`` and ``launch_ros`` are not on PyPI: where they are importable (a
Jazzy install) the launch description is built and its actions checked;
everywhere the file is read with ``ast`` and every node executable, package,
parameter and argument it names is checked against setup.py, package.xml
and the node.
"""

import ast
import glob
import importlib.util
import json
import os
from pathlib import Path
import re

from manual import section
from mcap.reader import make_reader
import pytest
from wheel_loader_kinematics.messages import LOOP_FIELDS
from wheel_loader_kinematics.node import PARAMETERS
import yaml

REPO = Path(__file__).resolve().parents[1]
LAUNCH = REPO / 'launch' / 'loader.launch.py'
RVIZ = REPO / 'rviz' / 'loader.rviz'
FOXGLOVE = REPO / 'foxglove' / 'loader.json'
BAGS = sorted((REPO / 'test' / 'data').glob('*.mcap'))
PACKAGE = 'wheel_loader_kinematics'


def _console_scripts():
    tree = ast.parse((REPO / 'setup.py').read_text(encoding='utf-8'))
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict):
            for key, value in zip(node.keys, node.values, strict=True):
                if isinstance(key, ast.Constant) and key.value == 'console_scripts':
                    return {s.value.split('=')[0].strip() for s in value.elts}
    raise AssertionError('setup.py has no console_scripts')


def _exec_depends():
    text = (REPO / 'package.xml').read_text(encoding='utf-8')
    return set(re.findall(r'<exec_depend>([^<]+)</exec_depend>', text))


def _keywords(call):
    """Return a call's keyword constants (the launch file's PACKAGE resolved)."""
    out = {}
    for k in call.keywords:
        if isinstance(k.value, ast.Constant):
            out[k.arg] = k.value.value
        elif isinstance(k.value, ast.Name) and k.value.id == 'PACKAGE':
            out[k.arg] = _constant('PACKAGE')
    return out


def _constant(name):
    tree = ast.parse(LAUNCH.read_text(encoding='utf-8'))
    for node in ast.walk(tree):
        if (isinstance(node, ast.Assign) and isinstance(node.targets[0], ast.Name)
                and node.targets[0].id == name):
            return ast.literal_eval(node.value)
    raise AssertionError(f'launch file has no {name}')


def _node_calls():
    tree = ast.parse(LAUNCH.read_text(encoding='utf-8'))
    return [node for node in ast.walk(tree) if isinstance(node, ast.Call)
            and isinstance(node.func, ast.Name) and node.func.id == 'Node']


def _arguments():
    return _constant('ARGUMENTS')


def test_launch_file_names_executables_that_exist():
    calls = [_keywords(call) for call in _node_calls()]
    assert {(c['package'], c['executable']) for c in calls} == {
        (PACKAGE, 'kinematics_node'), ('robot_state_publisher', 'robot_state_publisher'),
        ('rviz2', 'rviz2')}
    scripts, depends = _console_scripts(), _exec_depends()
    for c in calls:
        if c['package'] == PACKAGE:
            assert c['executable'] in scripts, c
        else:
            assert c['package'] in depends, f'{c["package"]} is not an exec_depend'
    for module in ('launch', 'launch_ros', 'ament_index_python'):
        assert module in depends


def test_launch_arguments_and_parameters():
    arguments = _arguments()
    assert list(arguments) == ['mechanism', 'namespace', 'rviz']
    assert arguments['mechanism'][0] == PARAMETERS['mechanism'][0]
    assert arguments['rviz'][0] == 'false'
    text = LAUNCH.read_text(encoding='utf-8')
    for name in arguments:
        assert f"LaunchConfiguration('{name}')" in text, name
    (kinematics,) = [call for call in _node_calls()
                     if _keywords(call).get('executable') == 'kinematics_node']
    parameters = next(k.value for k in kinematics.keywords if k.arg == 'parameters')
    names = {key.value for d in parameters.elts for key in d.keys}
    assert names and names <= set(PARAMETERS)
    assert 'from wheel_loader_kinematics.urdf import robot_description' in text
    from wheel_loader_kinematics import urdf
    assert callable(urdf.robot_description)


def test_one_publisher_of_robot_description():
    """kinematics_node publishes it; robot_state_publisher's copy is remapped aside."""
    (state_publisher,) = [call for call in _node_calls()
                          if _keywords(call).get('executable') == 'robot_state_publisher']
    remappings = next(k.value for k in state_publisher.keywords if k.arg == 'remappings')
    rules = dict(ast.literal_eval(remappings))
    assert rules == {'robot_description': 'robot_state_publisher/robot_description'}
    for call in _node_calls():  # joint_states and the rest: the same namespace, no remaps
        namespace = next(k.value for k in call.keywords if k.arg == 'namespace')
        assert isinstance(namespace, ast.Name) and namespace.id == 'namespace'
    text = (REPO / 'wheel_loader_kinematics' / 'node.py').read_text(encoding='utf-8')
    assert "'robot_description'," in text and "'joint_states'" in text


def test_setup_installs_launch_urdf_and_rviz_files():
    tree = ast.parse((REPO / 'setup.py').read_text(encoding='utf-8'))
    installed = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and getattr(node.func, 'id', None) == 'glob':
            parts = [a.value for a in node.args[0].args]
            installed.update(glob.glob(os.path.join(REPO, *parts)))
    shipped = [LAUNCH, RVIZ, FOXGLOVE, *(REPO / 'urdf').glob('*.xacro')]
    assert len(shipped) >= 6
    for path in shipped:
        assert str(path) in installed, f'{path.relative_to(REPO)} is not in data_files'


def test_rviz_config_shows_the_robot_model_and_the_node_topics():
    config = yaml.safe_load(RVIZ.read_text(encoding='utf-8'))['Visualization Manager']
    assert config['Global Options']['Fixed Frame'] == PARAMETERS['frame_id'][0]
    displays = {d['Class']: d for d in config['Displays']}
    model = displays['rviz_default_plugins/RobotModel']
    assert model['Description Topic']['Value'] == 'robot_description'
    assert model['Description Topic']['Durability Policy'] == 'Transient Local'
    readme = section('Topics')
    for cls in ('rviz_default_plugins/MarkerArray', 'rviz_default_plugins/PointStamped'):
        topic = displays[cls]['Topic']['Value']
        assert f'| `{topic}` |' in readme, f'{topic} is not a documented topic'


def test_launch_description_where_launch_is_importable():
    reason = ('launch and launch_ros are not installed (not on PyPI; part of a ROS 2 Jazzy '
              'install): the ast tests above cover the file')
    try:
        import launch
        import launch_ros  # noqa: F401
    except ImportError:
        pytest.skip(reason)
    if not hasattr(launch, 'LaunchDescription'):   # the repository's launch/ folder
        pytest.skip(reason)
    from launch.actions import DeclareLaunchArgument, OpaqueFunction
    from launch_ros.actions import Node

    spec = importlib.util.spec_from_file_location('loader_launch', LAUNCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    description = module.generate_launch_description()
    declared = [a for a in description.entities if isinstance(a, DeclareLaunchArgument)]
    assert [a.name for a in declared] == ['mechanism', 'namespace', 'rviz']
    (opaque,) = [a for a in description.entities if isinstance(a, OpaqueFunction)]
    context = launch.LaunchContext()
    context.launch_configurations.update(
        {'mechanism': 'loader_5t', 'namespace': 'loader1', 'rviz': 'false'})
    try:
        nodes = [a for a in opaque.execute(context) if isinstance(a, Node)]
    except Exception as exc:  # noqa: BLE001 - the package's share directory may be missing
        pytest.skip(f'the launch file needs the installed package: {exc}')
    assert len(nodes) == 3


def _panels(tree):
    if isinstance(tree, str):
        return [tree]
    return _panels(tree['first']) + _panels(tree['second'])


def _bag_topics(path):
    with open(path, 'rb') as handle:
        return {channel.topic for channel in make_reader(handle).get_summary().channels.values()}


def test_foxglove_layout_reads_the_recorded_bags():
    layout = json.loads(FOXGLOVE.read_text(encoding='utf-8'))
    configs = layout['configById']
    assert sorted(_panels(layout['layout'])) == sorted(configs)
    kinds = {panel.split('!')[0] for panel in configs}
    assert {'3D', 'Plot', 'DiagnosticSummary', 'DiagnosticStatusPanel'} <= kinds
    topics = set()
    for config in configs.values():
        topics.update(config.get('topics', {}))
        topics.update(layer['topic'] for layer in config.get('layers', {}).values()
                      if 'topic' in layer)
        if 'topicToRender' in config:
            topics.add(config['topicToRender'])
        for path in config.get('paths', []):
            topics.add(re.match(r'(/[a-z_]+)', path['value']).group(1))
    (urdf_layer,) = [layer for layer in configs['3D!loader']['layers'].values()
                     if layer['layerId'] == 'foxglove.Urdf']
    assert urdf_layer['topic'] == '/robot_description'
    assert BAGS
    for bag in BAGS:
        missing = topics - _bag_topics(bag)
        assert not missing, f'{bag.name} has no {sorted(missing)}'


def test_foxglove_cylinder_plot_indexes_the_cylinder_joints():
    configs = json.loads(FOXGLOVE.read_text(encoding='utf-8'))['configById']
    paths = configs['Plot!cylinders']['paths']
    fields = []
    for path in paths:
        index = int(re.fullmatch(r'/loop_state\.position\[(\d+)\]', path['value']).group(1))
        name, field = LOOP_FIELDS[index][:2]
        assert name in path['label'].replace(' ', '_') and field in path['label'], path
        fields.append(field)
    assert fields == ['r3', 'r8']
