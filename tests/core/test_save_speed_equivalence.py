"""The fast save path (issue 18) writes what loads back to the very same model.

The document's number arrays are formatted in one pass, the texture PNG is written by the
format's own encoder ("Up" filter, zlib) and :mod:`leafstudio.io` imports its submodules on
first use. Checked here: the JSON text equals the general path's text (a reference copy
below) on real and synthetic documents, floats round-trip exactly, the PNG decodes to exactly
the pixels, real scans' models load back equal and still validate against the schema, and
the lazy package gives the same objects as its submodules.
"""

from __future__ import annotations

import io
import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

from leafstudio.digitize.build import build_leaf
from leafstudio.io import LeafModelError, load_leaf, save_leaf
from leafstudio.io import _texture_file as texture_file
from leafstudio.io._json_text import dumps
from leafstudio.io.leaf_json import encode_png, model_to_json, schema
from leafstudio.model import LeafModel
from leafstudio.testing import LeafSpec, ScanSpec, synthesize_scan

__all__: list[str] = []

LEAFAREA = ["A1-01", "A123-01", "A123-02", "A2", "A300-1"]


def _reference_dumps(document: dict[str, Any]) -> str:
    """The layout written element by element with :func:`json.dumps` (the general path)."""

    def dump(value: Any, depth: int) -> str:
        pad = " " * (depth + 1)
        if isinstance(value, dict):
            if not value:
                return "{}"
            items = [f"{pad}{json.dumps(k)}: {dump(v, depth + 1)}" for k, v in value.items()]
            return "{\n" + ",\n".join(items) + "\n" + " " * depth + "}"
        if isinstance(value, list):
            if not value:
                return "[]"
            if all(not isinstance(v, dict | list) for v in value):
                return "[" + ", ".join(scalar(v) for v in value) + "]"
            rows = ",\n".join(pad + dump(v, depth + 1) for v in value)
            return "[\n" + rows + "\n" + " " * depth + "]"
        return scalar(value)

    def scalar(value: Any) -> str:
        if isinstance(value, float):
            return float.__repr__(value)
        return json.dumps(value, ensure_ascii=False)

    return dump(document, 0) + "\n"


@pytest.fixture(scope="module")
def real_models(scans_dir: Path) -> list[LeafModel]:
    return [build_leaf(scans_dir / f"leafarea__{name}.jpeg") for name in LEAFAREA]


@pytest.fixture(scope="module")
def synthetic_model() -> LeafModel:
    truth = synthesize_scan(
        LeafSpec(blade_length_cm=5, blade_width_cm=3, petiole_length_cm=1.2),
        ScanSpec(dpi=80, margin_cm=0.5),
        rng=11,
    )
    return build_leaf(truth.image_rgb, dpi=80)


def _assert_loads_equal(model: LeafModel, path: Path) -> None:
    """`path`, saved from `model`, loads to the same document and exactly the same pixels."""
    loaded = load_leaf(path)
    folder = path.parent.resolve()
    assert model_to_json(loaded, folder, {}) == model_to_json(model, folder, {})
    assert loaded.texture_rgba.dtype == np.uint8
    np.testing.assert_array_equal(loaded.texture_rgba, model.texture_rgba)
    assert loaded.texture_origin_px == model.texture_origin_px


def test_real_scans_models_load_back_equal_and_validate(
    real_models: list[LeafModel], tmp_path: Path
) -> None:
    jsonschema = pytest.importorskip("jsonschema")
    (tmp_path / "first").mkdir()
    (tmp_path / "again").mkdir()
    for i, model in enumerate(real_models):
        for mode in ("embedded", "external"):
            path = tmp_path / "first" / f"leaf{i}-{mode}.json"
            save_leaf(model, path, texture=mode)  # type: ignore[arg-type]
            _assert_loads_equal(model, path)
            jsonschema.validate(json.loads(path.read_text("utf-8")), schema())
            again = tmp_path / "again" / path.name
            save_leaf(load_leaf(path), again, texture=mode)  # type: ignore[arg-type]
            assert again.read_bytes() == path.read_bytes()


def test_synthetic_model_loads_back_equal(synthetic_model: LeafModel, tmp_path: Path) -> None:
    save_leaf(synthetic_model, tmp_path / "s.json")
    _assert_loads_equal(synthetic_model, tmp_path / "s.json")


def test_documents_text_equals_the_general_paths(
    real_models: list[LeafModel], synthetic_model: LeafModel, tmp_path: Path
) -> None:
    for model in [*real_models, synthetic_model]:
        document = model_to_json(model, tmp_path, {"data_uri": "x"})
        document["extras"] = {"rows": [[1, 2.5], [True, None]], "flags": [True, False, 1]}
        assert dumps(document) == _reference_dumps(document)


