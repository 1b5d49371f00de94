"""
A compiled variable-order BDF integrator for stiff systems: SciPy's ``BDF`` in numba.

A port of :class:`scipy.integrate.BDF` (SciPy 1.17, ``scipy/integrate/_ivp/bdf.py`` and
``common.py``) and of the event handling of :func:`scipy.integrate.solve_ivp`, for
systems of tens of equations whose right-hand side is itself compiled, so that the whole
integration runs without the interpreter.  The algorithm, step for step, is SciPy's:

* the quasi-constant step size, variable order (1 to 5) formulas of Shampine and
  Reichelt, "The MATLAB ODE Suite", SIAM J. Sci. Comput. 18 (1997) 1-22, in SciPy's
  form: the numerical differentiation formulas (NDF) with SciPy's coefficients
  kappa = (0, -0.1850, -1/9, -0.0823, -0.0415, 0), which make orders 1 to 4 the NDFs
  and order 5 the plain BDF, in backward differences ``D`` of the interpolating
  polynomial, ``alpha = (1 - kappa) gamma``, ``gamma_k = sum_{j <= k} 1/j``, the error
  constants ``kappa gamma + 1/(k + 1)``;
* the change of step size by the matrices R(factor) U of ``change_D``, applied when a
  step is rejected, clipped to ``max_step`` or to the end, or changed after k + 1 equal
  steps (Shampine and Reichelt, sec. 2.3);
* the simplified Newton iteration on ``(I - c J) dy = c f - psi - d`` with at most
  four iterations, the convergence rate test and tolerance
  ``max(10 eps / rtol, min(0.03, sqrt(rtol)))``; the LU factors of ``I - c J`` are
  kept from step to step and refactored after the step is clipped to the end, halved
  for a failed Newton iteration or changed after k + 1 equal steps, and after a new
  Jacobian (a step rejected for its error estimate keeps them, as in SciPy); the
  Jacobian is kept too and evaluated again (at the prediction) only when Newton fails
  with an old one, the step halved if it fails with the new one;
* the error estimate ``error_const[k] d``, the RMS norm with weights
  ``atol + rtol |y|``, the rejection factor ``max(0.2, safety err^(-1/(k+1)))`` and,
  after k + 1 equal steps, the choice of order k - 1, k or k + 1 with the largest
  step factor (at most 10);
* the initial step of ``select_initial_step`` (Hairer, Norsett and Wanner, Solving
  ODE I, sec. II.4) and the finite-difference Jacobian of ``num_jac`` (forward
  differences with the adaptive per-column factor and the one retry of columns whose
  difference is lost in round-off; dense, one column per evaluation);
* the events as ``solve_ivp`` locates them: on the dense output of the step (the
  interpolating polynomial of ``BdfDenseOutput``), by Brent's method
  (``scipy.optimize.brentq``'s algorithm) to ``xtol = rtol = 4 eps``, the state at the
  event the interpolated one.

Differences from SciPy: every event is terminal and triggers on a change of sign from
the last accepted step (an event exactly zero at ``t0`` does not trigger in the first
step; SciPy would count a zero at the previous point as a crossing); ``max_steps``
bounds the number of accepted steps (SciPy has no such limit); a start that is not finite
(y0 or f(t0, y0)) ends at once with status -1, and a step whose error estimate is not a
number is rejected (SciPy would accept it, or fail in its LU decomposition), so that a
right-hand side that turns non-finite ends the run with status -1 rather than looping on
a step size that is not a number; rtol is a scalar; the
LU decomposition is a compiled Doolittle elimination with partial pivoting (LAPACK's
``getrf`` pivots the same way, the rounding differs) and the matrix-vector products are
loops, so the results agree with SciPy's to rounding and the step sequences agree until
rounding tips a step-size decision.  ``nfev``, ``njev`` and ``nlu`` count as SciPy's
solver does: ``nfev`` excludes the evaluations of the finite-difference Jacobian
(``n + 1`` per Jacobian, plus one per column retried), the initial Jacobian reuses
``f(t0, y0)``.

Numba and caching: a function compiled with ``cache=True`` that takes a dispatcher (a
``@numba.njit`` function) as an argument compiles and runs, but its cache never hits in
a new process (the argument's type is keyed by the dispatcher object) and every run
appends one more entry to the cache.  Hence two entry points:

* :func:`integrate` takes the right-hand side and the event function as dispatchers
  and any ``args``; it is inlined (``inline='always'``) into a compiled caller, so a
  caller's own ``@numba.njit(cache=True)`` function that calls it with its module-level
  functions is cached whole, the right-hand side inlined.  Called from Python it is
  compiled in every process (not cached).
* :func:`integrate_cached` takes them as first-class function values of one fixed
  signature, ``float64[::1](float64, float64[::1], float64[::1])`` (``args``,
  ``event_args`` and ``atol`` 1-D float64 arrays), and is compiled once for every
  right-hand side and cached (on its first call, not at import); each evaluation is
  an indirect call.

Numba checks a cached function against its own source file only: a caller's cached
function that inlines :func:`integrate` keeps the old integrator after this file
changes until the caller's ``__pycache__`` entries are removed (or its file changes).
"""

from __future__ import annotations

import math
from typing import Any

import numba
from numba import types
import numpy as np

__all__ = ['FUNCTION_TYPE', 'integrate', 'integrate_cached', 'MAX_ORDER', 'no_event']

