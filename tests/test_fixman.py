"""The Fixman potential of the frozen inextensibility constraints (physics/fixman.py).

ln det Z of the tridiagonal bead–rod matrix and its gradient in the nodal rotations,
against a dense determinant and its central differences, for two pinned–roller
filaments with anisotropic drag at random (large) rotations; and the moments'
direction: U_F grows with bending, so the moments flatten a bent chain.
"""

import numpy as np

from fenics_filament.physics.fixman import (
    FixmanChain,
    _mobility_products,
    fixman_moments,
    log_det_and_gradient,
)

N = 20


def _chain():
    x = np.linspace(0.0, 1.0, N + 1)
    coordinates = np.stack([np.tile(x, 2), np.repeat([0.0, 3.0], N + 1)], axis=1)
    fixed_x = np.zeros(2 * N + 2, bool)
    fixed_y = np.zeros(2 * N + 2, bool)
    for first in (0, N + 1):  # pinned left end, roller (y fixed) right end
        fixed_x[first] = fixed_y[first] = fixed_y[first + N] = True
    weight = np.full(2 * N + 2, 1.0 / N)
    weight[[0, N, N + 1, 2 * N + 1]] /= 2
    permutation = np.random.default_rng(3).permutation(2 * N + 2)  # any node numbering
    return FixmanChain.from_nodes(
        coordinates[permutation],
        fixed_x[permutation],
        fixed_y[permutation],
        weight[permutation],
        (1.0, 2.0),
    )


def _dense_log_det(chain, theta):
    phi = 0.5 * (theta[chain.left] + theta[chain.right])
    E = len(phi)
    Z = np.zeros((E, E))
    Z[np.arange(E), np.arange(E)] = (
        _mobility_products(chain, theta, chain.left, phi, phi)[0]
        + _mobility_products(chain, theta, chain.right, phi, phi)[0]
    )
    e = np.flatnonzero(chain.link)
    Z[e, e + 1] = Z[e + 1, e] = -_mobility_products(
        chain, theta, chain.right[e], phi[e], phi[e + 1]
    )[0]
    sign, log_det = np.linalg.slogdet(Z)
    assert sign > 0
    return log_det


def test_log_det_and_gradient_match_the_dense_determinant():
    chain = _chain()
    assert len(chain.left) == 2 * N and np.count_nonzero(~chain.link) == 1
    theta = 0.3 * np.random.default_rng(0).standard_normal(2 * N + 2)
    log_det, grad = log_det_and_gradient(chain, theta)
    assert abs(log_det - _dense_log_det(chain, theta)) < 1e-10 * abs(log_det)
    h = 1e-6
    fd = np.array(
        [
            (_dense_log_det(chain, theta + h * e) - _dense_log_det(chain, theta - h * e)) / (2 * h)
            for e in np.eye(len(theta))
        ]
    )
    assert np.abs(fd - grad).max() < 1e-7 * np.abs(grad).max()


def test_moments_vanish_straight_and_flatten_a_bend():
    chain = _chain()
    kT = 4.0e-3
    assert np.abs(fixman_moments(chain, np.zeros(2 * N + 2), kT)).max() < 1e-15
    # One kinked node: its own moment turns it back (U_F grows with the bend).
    theta = np.zeros(2 * N + 2)
    kink = chain.right[N // 2]
    theta[kink] = 0.2
    assert fixman_moments(chain, theta, kT)[kink] < 0
