"""
The compiled BDF integrator of :mod:`wheel_loader_kinematics.hydraulics.stiff`.

References: SciPy's ``solve_ivp(method='BDF')`` at the same tolerances (the algorithm
ported, so the same steps), Radau at rtol 1e-12 (the solution), closed forms (a linear
system with eigenvalues -1 and -1e4, a falling ball), and a solution that blows up
(y' = y^2).  The right-hand sides are compiled once and cached: through
:func:`~wheel_loader_kinematics.hydraulics.stiff.integrate_cached` (one compilation for
all of them) and, for Van der Pol, through a compiled function of this module that
calls :func:`~wheel_loader_kinematics.hydraulics.stiff.integrate` (inlined; compiled in
every session, some 7 s).
"""

from collections.abc import Callable
import math
from typing import Any

from conftest import shared_scope
import numpy as np
import pytest
from scipy.integrate import solve_ivp

numba = pytest.importorskip('numba', reason='numba is not installed: no compiled integrator')
stiff = pytest.importorskip('wheel_loader_kinematics.hydraulics.stiff')
integrate, integrate_cached, no_event = stiff.integrate, stiff.integrate_cached, stiff.no_event

GRAVITY = 9.81
MU = 1000.0
RTOL = 1e-6


@numba.njit(cache=True)
def robertson(t: float, y: np.ndarray, args: np.ndarray) -> np.ndarray:
    """Return Robertson's chemical kinetics (stiff, three species)."""
    return np.array([-0.04 * y[0] + 1e4 * y[1] * y[2],
                     0.04 * y[0] - 1e4 * y[1] * y[2] - 3e7 * y[1] ** 2,
                     3e7 * y[1] ** 2])


@numba.njit(cache=True)
def van_der_pol(t: float, y: np.ndarray, mu: float) -> np.ndarray:
    """Return the Van der Pol oscillator, its parameter a scalar (generic ``args``)."""
    return np.array([y[1], mu * (1.0 - y[0] ** 2) * y[1] - y[0]])


@numba.njit(cache=True)
def van_der_pol_array(t: float, y: np.ndarray, args: np.ndarray) -> np.ndarray:
    """Return the Van der Pol oscillator, mu in ``args[0]`` (for integrate_cached)."""
    return np.array([y[1], args[0] * (1.0 - y[0] ** 2) * y[1] - y[0]])


@numba.njit
def run_van_der_pol(mu: float, t_end: float, rtol: float, atol: float) -> tuple:
    """
    Integrate Van der Pol from (2, 0) by :func:`integrate` inlined into this function.

    Not cached on purpose: numba would not recompile it when the integrator changes
    (a cache is checked against its own file only), and the test would run old code.
    """
    return integrate(van_der_pol, 0.0, t_end, np.array([2.0, 0.0]), mu, rtol, atol,
                     np.inf, no_event, 0.0, 1_000_000, np.empty(0), np.empty(0))


@numba.njit(cache=True)
def linear(t: float, y: np.ndarray, args: np.ndarray) -> np.ndarray:
    """Return ``A y`` for the 2 x 2 matrix A stored row by row in ``args``."""
    return np.array([args[0] * y[0] + args[1] * y[1], args[2] * y[0] + args[3] * y[1]])


@numba.njit(cache=True)
def ball(t: float, y: np.ndarray, args: np.ndarray) -> np.ndarray:
    """Return a ball in free fall: height, velocity; gravity in ``args[0]``."""
    return np.array([y[1], -args[0]])


@numba.njit(cache=True)
def levels(t: float, y: np.ndarray, event_args: np.ndarray) -> np.ndarray:
    """Return the height above each level of ``event_args`` (one event each)."""
    return y[0] - event_args


@numba.njit(cache=True)
def square(t: float, y: np.ndarray, args: np.ndarray) -> np.ndarray:
    """Return y' = y^2 (blows up at t = 1/y0)."""
    return y * y


def scipy_bdf(fun: Callable, span: tuple[float, float], y0: list[float], args: Any,
              rtol: float, atol: Any, method: str = 'BDF') -> Any:
    """Return SciPy's solution of the problem of a compiled right-hand side."""
    return solve_ivp(lambda t, y: fun(t, y, args), span, y0, method=method, rtol=rtol,
                     atol=atol)