#: Machine epsilon of float64.
EPS = float(np.finfo(np.float64).eps)
#: Highest order of the formulas.
MAX_ORDER = 5
#: Most Newton iterations per step attempt.
NEWTON_MAXITER = 4
#: Smallest factor of a rejected step.
MIN_FACTOR = 0.2
#: Largest factor of a step-size increase.
MAX_FACTOR = 10.0
#: ``num_jac``: differences below this fraction of |f| are retried with a larger step.
NUM_JAC_DIFF_REJECT = EPS ** 0.875
#: ``num_jac``: differences below this fraction of |f| enlarge the next step.
NUM_JAC_DIFF_SMALL = EPS ** 0.75
#: ``num_jac``: differences above this fraction of |f| reduce the next step.
NUM_JAC_DIFF_BIG = EPS ** 0.25
#: ``num_jac``: smallest relative difference step.
NUM_JAC_MIN_FACTOR = 1e3 * EPS
#: ``num_jac``: factor of an increase of the difference step.
NUM_JAC_FACTOR_INCREASE = 10.0
#: ``num_jac``: factor of a decrease of the difference step.
NUM_JAC_FACTOR_DECREASE = 0.1
#: Initial capacity of the output arrays (doubled as needed).
_CAPACITY = 256

_OPTIONS = {'error_model': 'numpy'}


@numba.njit(cache=True, **_OPTIONS)
def no_event(t: float, y: np.ndarray, event_args: np.ndarray) -> np.ndarray:
    """Return no event values: the event function of a run without events."""
    return np.empty(0)


