"""
The URDF robot model: forward kinematics by yourdfpy reproduces the package's pins.

The generated URDF is parsed and solved by a URDF library of its own
(yourdfpy), with the joint values of :func:`urdf.joint_positions`; every
pin frame is compared with ``geometry.pin_positions`` (the loops' rotating
vectors, Eq. 3), the two frames of each cut pin with each other, and
``bucket_tip`` with ``geometry.tip_kinematics``.  xacro checks the files as a
ROS install reads them; check_urdf (urdfdom's own parser) and the command line,
run as programs of their own, are in test_urdf_cli.py.
"""

import ast
import io
import math
from pathlib import Path
import re

from manual import section
import numpy as np
import pytest
from urdf_fk import frame_positions, link_poses, scene_graph_lag_bound
from wheel_loader_kinematics.descriptions import load_linkage
from wheel_loader_kinematics.kinematics.simulate import case_times, simulate_exact
from wheel_loader_kinematics.loader import drawing
from wheel_loader_kinematics.loader.geometry import pin_positions, tip_kinematics
from wheel_loader_kinematics.loader.hinge import builtin_loader_path, linkage_from_hinge_dict
from wheel_loader_kinematics.ros import urdf
import yaml
import yourdfpy

REPO = Path(__file__).resolve().parents[1]
TOLERANCE = 1e-9
#: Pins and tip of the URDF (forward kinematics composed exactly, urdf_fk) against the
#: package's geometry (m): round-off of the two compositions only.
FK_TOLERANCE = 1e-12
#: Frames of the cut pins' second sides and the pin they stand for.
SECOND_SIDES = {'pin_C_lift_cylinder_rod': 'C', 'pin_E_bucket_cylinder_rod': 'E',
                'pin_H_link': 'H'}
PIN_FRAME_NAMES = {f'pin_{p}': p for p in ('A', 'B', 'C', 'D', 'E', 'F', 'G', 'H', 'O5')}


def _arm_based():
    """Return loader_5t with the bucket cylinder's base D on the lift arm."""
    data = yaml.safe_load(builtin_loader_path().read_text(encoding='utf-8'))
    data['name'] = 'arm_based'
    data['hinge_points']['D'] = [0.100, 1.750]
    data['bucket_cylinder'].update(min_length=1.0, max_length=1.45, base='lift_arm')
    return linkage_from_hinge_dict(data)


def _motion(case):
    """Return (linkage, State over a motion) for a named case."""
    if case == 'li2015 case study':
        linkage = load_linkage('li2015')
        return linkage, simulate_exact(linkage.mechanism, case_times(0.05)).state
    linkage = load_linkage('loader_5t') if case == 'loader_5t work cycle' else _arm_based()
    return linkage, drawing.work_cycle(linkage, samples=200)


def _robot(text):
    return yourdfpy.URDF.load(io.StringIO(text), build_scene_graph=True, load_meshes=False,
                              build_collision_scene_graph=False)


def _frames(robot, values, k, names):
    """Positions (x, y, z) of frames in base_link after setting the joints of sample k."""
    return frame_positions(robot, {name: float(np.asarray(value).ravel()[k])
                                   for name, value in values.items()}, names)


CASES = ['li2015 case study', 'loader_5t work cycle', 'bucket cylinder on the lift arm']


@pytest.mark.parametrize('case', CASES)
def test_urdf_forward_kinematics_reproduces_every_pin(case):
    linkage, state = _motion(case)
    robot = _robot(urdf.urdf_xml(linkage))
    values = urdf.joint_positions(linkage, state)
    assert set(values) == {j.name for j in robot.robot.joints if j.type != 'fixed'}
    pins = pin_positions(linkage, state)
    tip = tip_kinematics(linkage, state).position
    names = [*PIN_FRAME_NAMES, *SECOND_SIDES, 'bucket_tip']
    worst = {'pin': 0.0, 'cut': 0.0, 'tip': 0.0}
    n = np.size(state.r3)
    assert n > 100
    for k in range(n):
        frames = _frames(robot, values, k, names)
        for frame, pin in PIN_FRAME_NAMES.items():
            expected = np.array([pins[pin][0][k], 0.0, pins[pin][1][k]])
            worst['pin'] = max(worst['pin'], float(np.max(np.abs(frames[frame] - expected))))
        for frame, pin in SECOND_SIDES.items():
            worst['cut'] = max(worst['cut'], float(np.max(np.abs(
                frames[frame] - frames[f'pin_{pin}']))))
        expected = np.array([tip[0][k], 0.0, tip[1][k]])
        worst['tip'] = max(worst['tip'], float(np.max(np.abs(frames['bucket_tip'] - expected))))
    assert max(worst.values()) < FK_TOLERANCE, worst


def test_the_case_study_really_moves_every_joint():
    """The comparison above is not a trivial one: every joint moves over the case study."""
    linkage, state = _motion('li2015 case study')
    for name, value in urdf.joint_positions(linkage, state).items():
        assert np.ptp(value) > 0.05, name


