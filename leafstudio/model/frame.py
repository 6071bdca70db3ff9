"""The image <-> leaf frame mapping (:class:`LeafFrame`) and the nominal scale of unscaled scans."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from leafstudio._checks import check_positive
from leafstudio.model._arrays import FloatArray, image_point

__all__ = [
    "NOMINAL_BLADE_LENGTH_CM",
    "LeafFrame",
    "nominal_px_per_cm",
]

#: Blade length (cm) that sets the nominal geometric scale of a scan with no known scale.
NOMINAL_BLADE_LENGTH_CM = 10.0


def nominal_px_per_cm(blade_length_px: float) -> float:
    """The nominal scale used for geometry when a scan has no known scale.

    Parameters
    ----------
    blade_length_px : float
        The blade's length (junction to tip) in pixels; must be > 0.

    Returns
    -------
    float
        Pixels per centimetre that make the blade :data:`NOMINAL_BLADE_LENGTH_CM` long.

    Examples
    --------
    >>> nominal_px_per_cm(1200.0)
    120.0
    """
    return check_positive(blade_length_px, "blade_length_px") / NOMINAL_BLADE_LENGTH_CM


@dataclass(frozen=True)
class LeafFrame:
    """Where the leaf frame sits in the image, and the scale its centimetres use.

    Parameters
    ----------
    base_px : tuple of float
        ``(row, col)`` of the frame's origin in the image: the petiole's free end, or the
        blade's base when there is no petiole.
    axis_px : tuple of float
        Unit ``(d_row, d_col)``: the image direction of +Z. The digitiser uses the petiole's
        chord (base to junction) when there is a petiole and the midrib (base to tip)
        otherwise. It is normalised here.
    px_per_cm : float
        The scale the geometry uses: the measured one, or the nominal one of
        :func:`nominal_px_per_cm` when the scan has no scale.

    Notes
    -----
    With ``u = axis_px``, ``b = base_px`` and ``s = px_per_cm``, an image point
    ``p = (row, col)`` with ``d = p - b`` maps to

    ::

        z = (d_row * u_row + d_col * u_col) / s
        x = (d_col * u_row - d_row * u_col) / s
        y = 0

    This is the rotation that takes +Z to ``u``, +Y out of the image towards the viewer and
    X = Y x Z. For a leaf lying tip-up (``u = (-1, 0)``): ``z = -d_row / s`` (up is +Z) and
    ``x = -d_col / s`` (+X is the viewer's left). The map reverses the orientation of the
    pair (row, col) -> (x, z) (Jacobian determinant -1), which is why a ring that is
    counter-clockwise seen from +Y has a positive area in (row, col) but a negative one in
    (x, z); see the module notes.

    Examples
    --------
    >>> frame = LeafFrame(base_px=(100.0, 50.0), axis_px=(-1.0, 0.0), px_per_cm=10.0)
    >>> frame.to_leaf_cm([[80.0, 40.0]]).tolist()  # 2 cm up and 1 cm to the viewer's left
    [[1.0, 0.0, 2.0]]
    >>> frame.to_image_px([[1.0, 0.0, 2.0]]).tolist()
    [[80.0, 40.0]]
    """

    base_px: tuple[float, float]
    axis_px: tuple[float, float]
    px_per_cm: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "base_px", image_point(self.base_px, "base_px"))
        u = np.asarray(image_point(self.axis_px, "axis_px"))
        norm = float(np.hypot(u[0], u[1]))
        if norm < 1e-12:
            raise ValueError("axis_px: must be a non-zero direction")
        object.__setattr__(self, "axis_px", (float(u[0] / norm), float(u[1] / norm)))
        object.__setattr__(self, "px_per_cm", check_positive(self.px_per_cm, "px_per_cm"))

    def to_leaf_cm(self, points_px: ArrayLike) -> FloatArray:
        """Map image points ``(row, col)`` (N, 2) to leaf-frame ``(x, y, z)`` (N, 3) in cm."""
        p = np.asarray(points_px, dtype=np.float64).reshape(-1, 2)
        d_row = p[:, 0] - self.base_px[0]
        d_col = p[:, 1] - self.base_px[1]
        u_row, u_col = self.axis_px
        out = np.zeros((p.shape[0], 3))
        out[:, 0] = (d_col * u_row - d_row * u_col) / self.px_per_cm
        out[:, 2] = (d_row * u_row + d_col * u_col) / self.px_per_cm
        return out

    def to_image_px(self, points_cm: ArrayLike) -> FloatArray:
        """Map leaf-frame points (N, 3) (or (N, 2) as ``(x, z)``) back to image ``(row, col)``.

        The y coordinate, if given, is ignored (the image is the plane y = 0).
        """
        q = np.asarray(points_cm, dtype=np.float64)
        q = q.reshape(-1, q.shape[-1]) if q.size else q.reshape(0, 3)
        if q.shape[1] == 3:
            x, z = q[:, 0], q[:, 2]
        elif q.shape[1] == 2:
            x, z = q[:, 0], q[:, 1]
        else:
            raise ValueError(f"points_cm: must have shape (N, 3) or (N, 2), got {q.shape}")
        u_row, u_col = self.axis_px
        x_px, z_px = x * self.px_per_cm, z * self.px_per_cm
        # Inverse of the rotation in to_leaf_cm (its matrix is symmetric and orthogonal).
        d_row = z_px * u_row - x_px * u_col
        d_col = z_px * u_col + x_px * u_row
        return np.stack([d_row + self.base_px[0], d_col + self.base_px[1]], axis=1)
