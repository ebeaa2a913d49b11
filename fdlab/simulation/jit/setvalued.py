"""Compiled event-driven period map, shooting and energies for a constant slip force.

A line-by-line numba transcription of the pure-Python reference:
:func:`fdlab.simulation.event_driven.integrate` (exact stick, closed-form slip of
:class:`~fdlab.simulation.phases.FreeMassSlip` / :class:`~fdlab.simulation.phases.LinearSlip`),
:func:`fdlab.simulation.roots.first_nonpositive` (grid bracketing, hidden-dip search by
the same bounded Brent minimiser as ``scipy.optimize.minimize_scalar``, bracketed
Newton), :func:`fdlab.simulation.shooting.shoot` with the half-period map of
:func:`fdlab.simulation.periodic._shoot_half_period`, and the energies, stick fraction
and event phase lag of :func:`fdlab.simulation.periodic._finish`. Every decision is the
reference's; results differ from it only by rounding (scalar formulas where the
reference evaluates some on numpy arrays).

Data passed in (built by :mod:`fdlab.simulation.jit.dispatch`):

* ``P``: the scene's scalars, indices ``I_*`` below;
* ``EX``: 5 x n array, rows ``om, a, b`` of the excitation's non-zero harmonics
  ``a cos(om t) + b sin(om t)`` and ``Re, Im`` of the spring-damper's complex amplitude
  per unit force of :class:`~fdlab.simulation.phases.LinearSlip`;
* ``TF``: the excitation's upward zero crossings in [0, T);
* ``GL``: 2 x 12 Gauss-Legendre nodes and weights of :mod:`fdlab.simulation.quadrature`.

Errors (more phases than the reference allows, a non-finite state inside the
integration) come back as a status code; the dispatcher then runs the Python path,
which raises the reference's own error.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from fdlab.simulation.jit import dop853_tableau as _dop

# DOP853 of scipy.integrate.solve_ivp (Hairer's tableau, written out in dop853_tableau
# so that loading the kernels does not import scipy.integrate; scipy's step control)
DOP_N = _dop.N_STAGES
DOP_A = np.ascontiguousarray(_dop.A[:DOP_N, :DOP_N])
DOP_B = np.ascontiguousarray(_dop.B)
DOP_C = np.ascontiguousarray(_dop.C[:DOP_N])
DOP_E3 = np.ascontiguousarray(_dop.E3)
DOP_E5 = np.ascontiguousarray(_dop.E5)
DOP_SAFETY, DOP_MIN_FACTOR, DOP_MAX_FACTOR = 0.9, 0.2, 10.0
DOP_ORDER = 7  # the error estimator's order

# scene scalars
I_M, I_K, I_C, I_FS, I_FD, I_T, I_H, I_XTOL, I_A0, I_FREE = 0, 1, 2, 3, 4, 5, 6, 7, 8, 9
I_V0, I_W0, I_KK, I_CC, I_MU, I_Q2, I_NEUTRAL, I_TRANSIENT, I_HALFWAVE = 10, 11, 12, 13, 14, 15, 16, 17, 18
I_F0 = 19
# numerical slip (Stribeck): the slip force g(|v|) + visc |v| and DOP853's settings
I_NUMERIC, I_GAMMA, I_VS, I_DELTA, I_VISC, I_SCUT, I_RTOL, I_XS, I_ES = 20, 21, 22, 23, 24, 25, 26, 27, 28
I_STEPS = 29  # the DOP853 step budget per period
N_SCENE = 30

#: phases kept per period map (MAX_PHASES_PER_PERIOD = 2000, one stick and one slip each)
MAX_PHASES = 2000
CAP = 2 * MAX_PHASES + 4
# phase record columns (energies and variational exponent: numerical slip phases only)
C_KIND, C_T0, C_T1, C_DIR, C_X, C_V, C_E, C_W, C_CE, C_EXPO = 0, 1, 2, 3, 4, 5, 6, 7, 8, 9
N_COL = 10

# status codes
OK, ERR_PHASES, ERR_NONFINITE, ERR_STIFF = 0, 1, 2, 3
# message codes
MSG_CONVERGED, MSG_HALF, MSG_NONFINITE, MSG_NOCONV = 0, 1, 2, 3

# result vector of solve_level / rows of solve_curve
R_X0, R_V0, R_CONV, R_RES, R_IT, R_M00, R_M01, R_M10, R_M11, R_HALF, R_MSG = range(11)
R_E, R_W, R_C, R_DRIFT, R_FRAC, R_LAG, R_MIRROR, R_NPH, R_STATUS, R_FLOQ = range(11, 21)
N_RESULT = 21
#: length of the work rows of :func:`integrate` (event samples: 65 per chunk of 64 h, and more)
N_WORK = 130
#: work rows: integrate's 0-3, shooting's 4-16
N_WORK_ROWS = 17

#: Flags and slot numbers passed as constants between kernels. numba types a constant
#: argument as a literal and compiles the callee once more for each (a second copy of
#: the period map and the shooting: about a minute of the first compile); numpy scalars
#: are typed as plain runtime values, so every caller shares one compiled callee.
FALSE, TRUE = np.bool_(False), np.bool_(True)
#: the phase slot of the finite-difference monodromy's perturbed period maps
SLOT_FD = np.int64(2)
# The event code stays a literal in the event search's loops (newton_bracketed,
# first_nonpositive: one copy per code, the closed-form events written in place without
# reference counting, a fifth of the Coulomb loop); the helpers they call once per event
# (g_at, dg_at, _nonpositive_side, minimize_bounded) take it as np.int64(code), one
# compiled copy for all codes.

SQRT_EPS = math.sqrt(2.2e-16)
GOLDEN = 0.5 * (3.0 - math.sqrt(5.0))
RTOL_ROOT = 4.0 * 2.220446049250313e-16


# --------------------------------------------------------------------------- excitation
# The small helpers the event search calls in its inner loop (the excitation's force and
# its integrals, the closed-form slip state) are inlined into their callers
# (``inline="always"``): numba compiles every @njit function apart, and a call with array
# arguments cost 3-4 times the helper's own arithmetic (the Coulomb loop took 24-36 us
# per level, 11-17 us inlined; the same operations, so the same numbers). The first
# compile of this file takes about 29 % longer (190 against 147 s CPU, side by side).
# g_at and dg_at stay calls: inlining them too gained 15 % more and lengthened the
# first compile again (230-264 against 168 s in single runs).


@njit(cache=True, inline="always")
def force_at(P, EX, t):
    out = P[I_A0]
    for j in range(EX.shape[1]):
        ph = EX[0, j] * t
        a, b = EX[1, j], EX[2, j]
        # a zero coefficient's term is skipped (the reference adds it: the same value)
        out += (a * math.cos(ph) if a != 0.0 else 0.0) + (b * math.sin(ph) if b != 0.0 else 0.0)
    return out


@njit(cache=True, inline="always")
def dforce_at(P, EX, t):
    out = 0.0
    for j in range(EX.shape[1]):
        om = EX[0, j]
        ph = om * t
        out += om * (EX[2, j] * math.cos(ph) - EX[1, j] * math.sin(ph))
    return out


@njit(cache=True, inline="always")
def integral_at(P, EX, t0, t):
    tau = t - t0
    out = P[I_A0] * tau
    for j in range(EX.shape[1]):
        om = EX[0, j]
        sh = 2.0 * math.sin(0.5 * om * tau) / om
        mid = 0.5 * om * (t + t0)
        a, b = EX[1, j], EX[2, j]
        out += sh * ((a * math.cos(mid) if a != 0.0 else 0.0) + (b * math.sin(mid) if b != 0.0 else 0.0))
    return out


@njit(cache=True, inline="always")
def double_integral_at(P, EX, t0, t):
    tau = t - t0
    out = 0.5 * P[I_A0] * tau * tau
    for j in range(EX.shape[1]):
        om = EX[0, j]
        th = om * tau
        if abs(th) < 1e-3:
            tms = th**3 / 6 - th**5 / 120 + th**7 / 5040
        else:
            tms = th - math.sin(th)
        omc = 2.0 * math.sin(0.5 * th) ** 2
        c0, s0 = math.cos(om * t0), math.sin(om * t0)
        out += (EX[1, j] * (c0 * omc - s0 * tms) + EX[2, j] * (s0 * omc + c0 * tms)) / (om * om)
    return out


# --------------------------------------------------------------------------- closed-form slip
# trajectory record TR: [t0, x0, v0, force, dx0, dv0, f]


@njit(cache=True, inline="always")
def _particular(P, EX, f, t):
    x = 0.0
    v = 0.0
    for j in range(EX.shape[1]):
        om = EX[0, j]
        c, s = math.cos(om * t), math.sin(om * t)
        x += c * EX[3, j] - s * EX[4, j]
        v += -om * (s * EX[3, j] + c * EX[4, j])
    kk, cc = P[I_KK], P[I_CC]
    if kk > 0:
        x = x + f / kk
    elif cc > 0:
        v = v + f / cc
        x = x + f / cc * t
    return x, v


@njit(cache=True, inline="always")
def _expm(P, tau):
    kk, mu, q2 = P[I_KK], P[I_MU], P[I_Q2]
    if q2 > 0:
        q = math.sqrt(q2)
        if abs(q * tau) >= 1.0:
            r1, r2 = -kk / (q - mu), mu - q
            a, b = math.exp(r1 * tau), math.exp(r2 * tau)
            e12 = (a - b) / (2.0 * q)
            e11 = (r1 * b - r2 * a) / (2.0 * q)
            e22 = (r1 * a - r2 * b) / (2.0 * q)
            return e11, e12, -kk * e12, e22
        ch, shq = math.cosh(q * tau), math.sinh(q * tau) / q
    elif q2 < 0:
        w = math.sqrt(-q2)
        ch, shq = math.cos(w * tau), math.sin(w * tau) / w
    else:
        ch, shq = 1.0, tau
    em = math.exp(mu * tau)
    return em * (ch - mu * shq), em * shq, em * (-kk * shq), em * (ch + mu * shq)


@njit(cache=True)
def traj_init(P, EX, TR, t0, x0, v0, force):
    """The slip trajectory from (t0, x0, v0) under the constant friction force ``force``."""
    TR[0], TR[1], TR[2], TR[3] = t0, x0, v0, force
    if P[I_FREE] == 0.0:
        f = (P[I_A0] - force) / P[I_M]
        xp, vp = _particular(P, EX, f, t0)
        TR[4], TR[5], TR[6] = x0 - xp, v0 - vp, f


@njit(cache=True, inline="always")
def traj_state(P, EX, TR, t):
    t0, x0, v0, force = TR[0], TR[1], TR[2], TR[3]
    if P[I_FREE] != 0.0:
        m = P[I_M]
        tau = t - t0
        x = x0 + v0 * tau + (double_integral_at(P, EX, t0, t) - 0.5 * force * tau * tau) / m
        v = v0 + (integral_at(P, EX, t0, t) - force * (t - t0)) / m
        return x, v
    xp, vp = _particular(P, EX, TR[6], t)
    e11, e12, e21, e22 = _expm(P, t - t0)
    return xp + e11 * TR[4] + e12 * TR[5], vp + e21 * TR[4] + e22 * TR[5]


@njit(cache=True, inline="always")
def traj_velocity(P, EX, TR, t):
    if P[I_FREE] != 0.0:
        return TR[2] + (integral_at(P, EX, TR[0], t) - TR[3] * (t - TR[0])) / P[I_M]
    return traj_state(P, EX, TR, t)[1]


@njit(cache=True, inline="always")
def traj_acceleration(P, EX, TR, t):
    m = P[I_M]
    if P[I_FREE] != 0.0:
        return (force_at(P, EX, t) - TR[3]) / m
    x, v = traj_state(P, EX, TR, t)
    return (force_at(P, EX, t) - TR[3] - m * (P[I_CC] * v + P[I_KK] * x)) / m


# --------------------------------------------------------------------------- event search
# event codes: 0 stick end (g = Fs - |F(t) - spring|, TR[0] = Fs, TR[1] = spring force);
# 1 slip (g = s v(t) of the trajectory TR)


@njit(cache=True)
def g_at(code, P, EX, TR, s, t):
    if code == 2:
        return _g_numeric(P, EX, TR, s, t)
    return g_closed(code, P, EX, TR, s, t)


@njit(cache=True)
def dg_at(code, P, EX, TR, s, t):
    if code == 2:
        return _dg_numeric(P, EX, TR, s, t)
    return dg_closed(code, P, EX, TR, s, t)


@njit(cache=True, inline="always")
def g_closed(code, P, EX, TR, s, t):
    """``g_at`` of the closed-form events (code 0: a stick's end, 1: a slip's), written
    in place where the event search evaluates them: no call per evaluation. Numba counts
    the references of the arrays an inlined function receives (an atomic increment and
    decrement each) unless nothing between could release them; a call in between (such
    as ``g_at``'s numerical event, code 2) keeps the count, so the event search calls
    ``g_at`` itself for code 2. In the Coulomb loop that counting took as long as the
    sines."""
    if code == 0:
        return TR[0] - abs(force_at(P, EX, t) - TR[1])
    return s * traj_velocity(P, EX, TR, t)


@njit(cache=True, inline="always")
def dg_closed(code, P, EX, TR, s, t):
    """``dg_at`` of the closed-form events, as :func:`g_closed`."""
    if code == 0:
        return -math.copysign(1.0, force_at(P, EX, t) - TR[1]) * dforce_at(P, EX, t)
    return s * traj_acceleration(P, EX, TR, t)


@njit(cache=True)
def _nonpositive_side(code, P, EX, TR, s, t, hi, tol):
    step = tol
    while t < hi:
        if g_at(code, P, EX, TR, s, t) <= 0:
            return t
        t = min(t + step, hi)
        step *= 2
    return hi


@njit(cache=True)
def newton_bracketed(code, P, EX, TR, s, lo, hi, xtol, start, has_start):
    """:func:`fdlab.simulation.roots.newton_bracketed` on the event ``code``."""
    t = start if has_start and lo < start < hi else 0.5 * (lo + hi)
    for _ in range(100):
        ft = g_closed(code, P, EX, TR, s, t) if code != 2 else g_at(np.int64(code), P, EX, TR, s, t)
        if ft > 0:
            lo = t
        else:
            hi = t
            if ft == 0:
                return t
        d = dg_closed(code, P, EX, TR, s, t) if code != 2 else dg_at(np.int64(code), P, EX, TR, s, t)
        if d != 0 and math.isfinite(d):
            t_new = t - ft / d
        else:
            t_new = 0.5 * (lo + hi)
        if not (lo < t_new < hi):
            t_new = 0.5 * (lo + hi)
        tol = xtol + RTOL_ROOT * abs(t_new)
        if abs(t_new - t) <= tol or hi - lo <= tol:
            return _nonpositive_side(np.int64(code), P, EX, TR, s, t_new, hi, tol)
        t = t_new
    return hi


@njit(cache=True)
def minimize_bounded(code, P, EX, TR, s, x1, x2, xatol):
    """``scipy.optimize.minimize_scalar(method="bounded")`` (maxiter 500): (x, f(x))."""
    a, b = x1, x2
    fulc = a + GOLDEN * (b - a)
    nfc, xf = fulc, fulc
    rat = e = 0.0
    x = xf
    fx = g_at(code, P, EX, TR, s, x)
    num = 1
    ffulc = fnfc = fx
    xm = 0.5 * (a + b)
    tol1 = SQRT_EPS * abs(xf) + xatol / 3.0
    tol2 = 2.0 * tol1
    while abs(xf - xm) > (tol2 - 0.5 * (b - a)):
        golden = True
        if abs(e) > tol1:
            golden = False
            r = (xf - nfc) * (fx - ffulc)
            q = (xf - fulc) * (fx - fnfc)
            p = (xf - fulc) * q - (xf - nfc) * r
            q = 2.0 * (q - r)
            if q > 0.0:
                p = -p
            q = abs(q)
            r = e
            e = rat
            if (abs(p) < abs(0.5 * q * r)) and (p > q * (a - xf)) and (p < q * (b - xf)):
                rat = (p + 0.0) / q
                x = xf + rat
                if ((x - a) < tol2) or ((b - x) < tol2):
                    d = xm - xf
                    si = (1.0 if d > 0 else (-1.0 if d < 0 else 0.0)) + (1.0 if d == 0 else 0.0)
                    rat = tol1 * si
            else:
                golden = True
        if golden:
            if xf >= xm:
                e = a - xf
            else:
                e = b - xf
            rat = GOLDEN * e
        si = (1.0 if rat > 0 else (-1.0 if rat < 0 else 0.0)) + (1.0 if rat == 0 else 0.0)
        x = xf + si * max(abs(rat), tol1)
        fu = g_at(code, P, EX, TR, s, x)
        num += 1
        if fu <= fx:
            if x >= xf:
                a = xf
            else:
                b = xf
            fulc, ffulc = nfc, fnfc
            nfc, fnfc = xf, fx
            xf, fx = x, fu
        else:
            if x < xf:
                a = x
            else:
                b = x
            if (fu <= fnfc) or (nfc == xf):
                fulc, ffulc = nfc, fnfc
                nfc, fnfc = x, fu
            elif (fu <= ffulc) or (fulc == xf) or (fulc == nfc):
                fulc, ffulc = x, fu
        xm = 0.5 * (a + b)
        tol1 = SQRT_EPS * abs(xf) + xatol / 3.0
        tol2 = 2.0 * tol1
        if num >= 500:
            break
    return xf, fx


@njit(cache=True)
def first_nonpositive(code, P, EX, TR, s, t0, t1, h, xtol, ts, gs):
    """:func:`fdlab.simulation.roots.first_nonpositive` with ``g_at``/``dg_at`` given:
    (found, t). ``ts``, ``gs``: work arrays (of at least 65 elements)."""
    a = t0
    g_left = -np.inf
    while a < t1:
        b = min(a + 64 * h, t1)
        n = max(2, int(math.ceil((b - a) / h)))
        if n > ts.size:
            ts = np.empty(n)
            gs = np.empty(n)
        if n <= 64:
            for k in range(n):
                ts[k] = a + ((b - a) / n) * float(k + 1)
        else:
            for k in range(n):
                ts[k] = a + (b - a) * float(k + 1) / n
        ts[n - 1] = b
        # the samples up to the first non-positive one: all that the dip search and the
        # bracket use (the reference evaluates the whole chunk at once)
        bad = n
        for k in range(n):
            gs[k] = g_closed(code, P, EX, TR, s, ts[k]) if code != 2 else g_at(np.int64(code), P, EX, TR, s, ts[k])
            if gs[k] <= 0:
                bad = k
                break
        # hidden dip: local minima of the samples before the first non-positive one
        last = min(bad, n) - 2
        if last >= 0:
            for i in range(0, last + 1):
                if i == 0:
                    cand = gs[0] <= g_left and gs[1] - gs[0] >= 0
                else:
                    cand = (gs[i] - gs[i - 1] <= 0) and (gs[i + 1] - gs[i] >= 0)
                if not cand:
                    continue
                lo = ts[i - 1] if i > 0 else a
                hi = ts[i + 1]
                xmin, fmin = minimize_bounded(np.int64(code), P, EX, TR, s, lo, hi, max(xtol, 1e-13 * abs(hi)))
                if fmin <= 0:
                    return True, newton_bracketed(code, P, EX, TR, s, lo, xmin, xtol, 0.0, FALSE)
        if bad < n:
            j = bad
            hi = ts[j]
            if gs[j] == 0:
                return True, hi
            if j > 0:
                lo = ts[j - 1]
                g_lo, g_hi = gs[j - 1], gs[j]
                start = 0.0
                has = g_lo > g_hi
                if has:
                    start = lo + (hi - lo) * g_lo / (g_lo - g_hi)
                return True, newton_bracketed(code, P, EX, TR, s, lo, hi, xtol, start, has)
            found = False
            lo = 0.0
            for k in range(1, 60):
                tk = a + (hi - a) * 2.0 ** (-k)
                if tk > a and g_at(np.int64(code), P, EX, TR, s, tk) > 0:
                    lo = tk
                    found = True
                    break
            if not found:
                return True, a
            return True, newton_bracketed(code, P, EX, TR, s, lo, hi, xtol, 0.0, FALSE)
        g_left = gs[n - 1]
        a = b
    return False, t1



# --------------------------------------------------------------------------- numerical slip
# :class:`fdlab.simulation.phases.NumericSlip`: the scaled state
# [x/X, v/V, E_friction/E, W_input/E, E_damper/E, exponent], DOP853 step by step until
# s v <= 0 at a step's end, then the crossing by bracketed Newton on re-integrations
# from the last step (event code 2: TR[0] = t_prev, TR[1:7] = physical state there,
# TR[7] = step budget, TR[8] = error flag, TR[9] = t and TR[10:16] = state of the
# last re-integration, for the derivative at the same instant).


@njit(cache=True)
def stribeck_at(P, speed):
    """``g(speed)`` of Eq. 16 and its slope (:class:`fdlab.friction.laws._StribeckCurve`)."""
    Fs, gamma, vs, delta = P[I_FS], P[I_GAMMA], P[I_VS], P[I_DELTA]
    sn = speed / vs
    if sn >= P[I_SCUT]:
        return Fs * gamma, 0.0
    if delta == 1.0:
        e = math.exp(-sn)
        return Fs * (gamma + (1.0 - gamma) * e), -Fs * (1.0 - gamma) * e / vs
    e = math.exp(-(sn**delta))
    g = Fs * (gamma + (1.0 - gamma) * e)
    if sn > 0:
        return g, -Fs * (1.0 - gamma) * delta * sn ** (delta - 1.0) * e / vs
    return g, 0.0


@njit(cache=True)
def slip_rhs(P, EX, s, t, y, out):
    """:func:`fdlab.simulation.phases._slip_rhs` (scaled)."""
    X, V, E = P[I_XS], P[I_V0], P[I_ES]
    m, k, c, visc = P[I_M], P[I_K], P[I_C], P[I_VISC]
    v = y[1] * V
    F = force_at(P, EX, t)
    if P[I_DELTA] == 1.0:  # the reference's exponential fast path
        Fd = P[I_FS] * P[I_GAMMA]
        dF = P[I_FS] * (1.0 - P[I_GAMMA])
        inv_vs = 1.0 / P[I_VS]
        if s * v >= 0:
            speed = v if v >= 0 else -v
            e = dF * math.exp(-speed * inv_vs)
            fr = s * (Fd + e + visc * speed)
            expo = c + visc - e * inv_vs
        else:
            fr = s * P[I_FS] + visc * v
            expo = c + visc - dF * inv_vs
    else:
        speed = v if v >= 0 else -v
        if s * v >= 0:
            g, _ = stribeck_at(P, speed)
            fr = s * (g + visc * speed)
        else:
            g0, _ = stribeck_at(P, 0.0)
            fr = s * g0 + visc * v
        _, dg = stribeck_at(P, speed)
        expo = c + dg + visc
    out[0] = v / X
    out[1] = (F - c * v - k * X * y[0] - fr) / (m * V)
    out[2] = fr * v / E
    out[3] = F * v / E
    out[4] = c * v * v / E
    out[5] = expo


@njit(cache=True)
def _rms(a, scale):
    acc = 0.0
    for i in range(a.size):
        q = a[i] / scale[i]
        acc += q * q
    return math.sqrt(acc / a.size)


@njit(cache=True)
def dop_first_step(P, EX, s, t0, y0, f0, t_bound, rtol, atol):
    """``scipy.integrate._ivp.common.select_initial_step`` for DOP853."""
    n = y0.size
    interval = abs(t_bound - t0)
    if interval == 0.0:
        return 0.0
    scale = np.empty(n)
    for i in range(n):
        scale[i] = atol + abs(y0[i]) * rtol
    d0 = _rms(y0, scale)
    d1 = _rms(f0, scale)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, interval)
    direction = 1.0 if t_bound > t0 else -1.0
    y1 = np.empty(n)
    for i in range(n):
        y1[i] = y0[i] + h0 * direction * f0[i]
    f1 = np.empty(n)
    slip_rhs(P, EX, s, t0 + h0 * direction, y1, f1)
    for i in range(n):
        y1[i] = f1[i] - f0[i]
    d2 = _rms(y1, scale) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / (DOP_ORDER + 1))
    return min(100 * h0, h1, interval)


@njit(cache=True)
def dop_step(P, EX, s, t, y, f, h, K, y_new, f_new, ytmp):
    """One DOP853 step (``scipy.integrate._ivp.rk.rk_step``): the error norm of
    ``DOP853._estimate_error_norm`` without the scale (returned: err5 and err3 per
    component in ``K[DOP_N + 1]``, ``K[DOP_N + 2]``)."""
    n = y.size
    for i in range(n):
        K[0, i] = f[i]
    for st in range(1, DOP_N):
        for i in range(n):
            acc = 0.0
            for j in range(st):
                acc += K[j, i] * DOP_A[st, j]
            ytmp[i] = y[i] + acc * h
        slip_rhs(P, EX, s, t + DOP_C[st] * h, ytmp, K[st])
    for i in range(n):
        acc = 0.0
        for j in range(DOP_N):
            acc += K[j, i] * DOP_B[j]
        y_new[i] = y[i] + h * acc
    slip_rhs(P, EX, s, t + h, y_new, f_new)
    for i in range(n):
        K[DOP_N, i] = f_new[i]
    for i in range(n):
        e5 = 0.0
        e3 = 0.0
        for j in range(DOP_N + 1):
            e5 += K[j, i] * DOP_E5[j]
            e3 += K[j, i] * DOP_E3[j]
        K[DOP_N + 1, i] = e5
        K[DOP_N + 2, i] = e3


@njit(cache=True)
def dop_run(P, EX, s, t0, y0, t1, rtol, atol, stop, max_steps, y_out, t_prev, y_prev):
    """Integrate the scaled slip state from ``t0`` to ``t1`` by DOP853 as
    ``solve_ivp(method="DOP853")`` steps; with ``stop``, until a step ends with
    ``s v <= 0`` (after ``t0``). Returns (status, t reached, steps, stopped); ``y_out`` the
    state there, ``t_prev[0]``/``y_prev`` the step before (``t0``/``y0`` for one step).
    Steps are counted as the reference's solout calls (the start point included)."""
    n = y0.size
    K = np.empty((DOP_N + 3, n))
    y = y0.copy()
    f = np.empty(n)
    y_new = np.empty(n)
    f_new = np.empty(n)
    ytmp = np.empty(n)
    slip_rhs(P, EX, s, t0, y, f)
    t = t0
    t_prev[0] = t0
    y_prev[:] = y0
    steps = 1
    if t1 == t0:
        y_out[:] = y
        return OK, t, steps, False
    h_abs = dop_first_step(P, EX, s, t0, y, f, t1, rtol, atol)
    exponent = -1.0 / (DOP_ORDER + 1)
    while True:
        min_step = 10 * abs(np.nextafter(t, np.inf) - t)
        if h_abs < min_step:
            h_abs = min_step
        accepted = False
        rejected = False
        while not accepted:
            if h_abs < min_step:
                y_out[:] = y
                return ERR_STIFF, t, steps, False
            t_new = t + h_abs
            if t_new - t1 > 0:
                t_new = t1
            h = t_new - t
            h_abs = abs(h)
            dop_step(P, EX, s, t, y, f, h, K, y_new, f_new, ytmp)
            e5n = 0.0
            e3n = 0.0
            for i in range(n):
                sc = atol + max(abs(y[i]), abs(y_new[i])) * rtol
                a = K[DOP_N + 1, i] / sc
                b = K[DOP_N + 2, i] / sc
                e5n += a * a
                e3n += b * b
            if e5n == 0 and e3n == 0:
                err = 0.0
            else:
                err = h_abs * e5n / math.sqrt((e5n + 0.01 * e3n) * n)
            if err < 1:
                if err == 0:
                    factor = DOP_MAX_FACTOR
                else:
                    factor = min(DOP_MAX_FACTOR, DOP_SAFETY * err**exponent)
                if rejected:
                    factor = min(1.0, factor)
                h_abs *= factor
                accepted = True
            elif err != err:  # NaN: the state overflowed
                y_out[:] = y_new
                return ERR_NONFINITE, t, steps, False
            else:
                h_abs *= max(DOP_MIN_FACTOR, DOP_SAFETY * err**exponent)
                rejected = True
        t_prev[0] = t
        y_prev[:] = y
        t = t_new
        for i in range(n):
            y[i] = y_new[i]
            f[i] = f_new[i]
        steps += 1
        if stop and s * y[1] <= 0:
            y_out[:] = y
            return OK, t, steps, True
        if steps > max_steps:
            y_out[:] = y
            return ERR_STIFF, t, steps, False
        if t == t1:
            y_out[:] = y
            return OK, t, steps, False


@njit(cache=True)
def _scaled(P, y, out):
    out[0], out[1] = y[0] / P[I_XS], y[1] / P[I_V0]
    out[2], out[3], out[4] = y[2] / P[I_ES], y[3] / P[I_ES], y[4] / P[I_ES]
    out[5] = y[5]


@njit(cache=True)
def _physical(P, y, out):
    out[0], out[1] = y[0] * P[I_XS], y[1] * P[I_V0]
    out[2], out[3], out[4] = y[2] * P[I_ES], y[3] * P[I_ES], y[4] * P[I_ES]
    out[5] = y[5]


@njit(cache=True)
def state_from(P, EX, s, t_a, y_a, t_b, max_steps, out):
    """The physical slip state at ``t_b`` from ``y_a`` at ``t_a`` (a fresh DOP853 run,
    as the reference's ``NumericSlip._state_from``); returns the status."""
    if t_b == t_a:
        out[:] = y_a
        return OK
    ya = np.empty(6)
    _scaled(P, y_a, ya)
    yb = np.empty(6)
    tp = np.empty(1)
    yp = np.empty(6)
    st, _, _, _ = dop_run(P, EX, s, t_a, ya, t_b, P[I_RTOL], P[I_RTOL], FALSE, max_steps, yb, tp, yp)
    _physical(P, yb, out)
    return st


@njit(cache=True)
def slip_dv_dt(P, EX, s, t, y):
    """Physical dv/dt of the physical slip state ``y``."""
    ys = np.empty(6)
    _scaled(P, y, ys)
    out = np.empty(6)
    slip_rhs(P, EX, s, t, ys, out)
    return out[1] * P[I_V0]


@njit(cache=True)
def _g_numeric(P, EX, TR, s, t):
    y = np.empty(6)
    st = state_from(P, EX, s, TR[0], TR[1:7], t, int(TR[7]), y)
    if st != OK:
        TR[8] = st
    TR[9] = t
    TR[10:16] = y
    return s * y[1]


@njit(cache=True)
def _dg_numeric(P, EX, TR, s, t):
    if TR[9] != t:
        _g_numeric(P, EX, TR, s, t)
    return s * slip_dv_dt(P, EX, s, t, TR[10:16])


@njit(cache=True)
def hermite_root(g0, d0, g1, d1):
    """:func:`fdlab.simulation.phases._hermite_root`."""
    u = g0 / (g0 - g1)
    for _ in range(8):
        h00, h10 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u
        h01, h11 = -2 * u**3 + 3 * u**2, u**3 - u**2
        p = h00 * g0 + h10 * d0 + h01 * g1 + h11 * d1
        dp = ((6 * u**2 - 6 * u) * g0 + (3 * u**2 - 4 * u + 1) * d0 + (6 * u - 6 * u**2) * g1
              + (3 * u**2 - 2 * u) * d1)
        if dp == 0:
            break
        u_new = u - p / dp
        if not 0.0 < u_new < 1.0:
            break
        if abs(u_new - u) < 1e-15:
            u = u_new
            break
        u = u_new
    return min(max(u, 1e-12), 1 - 1e-12)


@njit(cache=True)
def numeric_slip(P, EX, s, t0, x0, v0, t_end, max_steps, xtol, y_end):
    """:meth:`fdlab.simulation.phases.NumericSlip.run`: (status, stopped, t_end, steps);
    the physical end state (energies and exponent of the phase) in ``y_end``."""
    max_steps = max(int(max_steps), 1)
    rtol = P[I_RTOL]
    y0p = np.array([x0, v0, 0.0, 0.0, 0.0, 0.0])
    y0 = np.empty(6)
    _scaled(P, y0p, y0)
    ys = np.empty(6)
    tp = np.empty(1)
    yp = np.empty(6)
    st, t_last, steps, crossed = dop_run(P, EX, s, t0, y0, t_end, rtol, rtol, TRUE, max_steps, ys, tp, yp)
    if st != OK:
        return st, False, t0, steps
    if not crossed:
        _physical(P, ys, y_end)
        return OK, False, t_end, steps
    y_last = np.empty(6)
    _physical(P, ys, y_last)
    t_prev = tp[0]
    y_prev = np.empty(6)
    _physical(P, yp, y_prev)
    if t_prev == t0:
        # the first step crossed: a point after t0 still moving in the direction s
        found = False
        for kk in range(1, 60):
            tk = t0 + (t_last - t0) * 2.0 ** (-kk)
            if tk <= t0:
                break
            yk = np.empty(6)
            st = state_from(P, EX, s, t0, y0p, tk, max_steps, yk)
            if st != OK:
                return st, False, t0, steps
            if s * yk[1] > 0:
                t_prev = tk
                y_prev[:] = yk
                found = True
                break
        if not found:  # no motion away from v = 0 at all
            y_end[:] = y0p
            return OK, True, t0, steps
    TR = np.zeros(16)
    TR[0] = t_prev
    TR[1:7] = y_prev
    TR[7] = max_steps
    TR[9] = np.nan
    h = t_last - t_prev
    start = hermite_root(s * y_prev[1], s * slip_dv_dt(P, EX, s, t_prev, y_prev) * h,
                         s * y_last[1], s * slip_dv_dt(P, EX, s, t_last, y_last) * h)
    tc = newton_bracketed(2, P, EX, TR, s, t_prev, t_last, xtol, t_prev + h * start, TRUE)
    if TR[8] != 0.0:
        return int(TR[8]), False, t0, steps
    if TR[9] != tc:
        _g_numeric(P, EX, TR, s, tc)
        if TR[8] != 0.0:
            return int(TR[8]), False, t0, steps
    y_end[:] = TR[10:16]
    y_end[1] = 0.0
    return OK, True, tc, steps


# --------------------------------------------------------------------------- period map


@njit(cache=True)
def _record(PH, slot, i, kind, t0, t1, d, x, v):
    PH[slot, i, C_KIND] = kind
    PH[slot, i, C_T0] = t0
    PH[slot, i, C_T1] = t1
    PH[slot, i, C_DIR] = d
    PH[slot, i, C_X] = x
    PH[slot, i, C_V] = v


@njit(cache=True)
def integrate(P, EX, PH, NPH, slot, t0, x0, v0, t1, WK):
    """:func:`fdlab.simulation.event_driven.integrate` (keep=True, with the sensitivity
    ``dv1/dv0`` for scenes without spring): (status, x1, v1, sens, sens_defined).
    The phases go to ``PH[slot]``, their number to ``NPH[slot]``. ``WK``: work rows of
    :data:`N_WORK` values (the caller's, so that a period map allocates nothing)."""
    TR, ts, gs, YN = WK[0], WK[1], WK[2], WK[3, :6]
    numeric = P[I_NUMERIC] != 0.0
    # the DOP853 step budget of the numerical slip phases over [t0, t1]
    steps_left = int(P[I_STEPS] * max(1.0, (t1 - t0) / P[I_T]))
    k, Fs, Fd, m, c = P[I_K], P[I_FS], P[I_FD], P[I_M], P[I_C]
    h, xtol, T = P[I_H], P[I_XTOL], P[I_T]
    neutral = P[I_NEUTRAL] != 0.0
    t, x, v = t0, x0, v0
    sens = 1.0
    sens_ok = True
    n = 0
    nph = 0
    max_n = MAX_PHASES * max(1, int(math.ceil((t1 - t0) / T)))
    while t < t1:
        n += 1
        if n > max_n or nph + 2 > PH.shape[1]:
            NPH[slot] = nph
            return ERR_PHASES, x, v, sens, sens_ok
        if v == 0.0:
            xs = x
            applied = force_at(P, EX, t) - k * xs
            if abs(applied) <= Fs:
                sens = 0.0
                sens_ok = True
                TR[0], TR[1] = Fs, k * xs
                found, t_break = first_nonpositive(0, P, EX, TR, 0.0, t, t1, h, xtol, ts, gs)
                if not found:
                    _record(PH, slot, nph, 0.0, t, t1, 0.0, xs, 0.0)
                    nph += 1
                    NPH[slot] = nph
                    return OK, xs, 0.0, sens, sens_ok
                if t_break > t:
                    _record(PH, slot, nph, 0.0, t, t_break, 0.0, xs, 0.0)
                    nph += 1
                t = t_break
                applied = force_at(P, EX, t) - k * xs
            elif sens_ok and sens != 0.0 and nph > 0:
                s_old = PH[slot, nph - 1, C_DIR]
                a_minus = applied - s_old * Fd
                if a_minus == 0:
                    sens_ok = False
                else:
                    sens = sens * (applied + s_old * Fd) / a_minus
            direction = 1.0 if applied > 0 else -1.0
        else:
            direction = 1.0 if v > 0 else -1.0
        if numeric:
            if steps_left <= 0:
                NPH[slot] = nph
                return ERR_STIFF, x, v, sens, sens_ok
            st, found, t_end, steps = numeric_slip(P, EX, direction, t, x, v, t1, steps_left, xtol, YN)
            if st != OK:
                NPH[slot] = nph
                return st, x, v, sens, sens_ok
            steps_left -= steps
            _record(PH, slot, nph, 1.0, t, t_end, direction, x, v)
            PH[slot, nph, C_E], PH[slot, nph, C_W], PH[slot, nph, C_CE] = YN[2], YN[3], YN[4]
            PH[slot, nph, C_EXPO] = YN[5]
            x1, v1 = YN[0], YN[1]
            expo = YN[5]
        else:
            traj_init(P, EX, TR, t, x, v, direction * Fd)
            found, t_end = first_nonpositive(1, P, EX, TR, direction, t, t1, h, xtol, ts, gs)
            if not found:
                t_end = t1
            x1, v1 = traj_state(P, EX, TR, t_end)
            _record(PH, slot, nph, 1.0, t, t_end, direction, x, v)
            expo = c * (t_end - t)
        nph += 1
        x = x1
        v = 0.0 if found else v1
        if not (math.isfinite(x) and math.isfinite(v)):
            NPH[slot] = nph
            return ERR_NONFINITE, x, v, sens, sens_ok
        if neutral and sens_ok and sens != 0.0:
            sens *= math.exp(-expo / m)
        t = t_end
    NPH[slot] = nph
    return OK, x, v, sens, sens_ok


# --------------------------------------------------------------------------- shooting
# the shooting state: z (1 or 2 components: v, or x and v with a spring)


@njit(cache=True)
def _pmap(P, EX, PH, NPH, XE, WK, slot, full0, z, t_end, sign, out):
    """``z -> sign * state(t_end)`` on the shooting components; (status, M defined, M00)."""
    neutral = P[I_NEUTRAL] != 0.0
    if neutral:
        x0, v0 = full0[0], z[0]
    else:
        x0, v0 = z[0], z[1]
    st, x1, v1, sens, sens_ok = integrate(P, EX, PH, NPH, slot, 0.0, x0, v0, t_end, WK)
    XE[slot, 0], XE[slot, 1] = x1, v1
    if neutral:
        out[0] = sign * v1
        return st, sens_ok, sign * sens
    out[0], out[1] = sign * x1, sign * v1
    return st, False, 0.0


@njit(cache=True)
def _resid(a, b, scale):
    """``max |a - b| / scale``, NaN where any component is not finite (numpy's max)."""
    r = 0.0
    for i in range(a.size):
        d = abs(a[i] - b[i]) / scale[i]
        if d != d:
            return np.nan
        if d > r:
            r = d
    return r


@njit(cache=True)
def _spectral_radius(M, n):
    if n == 1:
        return abs(M[0, 0])
    tr = M[0, 0] + M[1, 1]
    det = M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0]
    disc = 0.25 * tr * tr - det
    if disc >= 0:
        sq = math.sqrt(disc)
        return max(abs(0.5 * tr + sq), abs(0.5 * tr - sq))
    return math.sqrt(det)