@pytest.mark.parametrize('case', CASES)
def test_joint_values_stay_within_the_urdf_limits(case):
    linkage, state = _motion(case)
    robot = _robot(urdf.urdf_xml(linkage))
    limits = {j.name: (j.limit.lower, j.limit.upper) for j in robot.robot.joints if j.limit}
    for name, value in urdf.joint_positions(linkage, state).items():
        low, high = limits[name]
        assert low - 1e-12 <= float(np.min(value)) and float(np.max(value)) <= high + 1e-12, \
            (name, low, high, float(np.min(value)), float(np.max(value)))


@pytest.mark.parametrize('name', ['li2015', 'loader_5t'])
def test_prismatic_limits_are_the_strokes(name):
    """Rod slides from the stroke ends less the layout's pin-to-pin length (hinge points)."""
    linkage = load_linkage(name)
    robot = _robot(urdf.urdf_xml(linkage))
    joints = {j.name: j for j in robot.robot.joints}
    lift, bucket = linkage.cylinders()
    p = linkage.pins
    for joint, cyl, base, end in (('lift_cylinder_rod_joint', lift, 'B', 'C'),
                                  ('bucket_cylinder_rod_joint', bucket, 'D', 'E')):
        length = math.dist(p[base], p[end])
        j = joints[joint]
        assert j.type == 'prismatic'
        assert j.limit.lower == pytest.approx(cyl.min_length - length, abs=1e-12)
        assert j.limit.upper == pytest.approx(cyl.max_length - length, abs=1e-12)
        axis = np.array([p[end][0] - p[base][0], 0.0, p[end][1] - p[base][1]]) / length
        assert np.allclose(j.axis, axis, atol=1e-12)


def test_inertials_are_the_descriptions_bodies():
    """Each body's mass and centre of mass, placed by yourdfpy at the layout, as in YAML."""
    linkage = load_linkage('loader_5t')
    data = yaml.safe_load(builtin_loader_path().read_text(encoding='utf-8'))['bodies']
    robot = _robot(urdf.urdf_xml(linkage))
    robot.update_cfg(np.zeros(len(robot.actuated_joint_names)))
    links = {link.name: link for link in robot.robot.links}
    for body, props in data.items():
        inertial = links[body].inertial
        assert inertial.mass == props['mass']
        com = robot.get_transform(body, 'base_link') @ inertial.origin[:, 3]
        assert np.allclose(com[:3], [props['com'][0], 0.0, props['com'][1]], atol=1e-12)
        assert inertial.inertia[1, 1] == props['inertia']
    assert links['base_link'].inertial is None
    li = _robot(urdf.urdf_xml(load_linkage('li2015')))
    assert all(link.inertial is None for link in li.robot.links)


def _yaml(name='loader_5t'):
    return yaml.safe_load(builtin_loader_path().read_text(encoding='utf-8'))


@pytest.mark.parametrize('name', ['li2015', 'loader_5t'])
def test_every_moving_joint_can_move_and_push(name):
    """No joint reads as immovable: every velocity and effort limit positive and finite."""
    robot = _robot(urdf.robot_description(name))
    moving = [j for j in robot.robot.joints if j.type != 'fixed']
    assert len(moving) == 8
    for j in moving:
        assert 0.0 < j.limit.velocity < math.inf and 0.0 < j.limit.effort < math.inf, j.name


def test_rod_limits_are_the_pump_flow_and_the_relief_on_the_piston_area():
    """By hand from the YAML: Q = D n / 60 eta_v; v = Q / A_piston, F = p_relief A_piston."""
    data = _yaml()
    h = data['hydraulics']
    flow = h['pump_displacement'] * h['engine_speed_rpm'] / 60.0 * h['volumetric_efficiency']
    assert flow == pytest.approx(5.5733e-3, rel=1e-4)
    robot = _robot(urdf.robot_description('loader_5t'))
    joints = {j.name: j for j in robot.robot.joints}
    for joint, key in (('lift_cylinder_rod_joint', 'lift_cylinder'),
                       ('bucket_cylinder_rod_joint', 'bucket_cylinder')):
        cyl = data[key]
        area = cyl.get('count', 1) * math.pi * cyl['bore'] ** 2 / 4.0
        assert joints[joint].limit.velocity == pytest.approx(flow / area, rel=1e-12)
        assert joints[joint].limit.effort == pytest.approx(h['relief_pressure'] * area,
                                                           rel=1e-12)
    # 160 mm x 2 lift cylinders: 0.139 m/s and 724 kN; one 180 mm bucket cylinder.
    assert joints['lift_cylinder_rod_joint'].limit.velocity == pytest.approx(0.1386, abs=1e-4)
    assert joints['bucket_cylinder_rod_joint'].limit.effort == pytest.approx(458.04e3, rel=1e-4)