ROBERTSON_ATOL = np.array([1e-8, 1e-12, 1e-8])
ROBERTSON = (robertson, (0.0, 1e5), [1.0, 0.0, 0.0], np.empty(0))
VAN_DER_POL = (van_der_pol_array, (0.0, 1000.0), [2.0, 0.0], np.array([MU]))


@pytest.fixture(scope=shared_scope)
def robertson_runs() -> dict:
    """Return this integrator's, SciPy's BDF and the Radau reference runs of Robertson."""
    fun, span, y0, args = ROBERTSON
    return {
        'ours': integrate_cached(fun, span[0], span[1], np.array(y0), args, RTOL,
                                 ROBERTSON_ATOL, np.inf),
        'bdf': scipy_bdf(fun, span, y0, args, RTOL, ROBERTSON_ATOL),
        'reference': scipy_bdf(fun, span, y0, args, 1e-12, ROBERTSON_ATOL * 1e-6, 'Radau'),
    }


@pytest.fixture(scope=shared_scope)
def van_der_pol_runs() -> dict:
    """Return the Van der Pol runs (mu = 1000, over its first relaxation jump)."""
    fun, span, y0, args = VAN_DER_POL
    return {
        'ours': run_van_der_pol(MU, span[1], RTOL, 1e-9),
        'cached': integrate_cached(fun, span[0], span[1], np.array(y0), args, RTOL, 1e-9,
                                   np.inf),
        'bdf': scipy_bdf(fun, span, y0, args, RTOL, 1e-9),
        'reference': scipy_bdf(fun, span, y0, args, 1e-12, 1e-15, 'Radau'),
    }


@pytest.fixture(params=['robertson', 'van_der_pol'])
def runs(request: pytest.FixtureRequest) -> dict:
    """Return the runs of one of the two stiff problems."""
    return request.getfixturevalue(f'{request.param}_runs')


def relative(a: np.ndarray, b: np.ndarray) -> float:
    """Return the largest component-wise relative difference of ``a`` from ``b``."""
    return float(np.max(np.abs(a - b) / np.abs(b)))


def test_end_state_matches_scipy_bdf(runs: dict) -> None:
    """The end state agrees with SciPy's BDF at the same tolerances to a few rtol."""
    status, ts, ys = runs['ours'][:3]
    bdf = runs['bdf']
    assert status == 0
    assert ts[-1] == bdf.t[-1]
    assert relative(ys[-1], bdf.y[:, -1]) < 3 * RTOL


def test_end_state_matches_reference(runs: dict) -> None:
    """The end state is as close to the Radau 1e-12 solution as SciPy's BDF is, < 50 rtol."""
    ys = runs['ours'][2]
    reference = runs['reference'].y[:, -1]
    error = relative(ys[-1], reference)
    assert error < 50 * RTOL
    assert error < 1.1 * relative(runs['bdf'].y[:, -1], reference) + RTOL


def test_steps_and_evaluations_like_scipy(runs: dict) -> None:
    """The numbers of steps, evaluations, Jacobians and LUs are SciPy's within 1.5."""
    _, ts, _, _, _, _, nfev, njev, nlu = runs['ours'][:9]
    bdf = runs['bdf']
    for ours, theirs in ((ts.size, bdf.t.size), (nfev, bdf.nfev), (njev, bdf.njev),
                         (nlu, bdf.nlu)):
        assert theirs / 1.5 <= ours <= 1.5 * theirs


def test_first_steps_are_scipys(runs: dict) -> None:
    """
    The same algorithm: the first 100 step times are SciPy's to 1e-7 relative.

    Only rounding differs (LAPACK's and BLAS's against compiled loops), and grows from
    1e-13 after ten steps to some 1e-8 after a hundred.
    """
    ts = runs['ours'][1][:100]
    np.testing.assert_allclose(ts, runs['bdf'].t[:100], rtol=1e-7, atol=0.0)


def test_inlined_and_cached_entry_points_agree(van_der_pol_runs: dict) -> None:
    """The inlined integrate (scalar args) and integrate_cached take the same steps."""
    ours = van_der_pol_runs['ours']
    cached = van_der_pol_runs['cached']
    assert ours[1].size == cached[1].size
    np.testing.assert_allclose(ours[1], cached[1], rtol=1e-12, atol=0.0)
    np.testing.assert_allclose(ours[2], cached[2], rtol=1e-10, atol=1e-12)
    assert ours[6:9] == cached[6:9]


