"""Displacement fields of tracked cells: rigid rotation (Kabsch) and Fourier modes."""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from activevertex.analysis._input import (
    _axis,
    _is_int,
    _scalar,
    _shaped,
)


@dataclass(frozen=True, eq=False)
class RigidRotation:
    r"""Best-fit rigid motion :math:`\mathbf r' = R(\theta)(\mathbf r - \mathbf c) + \mathbf c'`.

    Attributes
    ----------
    angle : float
        Rotation angle :math:`\theta` [rad], counter-clockwise positive.
    centre_ref, centre_cur : ndarray, shape (2,)
        Centroids :math:`\mathbf c` of the reference and :math:`\mathbf c'` of the current
        points [length].
    """

    angle: float
    centre_ref: np.ndarray
    centre_cur: np.ndarray

    @property
    def matrix(self) -> np.ndarray:
        r"""Rotation matrix :math:`R(\theta)`, shape (2, 2)."""
        c, s = math.cos(self.angle), math.sin(self.angle)
        return np.array([[c, -s], [s, c]])

    def apply(self, points: Any) -> np.ndarray:
        """Map points from the reference frame to the current one, shape (n, 2)."""
        p = _shaped(points, "points", (2,), "(n, 2)", last=2, allow_nan=True)
        return (p - self.centre_ref) @ self.matrix.T + self.centre_cur

    def remove(self, points: Any) -> np.ndarray:
        """Undo the rigid motion: map current points back to the reference frame, shape (n, 2)."""
        p = _shaped(points, "points", (2,), "(n, 2)", last=2, allow_nan=True)
        return (p - self.centre_cur) @ self.matrix + self.centre_ref


def _kabsch(ref: np.ndarray, cur: np.ndarray) -> RigidRotation:
    c_ref, c_cur = ref.mean(axis=0), cur.mean(axis=0)
    a, b = ref - c_ref, cur - c_cur
    cross = np.sum(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])
    dot = np.sum(a * b)
    if cross == 0 and dot == 0:
        raise ValueError("ref: the points are coincident (or cur is), so no rotation is defined")
    return RigidRotation(float(math.atan2(cross, dot)), c_ref, c_cur)


def rigid_rotation(ref: Any, cur: Any) -> RigidRotation:
    r"""Best-fit rotation and translation taking ``ref`` onto ``cur`` (2-D Kabsch/Procrustes).

    Minimises :math:`\sum_i |\mathbf r'_i - R(\theta)(\mathbf r_i - \mathbf c) - \mathbf c'|^2`
    over proper rotations; in 2-D the optimum is closed-form,
    :math:`\theta = \operatorname{atan2}\big(\sum \mathbf a_i \times \mathbf b_i,
    \sum \mathbf a_i \cdot \mathbf b_i\big)` with :math:`\mathbf a, \mathbf b` the
    centred points. Use it to report bulk rotation separately and to remove it
    (:meth:`RigidRotation.remove`) before analysing deformations.

    Parameters
    ----------
    ref, cur : array_like, shape (n, 2)
        The same material points (e.g. tracked cell centres) at two times [length]; rows
        with NaN in either are ignored.

    Returns
    -------
    RigidRotation
    """
    r = _shaped(ref, "ref", (2,), "(n, 2)", last=2, allow_nan=True)
    c = _shaped(cur, "cur", (2,), f"ref.shape = {r.shape}", last=2, allow_nan=True)
    if c.shape != r.shape:
        raise ValueError(f"cur: expected shape ref.shape = {r.shape}, got {c.shape}")
    ok = ~(np.isnan(r).any(axis=1) | np.isnan(c).any(axis=1))
    if ok.sum() < 2:
        raise ValueError("ref: need at least 2 points finite in both ref and cur")
    return _kabsch(r[ok], c[ok])


@dataclass(frozen=True)
class FourierAmplitude:
    r"""One Fourier mode of a displacement component, :math:`u = u_0 + \operatorname{Im}(\hat u\, e^{iky})`.

    Attributes
    ----------
    k : float
        Wavenumber [1/length].
    complex_amplitude : complex
        :math:`\hat u = s + i c` for :math:`u = u_0 + s \sin ky + c \cos ky` [length];
        real and positive for a field in phase with :math:`\sin ky`.
    offset : float
        :math:`u_0` [length].
    rotation : float
        Angle of the rigid rotation removed jointly with the fit [rad] (0 if none).
    rms_residual : float
        Root-mean-square misfit of the component [length].
    """

    k: float
    complex_amplitude: complex
    offset: float
    rotation: float
    rms_residual: float

    @property
    def modulus(self) -> float:
        r""":math:`|\hat u|` [length]."""
        return abs(self.complex_amplitude)

    @property
    def phase(self) -> float:
        r"""Phase of :math:`\hat u` [rad]; :math:`u \propto \sin(ky + \phi)`."""
        return math.atan2(self.complex_amplitude.imag, self.complex_amplitude.real)


