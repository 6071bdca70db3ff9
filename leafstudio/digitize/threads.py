"""How many threads one build may use: two (the default) or one (a batch worker's budget).

:func:`~leafstudio.digitize.build.build_leaf` runs part of its stages on a second thread
(:func:`second_thread`). A batch gives each of its jobs one core: inside :func:`one_thread`
(or for good, after :func:`use_one_thread`, in a worker process) the build's second thread
is this thread itself (:class:`InlineExecutor`: each queued call is made when it is queued)
and OpenCV runs on one thread. The stages queued on the second thread depend only on their
arguments, never on which thread makes them or when, so a build gives the same model either
way, except that OpenCV on one thread may round a float's last bits differently from OpenCV
on several (batch workers have always built with OpenCV on one thread).
"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Callable, Iterator
from concurrent.futures import Executor, Future, ThreadPoolExecutor
from typing import ParamSpec, TypeVar

import cv2

__all__ = ["InlineExecutor", "one_thread", "one_thread_now", "second_thread", "use_one_thread"]

_P = ParamSpec("_P")
_T = TypeVar("_T")

_lock = threading.Lock()
#: How many :func:`one_thread` blocks are open, plus one after :func:`use_one_thread`.
_one_thread_holds = 0
#: Whether :func:`use_one_thread` was called.
_for_good = False
#: OpenCV's thread count when the first open :func:`one_thread` block opened.
_opencv_threads_before = 0


class InlineExecutor(Executor):
    """An executor that makes each call in :meth:`submit`, on the calling thread.

    The future it returns is done: it holds the call's result or its exception (raised by
    ``future.result()``, as a thread pool's would be), and ``cancel()`` on it returns False.

    Examples
    --------
    >>> with InlineExecutor() as pool:
    ...     future = pool.submit(sum, [1, 2, 3])
    >>> future.done(), future.result()
    (True, 6)
    """

    def submit(self, fn: Callable[_P, _T], /, *args: _P.args, **kwargs: _P.kwargs) -> Future[_T]:
        """``fn(*args, **kwargs)`` made now; its done future."""
        future: Future[_T] = Future()
        try:
            result = fn(*args, **kwargs)
        except BaseException as error:  # (kept for future.result(), as a pool keeps it)
            future.set_exception(error)
        else:
            future.set_result(result)
        return future


def one_thread_now() -> bool:
    """Whether builds started now get one thread (:func:`one_thread`, :func:`use_one_thread`)."""
    return _one_thread_holds > 0


def second_thread() -> Executor:
    """Where a build queues its second thread's stages: one thread, or this thread itself."""
    return InlineExecutor() if one_thread_now() else ThreadPoolExecutor(max_workers=1)


@contextlib.contextmanager
def one_thread() -> Iterator[None]:
    """Builds started in this block (on any thread) get one thread, OpenCV's included.

    OpenCV's thread count is set to 1 for the block and restored after it (the last block
    to close restores the count the first one found). Blocks may nest and overlap.
    """
    global _one_thread_holds, _opencv_threads_before
    with _lock:
        if _one_thread_holds == 0:
            _opencv_threads_before = cv2.getNumThreads()
            cv2.setNumThreads(1)
        _one_thread_holds += 1
    try:
        yield
    finally:
        with _lock:
            _one_thread_holds -= 1
            if _one_thread_holds == 0:
                cv2.setNumThreads(_opencv_threads_before)


def use_one_thread() -> None:
    """From now on every build of this process gets one thread, OpenCV's included.

    For a batch's worker process, which shares the cores with the other workers; calling
    it again changes nothing.
    """
    global _one_thread_holds, _for_good
    with _lock:
        if not _for_good:
            _for_good = True
            _one_thread_holds += 1
        cv2.setNumThreads(1)
