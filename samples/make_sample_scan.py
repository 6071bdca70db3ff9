"""Make ``samples/cornus_sample_scan.png``, LeafStudio's bundled sample leaf scan.

The leaf imitates the paper's study leaf, *Cornus walteri* (Lin & He 2007, §1: a broad
elliptic-to-ovate blade 6-13 cm long and 3-9 cm wide, petiole 2-6.5 cm): a 10 x 6 cm ovate blade
with arcuate veins on a 4 cm, slightly curved petiole, laid a little askew on 1 mm graph paper
(heavier lines every 5 and 10 mm), as in the paper, and scanned with a mild blur, sensor noise,
a soft drop shadow and a few dust specks.

Format: 150 dpi lossless PNG (about 1 MB; 300 dpi would be about four times that). The DPI tag
is written, and the exact truth (areas, lengths, key points, the specs and the seed) is embedded
as JSON in the PNG text chunk ``truth``, so the scan can be checked or regenerated::

    from PIL import Image
    truth = json.loads(Image.open("samples/cornus_sample_scan.png").info["truth"])

The image is made by :func:`leafstudio.testing.synthesize_scan`, so it can be shipped
freely (it is not a copy of any real scan). Regenerate it from the repository root with::

    python samples/make_sample_scan.py
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
if str(REPO_ROOT) not in sys.path:  # runnable from a checkout without installing
    sys.path.insert(0, str(REPO_ROOT))

from leafstudio.testing import (  # noqa: E402
    LeafSpec,
    ScanSpec,
    synthesize_scan,
    write_scan,
)

OUTPUT = Path(__file__).resolve().parent / "cornus_sample_scan.png"
SEED = 20070601

LEAF = LeafSpec(
    blade_length_cm=10.0,
    blade_width_cm=6.0,
    shape="ovate",
    petiole_length_cm=4.0,
    petiole_width_cm=0.25,
    petiole_curvature_per_cm=0.08,
    holes=0,
    colour="green",
)
SCAN = ScanSpec(
    dpi=150.0,
    background="graph-paper",
    grid_period_mm=1.0,
    rotation_deg=-8.0,
    margin_cm=2.0,
    blur_px=0.8,
    jpeg_quality=None,
    noise_std=1.5,
    dust=8,
    shadow=True,
)


def main() -> None:
    """Generate the sample scan and write it, with its truth, next to this script."""
    scan = synthesize_scan(LEAF, SCAN, rng=SEED)
    truth = {"seed": SEED, **scan.truth()}
    write_scan(scan, OUTPUT, dpi=SCAN.dpi, metadata={"truth": json.dumps(truth)})
    height, width = scan.image_rgb.shape[:2]
    print(
        f"wrote {OUTPUT.name}: {width} x {height} px at {SCAN.dpi:g} dpi, "
        f"{OUTPUT.stat().st_size} bytes; blade {scan.blade_length_cm:g} x "
        f"{scan.blade_width_cm:g} cm, petiole {scan.petiole_length_cm:g} cm, "
        f"tissue {scan.tissue_area_cm2:.3f} cm2, grid {scan.grid_period_px:.4f} px"
    )


if __name__ == "__main__":
    main()
