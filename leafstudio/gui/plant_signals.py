"""What the plant mode's signals panel plots: one chosen leaf in the plant's coherent wind.

:func:`leaf_sampler` gives a :data:`~leafstudio.gui.signals_panel.Sampler` for leaf i of a
plant: its Nx, Ny, NR and pose angles exactly as :func:`~leafstudio.motion.coherent.
plant_poses` gives them for that leaf (its own noise mixed with the shared wind, delayed by
where it hangs), and the shared wind's strength at that leaf's wind time.
:class:`PlantMotion` is the panel's :class:`~leafstudio.gui.signals_panel.MotionSource`: the
plant's shared motion parameters.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from PySide6.QtCore import QObject, Signal

from leafstudio.gui.plant_document import PlantDocument
from leafstudio.gui.signals_panel import Sampler
from leafstudio.motion import REFERENCE_SPEED_M_S, MotionParams, wind_response
from leafstudio.motion.coherent import front_delays_s, plant_poses
from leafstudio.plant import Plant

__all__ = ["PlantMotion", "leaf_sampler"]


def leaf_sampler(plant: Plant, index: int) -> Sampler:
    """The signals of leaf `index` of `plant` (0-based), as plant_poses poses it.

    Returns
    -------
    Sampler
        ``sampler(params, t_s)``, shape (7, n): Nx, Ny, NR, x, y, R (degrees) of
        ``plant_poses(params, attach, seeds, t_s, plant.coherent, frames=...)`` for that leaf
        (the values it has there among all the plant's leaves), and ``v / v_ref`` at its wind
        time. Times before the wind reaches the leaf (``t + lead_s < d / v``, only for a
        leaf tens of metres downwind) read the first time it has.

    Raises
    ------
    IndexError
        For an index outside the plant's leaves.
    """
    leaf = plant.leaves[index]
    attach = leaf.attach_cm[None, :]
    seeds = np.array([leaf.seed], dtype=np.int64)
    frames = plant.frames()[index : index + 1]
    coherent = plant.coherent

    def sample(params: MotionParams, t_s: NDArray[np.float64]) -> NDArray[np.float64]:
        delay_s = float(front_delays_s(params.wind, attach, coherent)[0])
        times = np.maximum(np.asarray(t_s, dtype=np.float64), delay_s - coherent.lead_s)
        pose = plant_poses(params, attach, seeds, times, coherent, frames=frames)
        tau = times + coherent.lead_s - delay_s
        wind = wind_response(params.wind, tau).speed_m_s / REFERENCE_SPEED_M_S
        rows = (
            pose.noise_x[:, 0],
            pose.noise_y[:, 0],
            pose.noise_roll[:, 0],
            np.degrees(pose.angle_x_rad[:, 0]),
            np.degrees(pose.angle_y_rad[:, 0]),
            np.degrees(pose.roll_rad[:, 0]),
            np.broadcast_to(wind, times.shape),
        )
        return np.stack(rows)

    return sample


class PlantMotion(QObject):
    """The plant's shared motion parameters, for the signals panel.

    Parameters
    ----------
    document : PlantDocument
        The plant.
    parent : QObject, optional
        Qt parent.

    Signals
    -------
    changed(str)
        The plant changed (the parameter path, "" for several).
    """

    changed = Signal(str)

    def __init__(self, document: PlantDocument, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self._document = document
        document.plant_changed.connect(self.changed)

    @property
    def params(self) -> MotionParams:
        """The plant's motion (the default MotionParams before there is a plant)."""
        plant = self._document.plant
        return MotionParams() if plant is None else plant.motion
