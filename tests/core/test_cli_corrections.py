"""``leafstudio digitize SCAN --corrections MODEL.json`` (issue 15): fixes survive a rebuild."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from leafstudio.cli import main
from leafstudio.digitize.build import build_leaf
from leafstudio.digitize.corrections import stroke_polygon
from leafstudio.io.leaf_json import load_leaf, save_leaf
from leafstudio.model.corrections import Corrections, Stroke
from leafstudio.testing import LeafSpec, ScanSpec, synthesize_scan


@pytest.fixture(scope="module")
def scan_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    truth = synthesize_scan(LeafSpec(petiole_length_cm=2.0), ScanSpec(dpi=100), rng=11)
    folder = tmp_path_factory.mktemp("scans")
    path = folder / "leaf.png"
    Image.fromarray(truth.image_rgb).save(path, dpi=(100, 100))
    return path


def _cut_tip(model_size: tuple[int, int], tip: tuple[float, float], base: tuple[float, float]):  # type: ignore[no-untyped-def]
    """A "not leaf" stroke across the blade a fifth of the way down from the tip."""
    tip_a, base_a = np.asarray(tip), np.asarray(base)
    at = tip_a + 0.2 * (base_a - tip_a)
    across = np.array([-(base_a - tip_a)[1], (base_a - tip_a)[0]])
    across /= np.hypot(*across)
    line = np.stack([at - 400 * across, at + 400 * across])
    return Corrections(model_size, strokes=(Stroke("not_leaf", stroke_polygon(line, 3.0)),))


def test_corrections_saved_from_a_build_give_the_same_file(scan_file: Path, tmp_path: Path) -> None:
    plain = build_leaf(scan_file)
    corrections = _cut_tip(plain.source.size_px, plain.landmarks.tip_px, plain.landmarks.base_px)
    fixed = build_leaf(scan_file, corrections=corrections)
    # The tip beyond the cut is gone: the blade is shorter, the model keeps the fix.
    assert fixed.measurements.blade_length < 0.85 * plain.measurements.blade_length
    assert fixed.corrections is corrections
    saved_dir, out_dir = tmp_path / "app", tmp_path / "cli"
    saved_dir.mkdir()
    saved = saved_dir / "leaf.json"
    save_leaf(fixed, saved)
    assert load_leaf(saved).corrections is not None
    assert load_leaf(saved).corrections.same_as(corrections)  # type: ignore[union-attr]
    code = main(["digitize", str(scan_file), "-o", str(out_dir), "--corrections", str(saved)])
    assert code == 0
    assert (out_dir / "leaf.json").read_bytes() == saved.read_bytes()


def test_corrections_of_another_image_size_are_refused(
    scan_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    plain = build_leaf(scan_file)
    rows, cols = plain.source.size_px
    wrong = _cut_tip((rows + 10, cols), plain.landmarks.tip_px, plain.landmarks.base_px)
    old = tmp_path / "old.json"
    save_leaf(
        build_leaf(
            scan_file,
            corrections=_cut_tip((rows, cols), plain.landmarks.tip_px, plain.landmarks.base_px),
        ),
        old,
    )
    doc = old.read_text().replace(
        f'"scan_size_px": [{rows}, {cols}]', f'"scan_size_px": [{rows + 10}, {cols}]'
    )
    old.write_text(doc)
    assert load_leaf(old).corrections.same_as(wrong)  # type: ignore[union-attr]
    out = tmp_path / "out"
    assert main(["digitize", str(scan_file), "-o", str(out), "--corrections", str(old)]) == 2
    err = capsys.readouterr().err
    assert "old.json" in err and "leaf.png" in err and f"{cols} x {rows + 10} px" in err
    assert not list(out.glob("*.json"))


def test_a_model_without_corrections_or_with_all_is_refused(
    scan_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bare = tmp_path / "bare.json"
    save_leaf(build_leaf(scan_file), bare)
    out = tmp_path / "out"
    assert main(["digitize", str(scan_file), "-o", str(out), "--corrections", str(bare)]) == 2
    assert "bare.json: holds no corrections" in capsys.readouterr().err
    assert main(["digitize", str(scan_file), "--all", "--corrections", str(bare)]) == 2
    assert "can't go with --all" in capsys.readouterr().err
    assert main(["digitize", str(scan_file), "--corrections", str(tmp_path / "none.json")]) == 2
    assert "none.json" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize(
    ("old", "new", "words"),
    [
        ('"kind": "not_leaf"', '"kind": "maybe"', "corrections.strokes[0].kind"),
        ('"version": 4', '"version": 2', "corrections: needs format version 3"),
        ('"scan_size_px": [', '"scan_size_px": [0, ', "corrections.scan_size_px"),
    ],
)
def test_broken_corrections_in_a_file_are_named(
    scan_file: Path, tmp_path: Path, old: str, new: str, words: str
) -> None:
    from leafstudio.io import LeafModelError

    plain = build_leaf(scan_file)
    fixed = build_leaf(
        scan_file,
        corrections=_cut_tip(plain.source.size_px, plain.landmarks.tip_px, plain.landmarks.base_px),
    )
    path = tmp_path / "broken.json"
    save_leaf(fixed, path)
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new, 1))
    with pytest.raises(LeafModelError, match=words.replace("[", r"\[").replace("]", r"\]")) as info:
        load_leaf(path)
    assert "broken.json" in str(info.value)


def test_the_schema_takes_a_file_with_corrections(scan_file: Path, tmp_path: Path) -> None:
    import json

    jsonschema = pytest.importorskip("jsonschema")
    from leafstudio.io.leaf_json import schema

    plain = build_leaf(scan_file)
    fixed = build_leaf(
        scan_file,
        corrections=_cut_tip(plain.source.size_px, plain.landmarks.tip_px, plain.landmarks.base_px),
    )
    save_leaf(fixed, tmp_path / "c.json")
    document = json.loads((tmp_path / "c.json").read_text())
    jsonschema.validate(document, schema())
    document["corrections"]["strokes"][0]["kind"] = "maybe"
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(document, schema())
