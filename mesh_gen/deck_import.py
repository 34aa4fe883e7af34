"""Import a deck: our :class:`~mesh_gen.mesh.Mesh` from the files the deck reader read."""

from __future__ import annotations

from pathlib import Path

from mesh_gen.deck_geometry import oriented_tets
from mesh_gen.deck_reader import Deck, DeckError, read_deck


def import_deck(path, params=None, tets: str | None = None, deck: Deck | None = None):
    """Build our mesh from an M-LDPM deck (its case file: :mod:`mldpm_case.deck`).

    Parameters
    ----------
    path : str or Path
        the LDPM ``.inp`` of the deck; its companions are found by stem.
    deck : Deck, optional
        the deck already read by :func:`read_deck` (read from ``path`` if absent).

    Returns
    -------
    Mesh
        built by :func:`mesh_gen.tessellation.mesh_from_nodes` from the deck's
        particles and tets [m]; node sets named as in :data:`PRISM_SETS` /
        :data:`DISK_SETS`; ``metadata["source"] = "abaqus-deck"``;
        ``metadata["params"]`` the :class:`~mesh_gen.params.DeckMeshParams`
        (``params`` if given, else computed from ``path``) so that the file is
        the one the cache makes for ``[mesh] deck = ...``.
    """
    from mesh_gen.params import DeckMeshParams, deck_content_digest
    from mesh_gen.tessellation import mesh_from_nodes

    p = Path(path).resolve()
    if params is None:
        if not p.is_file():
            raise DeckError(f"{p}: deck not found")
        params = DeckMeshParams(deck=str(p), content=deck_content_digest(p), tets=tets or "deck")
    elif tets is not None and tets != params.tets:
        raise ValueError(f"tets={tets!r} contradicts params.tets={params.tets!r}")
    if deck is None:
        deck = read_deck(path, tets=params.tets)
    tets = oriented_tets(deck.coords, deck.tets)
    meta = {
        "source": "abaqus-deck",
        "deck": str(Path(path).resolve()),
        "deck_units": "mm, MPa, s, tonne/mm^3 (converted to SI)",
        "deck_set_names": dict(deck.set_names),
        "deck_frame": {
            "axes": list(deck.axes),
            "shift_m": deck.shift.tolist(),
            "rule": "ours[:, i] = deck_mm[:, axes[i]] * 1e-3 - shift_m[i]",
        },
        "loaded_set": deck.loaded_set,
        "tets_source": deck.tets_source,
        "surfaces": dict(deck.surfaces),
        "params": params.as_dict(),
        "n_aggregates": deck.n_aggregates,
    }
    mesh = mesh_from_nodes(
        deck.coords, deck.diameter, tets=tets, node_sets=deck.node_sets, metadata=meta
    )
    return mesh