@njit(cache=True)
def _newton_step(M, r, n, step):
    if n == 1:
        a = 1.0 - M[0, 0]
        step[0] = r[0] / a if a != 0.0 else r[0]
        if not math.isfinite(step[0]):
            step[0] = r[0]
        return
    a11, a12, a21, a22 = 1.0 - M[0, 0], -M[0, 1], -M[1, 0], 1.0 - M[1, 1]
    det = a11 * a22 - a12 * a21
    # 2-norm condition number from the singular values of the 2 x 2 matrix
    S = a11 * a11 + a12 * a12 + a21 * a21 + a22 * a22
    root = math.sqrt(max(S * S - 4.0 * det * det, 0.0))
    s_min2 = 0.5 * (S - root)
    s_max2 = 0.5 * (S + root)
    cond = math.sqrt(s_max2 / s_min2) if s_min2 > 0 else np.inf
    if det == 0.0:
        step[0], step[1] = r[0], r[1]
        return
    s0 = (a22 * r[0] - a12 * r[1]) / det
    s1 = (a11 * r[1] - a21 * r[0]) / det
    if not (math.isfinite(s0) and math.isfinite(s1)) or cond > 1e12:
        step[0], step[1] = r[0], r[1]
    else:
        step[0], step[1] = s0, s1


