"""Per-biped bodies (issue 25): the rows of ``physics.api.StateFields``' body fields, one
per biped, for bipeds of one model or of several morphologies of one structure.

The kernels read each biped's masses, coms, inertias, joint anchors and contact points
from these fields (``kernel_clear`` gives every biped the model's); a body of another
morphology keeps its template's contact candidates (``ModelFields.cand_index``), so every
biped of a batch has the same candidate list and one compiled kernel serves them all.
"""

import numpy as np

from physics.contacts import contact_candidates
from physics.model import BipedModel

BODY_FIELDS = ("body_mass", "body_com", "body_inertia", "body_pos", "cand_pos", "cand_radius")


def body_arrays(model: BipedModel, mass_scale=None, index=None) -> dict[str, np.ndarray]:
    """Rows ``[B, ...]`` of the per-biped body fields (``BODY_FIELDS``) for bipeds of the
    body ``model``: its masses and inertias times ``mass_scale`` [B, n_bodies] (None: one
    row, the model's own), its coms, joint anchors and contact points (those of ``index``,
    a ``ModelFields.cand_index``: the template's candidates; None: its own)."""
    scale = np.ones((1, model.n_bodies)) if mass_scale is None else np.asarray(mass_scale, float)
    _, cand_pos, cand_radius = contact_candidates(model, index)
    rows = lambda a: np.broadcast_to(a, (len(scale), *np.shape(a)))  # noqa: E731
    own = {
        "body_mass": model.body_mass[None],
        "body_com": rows(model.body_com),
        "body_inertia": model.body_inertia[None],
        "body_pos": rows(model.body_pos),
        "cand_pos": rows(cand_pos),
        "cand_radius": rows(cand_radius),
    }
    return scaled(own, scale)


def scaled(arrays: dict[str, np.ndarray], mass_scale) -> dict[str, np.ndarray]:
    """``arrays`` (body rows, or only their ``body_mass`` and ``body_inertia``) with the
    masses and inertias times ``mass_scale`` [B, n_bodies] (a trial's mass jitter)."""
    scale = np.asarray(mass_scale, dtype=np.float64)
    return {
        **arrays,
        "body_mass": arrays["body_mass"] * scale,
        "body_inertia": arrays["body_inertia"] * scale[:, :, None, None],
    }


def bodies_of(model_fields, models, mass_scale) -> dict[str, np.ndarray]:
    """``body_arrays`` of one model per biped, each another morphology of the body of
    ``model_fields`` (a ``physics.api.ModelFields``: its candidates are the points
    ``cand_index`` picks), masses times ``mass_scale`` [B, n_bodies]. ValueError for a
    model of another structure (counts, tree, or fewer sample points). The template's
    picks are valid for a morphology whose sample points coincide where the template's
    do: every arched sole (arc > 0)."""
    m = model_fields.model
    counts = (m.n_bodies, m.n_joints, m.n_dofs, m.n_base_dofs)
    rows = []
    for i, model in enumerate(models):
        try:
            own = (model.n_bodies, model.n_joints, model.n_dofs, model.n_base_dofs)
            if own != counts or not np.array_equal(model.body_parent, m.body_parent):
                raise ValueError("another tree")
            rows.append(body_arrays(model, mass_scale[i : i + 1], model_fields.cand_index))
        except ValueError as e:
            raise ValueError(f"biped {i}: a model of another structure ({e})") from None
    return {k: np.concatenate([r[k] for r in rows]) for k in BODY_FIELDS}


def load_bodies(state, arrays: dict[str, np.ndarray]) -> None:
    """Take ``body_arrays``' rows (or some of their fields) into ``state`` (a
    ``physics.api.StateFields``), one per biped slot (``state.n_envs`` of them)."""
    for name in arrays:
        if name not in BODY_FIELDS:
            raise KeyError(f"{name!r} is no body field ({', '.join(BODY_FIELDS)})")
        field = getattr(state, name)
        field.from_numpy(np.ascontiguousarray(arrays[name], dtype=field.to_numpy().dtype))
