"""A compiled stiff integrator: Radau IIA of order 5, scipy's algorithm in numba.

Why Radau IIA (5), and this implementation of it:

* the smooth laws are stiff (arctan ``eps`` up to 1e6, a viscous band down to 1e-6 v0,
  LuGre's bristles): the method must be L-stable; Radau IIA is, and stiffly accurate;
* it is order 5 (3 stages), so the tight tolerances the simulator runs at (1e-9 .. 1e-11
  relative) take few steps; an L-stable Rosenbrock method (RODAS, order 4; ROS3P, order
  3) costs less per step but needs more steps there, and its accuracy rests on an exact
  Jacobian and time derivative, which a law with a kink in its Jacobian (the viscous
  band's edge) does not have;
* it is what the reference already runs with ``method="Radau"`` (scipy's
  ``solve_ivp``, :mod:`fdlab.simulation.smooth`). This module is that algorithm line by
  line (Hairer & Wanner, *Solving ODEs II*, sec. IV.8, as in
  ``scipy/integrate/_ivp/radau.py``): the same simplified Newton on the transformed
  collocation system with the same stopping rules, the same embedded error estimate
  (with the extra solve after a rejection), the same step-size predictor (Gustafsson)
  and Jacobian reuse rules, the same initial step and the same cubic collocation
  polynomial as dense output. So it takes the same steps as ``solve_ivp(...,
  method="Radau")`` up to rounding, and the two are compared step for step in
  ``tests/test_simulation_jit_smooth.py`` (with van der Pol and Robertson, at several
  tolerances). What differs: the small linear systems are solved by an inline LU
  with partial pivoting (LAPACK's ``getrf`` would pick the same pivots), and the
  right-hand side is one compiled function instead of a Python callback, which is
  where the time went.

:func:`radau` integrates one interval and returns, with ``dense=True``, the dense
output's pieces (:class:`fdlab.simulation.jit.dense.RadauDense` evaluates them like
scipy's ``OdeSolution``).

The systems it integrates are here too, one entry point each, :func:`rhs` and
:func:`jac`, selected by an integer ``kind`` (numba compiles one specialisation per
function passed as an argument and caches none of them; and its cache does not see a
change in another module, so the right-hand sides live in this file):

* the smooth friction laws on the mass-spring-damper (:data:`ARCTAN`, :data:`LUGRE`,
  :data:`VISCOUS`, :data:`TANH`): the state ``[x, v, z..., (E_friction, W_input,
  E_damper)]`` of :func:`fdlab.simulation.smooth.make_rhs`, whose chain rule through
  ``applied = F(t) - c v - k x`` is repeated term by term (the law formulas are those
  of :mod:`fdlab.friction.laws` and :mod:`fdlab.friction.tanh`: Eqs. 11, 12, and LuGre
  over the Stribeck curve of Eq. 16; the energies of Eq. 7);
* two classic stiff test problems by which the integrator is proved against scipy
  (:data:`VAN_DER_POL`, :data:`ROBERTSON`).

``P`` holds the scene and law scalars (layout ``I_*``), ``EX`` the excitation's harmonics
as rows ``(omega, cos coefficient, sin coefficient)``.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

# --------------------------------------------------------------------------- systems

# kinds
ARCTAN, LUGRE, VISCOUS, TANH = 1, 2, 3, 4
VAN_DER_POL, ROBERTSON = 101, 102

# the scalars in P
I_M, I_K, I_C, I_A0, I_NS = 0, 1, 2, 3, 4
#: the law's parameters from here on: arctan (Fd, eps), viscous/tanh (Fd, eta),
#: LuGre (Fs, gamma, vs, delta, sigma0, sigma1, sigma2, s_cut); test problems (mu)
I_LAW = 5
N_P = I_LAW + 8

_TWO_PI = 2.0 / math.pi


@nb.njit(cache=True, nogil=True)
def excitation_force(EX, a0, t):
    """F(t) = a0 + sum (a cos(w t) + b sin(w t)) (as :meth:`Excitation.force`)."""
    out = a0
    for j in range(EX.shape[0]):
        ph = EX[j, 0] * t
        a = EX[j, 1]
        if a != 0.0:
            out += a * math.cos(ph) + EX[j, 2] * math.sin(ph)
        else:
            out += EX[j, 2] * math.sin(ph)
    return out


@nb.njit(cache=True, nogil=True)
def _stribeck(P, speed):
    """g(|v|) and dg/d|v| of Eq. 16 (as ``_StribeckCurve.stribeck_curve_at`` /
    ``stribeck_slope``).

    The same curve is compiled in :mod:`fdlab.simulation.jit.setvalued`, on purpose: numba's
    cache checks only the source file of the function it caches, so a kernel calling
    into another module's njit function would keep a stale compiled copy of it after
    that module changes."""
    Fs, gamma, vs, delta, s_cut = P[I_LAW], P[I_LAW + 1], P[I_LAW + 2], P[I_LAW + 3], P[I_LAW + 7]
    s = speed / vs
    if s >= s_cut:
        return Fs * gamma, 0.0
    if delta == 1.0:
        e = math.exp(-s)
        return Fs * (gamma + (1.0 - gamma) * e), -Fs * (1.0 - gamma) * e / vs
    e = math.exp(-(s**delta))
    g = Fs * (gamma + (1.0 - gamma) * e)
    if s > 0.0:
        return g, -Fs * (1.0 - gamma) * delta * s ** (delta - 1.0) * e / vs
    return g, 0.0


@nb.njit(cache=True, nogil=True)
def law_force(kind, P, v, z):
    """``(F_r, dF_r/dv, dF_r/dz, dz/dt, d(dz/dt)/dv, d(dz/dt)/dz)`` of a smooth law at
    velocity ``v`` and internal state ``z`` (0 for laws without one); no law here
    depends on the applied force."""
    if kind == ARCTAN:
        Fd, eps = P[I_LAW], P[I_LAW + 1]
        ev = eps * v
        return Fd * _TWO_PI * math.atan(ev), Fd * _TWO_PI * eps / (1.0 + ev * ev), 0.0, 0.0, 0.0, 0.0
    if kind == VISCOUS:
        Fd, eta = P[I_LAW], P[I_LAW + 1]
        r = min(max(v / eta, -1.0), 1.0)
        return Fd * r, (Fd / eta if abs(v) <= eta else 0.0), 0.0, 0.0, 0.0, 0.0
    if kind == TANH:
        Fd, eta = P[I_LAW], P[I_LAW + 1]
        th = math.tanh(v / eta)
        return Fd * th, Fd / eta * (1.0 - th * th), 0.0, 0.0, 0.0, 0.0
    # LuGre: dz/dt = v - sigma0 |v| z / g(v), F_r = sigma0 z + sigma1 dz/dt + sigma2 v
    s0, s1, s2 = P[I_LAW + 4], P[I_LAW + 5], P[I_LAW + 6]
    speed = abs(v)
    g, dg = _stribeck(P, speed)
    zd = v - s0 * speed * z / g
    sgn = 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)
    d_ratio = sgn / g - speed * dg * sgn / (g * g)
    dzd_dv = 1.0 - s0 * z * d_ratio
    dzd_dz = -s0 * speed / g
    return (s0 * z + s1 * zd + s2 * v, s1 * dzd_dv + s2, s0 + s1 * dzd_dz, zd, dzd_dv, dzd_dz)


@nb.njit(cache=True, nogil=True)
def rhs(kind, P, EX, t, y, out):
    """dy/dt into ``out``."""
    if kind == VAN_DER_POL:
        mu = P[I_LAW]
        out[0] = y[1]
        out[1] = mu * ((1.0 - y[0] * y[0]) * y[1] - y[0])
        return
    if kind == ROBERTSON:
        out[0] = -0.04 * y[0] + 1e4 * y[1] * y[2]
        out[2] = 3e7 * y[1] * y[1]
        out[1] = -out[0] - out[2]
        return
    m, k, c = P[I_M], P[I_K], P[I_C]
    ns = int(P[I_NS])
    x, v = y[0], y[1]
    F = excitation_force(EX, P[I_A0], t)
    z = y[2] if ns else 0.0
    fr, _, _, zd, _, _ = law_force(kind, P, v, z)
    out[0] = v
    out[1] = (F - c * v - k * x - fr) / m
    if ns:
        out[2] = zd
    if y.shape[0] > 2 + ns:
        ie = 2 + ns
        out[ie] = fr * v
        out[ie + 1] = F * v
        out[ie + 2] = c * v * v


@nb.njit(cache=True, nogil=True)
def jac(kind, P, EX, t, y, J):
    """d(dy/dt)/dy into ``J`` (as :func:`fdlab.simulation.smooth.make_rhs`'s ``jac``)."""
    J[:, :] = 0.0
    if kind == VAN_DER_POL:
        mu = P[I_LAW]
        J[0, 1] = 1.0
        J[1, 0] = mu * (-2.0 * y[0] * y[1] - 1.0)
        J[1, 1] = mu * (1.0 - y[0] * y[0])
        return
    if kind == ROBERTSON:
        J[0, 0], J[0, 1], J[0, 2] = -0.04, 1e4 * y[2], 1e4 * y[1]
        J[2, 1] = 6e7 * y[1]
        J[1, 0], J[1, 1], J[1, 2] = 0.04, -1e4 * y[2] - 6e7 * y[1], -1e4 * y[1]
        return
    m, k, c = P[I_M], P[I_K], P[I_C]
    ns = int(P[I_NS])
    v = y[1]
    n = y.shape[0]
    z = y[2] if ns else 0.0
    fr, dfr_dv, dfr_dz, _, dzd_dv, dzd_dz = law_force(kind, P, v, z)
    J[0, 1] = 1.0
    J[1, 0] = -k / m
    J[1, 1] = (-c - dfr_dv) / m
    if ns:
        J[1, 2] = -dfr_dz / m
        J[2, 1] = dzd_dv
        J[2, 2] = dzd_dz
    if n > 2 + ns:
        F = excitation_force(EX, P[I_A0], t)
        ie = n - 3
        J[ie, 1] = fr + dfr_dv * v
        if ns:
            J[ie, 2] = dfr_dz * v
        J[ie + 1, 1] = F
        J[ie + 2, 1] = 2 * c * v


# --------------------------------------------------------------------------- Radau IIA


S6 = 6**0.5
C = np.array([(4 - S6) / 10, (4 + S6) / 10, 1.0])
E = np.array([-13 - 7 * S6, -13 + 7 * S6, -1.0]) / 3
MU_REAL = 3 + 3 ** (2 / 3) - 3 ** (1 / 3)
MU_COMPLEX = (3 + 0.5 * (3 ** (1 / 3) - 3 ** (2 / 3))) - 0.5j * (3 ** (5 / 6) + 3 ** (7 / 6))
T = np.array([
    [0.09443876248897524, -0.14125529502095421, 0.03002919410514742],
    [0.25021312296533332, 0.20412935229379994, -0.38294211275726192],
    [1.0, 1.0, 0.0]])
TI = np.array([
    [4.17871859155190428, 0.32768282076106237, 0.52337644549944951],
    [-4.17871859155190428, -0.32768282076106237, 0.47662355450055044],
    [0.50287263494578682, -2.57192694985560522, 0.59603920482822492]])
TI_REAL = TI[0].copy()
TI_COMPLEX = TI[1] + 1j * TI[2]
PI = np.array([
    [13 / 3 + 7 * S6 / 3, -23 / 3 - 22 * S6 / 3, 10 / 3 + 5 * S6],
    [13 / 3 - 7 * S6 / 3, -23 / 3 + 22 * S6 / 3, 10 / 3 - 5 * S6],
    [1 / 3, -8 / 3, 10 / 3]])
NEWTON_MAXITER = 6
MIN_FACTOR = 0.2
MAX_FACTOR = 10.0
EPS = float(np.finfo(float).eps)

#: statuses of :func:`radau`
OK, TOO_SMALL_STEP, BUDGET, NON_FINITE = 0, 1, 2, 3


@nb.njit(cache=True, nogil=True)
def _norm(x):
    """RMS norm (scipy's ``common.norm``)."""
    s = 0.0
    for v in x.ravel():
        s += v * v
    return math.sqrt(s / x.size)


@nb.njit(cache=True, nogil=True)
def _scaled_norm(x, scale):
    """RMS norm of ``x / scale`` (no temporary)."""
    s = 0.0
    for j in range(x.shape[0]):
        q = x[j] / scale[j]
        s += q * q
    return math.sqrt(s / x.shape[0])


@nb.njit(cache=True, nogil=True)
def _lu(A, piv):
    """In-place LU with partial pivoting (real or complex ``A``)."""
    n = A.shape[0]
    for k in range(n):
        p = k
        big = abs(A[k, k])
        for i in range(k + 1, n):
            if abs(A[i, k]) > big:
                big, p = abs(A[i, k]), i
        piv[k] = p
        if p != k:
            for j in range(n):
                A[k, j], A[p, j] = A[p, j], A[k, j]
        d = A[k, k]
        if d == 0:
            continue
        for i in range(k + 1, n):
            A[i, k] /= d
            f = A[i, k]
            if f != 0:
                for j in range(k + 1, n):
                    A[i, j] -= f * A[k, j]


@nb.njit(cache=True, nogil=True)
def _lu_solve(A, piv, b):
    """Solve ``LU x = b`` in place (``b`` overwritten by ``x``)."""
    n = A.shape[0]
    for k in range(n):
        p = piv[k]
        if p != k:
            b[k], b[p] = b[p], b[k]
    for i in range(n):
        s = b[i]
        for j in range(i):
            s -= A[i, j] * b[j]
        b[i] = s
    for i in range(n - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, n):
            s -= A[i, j] * b[j]
        b[i] = s / A[i, i]


@nb.njit(cache=True, nogil=True)
def _predict_factor(h_abs, h_abs_old, error_norm, error_norm_old):
    """Step-size factor (scipy's ``predict_factor``; ``-1`` stands for None)."""
    if error_norm == 0.0:
        return np.inf
    if error_norm_old < 0 or h_abs_old < 0:
        multiplier = 1.0
    else:
        multiplier = h_abs / h_abs_old * (error_norm_old / error_norm) ** 0.25
    return min(1.0, multiplier) * error_norm**-0.25


@nb.njit(cache=True, nogil=True)
def _factor(J, h, LUr, pr, LUc, pc):
    n = J.shape[0]
    mr = MU_REAL / h
    mc = MU_COMPLEX / h
    for i in range(n):
        for j in range(n):
            LUr[i, j] = -J[i, j]
            LUc[i, j] = -J[i, j]
        LUr[i, i] += mr
        LUc[i, i] += mc
    _lu(LUr, pr)
    _lu(LUc, pc)


@nb.njit(cache=True, nogil=True)
def _collocation(kind, P, EX, t, y, h, Z0, scale, tol, LUr, pr, LUc, pc, Z, F, ytmp, W, dW, fr, fc):
    """The simplified Newton iteration of the collocation system (scipy's
    ``solve_collocation_system``); ``Z`` receives the solution (``F`` .. ``fc`` are work
    arrays). Returns ``(converged, iterations, rate)`` (rate -1: none yet)."""
    n = y.shape[0]
    Mr = MU_REAL / h
    Mc = MU_COMPLEX / h
    for i in range(3):
        for j in range(n):
            s = 0.0
            for k in range(3):
                s += TI[i, k] * Z0[k, j]
            W[i, j] = s
    Z[:, :] = Z0
    dW_norm_old = -1.0
    rate = -1.0
    converged = False
    k = 0
    for k in range(NEWTON_MAXITER):
        finite = True
        for i in range(3):
            for j in range(n):
                ytmp[j] = y[j] + Z[i, j]
            rhs(kind, P, EX, t + h * C[i], ytmp, F[i])
            for j in range(n):
                if not math.isfinite(F[i, j]):
                    finite = False
        if not finite:
            break
        for j in range(n):
            fr[j] = F[0, j] * TI_REAL[0] + F[1, j] * TI_REAL[1] + F[2, j] * TI_REAL[2] - Mr * W[0, j]
            fc[j] = (F[0, j] * TI_COMPLEX[0] + F[1, j] * TI_COMPLEX[1] + F[2, j] * TI_COMPLEX[2]
                     - Mc * (W[1, j] + 1j * W[2, j]))
        _lu_solve(LUr, pr, fr)
        _lu_solve(LUc, pc, fc)
        s = 0.0
        for j in range(n):
            dW[0, j] = fr[j]
            dW[1, j] = fc[j].real
            dW[2, j] = fc[j].imag
            for i in range(3):
                q = dW[i, j] / scale[j]
                s += q * q
        dW_norm = math.sqrt(s / (3 * n))
        if dW_norm_old >= 0:
            rate = dW_norm / dW_norm_old
        if rate >= 0 and (rate >= 1 or rate ** (NEWTON_MAXITER - k) / (1 - rate) * dW_norm > tol):
            break
        for i in range(3):
            for j in range(n):
                W[i, j] += dW[i, j]
        for i in range(3):
            for j in range(n):
                Z[i, j] = T[i, 0] * W[0, j] + T[i, 1] * W[1, j] + T[i, 2] * W[2, j]
        if dW_norm == 0 or (rate >= 0 and rate / (1 - rate) * dW_norm < tol):
            converged = True
            break
        dW_norm_old = dW_norm
    return converged, k + 1, rate


@nb.njit(cache=True, nogil=True)
def _initial_step(kind, P, EX, t0, y0, t_bound, max_step, f0, rtol, atol):
    """scipy's ``select_initial_step`` for error order 3 (one right-hand side)."""
    n = y0.shape[0]
    interval = abs(t_bound - t0)
    if interval == 0.0:
        return 0.0
    scale = atol + np.abs(y0) * rtol
    d0 = _norm(y0 / scale)
    d1 = _norm(f0 / scale)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, interval)
    y1 = y0 + h0 * f0
    f1 = np.empty(n)
    rhs(kind, P, EX, t0 + h0, y1, f1)
    d2 = _norm((f1 - f0) / scale) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** 0.25
    return min(100 * h0, h1, interval, max_step)


