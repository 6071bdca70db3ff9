"""The process-wide segment store: shared by equal channels, bounded, safe to fill from a thread."""

from __future__ import annotations

import pickle
import threading

import numpy as np
import pytest

from leafstudio.noise import SEGMENT_STORE, NoiseChannel
from leafstudio.noise.channel import SegmentStore

pytestmark = pytest.mark.core


def test_equal_channels_share_segments_and_the_phase_only_shifts_time() -> None:
    a = NoiseChannel(hurst=0.61, period_s=3.0, phase_s=0.0, seed=4242)
    t = np.arange(0.0, 30.0, 1 / 30)
    first = a.sample(t)
    b = NoiseChannel(hurst=0.61, period_s=3.0, phase_s=0.0, seed=4242)
    assert np.array_equal(b.sample(t), first)
    assert b.segments_generated == 0  # every segment came from the store
    shifted = NoiseChannel(hurst=0.61, period_s=3.0, phase_s=1.5, seed=4242)
    assert np.array_equal(shifted.sample(t[t < 28.0]), a.sample(t[t < 28.0] + 1.5))
    assert shifted.segments_generated <= 1  # one more at the far end, at most


def test_a_channel_object_holds_settings_only() -> None:
    channel = NoiseChannel(hurst=0.55, period_s=60.0, seed=77)
    channel.sample(np.arange(0.0, 120.0, 0.02))  # three 1.5 MiB segments and a table
    # What an undo history keeps of it: a few hundred bytes, not the generated signal.
    assert len(pickle.dumps(channel)) < 1000


def test_the_store_is_bounded_in_bytes_least_recent_out() -> None:
    store = SegmentStore(max_bytes=10 * 8000, max_tables=2)
    key = (0.5, 1.0, 0, "rmd")
    for k in range(25):
        store.put(key, k, (np.zeros(1000), 0.0))  # 8000 bytes each
        assert store.nbytes <= store.max_bytes
    assert len(store) == 10
    assert store.get(key, 14) is None and store.get(key, 15) is not None
    store.get(key, 15)  # now the most recent: it outlives 16..24
    store.put(key, 99, (np.zeros(1000), 0.0))
    assert store.get(key, 15) is not None and store.get(key, 16) is None
    held = store.put(key, 15, (np.ones(1000), 0.0))
    assert held[0][0] == 0.0  # the first stored wins: equal settings, equal segment


def test_many_channels_stay_within_the_store_budget() -> None:
    SEGMENT_STORE.clear()
    for seed in range(15):  # 15 winds at a 60 s period: 60 segments of 1.5 MiB
        NoiseChannel(hurst=0.5, period_s=60.0, seed=seed).sample(np.arange(0.0, 150.0, 0.5))
        assert SEGMENT_STORE.nbytes <= SEGMENT_STORE.max_bytes
    assert SEGMENT_STORE.nbytes > SEGMENT_STORE.max_bytes // 2  # it is used, not emptied


def test_prepare_makes_ready_and_matches_sampling_on_this_thread() -> None:
    channel = NoiseChannel(hurst=0.83, period_s=7.0, phase_s=2.0, seed=90210, method="exact")
    assert not channel.is_ready(50.0, 70.0)
    drawn: list[int] = []
    worker = threading.Thread(target=lambda: drawn.append(channel.prepare(50.0, 70.0)))
    worker.start()
    worker.join()
    assert drawn[0] == len(channel.segment_range(50.0, 70.0))
    assert channel.is_ready(50.0, 70.0)
    fresh = NoiseChannel(hurst=0.83, period_s=7.0, phase_s=2.0, seed=90210, method="exact")
    t = np.linspace(50.0, 70.0, 999)
    warmed = fresh.sample(t)
    assert fresh.segments_generated == 0
    SEGMENT_STORE.clear()
    cold = NoiseChannel(hurst=0.83, period_s=7.0, phase_s=2.0, seed=90210, method="exact")
    assert np.array_equal(cold.sample(t), warmed)  # the same signal, drawn either way


def test_concurrent_filling_gives_the_same_signal() -> None:
    SEGMENT_STORE.clear()
    channels = [NoiseChannel(hurst=0.4, period_s=2.0, seed=31337) for _ in range(4)]
    t = np.arange(0.0, 40.0, 1 / 50)
    results: list[np.ndarray] = [np.empty(0)] * 4

    def run(i: int) -> None:
        results[i] = channels[i].sample(t)

    threads = [threading.Thread(target=run, args=(i,)) for i in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    for result in results[1:]:
        assert np.array_equal(result, results[0])
    SEGMENT_STORE.clear()
    assert np.array_equal(NoiseChannel(hurst=0.4, period_s=2.0, seed=31337).sample(t), results[0])
