"""An orbit camera around the leaf, and the leaf's motion envelope it frames.

Pure numpy (no GL, no Qt), so the desktop view, the offscreen renderer and the tests all
build the very same matrices.

World frame
    The renderer draws the leaf in its *rest frame*, which is the leaf frame of
    :mod:`leafstudio.model` (paper section 2.2): origin at the petiole base, X across the
    blade, **Y the blade's normal, pointing up**, Z along the petiole towards the tip.
    The leaf therefore lies flat, top side up, and the paper's "vertical movement" (the
    flap y(t), eq. 10) moves the tip up and down on screen.
Matrices
    4 x 4 ``float32`` arrays for column vectors, ``p_clip = P @ V @ p_world``, OpenGL's clip
    conventions (right-handed eye space looking down -Z, NDC depth in [-1, 1]). Upload them
    to GLSL transposed (``m.T.tobytes()``), as GLSL reads matrices column by column.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from leafstudio.model import LeafModel
from leafstudio.motion import pose_transform

__all__ = [
    "OrbitCamera",
    "bounding_sphere",
    "look_at",
    "motion_envelope_cm",
    "perspective",
]

F32 = NDArray[np.float32]
F64 = NDArray[np.float64]

#: Pitch limits (degrees): straight down onto the top side to straight up at the underside.
PITCH_LIMIT_DEG = 90.0
#: Closest and farthest the camera may get, as multiples of the framed radius.
MIN_DISTANCE_FACTOR, MAX_DISTANCE_FACTOR = 0.05, 50.0


def perspective(fov_y_deg: float, aspect: float, near: float, far: float) -> F32:
    """OpenGL's ``gluPerspective`` matrix.

    Parameters
    ----------
    fov_y_deg : float
        Vertical field of view in degrees, in (0, 180).
    aspect : float
        Width over height of the viewport, > 0.
    near, far : float
        Clip distances, ``0 < near < far``.

    Returns
    -------
    ndarray, shape (4, 4), float32

    Examples
    --------
    >>> p = perspective(90.0, 1.0, 1.0, 3.0)
    >>> clip = p @ [0.0, 0.0, -1.0, 1.0]
    >>> float(clip[2] / clip[3])  # the near plane maps to NDC depth -1
    -1.0
    """
    if not (0.0 < fov_y_deg < 180.0 and aspect > 0.0 and 0.0 < near < far):
        raise ValueError(f"bad perspective: fov {fov_y_deg}, aspect {aspect}, {near}..{far}")
    f = 1.0 / math.tan(math.radians(fov_y_deg) / 2.0)
    m = np.zeros((4, 4), dtype=np.float64)
    m[0, 0] = f / aspect
    m[1, 1] = f
    m[2, 2] = (far + near) / (near - far)
    m[2, 3] = 2.0 * far * near / (near - far)
    m[3, 2] = -1.0
    return m.astype(np.float32)


def look_at(eye: ArrayLike, target: ArrayLike, up: ArrayLike) -> F32:
    """A view matrix with the eye at `eye` looking at `target`, `up` roughly up on screen.

    Parameters
    ----------
    eye, target, up : array_like, shape (3,)
        `up` must not be parallel to ``target - eye``.

    Returns
    -------
    ndarray, shape (4, 4), float32
    """
    e = np.asarray(eye, dtype=np.float64)
    forward = np.asarray(target, dtype=np.float64) - e
    norm = float(np.linalg.norm(forward))
    if norm <= 0.0:
        raise ValueError("look_at: eye and target coincide")
    forward /= norm
    right = np.cross(forward, np.asarray(up, dtype=np.float64))
    rnorm = float(np.linalg.norm(right))
    if rnorm < 1e-12:
        raise ValueError("look_at: up is parallel to the view direction")
    right /= rnorm
    true_up = np.cross(right, forward)
    m = np.eye(4, dtype=np.float64)
    m[0, :3], m[1, :3], m[2, :3] = right, true_up, -forward
    m[:3, 3] = -(m[:3, :3] @ e)
    return m.astype(np.float32)


def motion_envelope_cm(model: LeafModel, *, levels: int = 5) -> F64:
    """Points that bound everywhere the leaf goes under its motion (rest frame, cm).

    The blade outline, the blade's mesh vertices and the petiole centreline (reduced to the
    vertices of their convex hull: a rigid motion maps the hull of a set onto the hull of its
    image, and a projection keeps extreme points extreme, so nothing the framing needs is
    lost), each moved by the rigid transform of eq. (9)-(13) at every combination of the
    channel values ``Nx, Ny, NR`` in ``levels`` evenly spaced steps over [-1, 1] (the
    channels are bounded by 1, docs/noise.md, so W and D of the model's
    :class:`MotionParams` bound the motion). The bent petiole lies between its rest and its
    posed position, which are both included.

    Parameters
    ----------
    model : LeafModel
        The leaf, with its motion parameters.
    levels : int, keyword-only
        Steps per channel (>= 2; odd values include the rest pose).

    Returns
    -------
    ndarray, shape (N, 3), float64
    """
    if levels < 2:
        raise ValueError(f"levels: must be >= 2, got {levels}")
    mp = model.motion
    parts = [model.outline_cm, model.mesh.vertices_cm]
    if model.petiole.present:
        parts.append(model.petiole.centreline_cm)
    points = _hull_points(np.concatenate(parts, axis=0))
    n = np.linspace(-1.0, 1.0, levels)
    nx, ny, nr = (a.ravel() for a in np.meshgrid(n, n, n, indexing="ij"))
    x = mp.max_angle_x_rad * nx  # eq. (9)
    y = mp.max_angle_y_rad * ny  # eq. (10)
    roll = mp.max_roll_rad * nr + mp.helix_coupling * x  # eq. (13)
    m = pose_transform(x, y, roll, mp.max_shift_x_cm * nx, mp.max_shift_y_cm * ny)
    moved = np.einsum("kij,nj->kni", m[:, :3, :3], points) + m[:, None, :3, 3]
    return np.concatenate([points, moved.reshape(-1, 3)], axis=0)


def _hull_points(points: F64) -> F64:
    """The points on the convex hull of `points` (all of them where qhull cannot tell)."""
    if len(points) <= 64:
        return points
    from scipy.spatial import ConvexHull, QhullError

    try:
        # "QJ" joggles the input so a flat leaf (all points in one plane) still has a hull.
        hull = ConvexHull(points, qhull_options="QJ")
    except (QhullError, ValueError):
        return points
    on_hull: F64 = points[np.unique(hull.vertices)]
    return on_hull


def bounding_sphere(points: ArrayLike) -> tuple[F64, float]:
    """A small sphere holding every point: Ritter's two passes, then grown to fit.

    Parameters
    ----------
    points : array_like, shape (N, 3), N >= 1

    Returns
    -------
    centre : ndarray, shape (3,)
    radius : float
        At least a tiny positive value, so a single point still has a usable sphere.
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if p.shape[0] == 0 or not np.all(np.isfinite(p)):
        raise ValueError("points: need at least one finite point")
    a = p[int(np.argmax(np.linalg.norm(p - p[0], axis=1)))]
    b = p[int(np.argmax(np.linalg.norm(p - a, axis=1)))]
    centre = (a + b) / 2.0
    radius = float(np.linalg.norm(b - a)) / 2.0
    for q in p[np.linalg.norm(p - centre, axis=1) > radius]:
        d = float(np.linalg.norm(q - centre))
        if d > radius:  # grow the sphere to take in q (Ritter's update)
            new_radius = (radius + d) / 2.0
            centre = centre + (q - centre) * ((new_radius - radius) / d)
            radius = new_radius
    radius = max(radius, float(np.linalg.norm(p - centre, axis=1).max()), 1e-6)
    return centre, radius


