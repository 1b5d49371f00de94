"""
The URDF generator's edges: the command line in-process, the text comparison, the shapes.

Each generated document is read back by a parser of its own (xml.etree, yourdfpy and the
exact forward kinematics of ``urdf_fk``) and checked against what the description states:
the pins of ``geometry.pin_positions``, the strokes, bores and reliefs of the YAML, by hand.
"""

import math
import re
import xml.etree.ElementTree as ET

from manual import section
import numpy as np
import pytest
from test_urdf import _robot
from urdf_fk import link_poses
from wheel_loader_kinematics.descriptions import load_linkage
from wheel_loader_kinematics.kinematics.compound import initial_state
from wheel_loader_kinematics.loader.geometry import pin_positions
from wheel_loader_kinematics.loader.hinge import builtin_loader_path
from wheel_loader_kinematics.ros import urdf
import yaml

PROG = 'wheel-loader-kinematics urdf'


def _tip_at_layout(text, prefix=''):
    """Return bucket_tip (x, z) of a URDF text with every joint at zero (urdf_fk)."""
    robot = _robot(text)
    pose = link_poses(robot, {})[f'{prefix}bucket_tip']
    return pose[0, 3], pose[2, 3]


# --------------------------------------------------------------------------
# The command line, in-process


def test_main_writes_the_urdf_of_a_description(tmp_path, capsys):
    out = tmp_path / 'loader_5t.urdf'
    assert urdf.main(['loader_5t', '-o', str(out)]) == 0
    captured = capsys.readouterr()
    assert captured.out == ''
    assert captured.err == f'wrote {out}\n'
    text = out.read_text(encoding='utf-8')
    assert text.startswith('<?xml version="1.0"?>\n<robot name="loader_5t">')
    t = load_linkage('loader_5t').pins['T']
    assert np.allclose(_tip_at_layout(text), t, atol=1e-12)
    # The 5-t loader's hydraulics: the rods' limits are the pump's (not the declared 2 m/s).
    rod = ET.fromstring(text).find("joint[@name='lift_cylinder_rod_joint']/limit")
    assert float(rod.get('velocity')) == pytest.approx(0.1386, abs=1e-4)


def test_main_writes_to_standard_output_without_output(capsys, monkeypatch):
    monkeypatch.setattr('sys.argv', ['urdf', 'li2015', '--prefix', 'wl_'])
    assert urdf.main() == 0          # argv None: sys.argv's arguments
    captured = capsys.readouterr()
    assert captured.err == ''
    root = ET.fromstring(captured.out)
    assert root.get('name') == 'li2015'
    names = [e.get('name') for tag in ('link', 'joint', 'material') for e in root.findall(tag)]
    assert len(names) == 5 + 9 + 13 + 8 + 13  # materials, links, frames, joints, frame joints
    assert all(name.startswith('wl_') for name in names)
    t = load_linkage('li2015').pins['T']
    assert np.allclose(_tip_at_layout(captured.out, 'wl_'), t, atol=1e-12)


def test_main_defaults_to_the_nodes_machine(capsys):
    assert urdf.main([]) == 0
    assert ET.fromstring(capsys.readouterr().out).get('name') == 'loader_5t'


def test_main_writes_the_xacro_macro(tmp_path, capsys):
    out = tmp_path / 'li2015.urdf.xacro'
    assert urdf.main(['li2015', '--xacro', '--output', str(out)]) == 0
    root = ET.fromstring(out.read_text(encoding='utf-8'))
    macro = root.find('{http://www.ros.org/wiki/xacro}macro')
    assert macro is not None and macro.get('name') == 'wheel_loader_front_end'
    assert macro.get('params') == "prefix:='' parent:='' xyz:='0 0 0' rpy:='0 0 0'"
    links = [e.get('name') for e in macro.findall('link')]
    assert '${prefix}bucket_tip' in links and all(n.startswith('${prefix}') for n in links)
    # loader_5t's macro carries its circuit: the rods' speeds are the pump flow over the bore.
    assert urdf.main(['loader_5t', '--xacro', '-o', str(out)]) == 0
    data = yaml.safe_load(builtin_loader_path().read_text(encoding='utf-8'))
    h, cyl = data['hydraulics'], data['lift_cylinder']
    flow = h['pump_displacement'] * h['engine_speed_rpm'] / 60.0 * h['volumetric_efficiency']
    macro = ET.fromstring(out.read_text(encoding='utf-8')).find(
        '{http://www.ros.org/wiki/xacro}macro')
    rod = macro.find("joint[@name='${prefix}lift_cylinder_rod_joint']/limit")
    assert float(rod.get('velocity')) == pytest.approx(
        flow / (cyl['count'] * math.pi * cyl['bore'] ** 2 / 4.0), rel=1e-12)


