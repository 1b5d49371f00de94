"""
Edge cases of compound.py that the mutation run showed untested, by independent truth.

Truth from outside the code under test: the loop vectors summed here as complex numbers
(Eqs. 17-23), the branch a pose was solved on (forward and back), the refusals with their
whole text, and the dead-point geometry by the law of cosines.  The file is in the [mutmut]
test selection of setup.cfg (doc/validation.md, "Mutation testing").
"""

import dataclasses
import math
from types import SimpleNamespace

import numpy as np
import pytest
from wheel_loader_kinematics import compound
from wheel_loader_kinematics.compound import (
    assemble_state,
    branch_of,
    branch_signs,
    CLOSURE_LIMIT,
    forward,
    initial_state,
    inverse,
    KinematicsError,
    loop_errors,
    State,
    verify_state,
)
from wheel_loader_kinematics.mechanism import Branch, li2015

POSITIONS = compound._POSITIONS
RATES = compound._RATES
ACCELERATIONS = compound._ACCELERATIONS


@pytest.fixture(scope='module')
def mech():
    return li2015()


def _printed(mech):
    """The printed Table 1 configuration as loop_errors arguments (closes only to ~1e-4 m)."""
    p = mech.initial
    return {name: getattr(p, name) for name in POSITIONS}


def _residuals(mech, v):
    """The three loop residuals of Eqs. 17-22 summed here as complex numbers."""
    e = np.exp
    loop1 = (mech.r1 * e(1j * mech.theta1) + mech.r2 * e(1j * v['theta2'])
             + v['r3'] * e(1j * v['theta3']))
    loop2 = (v['r8'] * e(1j * v['theta8']) + mech.r9 * e(1j * v['theta9'])
             + mech.r10 * e(1j * v['theta10']) + mech.r11 * e(1j * mech.theta11))
    loop3 = (mech.r12 * e(1j * v['theta12']) + mech.r13 * e(1j * v['theta13'])
             + mech.r14 * e(1j * v['theta14']) + mech.r15 * e(1j * mech.theta15))
    return np.abs(loop1), np.abs(loop2), np.abs(loop3)


# --------------------------------------------------------------------------
# Loop-closure errors (Eqs. 17-23)


def test_eq23_sum_of_the_printed_table_by_hand(mech):
    # Table 1 as printed leaves all three loops open by its rounding: the Eq. 23 error is
    # the sum of the three norms, each of them non-zero.
    values = _printed(mech)
    e1, e2, e3, total = loop_errors(mech, **values)
    hand = _residuals(mech, values)
    assert min(hand) > 1e-6
    assert (e1, e2, e3) == pytest.approx(hand, rel=1e-9, abs=1e-15)
    assert total == pytest.approx(sum(hand), rel=1e-12)


