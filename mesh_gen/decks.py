"""The Abaqus M-LDPM deck import, in one place (the facade of four modules).

- :mod:`mesh_gen.deck_reader`: the file format: keywords, ``.dat`` files, the deck;
- :mod:`mesh_gen.deck_geometry`: our frame, our set names, tets and surfaces;
- :mod:`mesh_gen.deck_import`: :func:`import_deck`, our mesh from a deck;
- :mod:`mesh_gen.deck_check`: :func:`cross_check` against the deck's own files.

The case file of a deck is written by :mod:`mldpm_case.deck`. See ``docs/interop.md``.
"""

from __future__ import annotations

from mesh_gen.deck_check import (
    cross_check,
)
from mesh_gen.deck_geometry import (
    DISK_SETS,
    PRISM_SETS,
    delaunay_tets,
    infer_sets,
    oriented_tets,
    surface_of,
)
from mesh_gen.deck_import import (
    import_deck,
)
from mesh_gen.deck_reader import (
    FLOW_PROPERTIES,
    LDPM_PARAMETERS,
    MM,
    MM2,
    MPA,
    MPA_S,
    PAPER_DECKS,
    TET_SOURCES,
    TONNE_PER_MM3,
    Deck,
    DeckError,
    FlowDeck,
    Keyword,
    ParticleData,
    deck_dir,
    deck_error,
    deck_files,
    parse_elements,
    parse_float,
    parse_id_set,
    parse_int,
    parse_nodes,
    parse_parameters,
    read_deck,
    read_exchange_times,
    read_face_facets,
    read_facet_mp,
    read_flow_deck,
    read_keywords,
    read_lines,
    read_particles_dat,
)

__all__ = [
    "DISK_SETS",
    "Deck",
    "DeckError",
    "FLOW_PROPERTIES",
    "FlowDeck",
    "Keyword",
    "LDPM_PARAMETERS",
    "MM",
    "MM2",
    "MPA",
    "MPA_S",
    "PAPER_DECKS",
    "PRISM_SETS",
    "ParticleData",
    "TET_SOURCES",
    "TONNE_PER_MM3",
    "cross_check",
    "deck_dir",
    "deck_error",
    "deck_files",
    "delaunay_tets",
    "import_deck",
    "infer_sets",
    "oriented_tets",
    "parse_elements",
    "parse_float",
    "parse_id_set",
    "parse_int",
    "parse_nodes",
    "parse_parameters",
    "read_deck",
    "read_exchange_times",
    "read_face_facets",
    "read_facet_mp",
    "read_flow_deck",
    "read_keywords",
    "read_lines",
    "read_particles_dat",
    "surface_of",
]
