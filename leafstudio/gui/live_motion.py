"""The motion the views draw: the document's parameters, once their wind noise is ready.

A new H, period, seed or method needs new noise: a normalisation for the new H (up to half a
second at long periods) and fresh fBm segments for the minute of history the plots show. Made
on the GUI thread, that stalls the animation at every step of a slider drag. Here the new
channels are prepared on a background thread (:meth:`NoiseChannel.prepare` fills the shared,
thread-safe segment store) while the views keep drawing the previous wind; when the noise is
ready, :attr:`LiveMotion.params` switches and :attr:`LiveMotion.changed` fires. An amplitude
change (Wx, a, ...) needs no new noise and switches at once. During playback the segments a
few seconds ahead are prepared the same way, so the GUI thread never draws noise itself.
"""

from __future__ import annotations

from concurrent.futures import Future

from PySide6.QtCore import QObject, QTimer, Signal

from leafstudio._pools import LazyPool
from leafstudio.gui.clock import AnimationClock
from leafstudio.gui.document import ALL_FIELDS, LeafDocument
from leafstudio.motion import DeformWeights, LeafPose, MotionParams, motion_pose
from leafstudio.motion.deform_params import FLUTTER_LAG_PERIODS
from leafstudio.noise import NoiseChannel

__all__ = [
    "HISTORY_S",
    "LOOKAHEAD_S",
    "POLL_MS",
    "PREFETCH_MS",
    "LiveMotion",
    "blade_channels",
    "blade_ready",
    "channels",
    "noise_ready",
    "prepare_blade",
    "prepare_noise",
]

#: Seconds of past signal the views read (the signals panel's spectra use a minute).
HISTORY_S = 60.0
#: Seconds ahead of the clock prepared with new noise, and kept prepared while playing.
LOOKAHEAD_S = 10.0
#: Milliseconds between looks at a running preparation.
POLL_MS = 15
#: Milliseconds between checks that the noise ahead of the clock is ready.
PREFETCH_MS = 500

#: The one background thread that prepares noise.
_noise_pool = LazyPool(1, "leafstudio-noise")
#: The thread that draws the blade's noise (apart: it never delays the paper's channels).
_blade_pool = LazyPool(1, "leafstudio-blade-noise")


def channels(params: MotionParams) -> tuple[NoiseChannel, NoiseChannel, NoiseChannel]:
    """The three noise channels Nx, Ny, NR of `params`."""
    return params.channel_x, params.channel_y, params.channel_roll


def blade_channels(params: MotionParams) -> tuple[NoiseChannel, ...]:
    """The blade's bend, fold and flutter channels, when it bends (none for a rigid one)."""
    blade = params.deform
    if not blade.enabled:
        return ()
    return blade.channel_bend, blade.channel_fold, blade.channel_flutter


def _reach_s(params: MotionParams) -> float:
    """How far past a time the blade's weights read its noise (the flutter's lagged half)."""
    if not params.deform.enabled:
        return 0.0
    return FLUTTER_LAG_PERIODS * params.deform.channel_flutter.period_s


def noise_ready(params: MotionParams, t0_s: float, t1_s: float) -> bool:
    """True when sampling `params`' pose anywhere in [`t0_s`, `t1_s`] draws no new noise.

    The blade's channels are not waited for: the views draw it flat until they are ready
    (:func:`blade_ready`), so a new H or period never holds back the paper's motion.
    """
    return all(channel.is_ready(t0_s, t1_s) for channel in channels(params))


def blade_ready(params: MotionParams, t0_s: float, t1_s: float) -> bool:
    """True when the blade's weights anywhere in [`t0_s`, `t1_s`] draw no new noise."""
    t1_s += _reach_s(params)
    return all(channel.is_ready(t0_s, t1_s) for channel in blade_channels(params))


def prepare_noise(params: MotionParams, t0_s: float, t1_s: float) -> int:
    """Draw every segment `params`' pose needs in [`t0_s`, `t1_s`] (any thread); how many."""
    return sum(channel.prepare(t0_s, t1_s) for channel in channels(params))


def prepare_blade(params: MotionParams, t0_s: float, t1_s: float) -> int:
    """Draw every segment the blade's weights need in [`t0_s`, `t1_s`]; how many were new."""
    reach = t1_s + _reach_s(params)
    return sum(channel.prepare(t0_s, reach) for channel in blade_channels(params))


