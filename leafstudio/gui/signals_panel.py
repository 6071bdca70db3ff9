"""Live plots of the wind: Nx, Ny, NR and x, y, R over the last 10 s, and their spectra.

pyqtgraph habits (``examples/scrollingPlots.py``): every curve is created once and fed with
``setData`` from a ring buffer each tick. The scrolling plots' x axis is time relative to now
(-10 s .. 0) and their y ranges are fixed by the motion's maxima, so no axis is re-laid out
per frame (in pyqtgraph that costs more than the curves). The spectra (Welch over the last
minute) are refreshed twice a second, not every frame.

The plots follow :class:`~leafstudio.gui.live_motion.LiveMotion` (the wind once its noise is
ready), and refill their minute of history at most once per :data:`REFILL_MS` while a slider is
dragged: the last value always gets its refill.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Protocol

import numpy as np
import pyqtgraph as pg
from numpy.typing import NDArray
from PySide6.QtCore import QTimer, SignalInstance
from PySide6.QtWidgets import QVBoxLayout, QWidget

from leafstudio.gui.clock import AnimationClock
from leafstudio.gui.live_motion import HISTORY_S
from leafstudio.gui.uifile import child, load_ui
from leafstudio.motion import REFERENCE_SPEED_M_S, MotionParams, wind_pose, wind_response
from leafstudio.noise import slope_of_spectrum, welch_spectrum

__all__ = [
    "REFILL_MS",
    "SAMPLE_HZ",
    "SERIES",
    "SPECTRUM_MS",
    "SPECTRUM_TITLE",
    "WINDOW_S",
    "WIND_SERIES",
    "MotionSource",
    "Sampler",
    "SignalHistory",
    "SignalsPanel",
    "pose_limit_deg",
    "wind_samples",
]

#: Sampling rate of the plotted signals, Hz.
SAMPLE_HZ = 50.0
#: Seconds shown by the scrolling plots.
WINDOW_S = 10.0
#: The spectrum plot's title, followed by each channel's fitted slope and 2H + 1.
SPECTRUM_TITLE = "Spectrum (Welch, last 60 s), fitted β (2H+1): "
#: Milliseconds between spectrum updates.
SPECTRUM_MS = 500
#: Shortest time between two refills of the history while parameters change, milliseconds.
REFILL_MS = 120

#: Row names of :class:`SignalHistory`'s buffer: the noises and the pose angles (degrees), in
#: the leaf's wind; the buffer's last row is the wind's strength (:data:`WIND_SERIES`).
SERIES = ("Nx", "Ny", "NR", "x", "y", "R")
#: Name of the wind-strength row, v(t) / REFERENCE_SPEED_M_S (gusts included, not lagged).
WIND_SERIES = "wind"
_COLOURS = ("#e6550d", "#31a354", "#3182bd")
_CHANNELS = ("channel_x", "channel_y", "channel_roll")


#: What a history samples: ``sampler(params, t_s)`` gives, for times (n,) in seconds, the rows
#: of :data:`SERIES` and then the wind's strength (:data:`WIND_SERIES`): shape (7, n).
Sampler = Callable[[MotionParams, NDArray[np.float64]], NDArray[np.float64]]


class MotionSource(Protocol):
    """What the panel follows: the parameters shown, and a signal when they change.

    :class:`~leafstudio.gui.live_motion.LiveMotion` is one (the leaf's wind).
    """

    @property
    def params(self) -> MotionParams:
        """The motion parameters the plots show."""
        ...

    @property
    def changed(self) -> SignalInstance:
        """Emitted (with a field path, "" for several) when :attr:`params` changed."""
        ...


def wind_samples(params: MotionParams, t_s: NDArray[np.float64]) -> NDArray[np.float64]:
    """The lone leaf's signals in its wind at times `t_s`: the default :data:`Sampler`.

    Rows: Nx, Ny, NR, the pose angles x, y, R in degrees (``wind_pose``), and the wind's
    strength ``v(t) / REFERENCE_SPEED_M_S``.
    """
    pose = wind_pose(params, params.wind, t_s)
    wind = wind_response(params.wind, t_s).speed_m_s / REFERENCE_SPEED_M_S
    return np.stack(
        [
            pose.noise_x,
            pose.noise_y,
            pose.noise_roll,
            np.degrees(pose.angle_x_rad),
            np.degrees(pose.angle_y_rad),
            np.degrees(pose.roll_rad),
            wind,
        ]
    )


def pose_limit_deg(params: MotionParams) -> float:
    """Largest |x|, |y| or |R| the motion can reach, degrees (eq. 9, 10, 13: |N| <= 1)."""
    roll_max = params.max_roll_rad + abs(params.helix_coupling) * params.max_angle_x_rad
    limit = max(params.max_angle_x_rad, params.max_angle_y_rad, roll_max)
    return max(1.0, math.degrees(limit))


class SignalHistory:
    """A ring buffer of the six signals on the grid ``k / SAMPLE_HZ``, up to `HISTORY_S` long.

    Parameters
    ----------
    capacity : int
        Samples kept.
    sampler : Sampler, optional
        Where the samples come from (:func:`wind_samples`, the leaf's wind, by default).
    """

    def __init__(
        self, capacity: int = int(HISTORY_S * SAMPLE_HZ), sampler: Sampler | None = None
    ) -> None:
        self.capacity = capacity
        self.sampler: Sampler = wind_samples if sampler is None else sampler
        self._data = np.zeros((len(SERIES) + 1, capacity))
        self._times = np.zeros(capacity)
        self._next = 0  # ring position written next
        self._count = 0
        self._last_k = -1  # grid index of the newest sample
        self.params = MotionParams()

    @property
    def size(self) -> int:
        """Samples held."""
        return self._count

    def _sample(self, k: NDArray[np.int64]) -> NDArray[np.float64]:
        return self.sampler(self.params, k / SAMPLE_HZ)

    def _append(self, k: NDArray[np.int64]) -> None:
        values = self._sample(k)
        slots = (self._next + np.arange(k.size)) % self.capacity
        self._data[:, slots] = values
        self._times[slots] = k / SAMPLE_HZ
        self._next = int((self._next + k.size) % self.capacity)
        self._count = min(self.capacity, self._count + k.size)
        self._last_k = int(k[-1])

    def reset(self, params: MotionParams, time_s: float, sampler: Sampler | None = None) -> None:
        """Forget everything and fill the history up to `time_s` with `params`.

        `sampler`, when given, replaces :attr:`sampler` first.
        """
        self.params = params
        if sampler is not None:
            self.sampler = sampler
        self._next = self._count = 0
        newest = math.floor(time_s * SAMPLE_HZ)
        oldest = max(0, newest - self.capacity + 1)
        self._last_k = oldest - 1
        self.advance(time_s)

    def advance(self, time_s: float) -> None:
        """Add the grid samples up to `time_s` (a jump backwards refills from scratch)."""
        newest = math.floor(time_s * SAMPLE_HZ)
        if newest < self._last_k:
            self.reset(self.params, time_s)
            return
        if newest == self._last_k:
            return
        first = max(self._last_k + 1, newest - self.capacity + 1)
        self._append(np.arange(first, newest + 1, dtype=np.int64))

    def ordered(
        self, seconds: float | None = None
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(times, data) oldest first, the last `seconds` of them (all by default)."""
        n = self._count
        if seconds is not None:
            n = min(n, int(seconds * SAMPLE_HZ) + 1)
        index = (self._next - n + np.arange(n)) % self.capacity
        return self._times[index], self._data[:, index]


class SignalsPanel(QWidget):
    """Scrolling plots of N and of the pose, and log-log spectra with fitted slopes.

    Parameters
    ----------
    live : MotionSource
        Supplies the motion parameters (those the 3D view draws): a
        :class:`~leafstudio.gui.live_motion.LiveMotion`, or another source with ``params``
        and ``changed``.
    clock : AnimationClock
        The animation time the plots follow.
    parent : QWidget, optional
        Qt parent.

    Notes
    -----
    The samples come from :func:`wind_samples` (the leaf's own wind) unless
    :meth:`set_sampler` gives another source (a plant's leaf in its coherent wind).
    """

    def __init__(
        self, live: MotionSource, clock: AnimationClock, parent: QWidget | None = None
    ) -> None:
        super().__init__(parent)
        self.setObjectName("signals_panel")
        self._live = live
        self._clock = clock
        self._sampler: Sampler = wind_samples
        self.refills = 0
        self._last_refill_s = -math.inf
        self._refill_timer = QTimer(self)
        self._refill_timer.setSingleShot(True)
        self._refill_timer.timeout.connect(self.refill)
        self.history = SignalHistory()
        self.form = load_ui("signals_panel.ui")  # the layout; the plots are added here
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addWidget(self.form)
        self.graphics = child(self.form, pg.GraphicsLayoutWidget, "graphics")

        self.noise_plot = self.graphics.addPlot(row=0, col=0, title="Noise N(t)")
        self.pose_plot = self.graphics.addPlot(row=1, col=0, title="Pose x, y, R (°)")
        self.spectrum_plot = self.graphics.addPlot(row=0, col=1, title=SPECTRUM_TITLE)
        # (Beside the pose, under the spectrum: a third row would squeeze every plot.)
        self.wind_plot = self.graphics.addPlot(
            row=1, col=1, title="Wind strength v / v_ref (v_ref = 3 m/s)"
        )
        for plot in (self.noise_plot, self.pose_plot, self.wind_plot):
            plot.setXRange(-WINDOW_S, 0.0, padding=0)
            plot.setMouseEnabled(x=False, y=False)
            plot.enableAutoRange(x=False, y=False)
            plot.hideButtons()
            plot.setMenuEnabled(False)
        self.noise_plot.setYRange(-1.0, 1.0, padding=0.05)
        # Short plots: a few labelled ticks only, so the labels never run into each other.
        self.noise_plot.getAxis("left").setTicks([[(-1.0, "-1"), (0.0, "0"), (1.0, "1")], []])
        strengths = [(v, f"{v:g}") for v in (0.0, 1.0, 2.0, 4.0, 8.0, 16.0)]
        self.wind_plot.getAxis("left").setTicks([strengths, []])
        self.pose_plot.setLabel("bottom", "time before now", units="s")
        self.spectrum_plot.setLogMode(x=True, y=True)
        # Decades only on the log frequency axis (pyqtgraph labels every minor tick at width),
        # with the unit in the labels: no axis title to take the short plot's height.
        decades = [(math.log10(f), f"{f:g} Hz") for f in (0.001, 0.01, 0.1, 1.0, 10.0, 100.0)]
        self.spectrum_plot.getAxis("bottom").setTicks([decades, []])
        # Every fourth decade on the log power axis: a short plot has room for two or three.
        powers = [(float(k), f"1e{k}") for k in range(-16, 5, 4)]
        self.spectrum_plot.getAxis("left").setTicks([powers, []])
        # No legend on the spectra (three rows of it hid the curves on a short plot): the
        # colours are the noise plot's, and the fitted slopes are in the title.
        self.legends = {
            "noise": self.noise_plot.addLegend(offset=(-5, 1), brush=(0, 0, 0, 150), colCount=3),
            "pose": self.pose_plot.addLegend(offset=(-5, 1), brush=(0, 0, 0, 150), colCount=3),
        }

        self.curves: dict[str, pg.PlotDataItem] = {}
        for i, name in enumerate(SERIES):
            plot = self.noise_plot if i < 3 else self.pose_plot
            # Cosmetic 1-px pens: Qt's raster engine strokes wider lines far more slowly.
            curve = plot.plot(pen=pg.mkPen(_COLOURS[i % 3], width=1), name=name)
            self.curves[name] = curve
        self.curves[WIND_SERIES] = self.wind_plot.plot(pen=pg.mkPen("#756bb1", width=1))
        self.spectrum_curves: list[pg.PlotDataItem] = []
        self.fitted_slopes: list[float] = [math.nan] * 3
        for i in range(3):
            curve = self.spectrum_plot.plot(pen=pg.mkPen(_COLOURS[i], width=1.5))
            self.spectrum_curves.append(curve)

        self._spectrum_timer = QTimer(self)
        self._spectrum_timer.setInterval(SPECTRUM_MS)
        self._spectrum_timer.timeout.connect(self.update_spectra)
        self._spectrum_timer.start()

        live.changed.connect(self._on_params_changed)
        clock.ticked.connect(self._on_tick)
        self.refill()

    def set_sampler(self, sampler: Sampler | None) -> None:
        """Plot what `sampler` gives (None: :func:`wind_samples`); refilled as an edit is.

        The history is filled again with it (at once, or within :data:`REFILL_MS` while
        changes come quickly), at the shown parameters.
        """
        self._sampler = wind_samples if sampler is None else sampler
        self._on_params_changed("")

    def _on_params_changed(self, _field: str) -> None:
        params = self._live.params
        same_source = self._sampler is self.history.sampler
        if params == self.history.params and same_source and self.history.size > 0:
            return  # a new leaf with the same wind (a scan just digitized): nothing to redo
        wait_s = self._last_refill_s + REFILL_MS / 1000.0 - time.perf_counter()
        if wait_s <= 0 and not self._refill_timer.isActive():
            self.refill()
        elif not self._refill_timer.isActive():
            self._refill_timer.start(max(1, math.ceil(wait_s * 1000)))

    def refill(self) -> None:
        """Fill the history again with the shown parameters (at most every REFILL_MS)."""
        self._refill_timer.stop()
        self._last_refill_s = time.perf_counter()
        self.refills += 1
        params = self._live.params
        self.history.reset(params, self._clock.time_s, self._sampler)
        self.pose_plot.setYRange(-pose_limit_deg(params), pose_limit_deg(params), padding=0.05)
        self._redraw()
        self.update_spectra()

    def _on_tick(self, time_s: float) -> None:
        self.history.advance(time_s)
        self._redraw()

    def _redraw(self) -> None:
        times, data = self.history.ordered(WINDOW_S)
        ago = times - self._clock.time_s
        for row, name in enumerate(SERIES):
            self.curves[name].setData(ago, data[row], skipFiniteCheck=True)
        wind = data[len(SERIES)]
        self.curves[WIND_SERIES].setData(ago, wind, skipFiniteCheck=True)
        top = max(2.0, float(wind.max()) if wind.size else 2.0)
        self.wind_plot.setYRange(0.0, top, padding=0.05)

    def update_spectra(self) -> None:
        """Welch spectra of Nx, Ny, NR over the history, with the fitted slopes in the title."""
        _times, data = self.history.ordered()
        params = self.history.params
        fits: list[str] = []
        for i, channel_name in enumerate(_CHANNELS):
            hurst = getattr(params, channel_name).hurst
            signal = data[i]
            slope = math.nan
            if signal.size >= 64:
                f, power = welch_spectrum(signal, fs=SAMPLE_HZ)
                keep = (f > 0) & (power > 0)
                self.spectrum_curves[i].setData(f[keep], power[keep])
                try:
                    slope = slope_of_spectrum(f, power, fs=SAMPLE_HZ)
                except ValueError:
                    slope = math.nan
            else:
                self.spectrum_curves[i].setData([], [])
            self.fitted_slopes[i] = slope
            fits.append(f"{SERIES[i]} {slope:.2f} ({2 * hurst + 1:.2f})")
        self.spectrum_plot.setTitle(SPECTRUM_TITLE + ", ".join(fits), size="9pt")