@pytest.mark.parametrize('t_end', [1.0, 2.0])
def test_linear_stiff_closed_form(t_end: float) -> None:
    """The system y' = A y, eigenvalues -1 and -1e4: the end error is below 10 rtol."""
    eigenvalues = np.array([-1.0, -1e4])
    vectors = np.array([[1.0, 1.0], [1.0, -2.0]])
    a = vectors @ np.diag(eigenvalues) @ np.linalg.inv(vectors)
    y0 = np.array([1.0, 3.0])
    exact = vectors @ (np.exp(eigenvalues * t_end) * np.linalg.solve(vectors, y0))
    status, ts, ys = integrate_cached(linear, 0.0, t_end, y0, a.ravel(), RTOL, 1e-10,
                                      np.inf)[:3]
    assert status == 0
    assert ts[-1] == t_end
    assert np.all(np.diff(ts) > 0.0)
    assert relative(ys[-1], exact) < 10 * RTOL


def test_max_step_bounds_the_steps() -> None:
    """No step exceeds max_step, and the end is still reached."""
    y0 = np.array([1.0, 3.0])
    a = np.array([-1.0, 0.0, 0.0, -1e4])
    status, ts = integrate_cached(linear, 0.0, 2.0, y0, a, RTOL, 1e-10, 0.05)[:2]
    assert status == 0
    assert ts[-1] == 2.0
    assert np.max(np.diff(ts)) <= 0.05 * (1.0 + 1e-12)


def drop(height: float, velocity: float, heights: list[float]) -> tuple:
    """Return the run of a ball from ``height`` with events at the given heights."""
    return integrate_cached(ball, 0.0, 10.0, np.array([height, velocity]),
                            np.array([GRAVITY]), 1e-10, 1e-10, np.inf, levels,
                            np.array(heights))


def test_falling_ball_event() -> None:
    """The ball reaches the ground at sqrt(2 h / g) to 1e-9, the state interpolated."""
    status, ts, ys, t_event, y_event, which = drop(10.0, 0.0, [0.0])[:6]
    expected = math.sqrt(2.0 * 10.0 / GRAVITY)
    assert status == 1
    assert which == 0
    assert t_event == pytest.approx(expected, rel=1e-9)
    assert abs(y_event[0]) < 1e-9
    assert y_event[1] == pytest.approx(-GRAVITY * expected, rel=1e-9)
    assert ts[-1] == t_event
    np.testing.assert_array_equal(ys[-1], y_event)
    assert np.all(np.diff(ts) > 0.0)


def test_earliest_event_in_a_step_wins() -> None:
    """Of two events changing sign in one step the earlier wins, whatever its index."""
    both = drop(10.0, 0.0, [4.99, 5.0])
    alone = drop(10.0, 0.0, [4.99])
    assert both[0] == 1
    assert both[5] == 1
    assert both[3] == pytest.approx(math.sqrt(2.0 * 5.0 / GRAVITY), rel=1e-9)
    assert alone[5] == 0
    assert alone[3] == pytest.approx(math.sqrt(2.0 * 5.01 / GRAVITY), rel=1e-9)
    # the same steps up to the one in which both heights are crossed
    assert both[1].size == alone[1].size
    np.testing.assert_array_equal(both[1][:-1], alone[1][:-1])
    assert both[1][-2] < both[3] < alone[3]


def test_event_zero_at_start_does_not_trigger() -> None:
    """An event exactly 0 at t0 waits for its next change of sign; rising ones count."""
    v0 = 10.0
    rising = drop(0.0, v0, [0.0, 3.0])
    assert rising[0] == 1
    assert rising[5] == 1
    assert rising[3] == pytest.approx(
        (v0 - math.sqrt(v0 ** 2 - 2.0 * GRAVITY * 3.0)) / GRAVITY, rel=1e-9)
    landing = drop(0.0, v0, [0.0])
    assert landing[0] == 1
    assert landing[5] == 0
    assert landing[3] == pytest.approx(2.0 * v0 / GRAVITY, rel=1e-9)


def test_no_event_reaches_the_end() -> None:
    """Without a change of sign the run ends at t_end with no event reported."""
    status, ts, _, t_event, y_event, which = drop(10.0, 0.0, [20.0])[:6]
    assert status == 0
    assert ts[-1] == 10.0
    assert which == -1
    assert math.isnan(t_event)
    assert np.all(np.isnan(y_event))


