"""The animation clock every view follows: one QTimer, one time, play/pause/step/time scale."""

from __future__ import annotations

from PySide6.QtCore import QElapsedTimer, QObject, Qt, QTimer, Signal

__all__ = [
    "FRAME_MS",
    "STEP_S",
    "AnimationClock",
]

#: Frame interval the clock ticks at, in milliseconds (~60 fps).
FRAME_MS = 16
#: One "step" while paused, in seconds of animation time.
STEP_S = 1.0 / 30.0


class AnimationClock(QObject):
    """Animation time in seconds, advanced by wall time x :attr:`time_scale` while playing.

    Signals
    -------
    ticked(float)
        The animation time changed (each frame while playing, or on a step/reset).
    playing_changed(bool)
        Play or pause.
    """

    ticked = Signal(float)
    playing_changed = Signal(bool)

    def __init__(self, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self._time_s = 0.0
        self.time_scale = 1.0
        self._timer = QTimer(self)
        self._timer.setTimerType(Qt.TimerType.PreciseTimer)
        self._timer.setInterval(FRAME_MS)
        self._timer.timeout.connect(self._on_timeout)
        self._elapsed = QElapsedTimer()

    @property
    def time_s(self) -> float:
        """Current animation time, seconds (>= 0)."""
        return self._time_s

    @property
    def playing(self) -> bool:
        """True while the clock advances by itself."""
        return self._timer.isActive()

    def play(self) -> None:
        """Start advancing."""
        if not self.playing:
            self._elapsed.start()
            self._timer.start()
            self.playing_changed.emit(True)

    def pause(self) -> None:
        """Stop advancing (the time stays)."""
        if self.playing:
            self._timer.stop()
            self.playing_changed.emit(False)

    def toggle(self) -> None:
        """Play when paused, pause when playing."""
        if self.playing:
            self.pause()
        else:
            self.play()

    def step(self, seconds: float = STEP_S) -> None:
        """Advance by `seconds` of animation time (used while paused)."""
        self.seek(self._time_s + seconds)

    def seek(self, time_s: float) -> None:
        """Jump to `time_s` (clamped at 0)."""
        self._time_s = max(0.0, float(time_s))
        self.ticked.emit(self._time_s)

    def _on_timeout(self) -> None:
        dt = self._elapsed.restart() / 1000.0
        # A stalled event loop (a modal dialog, a long frame) must not make the leaf jump.
        self._time_s += min(dt, 0.1) * self.time_scale
        self.ticked.emit(self._time_s)