class LiveMotion(QObject):
    """The motion parameters the 3D view and the plots show: the document's, once ready.

    Parameters
    ----------
    document : LeafDocument
        The truth: its parameters are what is saved; these follow them.
    clock : AnimationClock
        The animation time (what "ready" is measured around).
    parent : QObject, optional
        Qt parent.

    Signals
    -------
    changed(str)
        :attr:`params` changed; the field path of the edit, or "" for several.
    """

    changed = Signal(str)

    def __init__(
        self, document: LeafDocument, clock: AnimationClock, parent: QObject | None = None
    ) -> None:
        super().__init__(parent)
        self._document = document
        self._clock = clock
        self._params = document.params
        self._fields: set[str] = set()
        self._job: tuple[MotionParams, Future[int]] | None = None
        self._blade_job: Future[int] | None = None
        self._poll = QTimer(self)
        self._poll.setInterval(POLL_MS)
        self._poll.timeout.connect(self._check)
        self._prefetch = QTimer(self)
        self._prefetch.setInterval(PREFETCH_MS)
        self._prefetch.timeout.connect(self._keep_ahead)
        self._prefetch.start()
        document.params_changed.connect(self._on_params_changed)

    @property
    def params(self) -> MotionParams:
        """What the views draw now."""
        return self._params

    def pose_at(self, time_s: float) -> tuple[LeafPose, DeformWeights]:
        """The pose the views draw at `time_s` (>= 0), with the blade's deformation weights.

        :func:`leafstudio.motion.motion_pose` of :attr:`params` (in their wind, not looped).
        """
        return motion_pose(self._params, time_s)

    @property
    def pending(self) -> bool:
        """True while the document's parameters are not shown yet (their noise is prepared)."""
        return self._params != self._document.params

    def settle(self, timeout_s: float = 60.0) -> None:
        """Prepare and show the document's parameters now, waiting for the noise (tests)."""
        if self._job is not None:
            self._job[1].result(timeout=timeout_s)
        target = self._document.params
        t = self._clock.time_s
        prepare_noise(target, t - HISTORY_S, t + LOOKAHEAD_S)
        self._check()
        if self._params != target:
            self._show(target)

    # -- internals ---------------------------------------------------------------------------
    def _window(self) -> tuple[float, float]:
        t = self._clock.time_s
        return max(0.0, t - HISTORY_S), t + LOOKAHEAD_S

    def _on_params_changed(self, field: str) -> None:
        self._fields.add(field)
        if self._job is None:
            self._advance()

    def _advance(self, prepared: MotionParams | None = None) -> None:
        """Show the document's parameters if their noise is ready, else start preparing it.

        `prepared` is what the job that just ended prepared: when that was the target and its
        noise is still not all there (the clock ran past the window, or the store let some
        go), the target is shown anyway rather than prepared again and again.
        """
        target = self._document.params
        if target == self._params:
            self._fields.clear()
            return
        t0, t1 = self._window()
        if target == prepared or noise_ready(target, t0, t1):
            self._show(target)
        else:
            self._start(target, t0, t1)

    def _start(self, target: MotionParams, t0_s: float, t1_s: float) -> None:
        self._job = (target, _noise_pool().submit(prepare_noise, target, t0_s, t1_s))
        self._poll.start()

    def _check(self) -> None:
        if self._job is None or not self._job[1].done():
            return
        prepared, future = self._job
        self._job = None
        self._poll.stop()
        future.exception()  # a failed preparation only means the GUI thread draws the noise
        self._advance(prepared)

    def _show(self, params: MotionParams) -> None:
        self._params = params
        fields, self._fields = self._fields, set()
        field = fields.pop() if len(fields) == 1 else ALL_FIELDS
        self.changed.emit(field)

    def _keep_ahead(self) -> None:
        """While playing, prepare the noise of the next seconds before the clock needs it."""
        if self._job is not None:
            return
        t = self._clock.time_s
        ahead = t + LOOKAHEAD_S
        blade_idle = self._blade_job is None or self._blade_job.done()
        if blade_idle and not blade_ready(self._params, t, ahead):
            # On a thread of its own: the blade's noise never holds back the paper's motion.
            self._blade_job = _blade_pool().submit(
                prepare_blade, self._params, t, t + 2 * LOOKAHEAD_S
            )
        if not noise_ready(self._params, t, ahead):
            self._start(self._params, t, t + 2 * LOOKAHEAD_S)