def _mode_fit(y: np.ndarray, u: np.ndarray, k: float) -> tuple[np.ndarray, np.ndarray]:
    design = np.column_stack([np.ones_like(y), np.sin(k * y), np.cos(k * y)])
    coef, _, rank, _ = np.linalg.lstsq(design, u, rcond=None)
    if rank < 3:
        raise ValueError("positions: the sample positions do not resolve sin(k y) and cos(k y) "
                         "(rank-deficient fit); use more spread-out points or another k")
    return coef, design


def fourier_amplitude(positions: Any, displacements: Any, k: float, axis: int = 1, component: int = 0,
                      *, remove_rotation: bool = False, tol: float = 1e-12,
                      max_iter: int = 1000) -> FourierAmplitude:
    r"""Amplitude of a displacement field at one wavenumber, by least squares.

    Fits :math:`u_\alpha(y) = u_0 + s \sin(k y) + c \cos(k y)` to scattered samples, with
    :math:`\alpha` = ``component`` and :math:`y` the reference coordinate along ``axis``,
    and returns :math:`\hat u = s + i c`. Least squares on the sample positions needs no
    grid and stays unbiased for non-uniform sampling, unlike an FFT.

    A bulk rotation of the tissue adds a displacement linear in position, which is not
    orthogonal to :math:`\sin ky` on a finite domain and would bias :math:`\hat u`. With
    ``remove_rotation=True`` the model is instead
    :math:`\mathbf r' = R(\theta)\big(\mathbf r + \hat e_\alpha\,[s \sin ky + c \cos ky]
    - \mathbf c\big) + \mathbf c'`, fitted jointly by alternating the exact minimisers of
    each block (Kabsch for :math:`\theta, \mathbf c'`; linear least squares for
    :math:`u_0, s, c`), which decreases the total misfit monotonically; the angle is
    reported in ``rotation``.

    Parameters
    ----------
    positions : array_like, shape (n, 2)
        Reference positions of the material points [length].
    displacements : array_like, shape (n, 2)
        Displacements from the reference positions [length]. Rows with NaN in either
        array are ignored.
    k : float
        Wavenumber :math:`k_0` [1/length], > 0.
    axis : {0, 1}, optional
        Coordinate the field varies along (default 1, y).
    component : {0, 1}, optional
        Displacement component analysed (default 0, x).
    remove_rotation : bool, optional
        Fit and remove a rigid rotation and translation jointly with the mode.
    tol : float, optional
        Convergence tolerance of the joint fit on the angle [rad] and on the coefficients
        relative to the displacement scale.
    max_iter : int, optional
        Iteration limit of the joint fit (a RuntimeWarning is issued if reached).

    Returns
    -------
    FourierAmplitude
    """
    ref = _shaped(positions, "positions", (2,), "(n, 2)", last=2, allow_nan=True)
    disp = _shaped(displacements, "displacements", (2,), f"positions.shape = {ref.shape}",
                   last=2, allow_nan=True)
    if disp.shape != ref.shape:
        raise ValueError(f"displacements: expected shape positions.shape = {ref.shape}, got {disp.shape}")
    k = _scalar(k, "k")
    axis, comp = _axis(axis, "axis"), _axis(component, "component")
    tol = _scalar(tol, "tol")
    if not _is_int(max_iter) or max_iter < 1:
        raise ValueError(f"max_iter: must be an integer >= 1, got {max_iter!r}")
    ok = ~(np.isnan(ref).any(axis=1) | np.isnan(disp).any(axis=1))
    ref, disp = ref[ok], disp[ok]
    if len(ref) < 4:
        raise ValueError(f"positions: need at least 4 finite points, got {len(ref)}")
    y = ref[:, axis]
    coef, design = _mode_fit(y, disp[:, comp], k)
    angle = 0.0
    if remove_rotation:
        cur = ref + disp
        scale = float(np.abs(disp).max()) or 1.0
        unit = np.eye(2)[comp]
        for _ in range(max_iter):
            moved = ref + np.outer(design[:, 1:] @ coef[1:], unit)
            rot = _kabsch(moved, cur)
            new = _mode_fit(y, (rot.remove(cur) - ref)[:, comp], k)[0]
            done = abs(rot.angle - angle) < tol and np.max(np.abs(new - coef)) < tol * scale
            coef, angle = new, rot.angle
            if done:
                break
        else:
            warnings.warn("fourier_amplitude: joint rotation fit did not converge within max_iter",
                          RuntimeWarning, stacklevel=2)
        u = (rot.remove(cur) - ref)[:, comp]
    else:
        u = disp[:, comp]
    rms = float(np.sqrt(np.mean((design @ coef - u) ** 2)))
    return FourierAmplitude(k, complex(coef[1], coef[2]), float(coef[0]), float(angle), rms)
