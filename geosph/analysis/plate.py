"""The oscillating plate against Euler-Bernoulli beam theory: the first
mode's period and shape, and the period of a recorded tip displacement
(its zero crossings)."""
import math

import numpy as np

__all__ = ["BETA_L", "SUPPORTS", "beam_period", "layered_beam_period",
           "mode_shape",
           "zero_crossings", "period_from_displacement", "tip_summary",
           "headline", "column_rotations", "odd_even_index"]



#: beta L of the first bending mode: clamped-free and free-free
BETA_L = {"wall": 1.875, "embedded": 1.875, "free": 4.730}


SUPPORTS = tuple(BETA_L)


def beam_period(length, thickness, E, nu, rho, support="wall",
                plane_strain=True):
    """Euler-Bernoulli first-mode period [s] of a plate ``length`` x
    ``thickness`` (per unit width), with ``E / (1 - nu^2)`` in plane
    strain."""
    Ep = E / (1.0 - nu * nu) if plane_strain else E
    bl = BETA_L[support]
    f = bl * bl / (2.0 * math.pi * length ** 2) * math.sqrt(
        Ep * thickness ** 2 / (12.0 * rho))
    return 1.0 / f


def layered_beam_period(length, layers, support="wall"):
    """The first-mode period [s] of a plate of layers across its
    thickness (``layers``: ``(thickness, E, nu, rho)`` from the top
    down), a composite Euler-Bernoulli beam: ``E'I`` of the transformed
    section about its neutral axis (each layer's ``E / (1 - nu^2)``, its
    own second moment plus the parallel-axis term), over ``rho A``, the
    layers' mass per length.  One layer gives :func:`beam_period`."""
    tops = np.cumsum([0.0] + [t for t, _, _, _ in layers[:-1]])
    mid = np.array([top + 0.5 * l[0] for top, l in zip(tops, layers)])
    h = np.array([l[0] for l in layers])
    ep = np.array([E / (1.0 - nu * nu) for _, E, nu, _ in layers])
    axis = float(np.sum(ep * h * mid) / np.sum(ep * h))
    ei = float(np.sum(ep * (h ** 3 / 12.0 + h * (mid - axis) ** 2)))
    rho_a = float(sum(rho * t for t, _, _, rho in layers))
    bl = BETA_L[support]
    f = bl * bl / (2.0 * math.pi * length ** 2) * math.sqrt(ei / rho_a)
    return 1.0 / f


def mode_shape(x, length, support="wall"):
    """First bending mode at ``x`` (0 at the root, ``length`` at the tip),
    scaled as PySPH's example scales it (about 1 at a clamped plate's tip),
    0 for ``x < 0``."""
    x = np.asarray(x, dtype=float)
    if support == "free":
        bl = BETA_L["free"]
        k = bl / length
        s = (math.cosh(bl) - math.cos(bl)) / (math.sinh(bl) - math.sin(bl))
        phi = (np.cosh(k * x) + np.cos(k * x) -
               s * (np.sinh(k * x) + np.sin(k * x)))
        return 0.5 * phi
    kl = BETA_L["wall"]
    k = kl / length
    m = math.sin(kl) + math.sinh(kl)
    n = math.cos(kl) + math.cosh(kl)
    q = 2.0 * (math.cos(kl) * math.sinh(kl) - math.sin(kl) * math.cosh(kl))
    phi = (m * (np.cos(k * x) - np.cosh(k * x)) -
           n * (np.sin(k * x) - np.sinh(k * x))) / q
    return np.where(x > 0.0, phi, 0.0)


def zero_crossings(t, u):
    """Times at which ``u(t)`` changes sign (linearly interpolated)."""
    t = np.asarray(t, dtype=float)
    u = np.asarray(u, dtype=float)
    s = np.signbit(u)
    i = np.nonzero(s[1:] != s[:-1])[0]
    return t[i] - u[i] * (t[i + 1] - t[i]) / (u[i + 1] - u[i])


def period_from_displacement(t, u):
    """Period of a displacement ``u(t)`` that starts at 0 (t = 0 with the
    initial velocity): twice the mean spacing of its zero crossings, the
    start counted; ``None`` before the first half period.  (The tip's
    velocity carries the higher modes the start excites and crosses zero
    more often than the fundamental does; its displacement does not.)"""
    tc = zero_crossings(t, u)
    if len(tc) < 1:
        return None
    return 2.0 * float(tc[-1]) / len(tc)


def tip_summary(rows, theory):
    """The results of a tip record ``rows`` (``t, v_tip, uy_tip,
    root_slip`` per step) against the beam-theory period ``theory``."""
    rows = np.asarray(rows, dtype=float).reshape(-1, 4)
    period = period_from_displacement(rows[:, 0], rows[:, 2])
    return dict(period_s=period, theory_period_s=theory,
                relative_error=(None if period is None else
                                period / theory - 1.0),
                root_slip_m=float(rows[:, 3].max()) if len(rows) else 0.0,
                tip_amplitude_m=float(np.abs(rows[:, 2]).max())
                if len(rows) else 0.0)


def headline(summary):
    """The run's result in one line: the period against beam theory and
    the root's slip along the wall."""
    period = summary["period_s"]
    return ("period %s s (beam theory %.4g s), root slip %.3g m"
            % ("%.4g" % period if period else "-",
               summary["theory_period_s"], summary["root_slip_m"]))


def column_rotations(plate, dx):
    """The rotation of each column of a plate's particles (``x0`` spaced
    ``dx``, from the root): minus the slope of the displacement ``ux``
    across the thickness (``y0``), a least-squares line per column."""
    col = np.round((plate.x0 - plate.x0.min()) / dx).astype(int)
    out = np.empty(col.max() + 1)
    for k in range(len(out)):
        s = col == k
        y = plate.y0[s] - plate.y0[s].mean()
        out[k] = -np.sum(y * (plate.ux[s] - plate.ux[s].mean())) / \
            np.sum(y * y)
    return out


def odd_even_index(theta):
    """How much a sequence of column rotations alternates from column to
    column: the rms of ``theta_k - (theta_{k-1} + theta_{k+1}) / 2`` over
    the rms of ``theta`` (0 for a smooth bending line; the odd-even
    mode, every second column rotating against the others, raises it)."""
    theta = np.asarray(theta, dtype=float)
    zz = theta[1:-1] - 0.5 * (theta[:-2] + theta[2:])
    rms = float(np.sqrt(np.mean(theta ** 2)))
    return float(np.sqrt(np.mean(zz ** 2))) / rms if rms > 0.0 else 0.0