@njit(cache=True)
def _monodromy(P, EX, PH, NPH, XE, WK, full0, z, Pz, scale, n, fd_step, t_end, sign, M):
    zp, out = WK[14, :n], WK[15, :n]
    for j in range(n):
        hh = fd_step * scale[j]
        for i in range(n):
            zp[i] = z[i]
        zp[j] += hh
        st, _, _ = _pmap(P, EX, PH, NPH, XE, WK, SLOT_FD, full0, zp, t_end, sign, out)
        if st != OK:
            return st
        for i in range(n):
            M[i, j] = (out[i] - Pz[i]) / hh
    return OK


@njit(cache=True)
def shoot(P, EX, PH, NPH, XE, WK, full0, z0, scale, n, tol, max_iter, fd_step, t_end, sign,
          use_first, slots, res_out, z_out, M_out):
    """:func:`fdlab.simulation.shooting.shoot`. ``slots[0]`` holds the phases of the
    current iterate (with ``use_first`` they are there already, ``z_out``/``M_out``
    holding P(z0) and its monodromy); returns (status, converged, residual, iterations,
    message code). Its vectors are rows 4-9 of ``WK``."""
    z = WK[4, :n]
    for i in range(n):
        z[i] = z0[i]
    Pz = WK[5, :n]
    M = np.zeros((2, 2))
    if use_first:
        for i in range(n):
            Pz[i] = z_out[i]
        M_def = res_out[0] != 0.0
        M[0, 0] = M_out[0, 0]
    else:
        st, M_def, m00 = _pmap(P, EX, PH, NPH, XE, WK, slots[0], full0, z, t_end, sign, Pz)
        if st != OK:
            return st, False, np.inf, 0, MSG_NONFINITE
        M[0, 0] = m00
    r, step, z_new, P_new = WK[6, :n], WK[7, :n], WK[8, :n], WK[9, :n]
    res = np.inf
    for it in range(1, max_iter + 1):
        finite = True
        for i in range(n):
            r[i] = Pz[i] - z[i]
            if not math.isfinite(r[i]):
                finite = False
        if not finite:
            z_out[:n] = z
            M_out[:, :] = 0.0
            return OK, False, np.inf, it, MSG_NONFINITE
        res = _resid(Pz, z, scale)
        if not M_def:
            st = _monodromy(P, EX, PH, NPH, XE, WK, full0, z, Pz, scale, n, fd_step, t_end, sign, M)
            if st != OK:
                return st, False, np.inf, it, MSG_NONFINITE
            M_def = True
        if res <= tol:
            z_out[:n] = z
            M_out[:, :] = M
            return OK, True, res, it, MSG_CONVERGED
        mmax = 0.0
        for i in range(n):
            for j in range(n):
                mmax = max(mmax, abs(M[i, j]))
        newton = mmax >= 1e-12
        if newton:
            _newton_step(M, r, n, step)
            for i in range(n):
                z_new[i] = z[i] + step[i]
        else:
            for i in range(n):
                z_new[i] = Pz[i]
        trial = slots[1]
        st, Mn_def, mn00 = _pmap(P, EX, PH, NPH, XE, WK, trial, full0, z_new, t_end, sign, P_new)
        if st != OK:
            return st, False, np.inf, it, MSG_NONFINITE
        r_new = _resid(P_new, z_new, scale)
        lam = 1.0
        while newton and (not math.isfinite(r_new) or r_new > 2 * res) and lam > 1 / 64:
            lam *= 0.5
            for i in range(n):
                z_new[i] = z[i] + lam * step[i]
            st, Mn_def, mn00 = _pmap(P, EX, PH, NPH, XE, WK, trial, full0, z_new, t_end, sign, P_new)
            if st != OK:
                return st, False, np.inf, it, MSG_NONFINITE
            r_new = _resid(P_new, z_new, scale)
        if not math.isfinite(r_new) or r_new > 2 * res:
            for i in range(n):
                z_new[i] = Pz[i]
            st, Mn_def, mn00 = _pmap(P, EX, PH, NPH, XE, WK, trial, full0, z_new, t_end, sign, P_new)
            if st != OK:
                return st, False, np.inf, it, MSG_NONFINITE
        for i in range(n):
            z[i] = z_new[i]
            Pz[i] = P_new[i]
        M[:, :] = 0.0
        M[0, 0] = mn00
        M_def = Mn_def
        slots[0], slots[1] = slots[1], slots[0]
    res = _resid(Pz, z, scale)
    if not M_def:
        st = _monodromy(P, EX, PH, NPH, XE, WK, full0, z, Pz, scale, n, fd_step, t_end, sign, M)
        if st != OK:
            return st, False, np.inf, max_iter, MSG_NONFINITE
    z_out[:n] = z
    M_out[:, :] = M
    ok = res <= tol
    return OK, ok, res, max_iter, MSG_CONVERGED if ok else MSG_NOCONV


