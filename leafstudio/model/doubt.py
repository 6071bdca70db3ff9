"""Why the digitiser may be unsure of a leaf: :class:`LeafWarning` and its known codes."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "MAX_WARNING_CODE_CHARS",
    "MAX_WARNING_MESSAGE_CHARS",
    "WARNING_CODES",
    "LeafWarning",
]

#: The warnings the digitiser gives, by code: what each says when the result may be wrong.
WARNING_CODES: dict[str, str] = {
    "touches_border": "touches the image border: the leaf may be cut off",
    "merged": "looks like several leaves or objects that touch, taken as one",
    "thin_lines": "is made of thin lines (a frame, a drawing, a crack), not a leaf blade",
    "regular_pattern": (
        "has the straight edges and right angles of a made object (a grid, a chart, a "
        "checkerboard), not a leaf"
    ),
    "background_in_texture": (
        "has background colour in its texture: the outline may run outside the leaf"
    ),
    "axis_uncertain": (
        "has an uncertain tip-base axis: its length, width and petiole may be wrong"
    ),
    "no_scale": "has no scale: lengths and areas are in pixels",
    "scale_conflict": "has two scales that disagree: check which one is right",
}

#: Longest warning code and message accepted (a file can't hold a novel here).
MAX_WARNING_CODE_CHARS = 64
MAX_WARNING_MESSAGE_CHARS = 1000


@dataclass(frozen=True)
class LeafWarning:
    """Something about a digitised leaf that may make it wrong: the digitiser is unsure.

    Parameters
    ----------
    code : str
        A stable name for the kind of doubt, e.g. one of :data:`WARNING_CODES`; codes this
        version does not know (from a newer file) are kept.
    message : str
        What to tell the user, with the figures that raised the doubt.

    Examples
    --------
    >>> LeafWarning.of("touches_border").message
    'touches the image border: the leaf may be cut off'
    """

    code: str
    message: str

    def __post_init__(self) -> None:
        for name, limit in (
            ("code", MAX_WARNING_CODE_CHARS),
            ("message", MAX_WARNING_MESSAGE_CHARS),
        ):
            value = getattr(self, name)
            if not isinstance(value, str) or not value.strip():
                raise ValueError(f"{name}: must be a non-empty string, got {value!r}")
            if len(value) > limit or "\n" in value:
                raise ValueError(f"{name}: must be one line of at most {limit} characters")

    @classmethod
    def of(cls, code: str, detail: str = "") -> LeafWarning:
        """The warning of a known `code`, its standard message followed by `detail`."""
        if code not in WARNING_CODES:
            raise ValueError(f"code: must be one of {sorted(WARNING_CODES)}, got {code!r}")
        text = WARNING_CODES[code]
        return cls(code, f"{text} ({detail})" if detail else text)
