"""Static tipping load (ISO 14397-1): carry pose, rollback end, centre of mass and refusals."""

from dataclasses import replace
import math

import numpy as np
import pytest
from test_dynamics import _body_kinematics
from wheel_loader_kinematics.descriptions import load_linkage
from wheel_loader_kinematics.kinematics.compound import forward, inverse, KinematicsError
from wheel_loader_kinematics.kinematics.mechanism import read_yaml
from wheel_loader_kinematics.loader.dynamics import DynamicsError
from wheel_loader_kinematics.loader.geometry import bucket_angle, pin_positions
from wheel_loader_kinematics.loader.hinge import (
    builtin_loader_path,
    HINGE_SCHEMA,
    linkage_from_hinge_dict,
    loader_5t_linkage,
)
from wheel_loader_kinematics.loader.tipping import (
    carry_state,
    machine_com,
    rated_operating_capacity,
    rollback_length,
    static_tipping_load,
    tipping_load_at,
)

#: What the description must give, as the user reads it.
NEEDS = ('the static tipping load needs the mass properties of the front end (bodies:) and '
         'of the whole machine (machine: mass, com, front_axle_x, rear_axle_x, '
         'articulation_x, track_width, articulation_angle, front_mass, front_com)')


def _loader_5t_raised(dz):
    """Return loader_5t described in a frame ``dz`` (m) lower: every height + dz, ground at dz."""
    data = read_yaml(builtin_loader_path())

    def up(point):
        return [float(point[0]), float(point[1]) + dz]

    data['ground_z'] = data.get('ground_z', 0.0) + dz
    data['hinge_points'] = {k: up(v) for k, v in data['hinge_points'].items()}
    data['bucket']['load_point'] = up(data['bucket']['load_point'])
    data['bucket']['outline'] = [up(p) for p in data['bucket']['outline']]
    for body in data['bodies'].values():
        body['com'] = up(body['com'])
    for key in ('com', 'front_com'):
        data['machine'][key] = up(data['machine'][key])
    return linkage_from_hinge_dict(data, source='loader_5t_raised')


# --------------------------------------------------------------------------
# The description's refusals: one message naming what is missing.

@pytest.mark.parametrize('what, make', [
    ('machine', lambda: replace(loader_5t_linkage(), machine=None)),
    ('bodies', lambda: replace(loader_5t_linkage(), bodies=None)),
    ('bodies and no machine', lambda: load_linkage('li2015')),
])
def test_a_description_without_mass_properties_is_refused_naming_what_is_missing(what, make):
    linkage = make()
    for call in (static_tipping_load, rated_operating_capacity,
                 lambda lk: machine_com(lk, lk.mechanism.initial),
                 lambda lk: tipping_load_at(lk, lk.mechanism.initial)):
        with pytest.raises(DynamicsError) as err:
            call(linkage)
        assert str(err.value) == f'{linkage.name}: the description has no {what} section: {NEEDS}'


def test_the_refusal_names_every_field_of_the_machine_section():
    # The fields the description reader requires (hinge.HINGE_SCHEMA), all in the message.
    with pytest.raises(DynamicsError) as err:
        static_tipping_load(replace(loader_5t_linkage(), machine=None))
    listed = str(err.value).split('(machine: ')[1].rstrip(')').split(', ')
    assert sorted(listed) == sorted(HINGE_SCHEMA['machine'].keys)


# --------------------------------------------------------------------------
# Rollback end of the bucket cylinder and the carry pose.

def test_rollback_end_is_the_stroke_end_of_the_largest_bucket_angle():
    linkage = loader_5t_linkage()
    m = linkage.mechanism
    r8 = np.linspace(m.r8_min, m.r8_max, 201)
    angles = bucket_angle(linkage, forward(m, np.full_like(r8, m.initial.r3), r8))
    assert rollback_length(linkage) == r8[np.argmax(angles)] == m.r8_max


def test_rollback_end_skips_a_stroke_end_that_cannot_close():
    # A Mechanism built in code is not checked over its working range: at 0.3 m the bucket
    # cylinder cannot reach the bellcrank, the other end (1.85 m) closes and rolls back.
    linkage = loader_5t_linkage()
    m = replace(linkage.mechanism, r8_min=0.3)
    with pytest.raises(KinematicsError, match='loop 2 cannot close'):
        forward(m, m.initial.r3, 0.3)
    assert rollback_length(replace(linkage, mechanism=m)) == 1.85


def test_a_bucket_stroke_without_a_closing_end_is_one_clear_error():
    linkage = loader_5t_linkage()
    m = replace(linkage.mechanism, r8_min=0.3, r8_max=2.5)
    for r8 in (0.3, 2.5):
        with pytest.raises(KinematicsError):
            forward(m, m.initial.r3, r8)
    with pytest.raises(KinematicsError) as err:
        rollback_length(replace(linkage, mechanism=m))
    assert str(err.value) == 'no stroke end of the bucket cylinder closes'
    assert err.value.reason in ('loop2_open', 'loop3_open')  # a loop that cannot close
    assert err.value.index is None


