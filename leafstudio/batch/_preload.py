"""What a local batch's worker server holds before it forks the workers (its preload).

Imported by the ``forkserver`` process of :mod:`leafstudio.batch.runner` (never by the batch's
own process): it imports the digitizer, the model file format and the image decoders' plug-ins,
sets OpenCV to one thread, and makes once the first-call set-up that every worker would
otherwise repeat on its first scan (OpenCV's float RGB -> Lab tables, about 0.1 s of CPU).
Each worker is forked from the server with all of that in place. None of it changes what a
build computes.
"""

from __future__ import annotations

import cv2
import numpy as np
from PIL import Image

# (imported for the modules they load)
import leafstudio.batch.scan
import leafstudio.digitize.build
import leafstudio.io.leaf_json  # noqa: F401

__all__ = ["warm_up"]


def warm_up() -> None:
    """Make the digitizer's first-call set-up in this process, on one thread.

    Loads the image plug-ins PIL registers on first use (:func:`PIL.Image.preinit` and the
    TIFF plug-in the EXIF tags are read with) and builds OpenCV's colour-conversion tables
    by converting one pixel, float and 8-bit.
    """
    from PIL import TiffImagePlugin  # noqa: F401  (the EXIF reader's)

    Image.preinit()
    cv2.setNumThreads(1)
    pixel = np.full((1, 1, 3), 0.5, np.float32)
    cv2.cvtColor(pixel, cv2.COLOR_RGB2Lab)
    cv2.cvtColor((pixel * 255).astype(np.uint8), cv2.COLOR_RGB2LAB)


warm_up()