@nb.njit(cache=True, nogil=True)
def radau(kind, P, EX, t0, y0, t_bound, rtol, atol, max_step, max_rhs, dense):
    """Integrate ``dy/dt = rhs(kind, P, EX, t, y)`` from ``t0`` to ``t_bound > t0``.

    Parameters
    ----------
    kind, P, EX
        The system (:func:`rhs`, :func:`jac`).
    y0 : numpy.ndarray
        Start state.
    rtol : float
        Relative tolerance; ``atol`` (array) the absolute tolerances.
    max_step : float
        Largest step (``inf``: none).
    max_rhs : int
        Right-hand-side evaluations at most (status ``BUDGET`` beyond).
    dense : bool
        Keep the dense output's pieces.

    Returns
    -------
    status, y_end, nfev, TS, YS, QS
        ``TS`` the step instants (``nsteps + 1``), ``YS`` the state at each step start,
        ``QS`` the collocation polynomial's coefficients ``(nsteps, n, 3)`` (empty
        without ``dense``).
    """
    n = y0.shape[0]
    y = y0.copy()
    t = t0
    f = np.empty(n)
    rhs(kind, P, EX, t, y, f)
    nfev = 1
    cap = 64 if dense else 0
    TS = np.empty(cap + 1)
    YS = np.empty((cap, n))
    QS = np.empty((cap, n, 3))
    TS[0] = t0
    nst = 0
    h_abs_s = _initial_step(kind, P, EX, t0, y0, t_bound, max_step, f, rtol, atol)
    nfev += 1
    h_abs_old_s = -1.0
    error_norm_old_s = -1.0
    newton_tol = max(10 * EPS / rtol, min(0.03, rtol**0.5))
    J = np.empty((n, n))
    jac(kind, P, EX, t, y, J)
    current_jac = True
    LUr = np.empty((n, n))
    LUc = np.empty((n, n), dtype=np.complex128)
    pr = np.zeros(n, dtype=np.int64)
    pc = np.zeros(n, dtype=np.int64)
    lu_ok = False
    have_sol = False
    sol_t0 = 0.0
    sol_h = 1.0
    sol_y = np.zeros(n)
    sol_Q = np.zeros((n, 3))
    Z = np.zeros((3, n))
    Z0 = np.zeros((3, n))
    F = np.empty((3, n))
    ytmp = np.empty(n)
    W = np.empty((3, n))
    dW = np.empty((3, n))
    fr = np.empty(n)
    fc = np.empty(n, dtype=np.complex128)
    y_new = np.empty(n)
    f_new = np.empty(n)
    err = np.empty(n)
    ZE = np.empty(n)
    scale = np.empty(n)
    if t == t_bound:
        return OK, y, nfev, TS[:1], YS[:0], QS[:0]
    while True:
        min_step = 10 * abs(np.nextafter(t, np.inf) - t)
        if h_abs_s > max_step:
            h_abs, h_abs_old, error_norm_old = max_step, -1.0, -1.0
        elif h_abs_s < min_step:
            h_abs, h_abs_old, error_norm_old = min_step, -1.0, -1.0
        else:
            h_abs, h_abs_old, error_norm_old = h_abs_s, h_abs_old_s, error_norm_old_s
        rejected = False
        accepted = False
        n_iter = 0
        rate = -1.0
        error_norm = 0.0
        safety = 0.0
        t_new = t
        h = h_abs
        while not accepted:
            if h_abs < min_step:
                return TOO_SMALL_STEP, y, nfev, TS[: nst + 1], YS[:nst], QS[:nst]
            h = h_abs
            t_new = t + h
            if t_new - t_bound > 0:
                t_new = t_bound
            h = t_new - t
            h_abs = abs(h)
            if have_sol:
                for i in range(3):
                    x = (t + h * C[i] - sol_t0) / sol_h
                    for j in range(n):
                        Z0[i, j] = (sol_y[j] + sol_Q[j, 0] * x + sol_Q[j, 1] * x * x
                                    + sol_Q[j, 2] * x * x * x) - y[j]
            else:
                Z0[:, :] = 0.0
            for j in range(n):
                scale[j] = atol[j] + abs(y[j]) * rtol
            converged = False
            while not converged:
                if not lu_ok:
                    _factor(J, h, LUr, pr, LUc, pc)
                    lu_ok = True
                converged, n_iter, rate = _collocation(kind, P, EX, t, y, h, Z0, scale, newton_tol,
                                                       LUr, pr, LUc, pc, Z, F, ytmp, W, dW, fr, fc)
                nfev += 3 * n_iter
                if nfev > max_rhs:
                    return BUDGET, y, nfev, TS[: nst + 1], YS[:nst], QS[:nst]
                if not converged:
                    if current_jac:
                        break
                    jac(kind, P, EX, t, y, J)
                    current_jac = True
                    lu_ok = False
            if not converged:
                h_abs *= 0.5
                lu_ok = False
                continue
            for j in range(n):
                y_new[j] = y[j] + Z[2, j]
                ZE[j] = (Z[0, j] * E[0] + Z[1, j] * E[1] + Z[2, j] * E[2]) / h
                err[j] = f[j] + ZE[j]
            _lu_solve(LUr, pr, err)
            for j in range(n):
                scale[j] = atol[j] + max(abs(y[j]), abs(y_new[j])) * rtol
            error_norm = _scaled_norm(err, scale)
            safety = 0.9 * (2 * NEWTON_MAXITER + 1) / (2 * NEWTON_MAXITER + n_iter)
            if rejected and error_norm > 1:
                for j in range(n):
                    ytmp[j] = y[j] + err[j]
                rhs(kind, P, EX, t, ytmp, err)
                nfev += 1
                for j in range(n):
                    err[j] += ZE[j]
                _lu_solve(LUr, pr, err)
                error_norm = _scaled_norm(err, scale)
            if not math.isfinite(error_norm):
                return NON_FINITE, y, nfev, TS[: nst + 1], YS[:nst], QS[:nst]
            if error_norm > 1:
                factor = _predict_factor(h_abs, h_abs_old, error_norm, error_norm_old)
                h_abs *= max(MIN_FACTOR, safety * factor)
                lu_ok = False
                rejected = True
            else:
                accepted = True
        recompute_jac = n_iter > 2 and rate > 1e-3
        factor = _predict_factor(h_abs, h_abs_old, error_norm, error_norm_old)
        factor = min(MAX_FACTOR, safety * factor)
        if not recompute_jac and factor < 1.2:
            factor = 1.0
        else:
            lu_ok = False
        rhs(kind, P, EX, t_new, y_new, f_new)
        nfev += 1
        if recompute_jac:
            jac(kind, P, EX, t_new, y_new, J)
            current_jac = True
        else:
            current_jac = False
        h_abs_old_s = h_abs_s
        error_norm_old_s = error_norm
        h_abs_s = h_abs * factor
        # the dense output of the step: y_old + Q p(x), Q = Z^T P
        sol_t0, sol_h = t, t_new - t
        for j in range(n):
            sol_y[j] = y[j]
            for c in range(3):
                sol_Q[j, c] = Z[0, j] * PI[0, c] + Z[1, j] * PI[1, c] + Z[2, j] * PI[2, c]
        have_sol = True
        if dense:
            if nst == cap:
                cap *= 2
                TS2 = np.empty(cap + 1)
                TS2[: nst + 1] = TS[: nst + 1]
                YS2 = np.empty((cap, n))
                YS2[:nst] = YS[:nst]
                QS2 = np.empty((cap, n, 3))
                QS2[:nst] = QS[:nst]
                TS, YS, QS = TS2, YS2, QS2
            YS[nst] = sol_y
            QS[nst] = sol_Q
            TS[nst + 1] = t_new
        nst += 1
        t = t_new
        y[:] = y_new
        f[:] = f_new
        if t - t_bound >= 0:
            break
    if not dense:
        return OK, y, nfev, TS[:1], YS[:0], QS[:0]
    return OK, y, nfev, TS[: nst + 1], YS[:nst], QS[:nst]

