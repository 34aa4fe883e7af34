"""Reuse a generated mesh: one file per distinct ``[mesh]`` section.

The key is :meth:`mesh_gen.params.MeshParams.digest`, a sha256 over the validated
``[mesh]`` parameters with their defaults filled in, the mesh format version and
the generator version. Two cases that differ only outside ``[mesh]`` (material,
loads, schedule) therefore share one mesh; changing the seed, a size or a default
of the generator makes a new one. A ``[mesh] deck = ...`` mesh is keyed by the content
of the deck's ``.inp`` and ``_particles.dat`` (not their path) and the importer
version. The cache directory is ``$MLDPM_CACHE`` if set,
else ``~/.cache/mldpm``.
"""

from __future__ import annotations

import json
import logging
import os
from pathlib import Path

from mesh_gen.build import Progress, build_mesh_from_params
from mesh_gen.io import MeshFileError, read_mesh, write_mesh
from mesh_gen.mesh import Mesh
from mesh_gen.params import DeckMeshParams
from mldpm_case import Case, CaseConfig, as_config, require

_log = logging.getLogger(__name__)


def default_cache_dir() -> Path:
    """``$MLDPM_CACHE`` or ``~/.cache/mldpm``."""
    env = os.environ.get("MLDPM_CACHE")
    return Path(env).expanduser() if env else Path.home() / ".cache" / "mldpm"


def _same_params(a: dict, b: dict) -> bool:
    return json.dumps(a, sort_keys=True) == json.dumps(json.loads(json.dumps(b)), sort_keys=True)


def mesh_for_case(
    case: CaseConfig | Case, cache_dir: str | Path | None = None, progress: Progress | None = None
) -> tuple[Mesh, Path]:
    """The mesh of ``case``'s ``[mesh]`` section, from the cache or freshly built.

    Returns
    -------
    (Mesh, Path)
        The mesh and the cached mesh.h5 it lives in. A cached file that cannot be
        read (other format version, a dataset that fails its checksum) or whose stored
        parameters differ is rebuilt and overwritten, with a note on stderr.
    """
    case = as_config(case, ("mesh",))  # validates before any work or any file
    params = require(case, "mesh", "the mesh generator")
    folder = Path(cache_dir).expanduser() if cache_dir is not None else default_cache_dir()
    path = folder / f"mesh-{params.digest()[:20]}.h5"
    if path.is_file():
        try:
            mesh = read_mesh(path)
            if _same_params(mesh.metadata.get("params", {}), params.as_dict()):
                if progress:
                    progress(f"reusing cached mesh {path}")
                return mesh, path
        except MeshFileError as exc:  # damaged, edited or of another version: make it anew
            _log.warning(f"note: rebuilding the cached mesh: {exc}")
    if isinstance(params, DeckMeshParams):
        from mesh_gen.deck_import import import_deck

        if progress:
            progress(f"importing deck {params.deck}")
        mesh = import_deck(params.deck, params=params)
    else:
        mesh = build_mesh_from_params(params, progress=progress, case_path=case.path)
    write_mesh(mesh, path)
    return mesh, path