@njit(cache=True)
def shoot_from_start(P, EX, PH, NPH, XE, WK, full0, z0, scale, n, tol, max_iter, fd_step, t_end,
                     sign, z_guess, has_guess, direct, slots, res_out, z_out, M_out):
    """:func:`fdlab.simulation.periodic._shoot_from_start`."""
    if direct:
        return shoot(P, EX, PH, NPH, XE, WK, full0, z_guess, scale, n, tol, max_iter, fd_step, t_end,
                     sign, FALSE, slots, res_out, z_out, M_out)
    first = WK[10, :n]
    st, M_def, m00 = _pmap(P, EX, PH, NPH, XE, WK, slots[0], full0, z0, t_end, sign, first)
    if st != OK:
        return st, False, np.inf, 0, MSG_NONFINITE
    finite = True
    for i in range(n):
        if not math.isfinite(first[i]):
            finite = False
    if finite and _resid(first, z0, scale) <= tol:
        z_out[:n] = first
        res_out[0] = 1.0 if M_def else 0.0
        M_out[:, :] = 0.0
        M_out[0, 0] = m00
        return shoot(P, EX, PH, NPH, XE, WK, full0, z0, scale, n, tol, max_iter, fd_step, t_end,
                     sign, TRUE, slots, res_out, z_out, M_out)
    z1 = z_guess if has_guess else first
    return shoot(P, EX, PH, NPH, XE, WK, full0, z1, scale, n, tol, max_iter, fd_step, t_end,
                 sign, FALSE, slots, res_out, z_out, M_out)