def test_blow_up_fails() -> None:
    """The blow-up of y' = y^2 from 1 over [0, 2] ends with status -1 just before t = 1."""
    status, ts, ys, t_event, _, which = integrate_cached(
        square, 0.0, 2.0, np.array([1.0]), None, RTOL, 1e-9, np.inf)[:6]
    assert status == -1
    assert which == -1
    assert math.isnan(t_event)
    assert 0.99 < ts[-1] < 1.0
    assert ys[-1, 0] > 1e6
    assert ts.shape[0] == ys.shape[0]


def test_max_steps_fails() -> None:
    """A run that needs more than max_steps steps stops after them with status -1."""
    fun, span, y0, args = ROBERTSON
    status, ts = integrate_cached(fun, span[0], span[1], np.array(y0), args, RTOL,
                                  ROBERTSON_ATOL, np.inf, max_steps=10)[:2]
    assert status == -1
    assert ts.size == 11
    assert ts[-1] < span[1]


def test_event_directions_count_only_their_crossing() -> None:
    """A level crossed going up and then down triggers on the crossing of its direction."""
    v0, level = 10.0, 3.0
    root = math.sqrt(v0 ** 2 - 2.0 * GRAVITY * level)
    runs = {sense: integrate_cached(ball, 0.0, 10.0, np.array([0.0, v0]), np.array([GRAVITY]),
                                    1e-10, 1e-10, np.inf, levels, np.array([level]),
                                    directions=[sense])
            for sense in (1.0, -1.0, 0.0)}
    assert runs[1.0][3] == pytest.approx((v0 - root) / GRAVITY, rel=1e-9)
    assert runs[-1.0][3] == pytest.approx((v0 + root) / GRAVITY, rel=1e-9)
    assert runs[0.0][3] == pytest.approx((v0 - root) / GRAVITY, rel=1e-9)
    assert all(run[0] == 1 for run in runs.values())


def test_t_eval_gives_the_dense_output_up_to_the_event() -> None:
    """The states at t_eval are the closed form; the points after the event are not given."""
    height = 10.0
    landing = math.sqrt(2.0 * height / GRAVITY)
    t_eval = np.array([0.0, 0.1, 0.37, 1.0, landing - 1e-3, landing + 0.2, 3.0])
    run = integrate_cached(ball, 0.0, 10.0, np.array([height, 0.0]), np.array([GRAVITY]),
                           1e-10, 1e-10, np.inf, levels, np.array([0.0]), t_eval=t_eval)
    te, ye = run[9], run[10]
    np.testing.assert_array_equal(te, t_eval[:5])
    np.testing.assert_allclose(ye[:, 0], height - 0.5 * GRAVITY * te ** 2, rtol=0,
                               atol=1e-9)
    np.testing.assert_allclose(ye[:, 1], -GRAVITY * te, rtol=0, atol=1e-9)
    # not on step points only: most requested times fall inside steps
    assert len(set(te[1:]) & set(run[1])) == 0


@numba.njit(cache=True)
def poisoned(t: float, y: np.ndarray, args: np.ndarray) -> np.ndarray:
    """Return -y, but NaN from t = args[0] on (a model that breaks down)."""
    if t >= args[0]:
        return np.array([math.nan])
    return -y


def test_a_start_or_a_rate_that_is_not_finite_fails_without_looping() -> None:
    """Status -1 at once for a NaN start; near the breakdown for a rate that turns NaN."""
    start = integrate_cached(poisoned, 0.0, 1.0, np.array([math.nan]), np.array([5.0]), RTOL,
                             1e-9, np.inf)
    assert start[0] == -1 and start[1].size == 1
    broken = integrate_cached(poisoned, 0.0, 1.0, np.array([1.0]), np.array([0.5]), RTOL,
                              1e-9, np.inf)
    assert broken[0] == -1
    assert 0.4 < broken[1][-1] <= 0.5
    assert np.all(np.isfinite(broken[2]))
    clean = integrate_cached(poisoned, 0.0, 1.0, np.array([1.0]), np.array([5.0]), RTOL,
                             1e-9, np.inf)
    assert clean[0] == 0 and clean[2][-1, 0] == pytest.approx(math.exp(-1.0), rel=1e-5)