@numba.njit(cache=True, **_OPTIONS)
def _coefficients() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Return SciPy's BDF (NDF) coefficients gamma, alpha and error_const.

    kappa = (0, -0.1850, -1/9, -0.0823, -0.0415, 0) (Shampine and Reichelt 1997,
    table 1, as in SciPy), ``gamma_k = sum_{j=1..k} 1/j``, ``alpha = (1 - kappa) gamma``,
    ``error_const = kappa gamma + 1/(k + 1)``.
    """
    kappa = np.array([0.0, -0.1850, -1.0 / 9.0, -0.0823, -0.0415, 0.0])
    gamma = np.zeros(MAX_ORDER + 1)
    s = 0.0
    for k in range(1, MAX_ORDER + 1):
        s += 1.0 / k
        gamma[k] = s
    alpha = (1.0 - kappa) * gamma
    error_const = np.empty(MAX_ORDER + 1)
    for k in range(MAX_ORDER + 1):
        error_const[k] = kappa[k] * gamma[k] + 1.0 / (k + 1)
    return gamma, alpha, error_const


@numba.njit(cache=True, **_OPTIONS)
def _rms(x: np.ndarray, scale: np.ndarray) -> float:
    """Return the RMS norm of ``x / scale`` (SciPy's ``norm``)."""
    s = 0.0
    for i in range(x.size):
        v = x[i] / scale[i]
        s += v * v
    return math.sqrt(s) / math.sqrt(x.size)


@numba.njit(cache=True, **_OPTIONS)
def _compute_r(order: int, factor: float) -> np.ndarray:
    """Return the matrix R of a change of the step size by ``factor`` (``compute_R``)."""
    m = order + 1
    r = np.zeros((m, m))
    for j in range(m):
        r[0, j] = 1.0
    for i in range(1, m):
        for j in range(1, m):
            r[i, j] = r[i - 1, j] * ((i - 1 - factor * j) / i)
    return r


@numba.njit(cache=True, **_OPTIONS)
def _change_d(d_arr: np.ndarray, order: int, factor: float) -> None:
    """Rescale the differences ``D[:order + 1]`` in place to a step times ``factor``."""
    m = order + 1
    r = _compute_r(order, factor)
    u = _compute_r(order, 1.0)
    ru = np.zeros((m, m))
    for i in range(m):
        for j in range(m):
            s = 0.0
            for k in range(m):
                s += r[i, k] * u[k, j]
            ru[i, j] = s
    n = d_arr.shape[1]
    new = np.zeros((m, n))
    for i in range(m):
        for k in range(m):
            w = ru[k, i]
            for col in range(n):
                new[i, col] += w * d_arr[k, col]
    d_arr[:m] = new


@numba.njit(cache=True, **_OPTIONS)
def _lu_factor(a: np.ndarray, piv: np.ndarray) -> None:
    """Factor ``a`` in place as P L U (partial pivoting, unit L below the diagonal)."""
    n = a.shape[0]
    for k in range(n):
        p = k
        amax = abs(a[k, k])
        for i in range(k + 1, n):
            v = abs(a[i, k])
            if v > amax:
                amax = v
                p = i
        piv[k] = p
        if p != k:
            for j in range(n):
                tmp = a[k, j]
                a[k, j] = a[p, j]
                a[p, j] = tmp
        akk = a[k, k]
        if akk != 0.0:
            for i in range(k + 1, n):
                lik = a[i, k] / akk
                a[i, k] = lik
                if lik != 0.0:
                    for j in range(k + 1, n):
                        a[i, j] -= lik * a[k, j]


@numba.njit(cache=True, **_OPTIONS)
def _lu_solve(lu: np.ndarray, piv: np.ndarray, b: np.ndarray) -> None:
    """Solve ``A x = b`` in place in ``b`` from the factors of :func:`_lu_factor`."""
    n = lu.shape[0]
    for k in range(n):
        p = piv[k]
        if p != k:
            tmp = b[k]
            b[k] = b[p]
            b[p] = tmp
    for i in range(n):
        s = b[i]
        for j in range(i):
            s -= lu[i, j] * b[j]
        b[i] = s
    for i in range(n - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, n):
            s -= lu[i, j] * b[j]
        b[i] = s / lu[i, i]


@numba.njit(cache=True, **_OPTIONS)
def _argmax_abs_diff(a: np.ndarray, b: np.ndarray) -> int:
    """Return the index of the largest ``|a - b|`` (the first NaN, as ``np.argmax``)."""
    best = -1.0
    index = 0
    for i in range(a.size):
        v = abs(a[i] - b[i])
        if v != v:
            return i
        if v > best:
            best = v
            index = i
    return index


@numba.njit(cache=True, **_OPTIONS)
def _dense(t_query: float, t: float, h: float, order: int, d_arr: np.ndarray,
           out: np.ndarray) -> None:
    """
    Evaluate the step's interpolating polynomial at ``t_query`` into ``out``.

    SciPy's ``BdfDenseOutput``: ``y = D[0] + sum_{k=1..order} D[k] prod_{j<k}
    (t_query - (t - j h)) / ((j + 1) h)``, with the step ``h`` and the differences as
    they are after the step (rescaled for the next one).
    """
    out[:] = d_arr[0]
    p = 1.0
    for k in range(order):
        p *= (t_query - (t - h * k)) / (h * (1 + k))
        for i in range(out.size):
            out[i] += d_arr[k + 1, i] * p


@numba.njit(cache=True, **_OPTIONS)
def _num_jac_steps(y: np.ndarray, f: np.ndarray, threshold: np.ndarray,
                   factor: np.ndarray, y_scale: np.ndarray, h: np.ndarray) -> None:
    """Set the difference steps ``h`` of :func:`_num_jac` (and ``y_scale``) in place."""
    for i in range(y.size):
        sign = 1.0 if f[i] >= 0.0 else -1.0
        y_scale[i] = sign * max(threshold[i], abs(y[i]))
        h[i] = (y[i] + factor[i] * y_scale[i]) - y[i]
        while h[i] == 0.0:
            factor[i] *= 10.0
            h[i] = (y[i] + factor[i] * y_scale[i]) - y[i]


@numba.njit(cache=True, **_OPTIONS)
def _num_jac_column(j: int, y: np.ndarray, f: np.ndarray, f_new: np.ndarray,
                    factor: np.ndarray, y_scale: np.ndarray, jac: np.ndarray,
                    work: np.ndarray) -> float:
    """
    Store column ``j`` of the differences, its largest |difference| and |f| there.

    ``work[0]``, ``work[1]`` = max_diff, scale.  Return the step of the retry with ten
    times the factor if the difference is below ``eps^0.875`` of |f|, else 0.
    """
    mi = _argmax_abs_diff(f_new, f)
    for i in range(y.size):
        jac[i, j] = f_new[i] - f[i]
    work[0] = abs(jac[mi, j])
    work[1] = max(abs(f[mi]), abs(f_new[mi]))
    if work[0] < NUM_JAC_DIFF_REJECT * work[1]:
        return (y[j] + NUM_JAC_FACTOR_INCREASE * factor[j] * y_scale[j]) - y[j]
    return 0.0


@numba.njit(cache=True, **_OPTIONS)
def _num_jac_retry(j: int, f: np.ndarray, f_new: np.ndarray, h_new: float,
                   factor: np.ndarray, h: np.ndarray, jac: np.ndarray,
                   work: np.ndarray) -> None:
    """Keep the retried column ``j`` if its difference stands out of round-off better."""
    mi = _argmax_abs_diff(f_new, f)
    max_diff_new = abs(f_new[mi] - f[mi])
    scale_new = max(abs(f[mi]), abs(f_new[mi]))
    if work[0] * scale_new < max_diff_new * work[1]:
        factor[j] = NUM_JAC_FACTOR_INCREASE * factor[j]
        h[j] = h_new
        for i in range(f.size):
            jac[i, j] = f_new[i] - f[i]
        work[0] = max_diff_new
        work[1] = scale_new


@numba.njit(cache=True, **_OPTIONS)
def _num_jac_finish(j: int, factor: np.ndarray, h: np.ndarray, jac: np.ndarray,
                    work: np.ndarray) -> None:
    """Divide column ``j`` by its step and adapt its factor for the next Jacobian."""
    for i in range(jac.shape[0]):
        jac[i, j] /= h[j]
    if work[0] < NUM_JAC_DIFF_SMALL * work[1]:
        factor[j] *= NUM_JAC_FACTOR_INCREASE
    elif work[0] > NUM_JAC_DIFF_BIG * work[1]:
        factor[j] *= NUM_JAC_FACTOR_DECREASE
    if factor[j] < NUM_JAC_MIN_FACTOR:
        factor[j] = NUM_JAC_MIN_FACTOR


@numba.njit(inline='always', **_OPTIONS)
def _num_jac(fun: Any, t: float, y: np.ndarray, f: np.ndarray, args: Any,
             threshold: np.ndarray, factor: np.ndarray, jac: np.ndarray) -> None:
    """
    Approximate the Jacobian into ``jac`` by forward differences (SciPy's ``num_jac``).

    Steps ``h_j = factor_j sign(f_j) max(threshold_j, |y_j|)``; a column whose largest
    difference is below ``eps^0.875`` of |f| is retried with ten times the factor and
    the better of the two kept; ``factor`` (updated in place) grows tenfold where the
    difference was below ``eps^0.75`` of |f|, shrinks tenfold where above ``eps^0.25``.
    """
    n = y.size
    y_scale = np.empty(n)
    h = np.empty(n)
    work = np.empty(2)
    _num_jac_steps(y, f, threshold, factor, y_scale, h)
    yt = y.copy()
    for j in range(n):
        yt[j] = y[j] + h[j]
        f_new = fun(t, yt, args)
        yt[j] = y[j]
        h_new = _num_jac_column(j, y, f, f_new, factor, y_scale, jac, work)
        if h_new != 0.0:
            yt[j] = y[j] + h_new
            f_retry = fun(t, yt, args)
            yt[j] = y[j]
            _num_jac_retry(j, f, f_retry, h_new, factor, h, jac, work)
        _num_jac_finish(j, factor, h, jac, work)


@numba.njit(cache=True, **_OPTIONS)
def _initial_h0(y0: np.ndarray, f0: np.ndarray, direction: float, rtol: float,
                atol: np.ndarray, interval_length: float, scale: np.ndarray,
                y1: np.ndarray) -> tuple[float, float]:
    """Return ``h0`` and ``d1`` of ``select_initial_step``, the Euler state in ``y1``."""
    for i in range(y0.size):
        scale[i] = atol[i] + abs(y0[i]) * rtol
    d0 = _rms(y0, scale)
    d1 = _rms(f0, scale)
    if d0 < 1e-5 or d1 < 1e-5:
        h0 = 1e-6
    else:
        h0 = 0.01 * d0 / d1
    h0 = min(h0, interval_length)
    for i in range(y0.size):
        y1[i] = y0[i] + h0 * direction * f0[i]
    return h0, d1


@numba.njit(cache=True, **_OPTIONS)
def _initial_h1(f0: np.ndarray, f1: np.ndarray, scale: np.ndarray, h0: float, d1: float,
                interval_length: float, max_step: float) -> float:
    """Return ``select_initial_step``'s step from the second-derivative estimate."""
    s = 0.0
    for i in range(f0.size):
        v = (f1[i] - f0[i]) / scale[i]
        s += v * v
    d2 = math.sqrt(s) / math.sqrt(f0.size) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** 0.5
    return min(100.0 * h0, h1, interval_length, max_step)


@numba.njit(inline='always', **_OPTIONS)
def _initial_step(fun: Any, t0: float, y0: np.ndarray, args: Any, t_bound: float,
                  max_step: float, f0: np.ndarray, direction: float, rtol: float,
                  atol: np.ndarray) -> float:
    """
    Return SciPy's ``select_initial_step`` for an error of order 1 (BDF's).

    Hairer, Norsett and Wanner, Solving ODE I, sec. II.4: ``h0`` from |y0| / |f0|, one
    explicit Euler step for an estimate of the second derivative, then
    ``min(100 h0, (0.01 / max(d1, d2))^(1/2), |t_bound - t0|, max_step)``.
    """
    interval_length = abs(t_bound - t0)
    scale = np.empty(y0.size)
    y1 = np.empty(y0.size)
    h0, d1 = _initial_h0(y0, f0, direction, rtol, atol, interval_length, scale, y1)
    f1 = fun(t0 + h0 * direction, y1, args)
    return _initial_h1(f0, f1, scale, h0, d1, interval_length, max_step)


@numba.njit(cache=True, **_OPTIONS)
def _newton_increment(f: np.ndarray, c: float, psi: np.ndarray, d: np.ndarray,
                      lu: np.ndarray, piv: np.ndarray, scale: np.ndarray,
                      dy: np.ndarray) -> float:
    """
    Solve ``(I - c J) dy = c f - psi - d`` into ``dy``; return its RMS norm.

    -1 if ``f`` is not finite (``dy`` is then not computed).
    """
    n = f.size
    for i in range(n):
        if not np.isfinite(f[i]):
            return -1.0
        dy[i] = c * f[i] - psi[i] - d[i]
    _lu_solve(lu, piv, dy)
    return _rms(dy, scale)


@numba.njit(cache=True, **_OPTIONS)
def _newton_update(y: np.ndarray, d: np.ndarray, dy: np.ndarray) -> None:
    """Add the Newton increment ``dy`` to the iterate ``y`` and the correction ``d``."""
    for i in range(y.size):
        y[i] += dy[i]
        d[i] += dy[i]


@numba.njit(inline='always', **_OPTIONS)
def _newton(fun: Any, t_new: float, y_predict: np.ndarray, args: Any, c: float,
            psi: np.ndarray, lu: np.ndarray, piv: np.ndarray, scale: np.ndarray,
            tol: float, y: np.ndarray, d: np.ndarray, dy: np.ndarray) -> tuple[bool, int]:
    """
    Solve the BDF system by simplified Newton (SciPy's ``solve_bdf_system``).

    Iterate ``(I - c J) dy = c f(t_new, y) - psi - d`` from the prediction, ``y`` and the
    correction ``d`` updated in place, at most four times; give up when the rate of
    convergence is >= 1 or too slow to meet ``tol`` in the iterations left, or when
    ``f`` is not finite.  Return (converged, iterations), the iterations being the
    evaluations of ``fun``.
    """
    y[:] = y_predict
    d[:] = 0.0
    dy_norm_old = 0.0
    have_old = False
    converged = False
    k = 0
    for k in range(NEWTON_MAXITER):
        f = fun(t_new, y, args)
        dy_norm = _newton_increment(f, c, psi, d, lu, piv, scale, dy)
        if dy_norm < 0.0:
            break
        rate = 0.0
        if have_old:
            rate = dy_norm / dy_norm_old
            if rate >= 1.0 or rate ** (NEWTON_MAXITER - k) / (1.0 - rate) * dy_norm > tol:
                break
        _newton_update(y, d, dy)
        if dy_norm == 0.0 or (have_old and rate / (1.0 - rate) * dy_norm < tol):
            converged = True
            break
        dy_norm_old = dy_norm
        have_old = True
    return converged, k + 1


@numba.njit(cache=True, **_OPTIONS)
def _brent_bracket(fa: float, fb: float) -> bool:
    """Return whether ``fa`` and ``fb`` bracket a root (opposite signs)."""
    return (fa < 0.0 < fb) or (fb < 0.0 < fa)


@numba.njit(inline='always', **_OPTIONS)
def _event_value(event: Any, index: int, tq: float, t: float, h: float, order: int,
                 d_arr: np.ndarray, event_args: Any, yq: np.ndarray) -> float:
    """Return event ``index`` at ``tq`` on the step's interpolant (the state in ``yq``)."""
    _dense(tq, t, h, order, d_arr, yq)
    return event(tq, yq, event_args)[index]


@numba.njit(inline='always', **_OPTIONS)
def _locate(event: Any, index: int, t_old: float, t: float, h: float, order: int,
            d_arr: np.ndarray, event_args: Any, yq: np.ndarray) -> float:
    """
    Return the zero of event ``index`` between ``t_old`` and ``t`` on the interpolant.

    Brent's method as ``scipy.optimize.brentq`` implements it (inverse quadratic
    interpolation, secant, bisection), ``xtol = rtol = 4 eps`` as ``solve_ivp`` sets
    them.  Should the interpolant not bracket the zero (it need not pass through the
    last step's state exactly), the end with the smaller |value| is returned.
    """
    xtol = 4.0 * EPS
    rtol = 4.0 * EPS
    xpre = t_old
    xcur = t
    fpre = _event_value(event, index, xpre, t, h, order, d_arr, event_args, yq)
    fcur = _event_value(event, index, xcur, t, h, order, d_arr, event_args, yq)
    if fpre == 0.0:
        return xpre
    if fcur == 0.0:
        return xcur
    if not _brent_bracket(fpre, fcur):
        return xpre if abs(fpre) < abs(fcur) else xcur
    xblk = 0.0
    fblk = 0.0
    spre = 0.0
    scur = 0.0
    for _ in range(200):
        if fpre != 0.0 and fcur != 0.0 and _brent_bracket(fpre, fcur):
            xblk = xpre
            fblk = fpre
            spre = xcur - xpre
            scur = spre
        if abs(fblk) < abs(fcur):
            xpre = xcur
            xcur = xblk
            xblk = xpre
            fpre = fcur
            fcur = fblk
            fblk = fpre
        delta = (xtol + rtol * abs(xcur)) / 2.0
        sbis = (xblk - xcur) / 2.0
        if fcur == 0.0 or abs(sbis) < delta:
            return xcur
        if abs(spre) > delta and abs(fcur) < abs(fpre):
            if xpre == xblk:
                stry = -fcur * (xcur - xpre) / (fcur - fpre)
            else:
                dpre = (fpre - fcur) / (xpre - xcur)
                dblk = (fblk - fcur) / (xblk - xcur)
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
            if 2.0 * abs(stry) < min(abs(spre), 3.0 * abs(sbis) - delta):
                spre = scur
                scur = stry
            else:
                spre = sbis
                scur = sbis
        else:
            spre = sbis
            scur = sbis
        xpre = xcur
        fpre = fcur
        if abs(scur) > delta:
            xcur += scur
        else:
            xcur += delta if sbis > 0.0 else -delta
        fcur = _event_value(event, index, xcur, t, h, order, d_arr, event_args, yq)
    return xcur


@numba.njit(cache=True, **_OPTIONS)
def _validate(y0: np.ndarray, atol: Any, rtol: float,
              max_step: float) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Return y0 and atol as float64 arrays, rtol (at least 100 eps) and max_step."""
    n = y0.size
    y = np.empty(n)
    for i in range(n):
        y[i] = y0[i]
    atol_a = np.empty(n)
    atol_a[:] = atol
    for i in range(n):
        if not atol_a[i] >= 0.0:
            raise ValueError('atol must be non-negative')
    max_step_f = float(max_step)
    if not max_step_f > 0.0:
        raise ValueError('max_step must be positive')
    return y, atol_a, max(float(rtol), 100.0 * EPS), max_step_f


@numba.njit(cache=True, **_OPTIONS)
def _start_d(y: np.ndarray, f: np.ndarray, h: float) -> np.ndarray:
    """Return the differences of the first step: ``D[0] = y``, ``D[1] = h f``."""
    d_arr = np.zeros((MAX_ORDER + 3, y.size))
    for i in range(y.size):
        d_arr[0, i] = y[i]
        d_arr[1, i] = f[i] * h
    return d_arr


@numba.njit(cache=True, **_OPTIONS)
def _bound_step(d_arr: np.ndarray, order: int, h_abs: float, max_step: float,
                min_step: float) -> tuple[float, bool]:
    """Clip the step to ``[min_step, max_step]``, rescaling D; return it, and if changed."""
    if h_abs > max_step:
        _change_d(d_arr, order, max_step / h_abs)
        return max_step, True
    if h_abs < min_step:
        _change_d(d_arr, order, min_step / h_abs)
        return min_step, True
    return h_abs, False


@numba.njit(cache=True, **_OPTIONS)
def _predict(d_arr: np.ndarray, order: int, gamma: np.ndarray, alpha: np.ndarray,
             atol: np.ndarray, rtol: float, y_predict: np.ndarray, scale: np.ndarray,
             psi: np.ndarray) -> None:
    """
    Set the prediction, its error weights and ``psi`` of a step of order ``order``.

    ``y_predict = sum_{k <= order} D[k]``, ``scale = atol + rtol |y_predict|``,
    ``psi = sum_{k=1..order} gamma_k D[k] / alpha_order``.
    """
    for i in range(y_predict.size):
        s = d_arr[0, i]
        for k in range(1, order + 1):
            s += d_arr[k, i]
        y_predict[i] = s
        scale[i] = atol[i] + rtol * abs(s)
        p = 0.0
        for k in range(1, order + 1):
            p += d_arr[k, i] * gamma[k]
        psi[i] = p / alpha[order]


@numba.njit(cache=True, **_OPTIONS)
def _factor(jac: np.ndarray, c: float, lu: np.ndarray, piv: np.ndarray) -> None:
    """Factor ``I - c J`` into ``lu``, ``piv``."""
    n = jac.shape[0]
    for i in range(n):
        for j in range(n):
            lu[i, j] = -c * jac[i, j]
        lu[i, i] += 1.0
    _lu_factor(lu, piv)


@numba.njit(cache=True, **_OPTIONS)
def _error_norm(d: np.ndarray, y_new: np.ndarray, atol: np.ndarray, rtol: float,
                error_const: float, scale: np.ndarray) -> float:
    """Return the RMS norm of ``error_const d / (atol + rtol |y_new|)`` (weights in scale)."""
    for i in range(d.size):
        scale[i] = atol[i] + rtol * abs(y_new[i])
    return error_const * _rms(d, scale)


@numba.njit(cache=True, **_OPTIONS)
def _update_d(d_arr: np.ndarray, d: np.ndarray, order: int) -> None:
    """
    Update the differences after an accepted step with the correction ``d``.

    ``D[order + 2] = d - D[order + 1]``, ``D[order + 1] = d``, then
    ``D[k] += D[k + 1]`` for k = order .. 0 (SciPy's update).
    """
    n = d.size
    for i in range(n):
        d_arr[order + 2, i] = d[i] - d_arr[order + 1, i]
        d_arr[order + 1, i] = d[i]
    for k in range(order, -1, -1):
        for i in range(n):
            d_arr[k, i] += d_arr[k + 1, i]


@numba.njit(cache=True, **_OPTIONS)
def _new_order(d_arr: np.ndarray, order: int, error_norm: float, scale: np.ndarray,
               safety: float, error_const: np.ndarray) -> tuple[int, float]:
    """
    Return the order (k - 1, k or k + 1) and step factor after k + 1 equal steps.

    The order whose error estimate allows the largest step, ``err^(-1/(order+1))``, and
    the factor ``min(10, safety max(factors))`` (SciPy's choice, ``np.argmax``'s ties).
    """
    if order > 1:
        error_m = error_const[order - 1] * _rms(d_arr[order], scale)
    else:
        error_m = np.inf
    if order < MAX_ORDER:
        error_p = error_const[order + 1] * _rms(d_arr[order + 2], scale)
    else:
        error_p = np.inf
    norms = np.array([error_m, error_norm, error_p])
    best = -1.0
    delta_order = 0
    for m in range(3):
        e = norms[m]
        if e == 0.0:
            fac = np.inf
        elif e == np.inf:
            fac = 0.0
        else:
            fac = e ** (-1.0 / (order + m))
        if fac != fac:
            best = fac
            delta_order = m - 1
            break
        if fac > best:
            best = fac
            delta_order = m - 1
    return order + delta_order, min(MAX_FACTOR, safety * best)


@numba.njit(cache=True, **_OPTIONS)
def _crosses(g_old: float, g_new: float, sense: float) -> bool:
    """
    Return whether an event value changed sign (or reached 0) from a non-zero value.

    ``sense`` > 0 counts only a rise through zero, < 0 only a fall, 0 either
    (``solve_ivp``'s ``direction``).
    """
    if sense >= 0.0 and g_old < 0.0 and g_new >= 0.0:
        return True
    return sense <= 0.0 and g_old > 0.0 and g_new <= 0.0


@numba.njit(cache=True, **_OPTIONS)
def _append(ts: np.ndarray, ys: np.ndarray, count: int, t: float,
            y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Store ``t``, ``y`` at row ``count``, doubling the arrays when full; return them."""
    if count == ts.size:
        ts_new = np.empty(2 * ts.size)
        ys_new = np.empty((2 * ts.size, y.size))
        ts_new[:count] = ts
        ys_new[:count] = ys
        ts = ts_new
        ys = ys_new
    ts[count] = t
    ys[count] = y
    return ts, ys


@numba.njit(inline='always', **_OPTIONS)
def integrate(fun: Any, t0: float, t_end: float, y0: np.ndarray, args: Any, rtol: float,
              atol: Any, max_step: float, event: Any, event_args: Any,
              max_steps: int, directions: np.ndarray, t_eval: np.ndarray) -> tuple:
    """
    Integrate ``y' = fun(t, y, args)`` from ``t0`` to ``t_end`` by SciPy's BDF.

    The variable-order (1 to 5) quasi-constant step NDF/BDF method of Shampine and
    Reichelt (1997) exactly as :class:`scipy.integrate.BDF` implements it, driven as
    :func:`scipy.integrate.solve_ivp` drives it, with terminal events (see the module
    docstring for the algorithm and the differences).

    ``fun(t, y, args)`` returns dy/dt as a new 1-D float64 array; ``event(t, y,
    event_args)`` returns a 1-D float64 array of event values (:func:`no_event` for
    none).  Every event is terminal and triggers on a change of sign of its value from
    the last accepted step to the new one (a value exactly 0 at ``t0`` does not
    trigger); the event time is the zero on the step's interpolant (Brent, to 4 eps),
    the earliest if several change sign in one step.  ``rtol`` is a scalar (raised to
    100 eps if below), ``atol`` a scalar or an array of ``len(y0)``, ``max_step`` may be
    ``np.inf``; at most ``max_steps`` steps are accepted.  ``directions`` (one per
    event, or empty for all 0): +1 counts only a rise through zero, -1 only a fall, 0
    either, as ``solve_ivp``'s ``direction``.  ``t_eval`` (in the direction of
    integration, within the span; may be empty): the times at which the solution is
    also returned, from the dense output of the step that covers each.

    Returns (status, ts, ys, t_event, y_event, which, nfev, njev, nlu, te, ye): status 0 when
    ``t_end`` was reached, 1 when an event ended the run, -1 on failure (step size below
    10 ulp of t, or ``max_steps`` steps without reaching the end); ts (m,) the accepted
    step times from ``t0`` to the last (the event time after an event), ys (m, n) the
    states there; the event's time and state and index (nan, nans and -1 if none);
    the counts of evaluations of ``fun`` (as SciPy counts them, without the Jacobian's),
    of Jacobians and of LU decompositions; te, ye the times of ``t_eval`` reached (up
    to the event) and the states there.
    """
    y, atol_a, rtol_f, max_step_f = _validate(y0, atol, rtol, max_step)
    n = y.size
    t0f = float(t0)
    t_endf = float(t_end)
    direction = 1.0 if t_endf >= t0f else -1.0
    ts = np.empty(_CAPACITY)
    ys = np.empty((_CAPACITY, n))
    count = 1
    ts[0] = t0f
    ys[0] = y
    t_event = np.nan
    y_event = np.full(n, np.nan)
    which = -1
    nfev = 0
    njev = 0
    nlu = 0
    status = 0

    f = fun(t0f, y, args)
    nfev += 1
    g = event(t0f, y, event_args)
    n_events = g.size
    senses = np.zeros(n_events)
    if directions.size:
        senses[:] = directions
    n_out = t_eval.size
    t_out = np.empty(n_out)
    y_out = np.empty((n_out, n))
    done = 0  # the points of t_eval written
    while done < n_out and t_eval[done] == t0f:
        t_out[done] = t0f
        y_out[done] = y
        done += 1
    if t_endf == t0f or n == 0:
        return (status, ts[:count].copy(), ys[:count].copy(), t_event, y_event, which,
                nfev, njev, nlu, t_out[:done].copy(), y_out[:done].copy())
    if not (np.all(np.isfinite(y)) and np.all(np.isfinite(f))):
        # Nothing to integrate from (SciPy's BDF would fail in its first LU or step).
        status = -1
        return (status, ts[:count].copy(), ys[:count].copy(), t_event, y_event, which,
                nfev, njev, nlu, t_out[:done].copy(), y_out[:done].copy())

    h_abs = _initial_step(fun, t0f, y, args, t_endf, max_step_f, f, direction, rtol_f,
                          atol_a)
    nfev += 1
    newton_tol = max(10.0 * EPS / rtol_f, min(0.03, rtol_f ** 0.5))
    gamma, alpha, error_const = _coefficients()
    jac_factor = np.full(n, EPS ** 0.5)
    jac = np.empty((n, n))
    _num_jac(fun, t0f, y, f, args, atol_a, jac_factor, jac)
    njev += 1
    d_arr = _start_d(y, f, h_abs * direction)
    order = 1
    n_equal_steps = 0
    lu = np.empty((n, n))
    piv = np.zeros(n, dtype=np.int64)
    lu_valid = False

    y_predict = np.empty(n)
    psi = np.empty(n)
    scale = np.empty(n)
    y_new = np.empty(n)
    d = np.empty(n)
    dy = np.empty(n)
    yq = np.empty(n)
    t = t0f
    t_old = t0f
    t_new = t0f
    n_steps = 0
    n_iter = 1
    while True:
        if n_steps >= max_steps:
            status = -1
            break
        # --- one step: BDF._step_impl ---
        min_step = 10.0 * abs(np.nextafter(t, direction * np.inf) - t)
        h_abs, reset = _bound_step(d_arr, order, h_abs, max_step_f, min_step)
        if reset:
            n_equal_steps = 0
        current_jac = False
        failed = False
        error_norm = 0.0
        safety = 0.0
        while True:
            if not h_abs >= min_step:  # also a step size that is not a number
                failed = True
                break
            t_new = t + h_abs * direction
            if direction * (t_new - t_endf) > 0.0:
                t_new = t_endf
                _change_d(d_arr, order, abs(t_new - t) / h_abs)
                n_equal_steps = 0
                lu_valid = False
            h = t_new - t
            h_abs = abs(h)
            _predict(d_arr, order, gamma, alpha, atol_a, rtol_f, y_predict, scale, psi)
            converged = False
            c = h / alpha[order]
            while not converged:
                if not lu_valid:
                    _factor(jac, c, lu, piv)
                    nlu += 1
                    lu_valid = True
                converged, n_iter = _newton(fun, t_new, y_predict, args, c, psi, lu, piv,
                                            scale, newton_tol, y_new, d, dy)
                nfev += n_iter
                if not converged:
                    if current_jac:
                        break
                    f_predict = fun(t_new, y_predict, args)
                    _num_jac(fun, t_new, y_predict, f_predict, args, atol_a, jac_factor,
                             jac)
                    njev += 1
                    lu_valid = False
                    current_jac = True
            if not converged:
                h_abs *= 0.5
                _change_d(d_arr, order, 0.5)
                n_equal_steps = 0
                lu_valid = False
                continue
            safety = 0.9 * (2 * NEWTON_MAXITER + 1) / (2 * NEWTON_MAXITER + n_iter)
            error_norm = _error_norm(d, y_new, atol_a, rtol_f, error_const[order], scale)
            if not error_norm <= 1.0:  # also an error that is not a number: rejected
                factor = MIN_FACTOR
                if error_norm == error_norm:
                    factor = max(MIN_FACTOR, safety * error_norm ** (-1.0 / (order + 1)))
                h_abs *= factor
                _change_d(d_arr, order, factor)
                n_equal_steps = 0
            else:
                break
        if failed:
            status = -1
            break
        n_equal_steps += 1
        t_old = t
        t = t_new
        y[:] = y_new
        _update_d(d_arr, d, order)
        if n_equal_steps >= order + 1:
            order, factor = _new_order(d_arr, order, error_norm, scale, safety,
                                       error_const)
            h_abs *= factor
            _change_d(d_arr, order, factor)
            n_equal_steps = 0
            lu_valid = False
        n_steps += 1
        # --- solve_ivp: events, output ---
        finished = direction * (t - t_endf) >= 0.0
        t_step = t
        h_dense = h_abs * direction
        if n_events > 0:
            g_new = event(t, y, event_args)
            for k in range(n_events):
                if _crosses(g[k], g_new[k], senses[k]):
                    root = _locate(event, k, t_old, t, h_dense, order, d_arr, event_args,
                                   yq)
                    if which < 0 or direction * (root - t_event) < 0.0:
                        t_event = root
                        which = k
            if which >= 0:
                _dense(t_event, t, h_dense, order, d_arr, y_event)
                status = 1
                t = t_event
                y[:] = y_event
            g = g_new
        # t_eval within this step (up to the event): the step's dense output.
        while done < n_out and direction * (t_eval[done] - t) <= 0.0:
            t_out[done] = t_eval[done]
            _dense(t_eval[done], t_step, h_dense, order, d_arr, y_out[done])
            done += 1
        ts, ys = _append(ts, ys, count, t, y)
        count += 1
        if status == 1:
            break
        if finished:
            status = 0
            break
    return (status, ts[:count].copy(), ys[:count].copy(), t_event, y_event, which, nfev,
            njev, nlu, t_out[:done].copy(), y_out[:done].copy())


#: The type of the right-hand side and of the event function for :func:`integrate_cached`.
FUNCTION_TYPE = types.FunctionType(
    types.float64[::1](types.float64, types.float64[::1], types.float64[::1]))
_RESULT = types.Tuple((types.int64, types.float64[::1], types.float64[:, ::1], types.float64,
                       types.float64[::1], types.int64, types.int64, types.int64,
                       types.int64, types.float64[::1], types.float64[:, ::1]))
_SIGNATURE = _RESULT(FUNCTION_TYPE, types.float64, types.float64, types.float64[::1],
                     types.float64[::1], types.float64, types.float64[::1], types.float64,
                     FUNCTION_TYPE, types.float64[::1], types.int64, types.float64[::1],
                     types.float64[::1])
_COMPILED: list = []


def _integrate_fn(fun: Any, t0: float, t_end: float, y0: np.ndarray, args: np.ndarray,
                  rtol: float, atol: np.ndarray, max_step: float, event: Any,
                  event_args: np.ndarray, max_steps: int, directions: np.ndarray,
                  t_eval: np.ndarray) -> tuple:
    """Run :func:`integrate` on first-class function values (compiled for one signature)."""
    return integrate(fun, t0, t_end, y0, args, rtol, atol, max_step, event, event_args,
                     max_steps, directions, t_eval)


def _compiled() -> Any:
    """Return the cached compilation of :func:`_integrate_fn` (compiled on first use)."""
    if not _COMPILED:
        _COMPILED.append(numba.njit(_SIGNATURE, cache=True, **_OPTIONS)(_integrate_fn))
    return _COMPILED[0]


def integrate_cached(fun: Any, t0: float, t_end: float, y0: Any, args: Any, rtol: float,
                     atol: Any, max_step: float, event: Any = no_event,
                     event_args: Any = None, max_steps: int = 100_000,
                     directions: Any = None, t_eval: Any = None) -> tuple:
    """
    Run :func:`integrate` compiled once, cached, for any right-hand side of one signature.

    ``fun`` and ``event`` are ``@numba.njit`` functions of the signature
    ``float64[::1](float64, float64[::1], float64[::1])`` (:data:`FUNCTION_TYPE`), called
    through function pointers; ``args`` and ``event_args`` are 1-D float64 arrays (None:
    empty), ``atol`` a scalar or an array, ``directions`` and ``t_eval`` sequences or
    None (empty).  The arguments are converted here, the result is that of
    :func:`integrate`.
    """
    def array(value: Any) -> np.ndarray:
        return np.ascontiguousarray(np.empty(0) if value is None else value,
                                    dtype=np.float64).reshape(-1)

    y0_a = array(y0)
    atol_a = np.empty_like(y0_a)
    atol_a[:] = atol
    return _compiled()(fun, float(t0), float(t_end), y0_a, array(args), float(rtol), atol_a,
                       float(max_step), event, array(event_args), int(max_steps),
                       array(directions), array(t_eval))
