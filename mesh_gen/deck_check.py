"""Cross-check of a mesh imported from a deck against the deck's own geometry files."""

from __future__ import annotations

import numpy as np

from mesh_gen.deck_reader import MM, Deck, read_face_facets, read_facet_mp


def cross_check(deck: Deck, mesh) -> dict:
    """Compare our mesh built from ``deck`` with the deck's own geometry files.

    Returns a dict of counts and distances (SI), with ``None`` where the deck
    lacks the file:

    * ``facets``: ours vs ``12 x`` the tets of ``*_facetMP.dat``, and whether
      the facetMP maps every tet's 12 facets to one flow node of its own
      (``facet_mp_one_node_per_tet``);
    * ``flow``: the ``U1`` elements of ``*-edgeEle.inp`` split into tet-tet,
      tet-face and face-ghost elements; the tet pairs common to both lattices;
      the distances between the deck's and our tet points and boundary nodes;
    * ``boundary``: our boundary triangles vs the faces of ``*_faceFacets.dat``
      (six sub-triangles each): count, faces whose three nodes coincide with one
      of ours, and the total areas.
    """
    out: dict = {"facets": None, "flow": None, "boundary": None}
    tet_flow = None
    if "facet_mp" in deck.files:
        fm = read_facet_mp(deck.files["facet_mp"]) - 1
        tet_flow = fm[:, 0]
        out["facets"] = {
            "ours": int(mesh.facets.n),
            "deck": int(fm.size),
            "facet_mp_one_node_per_tet": bool(
                (fm == fm[:, :1]).all() and len(np.unique(tet_flow)) == len(tet_flow)
            ),
        }
    if deck.flow is not None and tet_flow is not None:
        fl = deck.flow
        inv = -np.ones(len(fl.node_coords), dtype=np.int64)
        inv[tet_flow] = np.arange(len(tet_flow))
        a, b = inv[fl.elements[:, 0]], inv[fl.elements[:, 1]]
        tt = (a >= 0) & (b >= 0)
        tf = (a >= 0) ^ (b >= 0)
        fw = mesh.flow
        inside = fw.boundary_face < 0
        deck_pairs = {tuple(p) for p in np.sort(np.c_[a[tt], b[tt]], axis=1).tolist()}
        our_pairs = {tuple(p) for p in np.sort(fw.nodes[inside], axis=1).tolist()}
        d_tp = np.linalg.norm(fl.node_coords[tet_flow] - mesh.tets.tet_point, axis=1)
        # deck face nodes vs our boundary flow nodes of the same tet and face
        face_node = np.where(a >= 0, fl.elements[:, 1], fl.elements[:, 0])[tf]
        tet_of = np.where(a >= 0, a, b)[tf]
        ours_b = fw.node_coords[mesh.tets.n :]
        from scipy.spatial import cKDTree

        dist, idx = cKDTree(ours_b).query(fl.node_coords[face_node])
        out["flow"] = {
            "ours_interior": int(inside.sum()),
            "ours_boundary_layer": int((~inside).sum()),
            "ours_total": int(fw.n_elements),
            "deck_u1_total": int(len(fl.elements)),
            "deck_tet_tet": int(tt.sum()),
            "deck_tet_face": int(tf.sum()),
            "deck_face_ghost": int((~tt & ~tf).sum()),
            "common_tet_pairs": len(deck_pairs & our_pairs),
            "tet_point_distance_max": float(d_tp.max()),
            "tet_point_distance_median": float(np.median(d_tp)),
            "face_node_same_tet": float(np.mean(mesh.boundary_faces.tet[idx] == tet_of)),
            "face_node_distance_max": float(dist.max()),
            "face_node_distance_median": float(np.median(dist)),
            "ours_flow_nodes": int(fw.n_nodes),
            "deck_flow_nodes": int(len(fl.node_coords)),
        }
    if "face_facets" in deck.files:
        ids, tri = read_face_facets(deck.files["face_facets"])
        tri = tri[:, :, list(deck.axes)] * MM - deck.shift
        n_faces = len(ids) // 6
        groups = ids.reshape(n_faces, 6) - 1
        node_ok = np.linalg.norm(
            tri[:, 0] - deck.coords[np.clip(ids - 1, 0, len(deck.coords) - 1)], axis=1
        ) <= 1e-9 * float(np.ptp(deck.coords))
        node_ok &= (ids >= 1) & (ids <= len(deck.coords))
        face_keys = {
            tuple(sorted(set(g)))
            for g, ok in zip(groups.tolist(), node_ok.reshape(n_faces, 6).all(axis=1), strict=True)
            if ok
        }
        ours = {tuple(sorted(f)) for f in mesh.boundary_faces.nodes.tolist()}
        area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
        from scipy.spatial import cKDTree

        vdist, _ = cKDTree(deck.coords).query(tri[:, 0])
        out["boundary"] = {
            "ours": int(mesh.boundary_faces.n),
            "deck_faces": int(n_faces),
            # the vertices are those of the specimen's surface mesh, numbered on their own
            "deck_surface_vertices": int(len(np.unique(ids))),
            "deck_vertices_at_a_node": float(np.mean(vdist <= 1e-9 * float(np.ptp(deck.coords)))),
            "deck_vertex_node_distance_max": float(vdist.max()),
            "deck_lines_whose_node_is_a_deck_node": float(node_ok.mean()),
            "common_triangles": len(face_keys & ours),
            "ours_area": float(mesh.boundary_faces.area.sum()),
            "deck_area": float(area.sum()),
        }
    return out