def test_li2015_limits_are_the_declared_ones():
    """li2015 has no pump, bores or relief: 2 m/s and 18 MPa on the drawn 0.12 m bore."""
    linkage, circuit = urdf.load_model_inputs('li2015')
    assert circuit is None
    joints = {j.name: j for j in _robot(urdf.urdf_xml(linkage)).robot.joints}
    area = math.pi * 0.12 ** 2 / 4.0
    for joint in ('lift_cylinder_rod_joint', 'bucket_cylinder_rod_joint'):
        assert joints[joint].limit.velocity == 2.0
        assert joints[joint].limit.effort == pytest.approx(18e6 * area, rel=1e-12)


def _transmissions(linkage, r3, r8, branch, step=1e-6):
    """
    dq/dr3 and dq/dr8 of every joint by finite differences of the joint positions.

    Central inside the stroke, the three-point one-sided formula at its ends
    (both second order).
    """
    from wheel_loader_kinematics.kinematics.compound import forward

    m = linkage.mechanism

    def q(a, b):
        return urdf.joint_positions(linkage, forward(m, a, b, branch=branch))

    out = []
    for which, (x, low, high) in enumerate(((r3, m.r3_min, m.r3_max),
                                            (r8, m.r8_min, m.r8_max))):
        # Direction into the stroke at an end (+1 at the low end, -1 at the high end).
        inward = np.where(x - step < low, 1.0, np.where(x + step > high, -1.0, 0.0))

        def at(offset, x=x, which=which):
            moved = x + offset
            return q(moved, r8) if which == 0 else q(r3, moved)
        central_hi, central_lo = at(np.where(inward == 0, step, 0.0)), \
            at(np.where(inward == 0, -step, 0.0))
        f0, f1, f2 = at(0.0 * x), at(inward * step), at(2.0 * inward * step)
        out.append({k: np.where(inward == 0, (central_hi[k] - central_lo[k]) / (2 * step),
                                (-3 * f0[k] + 4 * f1[k] - f2[k]) / (2 * step * np.where(
                                    inward == 0, 1.0, inward)))
                    for k in f0})
    return out


def test_revolute_limits_follow_the_transmission_and_the_corner_power():
    """
    Revolute limits: the transmission at its worst over the stroke, by hand.

    Each revolute joint: velocity = max over the stroke grid of max_k |dq/dr_k| v_k and
    effort = min of F_d / |dq/dr_d| (d the fastest), dq/dr by finite differences here
    (second order: 1e-7);
    and velocity x effort = p_relief x Q, the circuit's corner power, for every joint.
    """
    from wheel_loader_kinematics.kinematics.compound import closes

    linkage = load_linkage('loader_5t')
    data = _yaml()
    h = data['hydraulics']
    flow = h['pump_displacement'] * h['engine_speed_rpm'] / 60.0 * h['volumetric_efficiency']
    areas = [data[k].get('count', 1) * math.pi * data[k]['bore'] ** 2 / 4.0
             for k in ('lift_cylinder', 'bucket_cylinder')]
    speed = np.array([flow / a for a in areas])
    force = np.array([h['relief_pressure'] * a for a in areas])
    m = linkage.mechanism
    grid = np.meshgrid(np.linspace(m.r3_min, m.r3_max, 41), np.linspace(m.r8_min, m.r8_max, 41))
    r3, r8 = (g.ravel() for g in grid)
    assert closes(m, r3, r8).all()  # loader_5t: the initial branch alone (no dead point)
    g3, g8 = _transmissions(linkage, r3, r8, m.branch)
    joints = {j.name: j for j in _robot(urdf.robot_description('loader_5t')).robot.joints}
    for name, j in joints.items():
        if j.type != 'revolute':
            continue
        ratio = np.abs(np.vstack([g3[name], g8[name]]))
        fastest = np.argmax(ratio * speed[:, None], axis=0)
        omega = ratio[fastest, np.arange(r3.size)] * speed[fastest]
        torque = force[fastest] / ratio[fastest, np.arange(r3.size)]
        assert j.limit.velocity == pytest.approx(float(omega.max()), rel=1e-7), name
        assert j.limit.effort == pytest.approx(float(torque.min()), rel=1e-7), name
    for name, j in joints.items():
        if j.type != 'fixed':
            assert j.limit.velocity * j.limit.effort == pytest.approx(
                h['relief_pressure'] * flow, rel=1e-9), name
    # The lift arm: the lift cylinder's fastest leverage; 0.4 rad/s raises it over its
    # 1.43 rad in 3.6 s at full flow (a 5-t loader's raise time is 5-6 s at the engine's
    # rated speed, the pump shared with steering).
    assert joints['lift_arm_joint'].limit.velocity == pytest.approx(0.4015, abs=1e-4)