@pytest.mark.parametrize(
    "value",
    [
        [1.5, -0.0, 1e-310, 2.0**60, -3.25e21, 0.1 + 0.2],
        [1, 2, -3, 10**30],
        [True, False],
        [1, 2.0],
        [1, True],
        [[1.0, 2.0], [3.0, 4.0]],
        [[1.0, 2.0, 3.0], [4.0], []],
        [[1, 2, 3], [4, 5, 6]],
        [[1, 2], [3.5, 4.5]],
        [[], []],
        [[True, 1], [0, 1]],
        [[1.0, [2.0]], [3.0]],
        [{}, []],
        [[{}], [1.0]],
        [[np.float64(0.5), 1.5]],
        [[[1.0, 2.0], [3.0, 4.0]], [[5.0, 6.0]]],
        ["a", 1.0],
        [["", "x"], ["y", 2]],
        [None, 1.0],
    ],
)
def test_odd_lists_read_as_the_general_path_writes_them(value: list[Any]) -> None:
    document = {"a": value, "b": {"c": [value, value]}}
    text = dumps(document)
    assert text == _reference_dumps(document)
    assert json.loads(text) == json.loads(json.dumps(document, default=float))


def test_floats_round_trip_exactly() -> None:
    rng = np.random.default_rng(3)
    bits = rng.integers(0, 2**64, 20000, dtype=np.uint64).view(np.float64)
    values = np.concatenate([bits[np.isfinite(bits)], rng.normal(0, 1e3, 20000)])
    rows = values[: len(values) // 3 * 3].reshape(-1, 3)
    back = json.loads(dumps({"flat": values.tolist(), "rows": rows.tolist()}))
    np.testing.assert_array_equal(np.array(back["flat"]).view(np.uint64), values.view(np.uint64))
    np.testing.assert_array_equal(np.array(back["rows"]).view(np.uint64), rows.view(np.uint64))


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_numbers_are_still_refused(bad: float) -> None:
    for value in ([1.0, bad], [[1.0, 2.0], [bad, 3.0]], [[1.0], [2.0, bad]]):
        with pytest.raises(LeafModelError, match="non-finite"):
            dumps({"a": value})


def _decoded(png: bytes) -> np.ndarray[Any, np.dtype[np.uint8]]:
    with Image.open(io.BytesIO(png)) as image:
        assert image.format == "PNG" and image.mode == "RGBA"
        image.load()
        return np.asarray(image, dtype=np.uint8)


@pytest.mark.parametrize("shape", [(1, 1), (1, 9), (7, 1), (255, 3), (256, 4), (257, 5), (600, 31)])
def test_the_png_decodes_to_exactly_the_pixels(shape: tuple[int, int]) -> None:
    rng = np.random.default_rng(sum(shape))
    rgba = rng.integers(0, 256, (*shape, 4), dtype=np.uint8)
    rgba[: shape[0] // 2, :, 3] = 0  # a transparent band, as around a leaf
    png = encode_png(rgba)
    np.testing.assert_array_equal(_decoded(png), rgba)
    assert png == encode_png(rgba.copy())  # deterministic
    assert texture_file.png_size(png) == shape


def test_a_texture_split_over_several_idat_chunks_decodes(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    rgba = np.random.default_rng(1).integers(0, 256, (300, 200, 4), dtype=np.uint8)
    monkeypatch.setattr(texture_file, "_PNG_MAX_CHUNK", 1000)
    png = encode_png(rgba)
    assert png.count(b"IDAT") > 10
    np.testing.assert_array_equal(_decoded(png), rgba)


def test_real_textures_decode_exactly_and_not_bigger(real_models: list[LeafModel]) -> None:
    for model in real_models:
        rgba = model.texture_rgba
        png = encode_png(rgba)
        np.testing.assert_array_equal(_decoded(png), rgba)
        np.testing.assert_array_equal(_decoded(encode_png(rgba[::2, ::3])), rgba[::2, ::3])
        pillow = io.BytesIO()
        Image.fromarray(rgba, mode="RGBA").save(pillow, format="PNG", compress_level=1)
        assert len(png) <= len(pillow.getvalue()) * 1.05


def test_the_io_package_is_lazy_and_gives_its_submodules_objects() -> None:
    code = (
        "import sys\nimport leafstudio.io\n"
        "assert not [m for m in sys.modules if m.startswith('leafstudio.io.')], sys.modules\n"
        "from leafstudio.io import save_leaf, load_leaf\n"
        "assert 'pygltflib' not in sys.modules and 'leafstudio.io.gltf' not in sys.modules\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
    import leafstudio.io.gltf
    import leafstudio.io.gltf_plant
    import leafstudio.io.leaf_json
    import leafstudio.io.plant_json

    for name in leafstudio.io.__all__:
        owners = [
            m
            for m in (
                leafstudio.io.leaf_json,
                leafstudio.io.plant_json,
                leafstudio.io.gltf,
                leafstudio.io.gltf_plant,
            )
            if name in vars(m)
        ]
        assert getattr(leafstudio.io, name) is getattr(owners[0], name), name
        assert name in dir(leafstudio.io)
    with pytest.raises(AttributeError, match="no_such_name"):
        leafstudio.io.no_such_name  # noqa: B018