@njit(cache=True)
def solve_from(P, EX, PH, NPH, XE, WK, full0, z_guess, has_guess, direct, use_symmetry, tol,
               max_iter, slots, z_out, M_out):
    """:func:`fdlab.simulation.periodic._solve_from`: (status, converged, residual,
    iterations, message, half_period); the phases of the solution in ``PH[slots[0]]``."""
    neutral = P[I_NEUTRAL] != 0.0
    T = P[I_T]
    n = 1 if neutral else 2
    scale, z0 = WK[11, :n], WK[12, :n]
    if neutral:
        scale[0] = P[I_V0]
        z0[0] = full0[1]
    else:
        scale[0], scale[1] = P[I_V0] / P[I_W0], P[I_V0]
        z0[0], z0[1] = full0[0], full0[1]
    fd_step = 1e-7
    res_out = WK[13, :1]
    res_out[0] = 0.0
    if use_symmetry and P[I_HALFWAVE] != 0.0:
        st, conv, res, it, msg = shoot_from_start(P, EX, PH, NPH, XE, WK, full0, z0, scale, n, 0.5 * tol,
                                                  max_iter, fd_step, 0.5 * T, -1.0, z_guess, has_guess,
                                                  direct, slots, res_out, z_out, M_out)
        if st == OK and conv:
            rho = _spectral_radius(M_out, n)
            if rho < 1.0:
                M2 = np.zeros((2, 2))
                for i in range(n):
                    for j in range(n):
                        acc = 0.0
                        for q in range(n):
                            acc += M_out[i, q] * M_out[q, j]
                        M2[i, j] = acc
                M_out[:, :] = M2
                return OK, True, res * (1.0 + rho), it, MSG_HALF, True
        # a failed half-period map (status != OK: the reference's FdlabConvergenceError)
        # leaves it to the full period
    st, conv, res, it, msg = shoot_from_start(P, EX, PH, NPH, XE, WK, full0, z0, scale, n, tol, max_iter,
                                              fd_step, T, 1.0, z_guess, has_guess, direct, slots,
                                              res_out, z_out, M_out)
    return st, conv, res, it, msg, False