def test_the_joint_rates_of_a_shared_flow_stay_below_the_velocity_limits():
    """Random poses, rates with |r3_dot| / v3 + |r8_dot| / v8 <= 1: joint rates within limits."""
    from wheel_loader_kinematics.kinematics.compound import forward
    from wheel_loader_kinematics.loader.joints import JointMap

    linkage, circuit = urdf.load_model_inputs('loader_5t')
    drive = urdf.drive_of(linkage, circuit)
    m = linkage.mechanism
    rng = np.random.default_rng(7)
    n = 20000
    r3 = rng.uniform(m.r3_min, m.r3_max, n)
    r8 = rng.uniform(m.r8_min, m.r8_max, n)
    share = rng.uniform(0.0, 1.0, n)
    sign = rng.choice([-1.0, 1.0], (2, n))
    state = forward(m, r3, r8, sign[0] * share * drive.lift_speed,
                    sign[1] * (1.0 - share) * drive.bucket_speed)
    rates = JointMap(linkage).velocities(state)
    joints = {j.name: j for j in _robot(urdf.urdf_xml(linkage, '', circuit)).robot.joints}
    for name, rate in rates.items():
        # The grid's largest transmission, 41 x 41: between its nodes by at most 1 %.
        assert float(np.max(np.abs(rate))) <= joints[name].limit.velocity * 1.01, name


def _hand_tensor(mass, planar, direction, width):
    """Return the tensor of a slender body along ``direction`` (x, z): S = planar u u^T."""
    ux, uz = np.asarray(direction) / np.linalg.norm(direction)
    syy = mass * width ** 2 / 12.0
    return np.array([[syy + planar * uz * uz, 0.0, -planar * ux * uz],
                     [0.0, planar, 0.0],
                     [-planar * ux * uz, 0.0, syy + planar * ux * ux]])


def test_inertia_tensors_are_3d_positive_definite_and_keep_the_planar_moment():
    linkage = load_linkage('loader_5t')
    data = _yaml()
    robot = _robot(urdf.urdf_xml(linkage))
    links = {link.name: link for link in robot.robot.links}
    for body, props in data['bodies'].items():
        i = np.asarray(links[body].inertial.inertia)
        assert i[1, 1] == props['inertia']  # the planar model's, about the revolute axes
        assert np.allclose(i, i.T)
        assert np.all(np.linalg.eigvalsh(i) > 0.0), body
        a, b, c = np.linalg.eigvalsh(i)  # ascending: a + b >= c is the one that can fail
        assert a + b >= c * (1.0 - 1e-12), body  # (equal for a body thin in the plane)
        assert not (i[0, 0] == i[1, 1] == i[2, 2]), body  # not the planar value copied
    # By hand: the link (two pins G, H) is a slender rod along G-H, 0.08 m thick across.
    p = linkage.pins
    link = data['bodies']['link']
    expected = _hand_tensor(link['mass'], link['inertia'], np.subtract(p['H'], p['G']), 0.08)
    assert np.allclose(links['link'].inertial.inertia, expected, rtol=1e-12, atol=1e-12)
    # The bucket: its across-plane second moment is a 2.8 m wide slab's, m w^2 / 12.
    i = np.asarray(links['bucket'].inertial.inertia)
    bucket = data['bodies']['bucket']
    s_yy = (i[0, 0] + i[2, 2] - i[1, 1]) / 2.0
    assert s_yy == pytest.approx(bucket['mass'] * data['bucket']['width'] ** 2 / 12.0,
                                 rel=1e-12)


def test_visual_boxes_and_cylinders_span_their_pins():
    """Every plate of the arms ends at two pins of its body; cylinders lie on their pin line."""
    linkage, state = _motion('loader_5t work cycle')
    robot = _robot(urdf.urdf_xml(linkage))
    values = urdf.joint_positions(linkage, state)
    k = 120
    poses = link_poses(robot, {name: float(v[k]) for name, v in values.items()})
    pins = pin_positions(linkage, state)
    points = np.array([[pins[p][0][k], 0.0, pins[p][1][k]] for p in PIN_FRAME_NAMES.values()])
    for link in ('base_link', 'lift_arm', 'bellcrank', 'link'):
        boxes = [v for v in robot.robot.links[[x.name for x in robot.robot.links].index(link)]
                 .visuals if v.geometry.box is not None]
        assert boxes, link
        for visual in boxes:
            pose = poses[link] @ visual.origin
            half = visual.geometry.box.size[0] / 2.0
            for end in (-half, half):
                point = (pose @ np.array([end, 0.0, 0.0, 1.0]))[:3]
                assert np.min(np.linalg.norm(points - point, axis=1)) < TOLERANCE, (link, end)
    for link, base, end in (('lift_cylinder_barrel', 'B', 'C'), ('lift_cylinder_rod', 'C', 'B'),
                            ('bucket_cylinder_barrel', 'D', 'E'),
                            ('bucket_cylinder_rod', 'E', 'D')):
        (visual,) = [x for x in robot.robot.links if x.name == link][0].visuals
        pose = poses[link] @ visual.origin
        start = (pose @ np.array([0.0, 0.0, -visual.geometry.cylinder.length / 2.0, 1.0]))[:3]
        p = np.array([pins[base][0][k], 0.0, pins[base][1][k]])
        q = np.array([pins[end][0][k], 0.0, pins[end][1][k]])
        assert np.linalg.norm(start - p) < TOLERANCE, link
        direction = pose[:3, 2]
        assert np.allclose(direction, (q - p) / np.linalg.norm(q - p), atol=1e-9), link


