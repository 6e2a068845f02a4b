"""Mode wavenumbers and exact evaluation of the paper's mode sums.

Every result of the paper is a sum over the pinned-end sine modes
``y(x) = sum_n u_n sin(z_n x)`` with ``z_n = n pi / L0`` (Eq. z-n).  The
summands are positive and, beyond the first few modes, decreasing and convex
in ``n`` (they are rational functions of ``z_n^2`` falling as a power law).
For such a summand ``g`` the tail after ``N`` terms is bracketed by two
integrals (trapezoid and midpoint rules are one-sided for convex functions):

    int_N^inf g(n) dn - g(N)/2  <=  sum_{n>N} g(n)  <=  int_{N+1/2}^inf g(n) dn ,

so ``sum_positive_series`` returns the partial sum plus the midpoint of this
bracket, and half its width (plus the quadrature error) as a rigorous bound
on the truncation error.  The bracket width is ``O(|g'(N)|)``, i.e. for a
summand ``~ n^-p`` the relative error is ``O(N^-p)``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import integrate

__all__ = ["SeriesResult", "mode_wavenumber", "sum_positive_series", "sum_modes"]


def mode_wavenumber(n, L0):
    """Wavenumber of the n-th pinned-end sine mode, ``z_n = n pi / L0`` (Eq. z-n).

    ``n`` may be an integer or an array (vectorised); ``L0`` in µm, result in 1/µm.
    """
    return np.pi * np.asarray(n, dtype=float) / L0


@dataclass(frozen=True)
class SeriesResult:
    """Value of an infinite series with a bound on its truncation error.

    Attributes:
        value: best estimate of the full (infinite) sum.
        error_bound: ``|value - exact| <= error_bound`` (given the summand is
            positive, decreasing and convex beyond ``n_terms``).
        n_terms: number of explicitly summed terms.
    """

    value: float
    error_bound: float
    n_terms: int

    def __float__(self) -> float:
        return float(self.value)


def sum_positive_series(
    term: Callable[[np.ndarray], np.ndarray],
    n_terms: int = 4096,
    start: int = 1,
) -> SeriesResult:
    """Sum ``term(n)`` for ``n = start, start+1, ...`` to infinity with an error bound.

    ``term`` must accept a float array of (integer-valued) ``n`` and, for real
    ``n >= start + n_terms - 1``, be positive, decreasing and convex (true for
    all summands in this package).  The first ``n_terms`` terms are summed
    explicitly; the tail is bracketed by the midpoint / trapezoid integrals
    (see module docstring) and its midpoint is added.
    """
    if n_terms < 1:
        raise ValueError(f"n_terms: must be >= 1 (got {n_terms})")
    n = np.arange(start, start + n_terms, dtype=float)
    values = np.asarray(term(n), dtype=float)
    partial = float(np.sum(values))
    N = float(n[-1])
    g_N = float(values[-1])

    def g_scalar(x: float) -> float:
        return float(np.asarray(term(np.array([x])), dtype=float)[0])

    if g_N == 0.0:
        return SeriesResult(partial, 0.0, n_terms)

    # int_a^inf g(n) dn, substituted n = a / t so the interval is finite.
    def tail_integral(a: float) -> tuple[float, float]:
        val, err = integrate.quad(
            lambda t: g_scalar(a / t) * a / t**2 if t > 0 else 0.0,
            0.0,
            1.0,
            epsabs=0.0,
            epsrel=1e-12,
            limit=200,
        )
        return val, err

    i_N, e_N = tail_integral(N)
    # int_{N+1/2}^inf = int_N^inf - int_N^{N+1/2}
    i_half, e_half = integrate.quad(g_scalar, N, N + 0.5, epsabs=0.0, epsrel=1e-13)
    lower = i_N - 0.5 * g_N
    upper = i_N - i_half
    lo, hi = min(lower, upper), max(lower, upper)
    tail = 0.5 * (lo + hi)
    bound = 0.5 * (hi - lo) + e_N + e_half
    return SeriesResult(partial + tail, bound, n_terms)


def sum_modes(term, n_max: int | None = None, n_terms: int = 4096, return_error: bool = False):
    """Sum a mode summand over ``n = 1..n_max`` (finite mode set) or ``1..inf``.

    Args:
        term: vectorised summand ``term(n)`` of float mode indices.
        n_max: ``None`` for the infinite sum (tail-corrected, with error
            bound); an integer for the exact finite sum over ``n = 1..n_max``
            (e.g. the modes a sampler really draws).
        n_terms: explicit terms before the tail estimate (infinite sum only).
        return_error: also return the truncation error bound (0 for finite sums).

    Returns:
        the sum as a float, or ``(value, error_bound)`` if ``return_error``.
    """
    if n_max is not None:
        n = np.arange(1, int(n_max) + 1, dtype=float)
        value = float(np.sum(term(n)))
        return (value, 0.0) if return_error else value
    res = sum_positive_series(term, n_terms=n_terms, start=1)
    return (res.value, res.error_bound) if return_error else res.value