@pytest.mark.parametrize('argv, reason', [
    (['loader_5t', '--xacro', '--prefix', 'wl_'],
     '--prefix is a parameter of the xacro macro; give it when expanding, not with --xacro'),
    (['no_such_loader'], None),
])
def test_main_refuses_in_one_line_and_writes_nothing(argv, reason, tmp_path, capsys):
    out = tmp_path / 'out.urdf'
    assert urdf.main([*argv, '-o', str(out)]) == 2
    captured = capsys.readouterr()
    assert not out.exists() and list(tmp_path.iterdir()) == []
    assert captured.out == ''
    lines = captured.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f'{PROG}: error: '), captured.err
    if reason is not None:
        assert lines[0] == f'{PROG}: error: {reason}'


def test_main_puts_a_yaml_error_of_several_lines_on_one(tmp_path, capsys):
    path = tmp_path / 'x.yaml'
    path.write_text('hinge_points:\n  A: [0.0, 1.0\n  B: [unclosed\n', encoding='utf-8')
    assert urdf.main([str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and err.startswith(f'{PROG}: error: ') and '  ' not in err


def test_main_cannot_write_is_exit_1_and_one_line(tmp_path, capsys):
    out = tmp_path / 'missing' / 'x.urdf'
    assert urdf.main(['li2015', '-o', str(out)]) == 1
    err = capsys.readouterr().err
    assert err == f'{PROG}: error: cannot write {out}: No such file or directory\n'
    assert list(tmp_path.iterdir()) == []


def test_main_bad_option_is_exit_2_and_help_exit_0(capsys, monkeypatch):
    assert urdf.main(['--no-such-option']) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and '--no-such-option' in err
    monkeypatch.setenv('COLUMNS', '100')
    monkeypatch.delenv('LINES', raising=False)
    assert urdf.main(['--help']) == 0
    body = section(f'`{PROG} --help`')
    documented = re.search(r'```text\n(.*?)\n```', body, re.S).group(1) + '\n'
    assert capsys.readouterr().out == documented


# --------------------------------------------------------------------------
# description_difference, on texts made by hand


A = '<robot name="r"><joint name="j" type="revolute"><origin xyz="1 0 0.5"/></joint></robot>'


@pytest.mark.parametrize('other, expected', [
    (A, 0.0),
    (A.replace('xyz="1 0 0.5"', 'xyz="1.0 0 0.5"'), 0.0),          # the same numbers
    (A.replace('0.5', '0.75'), 0.25),
    (A.replace('xyz="1 0 0.5"', 'xyz="0.5 0 0.5"'), 0.5),
    (A.replace('xyz="1 0 0.5"', 'xyz="1.5 0.1 0.5"'), 0.5),           # the largest of two
    (A.replace('xyz="1 0 0.5"', 'xyz="1 0.1 0.25"'), 0.25),
    (A.replace('0.5', 'nan'), math.inf),
    (A.replace('0.5', 'inf'), math.inf),
    (A.replace('xyz="1 0 0.5"', 'xyz="1 0"'), math.inf),              # one number fewer
    (A.replace('name="j"', 'name="k"'), math.inf),                     # a name
    (A.replace('revolute', 'prismatic'), math.inf),
    (A.replace('origin', 'origen'), math.inf),                         # a tag
    (A.replace('<origin', '<origin rpy="0 0 0"'), math.inf),           # an attribute more
    (A.replace('xyz=', 'rpy='), math.inf),                             # another attribute
    (A.replace('</joint>', '<axis xyz="0 -1 0"/></joint>'), math.inf),  # an element more
    (A.replace('</joint>', '</joint>text'), 0.0),                      # a tail is not text
    (A.replace('"/></joint>', '"/>4</joint>'), 0.0),
    (A.replace('<origin xyz="1 0 0.5"/>', 'text<origin xyz="1 0 0.5"/>'), math.inf),
    (A.replace('<origin xyz="1 0 0.5"/>', '  <origin xyz="1 0 0.5"/>\n'), 0.0),  # blanks
    (A.replace('<robot name="r">', '<robot name="r"><!-- a comment -->'), 0.0),
    (A[:-3], math.inf),                                                # not XML
])
def test_description_difference_by_hand(other, expected):
    assert urdf.description_difference(A, other) == expected
    assert urdf.description_difference(other, A) == expected


def test_description_difference_reads_every_number_of_the_generated_urdf():
    text = urdf.robot_description('loader_5t')
    assert urdf.description_difference(text, text) == 0.0
    changed = text.replace('velocity="', 'velocity="1', 1)
    first = ET.fromstring(text).find('joint/limit').get('velocity')
    assert urdf.description_difference(text, changed) == pytest.approx(
        float('1' + first) - float(first), rel=1e-12)
    # The comment is not compared (its text names the drive's figures in other digits).
    assert urdf.description_difference(text, re.sub(r'<!--.*?-->', '', text, flags=re.S)) \
        == 0.0


# --------------------------------------------------------------------------
# The joint limits: a drive whose cylinders differ widely, both branches of loop 3


def _grid_limits(linkage, drive):
    """
    Every joint's (lower, upper, effort, velocity) by hand, with finite-difference rates.

    The 41 x 41 grid of the strokes; the poses that close (the same on both branches of
    loop 3: its closure does not depend on the sign of the dyad); the initial branch,
    and the other one where some pose cannot close or one lies within BRANCH_BAND of the
    dead point (the docstring's rule).
    """
    from dataclasses import replace

    from test_urdf import _transmissions
    from wheel_loader_kinematics.kinematics.compound import BRANCH_BAND, closes, forward
    from wheel_loader_kinematics.loader.joints import joint_positions

    m = linkage.mechanism
    grid = np.meshgrid(np.linspace(m.r3_min, m.r3_max, 41), np.linspace(m.r8_min, m.r8_max, 41))
    r3, r8 = (g.ravel() for g in grid)
    mask = closes(m, r3, r8)
    r3, r8 = r3[mask], r8[mask]
    near = np.asarray(forward(m, r3, r8).transmission_bucket) < BRANCH_BAND
    branches = [m.branch]
    if not mask.all() or near.any():
        branches.append(replace(m.branch, bucket=-m.branch.bucket))
    speed = np.array([drive.lift_speed, drive.bucket_speed])
    force = np.array([drive.lift_force, drive.bucket_force])
    values, omegas, torques = {}, {}, {}
    for branch in branches:
        g3, g8 = _transmissions(linkage, r3, r8, branch)
        for name, q in joint_positions(linkage, forward(m, r3, r8, branch=branch)).items():
            ratio = np.abs(np.vstack([np.broadcast_to(g3[name], r3.shape),
                                      np.broadcast_to(g8[name], r3.shape)]))
            fastest = np.argmax(ratio * speed[:, None], axis=0)
            picked = ratio[fastest, np.arange(r3.size)]
            values.setdefault(name, [0.0]).extend(np.ravel(q))
            omegas.setdefault(name, []).extend(picked * speed[fastest])
            torques.setdefault(name, []).extend(force[fastest] / picked)
    margin = math.radians(1.0)
    return {name: (min(values[name]) - margin, max(values[name]) + margin, min(torques[name]),
                   max(omegas[name])) for name in values}, len(branches)


def _near_the_dead_point():
    """Return li2015 with its bucket stroke from 2.2 m: every pose closes, some within 5 deg."""
    from dataclasses import replace

    linkage = load_linkage('li2015')
    return replace(linkage, mechanism=replace(linkage.mechanism, r8_min=2.2))


@pytest.mark.parametrize('name, branches', [('li2015', 2), ('loader_5t', 1), ('near', 2)])
def test_revolute_limits_by_hand_for_a_drive_of_unequal_cylinders(name, branches):
    """
    A slow, strong lift cylinder and a fast, weak bucket cylinder: each joint's own.

    li2015's grid has poses that cannot close, so both branches of loop 3 are sampled; on
    a bucket stroke from 2.2 m every pose closes, and the poses within BRANCH_BAND of the
    dead point bring the other branch in (the four-bar may change branch there).
    """
    linkage = _near_the_dead_point() if name == 'near' else load_linkage(name)
    drive = urdf.Drive(lift_speed=0.01, bucket_speed=0.5, lift_force=2.0e6,
                       bucket_force=4.0e4, source='by hand')
    limits = urdf._limits(linkage, drive)
    expected, used = _grid_limits(linkage, drive)
    assert used == branches
    for joint, (kind, *_) in urdf.JOINTS.items():
        if kind == 'prismatic':
            lift = joint.startswith('lift')
            assert limits[joint][2:] == ((2.0e6, 0.01) if lift else (4.0e4, 0.5)), joint
            continue
        low, high, effort, velocity = limits[joint]
        assert (low, high) == pytest.approx(expected[joint][:2], abs=1e-12), joint
        # Finite differences: second order, 1e-7 relative (the rates ~1 rad/m).
        assert effort == pytest.approx(expected[joint][2], rel=1e-6), joint
        assert velocity == pytest.approx(expected[joint][3], rel=1e-6), joint


# --------------------------------------------------------------------------
# The inertia tensor, called as the public function it is


def test_inertia_tensor_of_a_slender_body_by_hand_is_symmetric():
    """A rod at 45 deg: S = planar u u^T (Meriam & Kraige Eq. 7/10), I_xz = -S_xz."""
    from test_urdf import _hand_tensor

    i = urdf.inertia_tensor(6.0, 2.0, [(0, 0), (1, 1)], 0.5)   # integer points taken too
    assert i.dtype == float
    assert np.array_equal(i, i.T)
    syy = 6.0 * 0.5 ** 2 / 12.0
    assert np.allclose(i, [[syy + 1.0, 0.0, -1.0], [0.0, 2.0, 0.0], [-1.0, 0.0, 1.0 + syy]],
                       rtol=1e-15, atol=1e-15)
    assert np.allclose(i, _hand_tensor(6.0, 2.0, (1.0, 1.0), 0.5), rtol=1e-15, atol=1e-15)
    # Three points: the spread's shape, the trace the planar moment, whatever their count.
    three = urdf.inertia_tensor(6.0, 2.0, [(0.0, 0.0), (0.5, 0.5), (1.0, 1.0)], 0.5)
    assert np.allclose(three, i, rtol=1e-15, atol=1e-15)


@pytest.mark.parametrize('points', [[(1.0, 2.0)], [(1.0, 2.0), (1.0, 2.0)]])
def test_inertia_tensor_without_spread_is_isotropic_in_the_plane(points):
    """One point, or all at one place: S = planar / 2 in both directions of the plane."""
    i = urdf.inertia_tensor(6.0, 4.0, points, 0.5)
    syy = 6.0 * 0.5 ** 2 / 12.0
    assert np.array_equal(i, np.array([[syy + 2.0, 0.0, 0.0], [0.0, 4.0, 0.0],
                                       [0.0, 0.0, 2.0 + syy]]))


# --------------------------------------------------------------------------
# The comment and the drive's source


def _renamed(name, to):
    from dataclasses import replace

    linkage = load_linkage(name)
    return replace(linkage, mechanism=replace(linkage.mechanism, name=to))


def test_a_name_with_dashes_makes_well_formed_comments():
    """XML forbids ``--`` inside a comment: ``a---b`` becomes ``a- - -b``, read by expat."""
    linkage = _renamed('li2015', 'a---b')
    for text, count in ((urdf.urdf_xml(linkage), 1), (urdf.xacro_macro(linkage), 2)):
        comments = re.findall(r'<!--(.*?)-->', text, re.S)
        assert len(comments) == count   # the xacro's own and the model's
        for comment in comments:
            assert '--' not in comment and 'a- - -b' in comment
        ET.fromstring(text)   # well formed
    assert ET.fromstring(urdf.urdf_xml(linkage)).get('name') == 'a---b'


def test_the_drive_says_where_its_figures_come_from():
    loader_5t, li2015 = load_linkage('loader_5t'), load_linkage('li2015')
    assert urdf.drive_of(li2015).source == (
        'no pump data: declared cylinder speed 2 m/s, relief 1.8e+07 Pa (declared)')
    # loader_5t's relief without its circuit: the description's, not declared.
    assert urdf.drive_of(loader_5t).source == (
        'no pump data: declared cylinder speed 2 m/s, relief 1.8e+07 Pa')
    _, circuit = urdf.load_model_inputs('loader_5t')
    h = yaml.safe_load(builtin_loader_path().read_text(encoding='utf-8'))['hydraulics']
    flow = h['pump_displacement'] * h['engine_speed_rpm'] / 60.0 * h['volumetric_efficiency']
    assert urdf.drive_of(loader_5t, circuit).source == (
        f'pump flow {flow:.6g} m3/s into the piston side, relief {h["relief_pressure"]:.6g} Pa')
    text = urdf.urdf_xml(li2015)
    assert 'and the drive (no pump data: declared cylinder speed 2 m/s, relief 1.8e+07 Pa ' \
        '(declared))' in text


def test_the_models_shapes_say_what_they_are():
    """The RobotModel's own record (Shape): boxes for the plates, cylinders (r, l, 0) for rams."""
    linkage = load_linkage('loader_5t')
    model = urdf.robot_model(linkage)
    shapes = {link.name: link.shapes for link in model.links}
    for name in ('lift_cylinder_barrel', 'lift_cylinder_rod', 'bucket_cylinder_barrel',
                 'bucket_cylinder_rod'):
        (shape,) = shapes[name]
        assert shape.kind == 'cylinder' and shape.size[2] == 0.0, name
    for name in ('base_link', 'lift_arm', 'bellcrank', 'link', 'bucket'):
        assert shapes[name] and all(s.kind == 'box' for s in shapes[name]), name


def test_model_xml_without_a_prefix_names_the_links_as_the_model():
    model = urdf.robot_model(load_linkage('li2015'))
    root = ET.fromstring(urdf.model_xml(model))
    assert [e.get('name') for e in root.findall('link')] == [link.name for link in model.links]


# --------------------------------------------------------------------------
# The bucket cylinder based on the lift arm: D is the lift arm's pin


def test_with_d_on_the_lift_arm_every_plate_ends_on_its_own_bodys_pins():
    """At a raised pose, the frame's plates end on A and B, the lift arm's on A, C, F, O5, D."""
    from test_urdf import _motion

    linkage, state = _motion('bucket cylinder on the lift arm')
    robot = _robot(urdf.urdf_xml(linkage))
    values = urdf.joint_positions(linkage, state)
    k = int(np.argmax(np.asarray(state.r3)))   # the highest lift: D far from its layout place
    poses = link_poses(robot, {name: float(v[k]) for name, v in values.items()})
    pins = pin_positions(linkage, state)
    links = {link.name: link for link in robot.robot.links}
    for body, own in (('base_link', 'AB'), ('lift_arm', ('A', 'C', 'F', 'O5', 'D'))):
        points = {p: np.array([pins[p][0][k], 0.0, pins[p][1][k]]) for p in own}
        reached = set()
        for visual in links[body].visuals:
            pose = poses[body] @ visual.origin
            half = visual.geometry.box.size[0] / 2.0
            for end in (-half, half):
                point = (pose @ np.array([end, 0.0, 0.0, 1.0]))[:3]
                near = [p for p, at in points.items() if np.linalg.norm(at - point) < 1e-9]
                assert near, (body, end)
                reached.update(near)
        assert reached == set(own), body


def _slab_tensor(mass, planar, points, width):
    """Hand sums of the docstring's formula: S from the points' spread, scaled to ``planar``."""
    n = len(points)
    xm = sum(p[0] for p in points) / n
    zm = sum(p[1] for p in points) / n
    sxx = sum((p[0] - xm) ** 2 for p in points) / n
    szz = sum((p[1] - zm) ** 2 for p in points) / n
    sxz = sum((p[0] - xm) * (p[1] - zm) for p in points) / n
    scale = planar / (sxx + szz)
    sxx, szz, sxz = sxx * scale, szz * scale, sxz * scale
    syy = mass * width ** 2 / 12.0
    return np.array([[syy + szz, 0.0, -sxz], [0.0, sxx + szz, 0.0], [-sxz, 0.0, sxx + syy]])


def test_with_d_on_the_lift_arm_the_arms_inertia_spans_d():
    """The lift arm's mass model spreads over its five pins, D included (0.08 m slab)."""
    from test_urdf import _arm_based

    linkage = _arm_based()
    p = pin_positions(linkage, initial_state(linkage.mechanism))
    points = [(float(p[q][0]), float(p[q][1])) for q in ('A', 'C', 'F', 'O5', 'D')]
    arm = linkage.bodies['lift_arm']
    links = {link.name: link for link in _robot(urdf.urdf_xml(linkage)).robot.links}
    assert np.allclose(links['lift_arm'].inertial.inertia,
                       _slab_tensor(arm.mass, arm.inertia, points, 0.08), rtol=1e-12, atol=1e-9)
    plain = {link.name: link
             for link in _robot(urdf.urdf_xml(load_linkage('loader_5t'))).robot.links}
    assert not np.allclose(plain['lift_arm'].inertial.inertia,
                           links['lift_arm'].inertial.inertia, rtol=1e-6)


# --------------------------------------------------------------------------
# Bodies without mass, short cylinders, a two-point bucket outline


@pytest.mark.parametrize('mass, inertial', [(0.0, False), (0.5, True)])
def test_a_body_without_mass_has_no_inertial(mass, inertial):
    """A body of 0 kg is left without inertial (a URDF inertial is a mass), one of 0.5 kg kept."""
    from dataclasses import replace

    linkage = load_linkage('loader_5t')
    bodies = dict(linkage.bodies)
    bodies['link'] = replace(bodies['link'], mass=mass)
    links = {link.name: link for link in urdf.robot_model(replace(linkage, bodies=bodies)).links}
    assert (links['link'].inertial is not None) == inertial
    if inertial:
        assert links['link'].inertial.mass == 0.5
    assert links['bucket'].inertial.mass == linkage.bodies['bucket'].mass


@pytest.mark.parametrize('lengths', [None, (0.6, 0.9), (0.3, 0.45), (0.08, 0.11)])
def test_the_drawn_cylinder_fits_its_stroke(lengths):
    """
    Barrel and rod: each within the cylinder at its shortest, together past it at its longest.

    They overlap over the whole stroke: the barrel its shortest length less 5 cm, or half of
    it for a cylinder shorter than 10 cm, the rod what spans the rest plus 5 cm.
    """
    from dataclasses import replace

    linkage = load_linkage('loader_5t')
    if lengths is not None:
        linkage = replace(linkage, lift_cylinder=replace(
            linkage.lift_cylinder, min_length=lengths[0], max_length=lengths[1]))
    lift = linkage.lift_cylinder
    shapes = {link.name: link.shapes for link in urdf.robot_model(linkage).links}
    (barrel,), (rod,) = shapes['lift_cylinder_barrel'], shapes['lift_cylinder_rod']
    assert barrel.size[0] == lift.bore / 2.0 and rod.size[0] == lift.rod / 2.0
    assert barrel.size[1] <= lift.min_length and rod.size[1] <= lift.min_length
    assert barrel.size[1] + rod.size[1] >= lift.max_length
    short = lift.min_length - 0.05 < 0.5 * lift.min_length
    assert barrel.size[1] == pytest.approx(
        0.5 * lift.min_length if short else lift.min_length - 0.05, abs=1e-15)
    assert rod.size[1] == pytest.approx(
        min(lift.max_length - barrel.size[1] + 0.05, lift.min_length), abs=1e-15)


def test_a_bucket_outline_of_two_points_is_one_plate_from_heel_to_tip():
    """Outline (heel, tip) in the bucket frame: one plate whose ends are the pins heel and T."""
    from dataclasses import replace

    linkage = load_linkage('loader_5t')
    linkage = replace(linkage, outline=(linkage.heel, linkage.tip))
    robot = _robot(urdf.urdf_xml(linkage))
    poses = link_poses(robot, {})
    pins = pin_positions(linkage, initial_state(linkage.mechanism))
    (bucket,) = [link for link in robot.robot.links if link.name == 'bucket']
    assert len(bucket.visuals) == 2   # the outline's plate and the H-O5 plate
    ends = []
    for visual in bucket.visuals:
        pose = poses['bucket'] @ visual.origin
        half = visual.geometry.box.size[0] / 2.0
        ends.append({tuple(np.round((pose @ np.array([e, 0.0, 0.0, 1.0]))[[0, 2]], 9))
                     for e in (-half, half)})
    expected = [{tuple(np.round(np.asarray(pins[q], dtype=float), 9)) for q in pair}
                for pair in (('heel', 'T'), ('H', 'O5'))]
    assert ends == expected