def test_urdf_comment_names_the_cut_pins():
    text = urdf.urdf_xml(load_linkage('loader_5t'))
    comment = text[text.index('<!--'):text.index('-->')]
    for pin, (_, side, other) in urdf.CUT_PINS.items():
        assert f'at pin {pin} ({side} / {other}' in comment
    for name in ('lift_arm_joint', 'bellcrank_joint', 'link_joint', 'bucket_joint',
                 'lift_cylinder_joint', 'lift_cylinder_rod_joint', 'bucket_cylinder_joint',
                 'bucket_cylinder_rod_joint'):
        assert f'<joint name="{name}"' in text


# --------------------------------------------------------------------------
# xacro


@pytest.mark.parametrize('name', ['li2015', 'loader_5t'])
def test_shipped_xacro_macro_is_the_generators(name):
    shipped = (REPO / 'urdf' / f'{name}.urdf.xacro').read_text(encoding='utf-8')
    assert_same_text_and_numbers(
        shipped, urdf.xacro_macro(*urdf.load_model_inputs(name)),
        f'urdf/{name}.urdf.xacro is stale: wheel-loader-kinematics urdf {name} --xacro -o ...')


#: A number in generated text (an XML attribute's or a YAML value's digits).
_NUMBER = re.compile(r'[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?')

#: How far two generators' numbers may differ: numpy and libm take other SIMD
#: paths on other CPUs, and the last bits of a joint limit differ between them.
NUMBER_RTOL = 1e-12


def assert_same_text_and_numbers(committed: str, generated: str, stale: str) -> None:
    """
    Assert two texts are the same but for the last digits of their numbers.

    The text between the numbers must be equal to the letter, the numbers equal
    within :data:`NUMBER_RTOL` (relative, or absolute near zero): committed text
    is never compared with a generator's floats byte for byte.
    """
    text_a, text_b = _NUMBER.split(committed), _NUMBER.split(generated)
    assert text_a == text_b, stale
    numbers_a = [float(x) for x in _NUMBER.findall(committed)]
    numbers_b = [float(x) for x in _NUMBER.findall(generated)]
    assert len(numbers_a) == len(numbers_b), stale
    assert np.allclose(numbers_a, numbers_b, rtol=NUMBER_RTOL, atol=NUMBER_RTOL), stale


def test_the_text_comparison_sees_a_changed_number_and_forgives_the_last_bits():
    """The comparison of committed text fails on a real change, not on the last bits."""
    text = '<limit lower="-0.20359369762524723" upper="0.21873121970892037" />'
    assert_same_text_and_numbers(
        text, text.replace('0.20359369762524723', '0.20359369762524746'), 'stale')
    for changed in (text.replace('0.2035936976', '0.2035936977'),
                    text.replace('lower', 'lowest'), text.replace(' />', ' effort="0" />')):
        with pytest.raises(AssertionError):
            assert_same_text_and_numbers(text, changed, 'stale')


def _xacro(path, **mappings):
    import xacro

    return xacro.process_file(str(path), mappings=mappings).toprettyxml(indent='  ')


def _same_model(a, b, prefix=''):
    """Compare two parsed URDFs: names, joint types, origins, axes, limits, inertials."""
    ja = {j.name: j for j in a.robot.joints}
    jb = {j.name: j for j in b.robot.joints}
    assert {prefix + name for name in ja} <= set(jb)
    for name, j in ja.items():
        other = jb[prefix + name]
        assert (other.type, other.parent, other.child) == (
            j.type, prefix + j.parent, prefix + j.child)
        assert np.allclose(other.origin, j.origin, atol=1e-15)
        if j.type != 'fixed':
            assert np.allclose(other.axis, j.axis, atol=1e-15)
            limits = ('lower', 'upper', 'effort', 'velocity')
            assert np.allclose([getattr(other.limit, k) for k in limits],
                               [getattr(j.limit, k) for k in limits],
                               rtol=NUMBER_RTOL, atol=NUMBER_RTOL)
    la = {link.name: link for link in a.robot.links}
    lb = {link.name: link for link in b.robot.links}
    for name, link in la.items():
        other = lb[prefix + name]
        assert len(other.visuals) == len(link.visuals)
        assert (other.inertial is None) == (link.inertial is None)
        if link.inertial is not None:
            assert other.inertial.mass == link.inertial.mass
            assert np.allclose(other.inertial.inertia, link.inertial.inertia,
                               rtol=NUMBER_RTOL, atol=NUMBER_RTOL)


