"""The renderer's side of the bending blade: fields to upload, weights to pass.

:func:`deform_fields` computes a model's mode fields (:mod:`leafstudio.geometry.deform`),
packs them for the ``DEFORM`` programs' vertex attributes and picks those programs;
:func:`weights_vector` turns one time's weights into the six uniforms, or None when the
rigid programs must draw (no weights, or all of them zero: today's pixels exactly).
"""

from __future__ import annotations

import moderngl
import numpy as np
from numpy.typing import ArrayLike, NDArray

from leafstudio.geometry.deform import blade_mode_fields, petiole_mode_fields
from leafstudio.model import LeafModel
from leafstudio.motion.deform_params import DeformParams, DeformWeights
from leafstudio.render._scene_gl import Mesh, ScenePrograms, deform_vertex_data, set_uniform

__all__ = [
    "ProgramPair",
    "deform_fields",
    "leaf_draws",
    "packed_fields",
    "weights_vector",
]

F32 = NDArray[np.float32]
#: A mesh's colour and shadow programs.
ProgramPair = tuple[moderngl.Program, moderngl.Program]


def packed_fields(model: LeafModel, deform: DeformParams) -> tuple[F32, F32 | None]:
    """The blade's and the petiole's packed mode fields (V, 36); pure numpy, any thread.

    The petiole's is None when the model has none.
    """
    frame, blade = blade_mode_fields(model, deform)
    petiole: F32 | None = None
    if model.petiole.present:
        pet = petiole_mode_fields(model, frame, deform)
        petiole = deform_vertex_data(pet.positions, pet.normals)
    return deform_vertex_data(blade.positions, blade.normals), petiole


def deform_fields(
    programs: ScenePrograms,
    model: LeafModel,
    deform: DeformParams | None,
    packed: tuple[F32, F32 | None] | None = None,
) -> tuple[tuple[F32 | None, F32 | None], tuple[ProgramPair | None, ProgramPair | None]]:
    """The blade's and the petiole's packed fields (V, 36) and their DEFORM program pairs.

    With `deform` None: ``((None, None), (None, None))``, the rigid leaf only. The petiole's
    entries are None when the model has none. The DEFORM programs are compiled on first use.
    `packed` is :func:`packed_fields` of the model and `deform`, made beforehand (e.g. on
    another thread); None makes it here.
    """
    if deform is None:
        return (None, None), (None, None)
    progs = programs.deformed()
    blade_fields, petiole = packed_fields(model, deform) if packed is None else packed
    return (blade_fields, petiole), (
        (progs.blade, progs.blade_shadow),
        (progs.petiole, progs.petiole_shadow),
    )


def weights_vector(
    deform_weights: DeformWeights | ArrayLike | None, blade: Mesh | None
) -> F32 | None:
    """The six weights as float32, or None when absent or all exactly zero.

    Raises
    ------
    ValueError
        Naming ``deform_weights``: not six finite numbers (one time), or non-zero weights
        for a `blade` uploaded without fields.
    """
    if deform_weights is None:
        return None
    if isinstance(deform_weights, DeformWeights):
        w = np.asarray(deform_weights.stacked, dtype=np.float64)
    else:
        w = np.asarray(deform_weights, dtype=np.float64)
    if w.shape != (6,) or not np.all(np.isfinite(w)):
        raise ValueError(f"deform_weights: need six finite weights (one time), got {w.shape}")
    if not np.any(w):
        return None
    if blade is not None and not blade.deformable:
        raise ValueError("deform_weights: upload the fields first, set_model(..., deform=...)")
    return w.astype(np.float32)


def leaf_draws(
    petiole: Mesh | None, blade: Mesh | None, weights: F32 | None, *, shadow: bool
) -> list[tuple[moderngl.Program, moderngl.VertexArray, Mesh, bool]]:
    """(program, VAO, mesh, is_blade) for the petiole, then the blade, rigid or deformed.

    The colour pass's (`shadow` False) or the shadow pass's; with `weights` the DEFORM
    programs, their ``u_weights`` set.
    """
    which = 1 if shadow else 0
    out = []
    for mesh, is_blade in ((petiole, False), (blade, True)):
        if mesh is None:
            continue
        vao = mesh.vaos[which] if weights is None else mesh.deform_vaos[which]
        prog = vao.program
        if weights is not None:
            set_uniform(prog, "u_weights", weights)
        out.append((prog, vao, mesh, is_blade))
    return out