@pytest.mark.parametrize('height', [0.5, 1.1, 2.1, 3.5])
def test_carry_pose_puts_the_bucket_pivot_at_the_carry_height_to_a_micrometre(height):
    linkage = replace(loader_5t_linkage(), carry_height=height)
    state = carry_state(linkage)
    assert state.r8 == linkage.mechanism.r8_max  # rolled back
    z = float(pin_positions(linkage, state)['O5'][1])
    assert z == pytest.approx(height, abs=1e-6)


def test_carry_pose_below_the_reach_of_the_pivot_is_the_lowest_lift():
    linkage = replace(loader_5t_linkage(), carry_height=0.2)  # O5 is 0.356 m at r3_min
    assert carry_state(linkage).r3 == pytest.approx(linkage.mechanism.r3_min, abs=1e-6)


def test_carry_pose_and_tipping_load_do_not_depend_on_the_frame_height():
    # The same machine described in a frame 0.4 m lower: the carry height is above the ground.
    linkage, raised = loader_5t_linkage(), _loader_5t_raised(0.4)
    assert raised.ground_z == 0.4
    state = carry_state(raised)
    assert state.r3 == pytest.approx(carry_state(linkage).r3, abs=1e-7)
    assert float(pin_positions(raised, state)['O5'][1]) == pytest.approx(
        0.4 + linkage.carry_height, abs=1e-6)
    assert static_tipping_load(raised).load == pytest.approx(
        static_tipping_load(linkage).load, rel=1e-9)


# --------------------------------------------------------------------------
# Centre of mass of the machine and of its front part.

def _shift(linkage, state, axis):
    """Sum of m (position - carry position) of the bodies along ``axis``, computed here."""
    carry = carry_state(linkage)
    rest = inverse(linkage.mechanism, state.theta2, state.theta14, check_stroke=False)
    return sum(b.mass * (_body_kinematics(linkage, rest, k)[0][axis]
                         - _body_kinematics(linkage, carry, k)[0][axis])
               for k, b in linkage.bodies.items())


def test_machine_and_front_centres_of_mass_move_with_the_bodies_in_height_too():
    linkage = loader_5t_linkage()
    machine, m = linkage.machine, linkage.mechanism
    state = forward(m, m.r3_max, m.r8_min)  # full lift, dumped: the bodies well above carry
    (cx, cz), (fx, fz) = machine_com(linkage, state)
    sx, sz = _shift(linkage, state, 0), _shift(linkage, state, 1)
    assert sz > 1000.0  # kg m: the heights are in play
    assert cx == pytest.approx(machine.com[0] + sx / machine.mass, abs=1e-12)
    assert cz == pytest.approx(machine.com[1] + sz / machine.mass, abs=1e-12)
    assert fx == pytest.approx(machine.front_com[0] + sx / machine.front_mass, abs=1e-12)
    assert fz == pytest.approx(machine.front_com[1] + sz / machine.front_mass, abs=1e-12)
    # The rear frame does not move: (M c - m_f f) / (M - m_f) is the same in every pose.
    rear = machine.mass - machine.front_mass
    for axis, now, front_now in ((0, cx, fx), (1, cz, fz)):
        assert (machine.mass * now - machine.front_mass * front_now) / rear == pytest.approx(
            (machine.mass * machine.com[axis] - machine.front_mass * machine.front_com[axis])
            / rear, abs=1e-12)


def test_centre_of_mass_in_the_carry_pose_is_the_description_s():
    linkage = loader_5t_linkage()
    com, front = machine_com(linkage, carry_state(linkage))
    assert com == pytest.approx(linkage.machine.com, abs=1e-12)
    assert front == pytest.approx(linkage.machine.front_com, abs=1e-12)


def test_centre_of_mass_depends_on_the_pose_not_on_the_stroke_limits():
    # A pose beyond the lift stroke of the machine (a longer lift cylinder considered): the
    # bodies are where the pose puts them, the tipping load follows from their moments.
    linkage = loader_5t_linkage()
    m = linkage.mechanism
    short = replace(linkage, mechanism=replace(m, r3_max=1.9))
    state = forward(m, m.r3_max, m.r8_max)
    assert carry_state(short).r3 == pytest.approx(carry_state(linkage).r3, abs=1e-7)
    for a, b in zip(machine_com(short, state), machine_com(linkage, state), strict=True):
        assert a == pytest.approx(b, abs=1e-6)
    assert tipping_load_at(short, state)[0] == pytest.approx(
        tipping_load_at(linkage, state)[0], rel=1e-6)


# --------------------------------------------------------------------------
# The figures of the rated operating capacity.