@pytest.mark.parametrize('name', ['li2015', 'loader_5t'])
def test_xacro_expands_to_the_generated_urdf(name):
    expanded = _robot(_xacro(REPO / 'urdf' / 'loader.urdf.xacro', mechanism=name))
    generated = _robot(urdf.robot_description(name))
    _same_model(generated, expanded)
    _same_model(expanded, generated)
    assert expanded.robot.name == name


def test_xacro_macro_with_prefix_and_parent(tmp_path):
    """The macro attaches the front end to a robot's link, every name prefixed."""
    (tmp_path / 'robot.urdf.xacro').write_text(f"""<?xml version="1.0"?>
<robot name="carrier" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:include filename="{REPO / 'urdf' / 'loader_5t.urdf.xacro'}"/>
  <link name="chassis"/>
  <xacro:wheel_loader_front_end prefix="loader_" parent="chassis" xyz="1.5 0 0.25"/>
</robot>
""", encoding='utf-8')
    robot = _robot(_xacro(tmp_path / 'robot.urdf.xacro'))
    linkage = load_linkage('loader_5t')
    _same_model(_robot(urdf.robot_description('loader_5t')), robot, prefix='loader_')
    robot.update_cfg(np.zeros(len(robot.actuated_joint_names)))
    tip = robot.get_transform('loader_bucket_tip', 'chassis')[:3, 3]
    t = linkage.pins['T']
    assert np.allclose(tip, [t[0] + 1.5, 0.0, t[1] + 0.25], atol=1e-12)


# --------------------------------------------------------------------------
# The manual's tables


def _tables(text):
    """Return every table of a text as a list of rows of cells (header row dropped)."""
    tables, rows = [], None
    for line in text.splitlines():
        if line.startswith('|'):
            if rows is None:
                rows = []
                tables.append(rows)
            if not set(line) <= set('|-: '):
                rows.append([cell.strip() for cell in line.strip('|').split('|')])
        else:
            rows = None
    return [t[1:] for t in tables]


def _ticked(cell):
    return re.findall(r'`([^`]+)`', cell)


def _readme_tables():
    tables = _tables(section('The robot model (URDF)'))
    by_header = {}
    for table, header in zip(tables, ('option', 'cut', 'link'), strict=True):
        by_header[header] = table
    # The launch arguments are documented once, with the node (doc/node.md#launch).
    (by_header['launch'],) = _tables(section('Launch'))
    # The URDF's joints are rows of the one joint table (topic joint_states).
    joints = _tables(section('Joints, variables and conventions'))[0]
    by_header['joint'] = [row for row in joints if row[3] == '`joint_states`']
    return by_header


def test_readme_joint_and_cut_pin_tables_match_the_model():
    tables = _readme_tables()
    model = urdf.robot_model(load_linkage('loader_5t'))
    joints = {j.name: j for j in model.joints}
    rows = tables['joint']
    assert [_ticked(r[2])[0] for r in rows] == list(urdf.JOINTS)
    for row in rows:
        j = joints[_ticked(row[2])[0]]
        what = _ticked(row[6])
        assert (row[2].split()[-1], _ticked(row[5])[0], what[0], what[-1]) == (
            f'({j.kind})', j.parent, j.child, urdf.JOINTS[j.name][3])
    arm = {j.name: j for j in urdf.robot_model(_arm_based()).joints}
    assert arm['bucket_cylinder_joint'].parent == 'lift_arm'
    cuts = tables['cut']
    assert [_ticked(r[1])[0] for r in cuts] == list(urdf.CUT_PINS)
    for row in cuts:
        pin = _ticked(row[1])[0]
        loop, side, other = urdf.CUT_PINS[pin]
        assert row[0] == loop
        assert _ticked(row[2]) == [f'pin_{pin}', side]
        assert _ticked(row[3]) == [f'pin_{pin}_{other}', other]


def test_readme_link_table_matches_the_model():
    rows = _readme_tables()['link']
    model = urdf.robot_model(load_linkage('loader_5t'))
    frames = {j.child: j.parent for j in model.joints if j.kind == 'fixed'}
    bodies = [link.name for link in model.links if link.name not in frames]
    assert [_ticked(r[0])[0] for r in rows] == bodies
    for row in rows:
        body = _ticked(row[0])[0]
        assert set(_ticked(row[1])) == {f for f, parent in frames.items() if parent == body}
        link = next(x for x in model.links if x.name == body)
        assert (link.inertial is not None) == (body != 'base_link')
        if link.inertial is not None:
            assert _ticked(row[3]) == [body]


