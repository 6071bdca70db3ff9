"""Thread pools that start on first use and live as long as the process."""

from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor

__all__ = ["LazyPool"]


class LazyPool:
    """A thread pool of ``workers`` threads, started when first asked for (thread-safe).

    One per purpose, shared by the whole process: ``pool = LazyPool(2, "name")`` at module
    level, then ``pool().submit(...)``. Its threads are named ``name_0``, ``name_1``, ...

    Examples
    --------
    >>> pool = LazyPool(1, "leafstudio-doc")
    >>> pool().submit(sum, [1, 2, 3]).result(), pool() is pool()
    (6, True)
    """

    def __init__(self, workers: int, name: str) -> None:
        self._workers, self._name = int(workers), name
        self._lock = threading.Lock()
        self._pool: ThreadPoolExecutor | None = None

    def __call__(self) -> ThreadPoolExecutor:
        """The pool (started now if this is the first call)."""
        with self._lock:
            if self._pool is None:
                self._pool = ThreadPoolExecutor(self._workers, thread_name_prefix=self._name)
            return self._pool