# --------------------------------------------------------------------------- finishing


@njit(cache=True)
def _gl_pieces(P, t_start, t_end):
    """:attr:`fdlab.simulation.phases.Phase.smooth_pieces` of a closed-form slip phase."""
    piece = 16.0 * P[I_H]
    dur = t_end - t_start
    n = max(1, int(math.ceil(dur / piece))) if math.isfinite(piece) else 1
    base = np.empty(n + 1)
    for i in range(n + 1):
        base[i] = t_start + (t_end - t_start) / n * float(i)
    base[n] = t_end
    tr = P[I_TRANSIENT]
    if 0.0 < tr < base[1] - base[0]:
        k = int(math.ceil(math.log2((base[1] - base[0]) / tr)))
        out = np.empty(n + 1 + k)
        out[0] = base[0]
        cnt = 1
        for j in range(k):
            g = t_start + tr * 2.0 ** j
            if g < base[1] and g > out[cnt - 1]:
                out[cnt] = g
                cnt += 1
        for i in range(1, n + 1):
            if base[i] > out[cnt - 1]:
                out[cnt] = base[i]
                cnt += 1
        return out[:cnt]
    return base


@njit(cache=True)
def energies(P, EX, GL, PH, slot, nph):
    """E_d, W_in and E_damper of the phases (:func:`fdlab.simulation.periodic._phase_energies`)."""
    TR = np.empty(16)
    E = W = C = 0.0
    Fd, c = P[I_FD], P[I_C]
    for i in range(nph):
        if PH[slot, i, C_KIND] != 1.0:
            continue
        t0, t1 = PH[slot, i, C_T0], PH[slot, i, C_T1]
        if t1 - t0 <= 0:
            continue
        if P[I_NUMERIC] != 0.0:  # integrated with the phase
            E += PH[slot, i, C_E]
            W += PH[slot, i, C_W]
            C += PH[slot, i, C_CE]
            continue
        d = PH[slot, i, C_DIR]
        x0, v0 = PH[slot, i, C_X], PH[slot, i, C_V]
        if P[I_FREE] != 0.0:  # FreeMassSlip.energies: the input work in closed form
            force = d * Fd
            tau = t1 - t0
            I1 = integral_at(P, EX, t0, t1)
            J1 = double_integral_at(P, EX, t0, t1)
            m = P[I_M]
            x_end = x0 + v0 * tau + (J1 - 0.5 * force * tau * tau) / m
            E += Fd * abs(x_end - x0)
            W += v0 * I1 + I1 * I1 / (2.0 * m) - force * (tau * I1 - J1) / m
            continue
        traj_init(P, EX, TR, t0, x0, v0, d * Fd)
        x_end = traj_state(P, EX, TR, t1)[0]
        E += Fd * abs(x_end - x0)
        bp = _gl_pieces(P, t0, t1)
        w_acc = 0.0
        c_acc = 0.0
        for q in range(bp.size - 1):
            mid, half = 0.5 * (bp[q] + bp[q + 1]), 0.5 * (bp[q + 1] - bp[q])
            for j in range(GL.shape[1]):
                tt = mid + half * GL[0, j]
                wt = half * GL[1, j]
                if c != 0.0:
                    vv = traj_state(P, EX, TR, tt)[1]
                    c_acc += wt * (c * vv * vv)
                    w_acc += wt * (force_at(P, EX, tt) * vv)
                else:
                    w_acc += wt * (force_at(P, EX, tt) * traj_velocity(P, EX, TR, tt))
        W += w_acc
        C += c_acc
    return E, W, C


