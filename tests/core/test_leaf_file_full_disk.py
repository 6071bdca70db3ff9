"""A save that runs out of room (a full disk) leaves the old file whole and no orphan files.

The disk is made "full" for a child process with ``RLIMIT_FSIZE``: any write past the limit fails
with EFBIG, as a write to a full disk fails with ENOSPC, at whatever point of the save it falls.
"""

from __future__ import annotations

import errno
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from leafstudio.io import load_leaf, save_leaf
from leafstudio.paths import samples_dir

pytestmark = [
    pytest.mark.core,
    pytest.mark.skipif(sys.platform == "win32", reason="RLIMIT_FSIZE is POSIX"),
]

SAMPLE_MODEL = samples_dir() / "cornus_sample_leaf.json"

_CHILD = textwrap.dedent(
    """
    import resource, signal, sys
    from leafstudio.io import load_leaf, save_leaf
    model = load_leaf(sys.argv[1])
    model = model.__class__(**{**model.__dict__, "motion": model.motion.with_changes(
        helix_coupling=2.5)})
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a failed write, not a killed process
    limit = int(sys.argv[4])
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    try:
        save_leaf(model, sys.argv[2], texture=sys.argv[3])
    except (OSError, ValueError) as error:  # LeafModelError: "could not save (...)"
        print("refused:", error)
        sys.exit(3)
    print("saved")
    """
)


@pytest.mark.parametrize("texture", ["embedded", "external"])
@pytest.mark.parametrize("limit", [0, 4096, 60_000, 200_000])
def test_a_save_that_runs_out_of_room_leaves_the_old_file_and_no_orphans(
    tmp_path: Path, texture: str, limit: int
) -> None:
    target = tmp_path / "leaf.json"
    save_leaf(load_leaf(SAMPLE_MODEL), target, texture=texture)
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    size = sum(len(b) for b in before.values())
    assert size > limit  # the new save cannot fit under the limit
    run = subprocess.run(
        [sys.executable, "-c", _CHILD, str(SAMPLE_MODEL), str(target), texture, str(limit)],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert run.returncode == 3, run.stdout + run.stderr
    # LeafModelError's one line: the file, then the OS's words for the failed write (EFBIG).
    assert run.stdout == f"refused: {target}: could not save ({os.strerror(errno.EFBIG)})\n"
    assert "Traceback" not in run.stderr
    after = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    assert after == before  # the old model whole, and not one file more or less
    assert load_leaf(target).motion.helix_coupling == pytest.approx(0.5)