def test_readme_option_and_launch_tables_match_the_code():
    tables = _readme_tables()
    parser = urdf._parser()
    options = [a for a in parser._actions if a.dest != 'help']
    documented = [_ticked(r[0]) for r in tables['option']]
    assert documented == [list(a.option_strings) or [a.metavar] for a in options]
    for row, action in zip(tables['option'], options, strict=True):
        if action.default not in (None, False, ''):
            assert _ticked(row[1]) == [action.default]
    launch = tables['launch']
    arguments = ast.literal_eval(next(
        node.value for node in ast.walk(ast.parse(
            (REPO / 'launch' / 'loader.launch.py').read_text(encoding='utf-8')))
        if isinstance(node, ast.Assign) and getattr(node.targets[0], 'id', '') == 'ARGUMENTS'))
    assert [_ticked(r[0])[0] for r in launch] == list(arguments)
    for row in launch:
        default = arguments[_ticked(row[0])[0]][0]
        assert (_ticked(row[1]) or [''])[0] == default or (row[1] == 'empty' and default == '')


# --------------------------------------------------------------------------
# The recorded bags: the bag's robot_description with the joint_states of a tick puts
# the bucket_tip frame on the node's bucket_tip of the same tick.


def _same_urdf(text, expected, tolerance=1e-12):
    """Assert two URDFs have the same elements and attributes, numbers within ``tolerance``."""
    import xml.etree.ElementTree as ET

    got, want = list(ET.fromstring(text).iter()), list(ET.fromstring(expected).iter())
    assert [e.tag for e in got] == [e.tag for e in want]
    for a, b in zip(got, want, strict=True):
        assert a.attrib.keys() == b.attrib.keys(), (a.tag, a.attrib, b.attrib)
        for key, value in a.attrib.items():
            if value == b.attrib[key]:
                continue
            try:
                numbers = [np.array(v.split(), dtype=float) for v in (value, b.attrib[key])]
            except ValueError:
                raise AssertionError((a.tag, key, value, b.attrib[key])) from None
            assert numbers[0].shape == numbers[1].shape, (a.tag, key)
            assert np.allclose(*numbers, rtol=tolerance, atol=tolerance), (a.tag, key)


def test_same_urdf_sees_a_changed_number_and_a_changed_name():
    text = urdf.urdf_xml(load_linkage('loader_5t'))
    assert 'ixy="0"' in text
    _same_urdf(text.replace('ixy="0"', 'ixy="0.0"'), text)
    assert '0.5' in text
    for changed in (text.replace('pin_A', 'pin_Z'), text.replace('0.5', '0.5000001', 1)):
        with pytest.raises(AssertionError):
            _same_urdf(changed, text)


