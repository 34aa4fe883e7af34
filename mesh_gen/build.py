"""The mesh of a case: sizes, placement, boundary nodes, Delaunay, geometry.

``build_mesh(case)`` runs the steps of Cusatis 2011 Sec. 2 / the paper's Sec. 2.2.2:

1. aggregate sizes from the Fuller curve until the simulated volume is reached
   (:mod:`mesh_gen.sieve`);
2. random sequential addition, largest first (:mod:`mesh_gen.placement`);
3. zero-size boundary nodes on vertices, edges and surfaces (:mod:`mesh_gen.geometry`);
4. Delaunay tetrahedralization of all nodes; for a hollow cylinder the tets of the
   hole are removed;
5. facets, cells, boundary faces, flow lattice, named sets
   (:func:`mesh_gen.tessellation.mesh_from_nodes`).

All randomness flows from ``[mesh] seed``: the sizes and the surface jitter from a
numpy ``Generator``, the placement from the numba kernel seeded with the same seed.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
from scipy.spatial import Delaunay

from mesh_gen import sieve
from mesh_gen.mesh import INDEX, Mesh
from mesh_gen.params import GENERATOR_VERSION, DeckMeshParams, MeshParams
from mesh_gen.placement import place_particles
from mesh_gen.tessellation import mesh_from_nodes, peel_surface_slivers
from mldpm_case import Case, CaseConfig, CaseError, as_config, require

Progress = Callable[[str], None]


def _quiet(msg: str) -> None:
    pass


def build_mesh(case: CaseConfig | Case, progress: Progress | None = None) -> Mesh:
    """Generate the mesh described by the ``[mesh]`` section of ``case``.

    Parameters
    ----------
    case : mldpm_case.CaseConfig (or a parsed :class:`mldpm_case.Case`)
        A case whose ``[mesh]`` section is validated first (no work is done on bad input).
    progress : callable, optional
        Called with a short message before each step.

    Raises
    ------
    mldpm_case.CaseError
        For invalid input, and when the aggregates cannot be packed.
    """
    case = as_config(case, ("mesh",))
    params = require(case, "mesh", "the mesh generator")
    if isinstance(params, DeckMeshParams):  # [mesh] deck = "...": import, do not generate
        from mesh_gen.deck_import import import_deck

        (progress or _quiet)(f"importing deck {params.deck}")
        return import_deck(params.deck, params=params)
    return build_mesh_from_params(params, progress=progress, case_path=case.path)


def build_mesh_from_params(
    params: MeshParams, progress: Progress | None = None, case_path: str = "<string>"
) -> Mesh:
    say = progress or _quiet
    t0 = time.perf_counter()
    domain = params.domain
    rng = np.random.default_rng(params.seed)

    say("sizing aggregates (Fuller curve)")
    target = params.simulated_fraction * domain.volume
    diameters = sieve.sample_diameters(rng, target, params.d_min, params.d_max, params.n_F)

    say(f"placing {diameters.size} aggregates")
    coords, n_placed = place_particles(
        diameters, domain, params.surface_offset, params.min_distance_factor, params.seed
    )
    if n_placed < diameters.size:
        key = "[mesh.aggregates.mix] c" if params.mix else "[mesh.aggregates] volume_fraction"
        placed = float(np.sum(np.pi / 6.0 * diameters[:n_placed] ** 3)) / domain.volume
        raise CaseError(
            f"{case_path}: {key}: only {n_placed} of {diameters.size} aggregates could be placed "
            f"(simulated fraction reached {placed:.3f} of the requested "
            f"{params.simulated_fraction:.3f}); the volume fraction is beyond what can be packed "
            "with this min_distance_factor and surface_offset: lower it"
        )

    say("boundary nodes")
    bnodes = domain.boundary_nodes(params.boundary_spacing, rng)
    all_coords = np.concatenate([coords, bnodes])
    all_diam = np.concatenate([diameters, np.zeros(bnodes.shape[0])])
    node_sets = domain.node_sets(all_coords)

    say(f"Delaunay tetrahedralization of {all_coords.shape[0]} nodes")
    simplices = Delaunay(all_coords).simplices.astype(INDEX)
    keep = domain.keep_tets(all_coords[simplices].mean(axis=1))
    n_hull = int(simplices.shape[0])
    simplices = peel_surface_slivers(all_coords, simplices[keep], node_sets)
    n_peeled = n_hull - int((~keep).sum()) - simplices.shape[0]

    say(f"facets, cells and flow lattice of {simplices.shape[0]} tets")
    meta = {
        "generator": "mesh_gen",
        "generator_version": GENERATOR_VERSION,
        "params": params.as_dict(),
        "seed": params.seed,
        "domain_volume": domain.volume,
        "volume_error_bound": domain.polygonal_volume_error(params.boundary_spacing),
        "n_aggregates": int(diameters.size),
        "n_boundary_nodes": int(bnodes.shape[0]),
        "removed_outside_tets": int((~keep).sum()),
        "peeled_surface_slivers": int(n_peeled),
        "set_names": list(domain.set_names),
    }
    mesh = mesh_from_nodes(all_coords, all_diam, tets=simplices, node_sets=node_sets, metadata=meta)
    mesh.metadata["seconds"] = time.perf_counter() - t0
    return mesh
