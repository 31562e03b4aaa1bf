"""Smooth random scalar/vector fields over the floor plane (random Fourier features).

A field with squared-exponential covariance ``sd^2 exp(-|d|^2 / (2 l^2))`` is
approximated by ``sd sqrt(2/K) sum_k a_k cos(w_k . p + b_k)`` with ``w_k ~ N(0, I/l^2)``,
``b_k ~ U(0, 2 pi)`` and ``a_k ~ N(0, 1)`` (Rahimi & Recht 2007). Evaluation is one
matrix product, so a 10-minute walk at 100 Hz costs a few tens of milliseconds, and the
field is a fixed function of position: revisits see the same value.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["RandomField", "random_field"]


@dataclass(frozen=True)
class RandomField:
    """A fixed smooth random field ``R^2 -> R^c``.

    Attributes
    ----------
    w : (2, K) float, rad/m
    b : (K,) float, rad
    a : (K, c) float, output units (already scaled by ``sd sqrt(2/K)``)
    """

    w: np.ndarray
    b: np.ndarray
    a: np.ndarray

    def __call__(self, xy: np.ndarray, chunk: int = 20000) -> np.ndarray:
        """Evaluate at points ``xy`` (n, 2) m; returns (n, c)."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        out = np.empty((xy.shape[0], self.a.shape[1]))
        for i in range(0, xy.shape[0], chunk):
            ph = xy[i : i + chunk] @ self.w
            ph += self.b
            out[i : i + chunk] = np.cos(ph, out=ph) @ self.a
        return out


def random_field(
    rng: np.random.Generator, sd: float, corr_len_m: float, n_out: int = 1, n_features: int = 64
) -> RandomField:
    """Draw a field with per-output standard deviation ``sd`` and correlation length ``corr_len_m``.

    Parameters
    ----------
    rng : np.random.Generator
    sd : float
        Marginal standard deviation of each output component.
    corr_len_m : float
        Length scale ``l`` of the squared-exponential covariance, m.
    n_out : int
        Number of independent output components ``c``.
    n_features : int
        Number of Fourier features ``K``.
    """
    w = rng.normal(0.0, 1.0 / corr_len_m, size=(2, n_features))
    b = rng.uniform(0.0, 2 * np.pi, size=n_features)
    a = rng.normal(0.0, 1.0, size=(n_features, n_out)) * sd * np.sqrt(2.0 / n_features)
    return RandomField(w=w, b=b, a=a)
