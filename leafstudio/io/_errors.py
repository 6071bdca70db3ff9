"""The leaf model file's error, shared by the modules that read and write the file.

Re-exported as :class:`leafstudio.io.leaf_json.LeafModelError` and
:class:`leafstudio.io.LeafModelError`, where callers import it from.
"""

from __future__ import annotations

__all__ = ["LeafModelError"]


class LeafModelError(ValueError):
    """A leaf model file that cannot be read or written; the message names file and field."""