def test_rated_operating_capacity_gives_the_edge_the_angle_and_the_description_s_rated_load():
    data = read_yaml(builtin_loader_path())
    out = rated_operating_capacity(loader_5t_linkage())
    # ISO 14397-1: the rear wheels lift off, about the front axle line, straight and turned.
    assert out['straight']['edge'] == out['articulated']['edge'] == 'front_axle'
    assert out['articulation_angle'] == pytest.approx(math.radians(38.0), abs=1e-4)
    assert out['rated_load'] == data['bucket']['rated_load'] == 5000.0


# --------------------------------------------------------------------------
# The edges of the support triangle and the worst pose.

def _side_balance(linkage, state, side):
    """Tipping load (kg) about a front tyre - rear pin line at full articulation, by hand."""
    machine = linkage.machine
    gamma, joint = machine.articulation_angle, machine.articulation_x
    (cx, _), (fx, _) = machine_com(linkage, state)
    load_x = tip_load_x(linkage, state)
    rear = machine.mass - machine.front_mass
    rear_x = (machine.mass * cx - machine.front_mass * fx) / rear

    def turned(x):
        return np.array([joint + (x - joint) * math.cos(gamma), (x - joint) * math.sin(gamma)])

    axle = turned(machine.front_axle_x)
    sign = 1.0 if side == 'left' else -1.0
    tyre = axle + sign * 0.5 * machine.track_width * np.array([-math.sin(gamma), math.cos(gamma)])
    pin = np.array([machine.rear_axle_x, 0.0])
    com = (machine.front_mass * turned(fx) + rear * np.array([rear_x, 0.0])) / machine.mass
    u = (tyre - pin) / np.hypot(*(tyre - pin))
    inward = np.array([-u[1], u[0]]) * (1.0 if side == 'right' else -1.0)
    return machine.mass * ((com - pin) @ inward) / -((turned(load_x) - pin) @ inward)


def tip_load_x(linkage, state):
    """Load-centre x (machine frame) at a pose."""
    from wheel_loader_kinematics.loader.geometry import bucket_point
    return float(bucket_point(linkage, state, linkage.bucket.load_point).position[0])


def test_a_narrow_machine_at_full_articulation_tips_over_the_side_by_the_moment_balance():
    linkage = loader_5t_linkage()
    narrow = replace(linkage, machine=replace(linkage.machine, track_width=0.6))
    state = static_tipping_load(linkage, True).state
    load, edge = tipping_load_at(narrow, state, articulated=True)
    assert edge == 'left'  # the front turned to +y: the load centre lies beyond the left edge
    assert load == pytest.approx(_side_balance(narrow, state, 'left'), rel=1e-9)
    assert load < tipping_load_at(linkage, state, articulated=True)[0]
    mirror = replace(narrow, machine=replace(narrow.machine, articulation_angle=-0.6632))
    load_r, edge_r = tipping_load_at(mirror, state, articulated=True)
    assert edge_r == 'right' and load_r == pytest.approx(load, rel=1e-12)


def test_a_load_centre_inside_the_support_cannot_tip_the_machine():
    # The front axle 0.5 m ahead of the load centre: no edge has the load outside it.
    linkage = loader_5t_linkage()
    state = static_tipping_load(linkage).state
    ahead = replace(linkage, machine=replace(
        linkage.machine, front_axle_x=tip_load_x(linkage, state) + 0.5))
    assert tipping_load_at(ahead, state) == (math.inf, 'none')
    both = forward(linkage.mechanism, [1.7, state.r3], [state.r8, state.r8])
    loads, edges = tipping_load_at(ahead, both)
    assert list(loads) == [math.inf, math.inf] and list(edges) == ['none', 'none']


def test_tipping_load_puts_the_load_centre_where_the_moment_balance_does():
    linkage = loader_5t_linkage()
    machine = linkage.machine
    for turned in (False, True):
        tip = static_tipping_load(linkage, turned)
        assert tip.articulated is turned
        if not turned:
            (cx, _), _ = machine_com(linkage, tip.state)
            x = machine.front_axle_x + machine.mass * (machine.front_axle_x - cx) / tip.load
            assert tip.load_centre_x == pytest.approx(x, abs=1e-9)
        # The worst pose of the lift, refined between the samples: no denser sample is lower.
        m = linkage.mechanism
        r3 = np.linspace(m.r3_min, m.r3_max, 2001)
        loads, _ = tipping_load_at(linkage, forward(m, r3, np.full_like(r3, tip.state.r8)),
                                   turned)
        assert tip.load <= np.min(loads) * (1 + 1e-9)


def test_worst_pose_at_the_end_of_a_short_lift_stroke():
    # The lift stroke ends before the largest reach of the load centre: the worst pose is there.
    linkage = loader_5t_linkage()
    short = replace(linkage, mechanism=replace(linkage.mechanism, r3_max=1.6))
    for turned in (False, True):
        tip = static_tipping_load(short, turned)
        assert tip.state.r3 == pytest.approx(1.6, abs=1e-9)
        end = forward(short.mechanism, 1.6, short.mechanism.r8_max)
        assert tip.load == pytest.approx(tipping_load_at(short, end, turned)[0], rel=1e-12)