@pytest.mark.parametrize('bag', sorted(p.name for p in (REPO / 'test' / 'data').glob('*.mcap')))
def test_bucket_tip_frame_is_the_recorded_bucket_tip(bag):
    from types import SimpleNamespace

    from rosbags.highlevel import AnyReader
    from rosbags.typesys import get_typestore, Stores
    from wheel_loader_kinematics.ros.messages import LOOP_FIELDS

    joints, loops, tips, descriptions = {}, {}, {}, []
    topics = ('/joint_states', '/loop_state', '/bucket_tip', '/robot_description')
    with AnyReader([REPO / 'test' / 'data' / bag],
                   default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        wanted = [c for c in reader.connections if c.topic in topics]
        for connection, _, raw in reader.messages(connections=wanted):
            msg = reader.deserialize(raw, connection.msgtype)
            if connection.topic == '/robot_description':
                descriptions.append(msg.data)
                continue
            stamp = (msg.header.stamp.sec, msg.header.stamp.nanosec)
            if connection.topic == '/bucket_tip':
                tips[stamp] = (msg.point.x, msg.point.y, msg.point.z)
            else:
                store = joints if connection.topic == '/joint_states' else loops
                store[stamp] = (dict(zip(msg.name, msg.position, strict=True)),
                                dict(zip(msg.name, msg.velocity, strict=True)))
    linkage = load_linkage('li2015')
    # The recording holds its robot model: the URDF of the node's mechanism (numbers to
    # 1e-12: a core change that moves round-off moves a sampled joint limit's last digit).
    assert len(descriptions) == 1
    _same_urdf(descriptions[0], urdf.urdf_xml(linkage))
    ticks = sorted(set(joints) & set(tips) & set(loops))
    assert len(ticks) > 100 and len(ticks) >= 0.9 * len(tips)
    robot = _robot(descriptions[0])
    worst, worst_map = 0.0, 0.0
    for stamp in ticks:
        position, velocity = joints[stamp]
        frame = frame_positions(robot, position, ['bucket_tip'])['bucket_tip']
        worst = max(worst, float(np.max(np.abs(frame - np.array(tips[stamp])))))
        # The URDF joints are those of the loop variables of the same tick.
        loop_position, loop_velocity = loops[stamp]
        state = SimpleNamespace(**{field: loop_position[name]
                                   for name, field, _, _ in LOOP_FIELDS})
        for name, value in urdf.joint_positions(linkage, state).items():
            worst_map = max(worst_map, abs(value - position[name]))
        assert all(np.isfinite(list(velocity.values())))
    assert worst < FK_TOLERANCE, worst
    assert worst_map < 1e-12, worst_map


@pytest.mark.parametrize('name', ['li2015', 'loader_5t'])
def test_poses_within_1e_8_rad_of_the_layout_place_the_pins_exactly(name):
    # The lift arm 3e-10 rad off its layout angle: every URDF joint value is below
    # 1e-8, where yourdfpy's scene graph keeps the layout's transforms (an update
    # within trimesh's allclose tolerance is skipped) and the frames lag by 1e-10 m;
    # the exact composition (urdf_fk) places every pin to the last bits.
    from wheel_loader_kinematics.kinematics.compound import initial_state, inverse

    linkage = load_linkage(name)
    layout = initial_state(linkage.mechanism)
    state = inverse(linkage.mechanism, float(layout.theta2) + 3e-10, float(layout.theta14))
    values = {joint: float(v) for joint, v in urdf.joint_positions(linkage, state).items()}
    assert 0.0 < max(abs(v) for v in values.values()) < 1e-8
    robot = _robot(urdf.urdf_xml(linkage))
    frames = frame_positions(robot, values, [*PIN_FRAME_NAMES, 'bucket_tip'])
    pins = pin_positions(linkage, state)
    moved = 0.0
    for frame, pin in PIN_FRAME_NAMES.items():
        expected = np.array([float(pins[pin][0]), 0.0, float(pins[pin][1])])
        assert np.max(np.abs(frames[frame] - expected)) < 1e-14, frame
        at_layout = pin_positions(linkage, layout)[pin]
        moved = max(moved, math.hypot(float(pins[pin][0] - at_layout[0]),
                                      float(pins[pin][1] - at_layout[1])))
    tip = tip_kinematics(linkage, state).position
    assert np.max(np.abs(frames['bucket_tip'] - [float(tip[0]), 0.0, float(tip[1])])) < 1e-14
    assert moved > 1e-10  # the pose is not the layout's to the test's precision
    # The scene graph's frames lag (the reason for urdf_fk).
    robot.update_cfg(values)
    lag = max(float(np.max(np.abs(robot.get_transform(frame, 'base_link')[:3, 3] - frames[frame])))
              for frame in PIN_FRAME_NAMES)
    assert lag > 1e-11


@pytest.mark.parametrize('name', ['li2015', 'loader_5t'])
def test_yourdfpy_scene_graph_lags_within_its_bound_and_urdf_fk_is_exact(name):
    # A slow motion from the layout, 4e-9 rad of lift arm and 3e-9 rad of bucket a step (a
    # loaded host's ticks at the start of a motion): each step's joint change is below
    # trimesh's update threshold, so yourdfpy's frames lag until the change adds up. The
    # exact composition puts the tip on tip_kinematics to 1e-12 m at every step; the scene
    # graph's tip is off by more than 1e-12 m but within the bound of the mechanism
    # (urdf_fk.scene_graph_lag_bound), and a full update (every joint moved away and back)
    # puts it back on the exact pose.
    from wheel_loader_kinematics.kinematics.compound import initial_state, inverse

    linkage = load_linkage(name)
    layout = initial_state(linkage.mechanism)
    k = np.arange(400)
    state = inverse(linkage.mechanism, float(layout.theta2) + 4e-9 * k,
                    float(layout.theta14) + 3e-9 * k)
    values = urdf.joint_positions(linkage, state)
    tip = tip_kinematics(linkage, state).position
    robot = _robot(urdf.urdf_xml(linkage))
    worst_exact, worst_lag, worst_share, worst_full = 0.0, 0.0, 0.0, 0.0
    for i in k:
        configuration = {joint: float(v[i]) for joint, v in values.items()}
        exact = frame_positions(robot, configuration, ['bucket_tip'])['bucket_tip']
        worst_exact = max(worst_exact, float(np.max(np.abs(
            exact - [float(tip[0][i]), 0.0, float(tip[1][i])]))))
        robot.update_cfg(configuration)
        lag = float(np.linalg.norm(robot.get_transform('bucket_tip', 'base_link')[:3, 3] - exact))
        bound = scene_graph_lag_bound(robot, configuration, 'bucket_tip')
        worst_lag = max(worst_lag, lag)
        worst_share = max(worst_share, lag / bound)
    robot.update_cfg({joint: v + 1.0 for joint, v in configuration.items()})
    robot.update_cfg(configuration)
    worst_full = float(np.max(np.abs(robot.get_transform('bucket_tip', 'base_link')[:3, 3]
                                     - exact)))
    assert worst_exact < FK_TOLERANCE, worst_exact
    assert worst_lag > 1e-9, worst_lag            # the route's lag: far above 1e-12 m
    assert worst_share <= 1.0, worst_share        # and never beyond the mechanism's bound
    assert worst_full < FK_TOLERANCE, worst_full