@dataclass
class OrbitCamera:
    """A perspective camera orbiting a target point, for viewing a leaf from any side.

    The eye sits on a sphere of radius `distance_cm` around `target_cm`, at longitude
    `yaw_deg` about the world's +Y (up) axis and latitude `pitch_deg` above the horizontal
    plane: yaw 0 looks along -Z (from the leaf's tip towards its petiole), yaw -90 looks
    along +X with the tip to the right of the screen; pitch +90 looks straight down at
    the blade's top side, -90 straight up at its underside.

    Parameters
    ----------
    yaw_deg, pitch_deg : float
        The eye's direction from the target; pitch is clamped to [-90, 90].
    distance_cm : float
        Eye-to-target distance (> 0).
    target_cm : array_like, shape (3,)
        The point looked at, in the rest frame.
    fov_y_deg : float
        Vertical field of view.

    Notes
    -----
    The "up" vector is the derivative of the eye direction with respect to pitch, so the
    view stays well defined straight above and below the target (no gimbal flip).
    :meth:`frame_model` sets a default framing and remembers it for :meth:`reset`.
    """

    yaw_deg: float = -70.0
    pitch_deg: float = 32.0
    distance_cm: float = 30.0
    target_cm: F64 = field(default_factory=lambda: np.array([0.0, 0.0, 7.0]))
    fov_y_deg: float = 30.0
    _home: tuple[float, float, float, F64, float] | None = field(
        default=None, repr=False, compare=False
    )
    _radius_cm: float = field(default=10.0, repr=False, compare=False)

    def __post_init__(self) -> None:
        self.target_cm = np.array(self.target_cm, dtype=np.float64).reshape(3)
        self.pitch_deg = _clamp(float(self.pitch_deg), -PITCH_LIMIT_DEG, PITCH_LIMIT_DEG)
        if not (self.distance_cm > 0.0 and 0.0 < self.fov_y_deg < 180.0):
            raise ValueError("distance_cm must be > 0 and fov_y_deg in (0, 180)")
        if self._home is None:
            self._home = self._state()

    # -- state ---------------------------------------------------------------------------

    def _state(self) -> tuple[float, float, float, F64, float]:
        return (
            self.yaw_deg,
            self.pitch_deg,
            self.distance_cm,
            self.target_cm.copy(),
            self.fov_y_deg,
        )

    def reset(self) -> None:
        """Go back to the framing of the last :meth:`frame_model` (or the initial one)."""
        assert self._home is not None
        self.yaw_deg, self.pitch_deg, self.distance_cm, target, self.fov_y_deg = self._home
        self.target_cm = target.copy()

    def copy(self) -> OrbitCamera:
        """An independent copy (its own home framing included)."""
        other = OrbitCamera(
            self.yaw_deg, self.pitch_deg, self.distance_cm, self.target_cm.copy(), self.fov_y_deg
        )
        other._home = self._home
        other._radius_cm = self._radius_cm
        return other

    def seen_at(self, view_aspect: float, aspect: float) -> OrbitCamera:
        """A copy showing in a frame of width/height `aspect` all this one shows at `view_aspect`.

        What you see in the view is what an export of another shape gets. A wider frame keeps
        the vertical field of view (it shows a little more at the sides);
        a narrower one widens it until the view's horizontal extent fits.
        """
        if not (view_aspect > 0.0 and aspect > 0.0):
            raise ValueError(f"aspects must be > 0, got {view_aspect!r} and {aspect!r}")
        other = self.copy()
        if aspect < view_aspect:
            tan_x = math.tan(math.radians(self.fov_y_deg) / 2.0) * view_aspect
            fov = math.degrees(2.0 * math.atan(tan_x / aspect))
            other.fov_y_deg = min(fov, 170.0)
        return other

    # -- interaction ----------------------------------------------------------------------

    def orbit(self, d_yaw_deg: float, d_pitch_deg: float) -> None:
        """Turn around the target: yaw by `d_yaw_deg`, pitch by `d_pitch_deg` (clamped)."""
        self.yaw_deg = math.remainder(self.yaw_deg + float(d_yaw_deg), 360.0)
        self.pitch_deg = _clamp(
            self.pitch_deg + float(d_pitch_deg), -PITCH_LIMIT_DEG, PITCH_LIMIT_DEG
        )

    def zoom(self, factor: float) -> None:
        """Move towards the target by `factor` (> 1 zooms in, < 1 out), within limits."""
        if not (math.isfinite(factor) and factor > 0.0):
            raise ValueError(f"zoom factor: must be finite and > 0, got {factor!r}")
        lo, hi = self._radius_cm * MIN_DISTANCE_FACTOR, self._radius_cm * MAX_DISTANCE_FACTOR
        self.distance_cm = _clamp(self.distance_cm / factor, lo, hi)

    def pan(self, dx: float, dy: float) -> None:
        """Drag the scene across the screen (the target moves the other way).

        Parameters
        ----------
        dx, dy : float
            Right and up, as fractions of the viewport's *height*: the point at the
            target's depth moves by that much on screen, so a mouse drag of
            ``(px_x, -px_y) / viewport_height`` keeps the point under the cursor.
        """
        right, up, _ = self.basis()
        visible_cm = 2.0 * self.distance_cm * math.tan(math.radians(self.fov_y_deg) / 2.0)
        self.target_cm = self.target_cm - (right * float(dx) + up * float(dy)) * visible_cm

    # -- geometry -------------------------------------------------------------------------

    def direction(self) -> F64:
        """Unit vector from the target towards the eye."""
        yaw, pitch = math.radians(self.yaw_deg), math.radians(self.pitch_deg)
        return np.array(
            [math.sin(yaw) * math.cos(pitch), math.sin(pitch), math.cos(yaw) * math.cos(pitch)]
        )

    def basis(self) -> tuple[F64, F64, F64]:
        """The camera's unit ``(right, up, back)`` vectors in world coordinates."""
        yaw, pitch = math.radians(self.yaw_deg), math.radians(self.pitch_deg)
        back = self.direction()
        up = np.array(
            [-math.sin(yaw) * math.sin(pitch), math.cos(pitch), -math.cos(yaw) * math.sin(pitch)]
        )
        right = np.cross(up, back)
        return right, up, back

    @property
    def eye_cm(self) -> F64:
        """Where the eye is, in the rest frame."""
        return np.asarray(self.target_cm + self.distance_cm * self.direction(), dtype=np.float64)

    def near_far(self) -> tuple[float, float]:
        """Clip distances: generous around the framed radius, tight enough for 24-bit depth."""
        near = max(self.distance_cm * 0.05, 1e-3)
        return near, max(self.distance_cm + 8.0 * self._radius_cm, near * 4.0)

    def view_matrix(self) -> F32:
        """World-to-eye matrix (4 x 4, float32)."""
        right, up, back = self.basis()
        m = np.eye(4, dtype=np.float64)
        m[0, :3], m[1, :3], m[2, :3] = right, up, back
        m[:3, 3] = -(m[:3, :3] @ self.eye_cm)
        return m.astype(np.float32)

    def projection_matrix(self, aspect: float) -> F32:
        """Eye-to-clip perspective matrix for a viewport of width/height `aspect`."""
        near, far = self.near_far()
        return perspective(self.fov_y_deg, aspect, near, far)

    def view_projection(self, aspect: float) -> F32:
        """``projection_matrix(aspect) @ view_matrix()``."""
        return np.asarray(self.projection_matrix(aspect) @ self.view_matrix(), dtype=np.float32)

    def project(self, points: ArrayLike, size: tuple[int, int]) -> F64:
        """Window pixel coordinates of world points, as the GL rasteriser places them.

        Parameters
        ----------
        points : array_like, shape (N, 3)
        size : (width, height)
            The viewport in pixels.

        Returns
        -------
        ndarray, shape (N, 3)
            ``(x, y_down, depth)``: x to the right from the left edge, y *downwards* from the
            top edge (image row direction, as the read-back image is shown), both in pixels
            with pixel centres at half-integers; depth is NDC z.
        """
        w, h = size
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        clip = np.c_[p, np.ones(len(p))] @ self.view_projection(w / h).astype(np.float64).T
        ndc = clip[:, :3] / clip[:, 3:4]
        return np.stack([(ndc[:, 0] + 1.0) * w / 2.0, (1.0 - ndc[:, 1]) * h / 2.0, ndc[:, 2]], 1)

    # -- framing --------------------------------------------------------------------------

    def frame_model(
        self,
        model: LeafModel,
        *,
        aspect: float = 16.0 / 9.0,
        fit: Literal["view", "sphere"] = "view",
        margin: float = 1.08,
    ) -> OrbitCamera:
        """Aim at the leaf and back off until all of its motion envelope is in view.

        The target is the centre of the bounding sphere of :func:`motion_envelope_cm`, so
        the framing holds for any leaf size and for every pose the motion can reach.

        Parameters
        ----------
        model : LeafModel
            The leaf to frame.
        aspect : float, keyword-only
            Width over height of the viewport the framing is for.
        fit : {"view", "sphere"}, keyword-only
            ``"sphere"``: the distance at which the whole bounding sphere fits the field of
            view (safe from every direction, so orbiting never cuts the leaf off).
            ``"view"`` (default): the smallest distance at which every envelope point is
            inside the frustum for the current yaw and pitch, with the target re-centred on
            the envelope's on-screen box: a leaf fills the frame as a photographer would
            frame it. Never closer than just outside the sphere.
        margin : float, keyword-only
            Extra room, as a factor on the fitted size (>= 1).

        Returns
        -------
        OrbitCamera
            `self`, whose :meth:`reset` now returns to this framing.
        """
        if not (aspect > 0.0 and margin >= 1.0):
            raise ValueError("aspect must be > 0 and margin >= 1")
        points = motion_envelope_cm(model)
        centre, radius = bounding_sphere(points)
        self._radius_cm = radius
        self.target_cm = centre
        half_y = math.radians(self.fov_y_deg) / 2.0
        tan_y = math.tan(half_y)
        tan_x = tan_y * aspect
        half_min = min(half_y, math.atan(tan_x))
        if fit == "sphere":
            self.distance_cm = margin * radius / math.sin(half_min)
        elif fit == "view":
            right, up, back = self.basis()
            for _ in range(3):  # re-centre, refit: converges in two or three rounds
                q = points - self.target_cm
                qx, qy, qz = q @ right, q @ up, q @ back
                # depth of a point in front of an eye at distance d: d - qz
                d_x = np.abs(qx) * margin / tan_x + qz
                d_y = np.abs(qy) * margin / tan_y + qz
                self.distance_cm = float(max(d_x.max(), d_y.max(), radius * 1.02))
                depth = self.distance_cm - qz
                sx, sy = qx / depth, qy / depth
                shift_x = (sx.max() + sx.min()) / 2.0 * self.distance_cm
                shift_y = (sy.max() + sy.min()) / 2.0 * self.distance_cm
                self.target_cm = self.target_cm + right * shift_x + up * shift_y
        else:
            raise ValueError(f"fit: must be 'view' or 'sphere', got {fit!r}")
        self._home = self._state()
        return self


def _clamp(value: float, lo: float, hi: float) -> float:
    return min(max(value, lo), hi)