@njit(cache=True, inline="always")
def _period_phase(PH, slot, nph, i, col):
    """Column ``col`` of the record of phase ``i`` of the period: ``i >= nph`` is the
    mirrored half wave's, recorded as phase ``i - nph`` (its direction and start time
    the caller mirrors)."""
    return PH[slot, i if i < nph else i - nph, col]


@njit(cache=True, inline="always")
def _phase_dir(PH, slot, nph, i):
    """Direction of phase ``i`` of the period (``i >= nph``: the mirrored half wave)."""
    d = _period_phase(PH, slot, nph, i, C_DIR)
    return d if i < nph else -d


@njit(cache=True, inline="always")
def _is_upward_start(PH, slot, nph, i, m):
    """Whether phase ``i`` of the ``m`` phases of the period is a slip in +1 after a
    phase that was not (the velocity crossing zero upwards)."""
    kind = _period_phase(PH, slot, nph, i, C_KIND)
    prev = _phase_dir(PH, slot, nph, i - 1 if i > 0 else m - 1)
    return kind == 1.0 and _phase_dir(PH, slot, nph, i) == 1.0 and prev != 1.0


@njit(cache=True)
def event_phase_lag(P, TF, PH, slot, nph, mirror):
    """:meth:`fdlab.simulation.periodic.PeriodicSolution._event_phase_lag`, with two
    work arrays (the velocity's upward crossings, the lags)."""
    T = P[I_T]
    m = 2 * nph if mirror else nph
    cnt = 0
    for i in range(m):  # first pass: the number of upward crossings
        if _is_upward_start(PH, slot, nph, i, m):
            cnt += 1
    if cnt == 0 or TF.size == 0:
        return np.nan
    tv2 = np.empty(2 * cnt)  # the crossings, sorted, then the same one period later
    c = 0
    for i in range(m):
        if _is_upward_start(PH, slot, nph, i, m):
            t0 = _period_phase(PH, slot, nph, i, C_T0)
            tv2[c] = t0 if i < nph else t0 + 0.5 * T
            c += 1
    tv2[:cnt].sort()
    for i in range(cnt):
        tv2[cnt + i] = tv2[i] + T
    lags = np.empty(TF.size)
    for j in range(TF.size):
        t = TF[j]
        k = np.searchsorted(tv2, t)  # bisect_left
        lags[j] = (tv2[k] - t) % T  # Python's float modulo (numba keeps its semantics)
    lags.sort()
    q = lags.size
    med = lags[q // 2] if q % 2 == 1 else 0.5 * (lags[q // 2 - 1] + lags[q // 2])
    return 2 * math.pi * med / T


@njit(cache=True)
def finish(P, EX, TF, GL, PH, XE, slot, NPH, full0, half, R):
    """Energies, stick fraction, drift, mirror and phase lag of the solution in ``PH[slot]``."""
    T = P[I_T]
    nph = NPH[slot]
    E, W, C = energies(P, EX, GL, PH, slot, nph)
    stick = 0.0
    for i in range(nph):
        if PH[slot, i, C_KIND] == 0.0:
            stick += PH[slot, i, C_T1] - PH[slot, i, C_T0]
    frac = stick / T
    x1 = XE[slot, 0]
    drift = x1 - full0[0]
    mirror = np.nan
    if half:
        E, W, C, frac, drift = 2 * E, 2 * W, 2 * C, 2 * frac, 0.0
        mirror = full0[0] + x1
    R[R_E], R[R_W], R[R_C], R[R_DRIFT], R[R_FRAC], R[R_MIRROR] = E, W, C, drift, frac, mirror
    R[R_NPH] = nph
    if frac >= 1 - 1e-12:
        R[R_LAG] = np.nan
    else:
        R[R_LAG] = event_phase_lag(P, TF, PH, slot, nph, half)


@njit(cache=True)
def solve_level(P, EX, TF, GL, PH, full0, z_guess, has_guess, direct, use_symmetry, tol,
                max_iter, R):
    """One periodic solution (shooting and finishing) into the result vector ``R``;
    returns the slot of ``PH`` that holds its phases."""
    return solve_level_in(P, EX, TF, GL, PH, full0, z_guess, has_guess, direct, use_symmetry,
                          tol, max_iter, R, work_buffers())


@njit(cache=True)
def work_buffers():
    """The buffers of :func:`solve_level_in`: (NPH, XE, WK, slots, z_out, M_out); a curve
    allocates them once, not per level."""
    return (np.zeros(3, dtype=np.int64), np.zeros((3, 2)), np.zeros((N_WORK_ROWS, N_WORK)),
            np.array([0, 1], dtype=np.int64), np.zeros(2), np.zeros((2, 2)))


@njit(cache=True)
def solve_level_in(P, EX, TF, GL, PH, full0, z_guess, has_guess, direct, use_symmetry, tol,
                   max_iter, R, buffers):
    """:func:`solve_level` in the caller's :func:`work_buffers`."""
    NPH, XE, WK, slots, z_out, M_out = buffers
    NPH[:] = 0
    XE[:, :] = 0.0
    slots[0], slots[1] = 0, 1
    z_out[:] = 0.0
    M_out[:, :] = 0.0
    st, conv, res, it, msg, half = solve_from(P, EX, PH, NPH, XE, WK, full0, z_guess, has_guess, direct,
                                              use_symmetry, tol, max_iter, slots, z_out, M_out)
    R[R_STATUS] = st
    if st != OK:
        return slots[0]
    neutral = P[I_NEUTRAL] != 0.0
    n = 1 if neutral else 2
    if neutral:
        R[R_X0], R[R_V0] = full0[0], z_out[0]
    else:
        R[R_X0], R[R_V0] = z_out[0], z_out[1]
    R[R_CONV] = 1.0 if conv else 0.0
    R[R_RES], R[R_IT], R[R_MSG], R[R_HALF] = res, it, msg, 1.0 if half else 0.0
    R[R_M00], R[R_M01], R[R_M10], R[R_M11] = M_out[0, 0], M_out[0, 1], M_out[1, 0], M_out[1, 1]
    R[R_FLOQ] = _spectral_radius(M_out, n)
    full = WK[16, :2]
    full[0], full[1] = R[R_X0], R[R_V0]
    finish(P, EX, TF, GL, PH, XE, slots[0], NPH, full, half, R)
    return slots[0]


@njit(cache=True)
def solve_curve(PS, EX, TF, GL, fr, monotone, continuation, use_symmetry, tol, max_iter,
                energy_tol, start_limit, RS):
    """:func:`fdlab.simulation.curve.energy_curve` over the levels of one scene family:
    ``PS[i]`` the scene scalars at level ``fr[i]``, rows ``RS[i]`` the results. With
    ``continuation`` and a ``monotone`` law Newton starts from the state extrapolated
    from the preceding continuous-sliding levels (as the reference does)."""
    PH = np.empty((3, CAP, N_COL))
    full0 = np.zeros(2)
    run_f = np.empty(3)
    run_z = np.empty((3, 2))
    n_run = 0
    buffers = work_buffers()
    guess = np.zeros(2)
    zg1, zg2 = np.zeros(1), np.zeros(2)
    for i in range(fr.size):
        P = PS[i]
        f = fr[i]
        guess[0], guess[1] = 0.0, 0.0
        has_guess = False
        if continuation and monotone[i] and n_run > 0:
            new = True
            for q in range(n_run):
                if run_f[q] == f:
                    new = False
            if new:
                # Lagrange through the last (up to) three levels' states
                for q in range(n_run):
                    w = 1.0
                    for r in range(n_run):
                        if r != q:
                            w *= (f - run_f[r]) / (run_f[q] - run_f[r])
                    guess[0] = guess[0] + w * run_z[q, 0]
                    guess[1] = guess[1] + w * run_z[q, 1]
                has_guess = True
        R = RS[i]
        if has_guess:
            scale_x, scale_v = P[I_V0] / P[I_W0], P[I_V0]
            if not (abs(guess[0]) <= start_limit * scale_x and abs(guess[1]) <= start_limit * scale_v):
                R[R_STATUS] = ERR_NONFINITE  # the reference refuses such a start: leave it to it
                n_run = 0
                continue
        neutral = P[I_NEUTRAL] != 0.0
        if neutral:
            zg1[0] = guess[1]
            zg = zg1
        else:
            zg2[0], zg2[1] = guess[0], guess[1]
            zg = zg2
        solve_level_in(P, EX, TF, GL, PH, full0, zg, has_guess, has_guess and monotone[i],
                       use_symmetry, tol, max_iter, R, buffers)
        if R[R_STATUS] != OK:
            n_run = 0
            continue
        # the energy check of fdlab.simulation.periodic._check_energy
        if R[R_CONV] != 0.0:
            ref = max(abs(R[R_W]), 1e-3 * P[I_F0] * P[I_V0] * P[I_T])
            mismatch = (R[R_W] - R[R_E] - R[R_C]) / ref
            if not (math.isfinite(R[R_E]) and abs(mismatch) <= energy_tol):
                R[R_CONV] = 0.0
        if R[R_CONV] != 0.0 and R[R_FRAC] <= 0.0:
            if n_run == 3:
                for q in range(2):
                    run_f[q] = run_f[q + 1]
                    run_z[q, 0], run_z[q, 1] = run_z[q + 1, 0], run_z[q + 1, 1]
                n_run = 2
            run_f[n_run] = f
            run_z[n_run, 0], run_z[n_run, 1] = R[R_X0], R[R_V0]
            n_run += 1
        else:
            n_run = 0