@pytest.mark.parametrize('as_array', POSITIONS)
def test_loop_errors_take_an_array_in_any_argument_alone(mech, as_array):
    # Without a namespace given, one array among floats must be enough to sum the loops
    # element-wise (the float math functions raise on arrays): r3, r8 lengthened by 1, 2, 3 mm,
    # the angles turned by 1, 2, 3 mrad from the printed table.
    values = _printed(mech)
    values[as_array] = values[as_array] + np.array([1e-3, 2e-3, 3e-3])
    errors = loop_errors(mech, **values)
    hand = _residuals(mech, values)
    assert np.shape(errors[3]) == (3,)
    for error, by_hand in zip(errors[:3], hand, strict=True):
        np.testing.assert_allclose(error, by_hand, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(errors[3], sum(hand), rtol=1e-12)


# --------------------------------------------------------------------------
# Branch signs of solved poses


BRANCHES = [Branch(lift=a, bellcrank=b, bucket=c, link=1)
            for a in (1, -1) for b in (1, -1) for c in (1, -1)]


@pytest.mark.parametrize('branch', BRANCHES)
def test_branch_signs_of_a_pose_solved_on_a_branch_are_that_branch(mech, branch):
    # forward solves each dyad on the given side (every side closes at r8 = 2.25 m); the signs read back from the solved angles
    # (one pose: ints, many poses: integer arrays) are those sides, exactly +1 or -1.
    one = forward(mech, 2.5, 2.25, branch=branch)
    signs = branch_signs(one)
    assert signs[:3] == (branch.lift, branch.bellcrank, branch.bucket)
    assert all(type(sign) is int for sign in signs)
    many = forward(mech, np.array([2.0, 2.8]), 2.25, branch=branch)
    for sign, expected in zip(branch_signs(many)[:3],
                              (branch.lift, branch.bellcrank, branch.bucket), strict=True):
        np.testing.assert_array_equal(sign, [expected, expected])
    b = branch_of(one)
    assert (b.lift, b.bellcrank, b.bucket) == signs[:3]


@pytest.mark.parametrize('link', [1, -1])
def test_link_sign_of_a_pose_solved_on_a_link_branch_is_that_branch(mech, link):
    branch = dataclasses.replace(mech.branch, link=link)
    one = inverse(mech, 1.6, 1.07, branch=branch, check_stroke=False)
    assert branch_signs(one)[3] == link and branch_of(one).link == link
    many = inverse(mech, np.array([1.6, 1.7]), 1.07, branch=branch, check_stroke=False)
    np.testing.assert_array_equal(branch_signs(many)[3], [link, link])


def test_a_dyad_exactly_in_line_counts_as_the_positive_branch():
    # sin(th_b - th_a) exactly 0 (the links in line, exactly at the dead point): the sign
    # convention of Branch, +1, for one pose and for arrays, and as branch_of reads it.
    line = SimpleNamespace(**{name: 0.25 for name in POSITIONS[2:]})
    assert branch_signs(line) == (1, 1, 1, 1)
    assert branch_of(line) == Branch(1, 1, 1, 1)
    many = SimpleNamespace(**{name: np.array([0.25, 0.25]) for name in POSITIONS[2:]})
    for sign in branch_signs(many):
        np.testing.assert_array_equal(sign, [1, 1])


# --------------------------------------------------------------------------
# verify_state: what may be published


def _open_state(mech, name, shift):
    """The initial pose with one position shifted, loop errors and transmissions recomputed."""
    s = initial_state(mech)
    values = {n: getattr(s, n) for n in POSITIONS + RATES + ACCELERATIONS}
    values[name] += shift
    return assemble_state(mech, **values)


@pytest.mark.parametrize('name', [f.name for f in dataclasses.fields(State)][:-1])
@pytest.mark.parametrize('bad', [math.nan, math.inf])
def test_verify_state_refuses_every_non_finite_field(mech, name, bad):
    state = dataclasses.replace(initial_state(mech), **{name: bad})
    with pytest.raises(KinematicsError) as info:
        verify_state(mech, state)
    assert info.value.reason == 'not_finite'
    assert str(info.value) == f'{name} is not finite: {bad!r}'
    assert info.value.index is None


@pytest.mark.parametrize('loop, name', [(1, 'r3'), (2, 'r8'), (3, 'theta14')])
def test_verify_state_refuses_an_open_loop_by_its_error(mech, loop, name):
    # Lengthening r3 (r8) by 1 um along its own direction opens loop 1 (2) by exactly 1 um;
    # turning theta14 by 1 urad opens loop 3 by the chord r14 * 1e-6.
    expected = mech.r14 * 1e-6 if name == 'theta14' else 1e-6
    state = _open_state(mech, name, 1e-6)
    assert getattr(state, f'e_loop{loop}') == pytest.approx(expected, rel=1e-6)
    with pytest.raises(KinematicsError) as info:
        verify_state(mech, state)
    assert info.value.reason == f'loop{loop}_open'
    assert str(info.value) == f'loop {loop} closure error {expected:.3e} m'


def test_verify_state_takes_an_error_up_to_the_limit_itself(mech):
    # CLOSURE_LIMIT is the largest error that may be published: equal passes, above fails.
    s = initial_state(mech)
    for field in ('e_loop1', 'e_loop2', 'e_loop3'):
        verify_state(mech, dataclasses.replace(s, **{field: CLOSURE_LIMIT}))
        with pytest.raises(KinematicsError):
            verify_state(mech, dataclasses.replace(
                s, **{field: math.nextafter(CLOSURE_LIMIT, 1.0)}))
