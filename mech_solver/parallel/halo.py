"""The per-rank view of a partitioned mesh and the one ghost exchange per step.

Ownership (``owner computes``, LAMMPS' "newton off"):

* a rank owns the particles METIS gave it and integrates only those;
* it computes every tet that has at least one owned node: its *interior*
  tets (all four nodes owned) and its *boundary* tets (some node owned by
  another rank). A boundary tet is therefore computed by every rank owning
  one of its nodes; the copies see bit-identical inputs (the same ghost
  kinematics, the same history) and so stay bit-identical, and each owned
  particle gets the force of every facet it touches without a second,
  reverse exchange of ghost forces. A facet's record (output, energy) is
  kept by one rank only, the owner of its tet (:attr:`LocalLayout.tet_owned`,
  the owner of the tet's first node);
* the nodes of the boundary tets that the rank does not own are its ghost
  particles; their displacements and rotations (6 float64 = 48 bytes each)
  come from their owners once per step (:class:`Halo`).

Local numbering: particles owned first (ascending global id), then ghosts
(ascending); tets interior first, then boundary (each ascending); facet
``12 i + j`` of local tet ``i`` is facet ``12 t + j`` of global tet ``t``.
The particle -> facet CSR of the owned particles lists each particle's
facets in ascending *global* facet order, so the per-particle force sum is
done in the same order as the serial solver's ``csr`` scatter, whatever the
partition.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: MPI tag of the ghost exchange
TAG_GHOST = 11


def ghost_pairs(parts: np.ndarray, tet_nodes: np.ndarray) -> np.ndarray:
    """Unique (particle, rank) pairs: ``particle`` is a ghost of ``rank``, sorted."""
    tn = np.asarray(tet_nodes, dtype=np.int64)
    tp = parts[tn]  # owner of each node
    node = np.repeat(tn, 4, axis=1).reshape(-1)  # node a with every owner b
    rank = np.tile(tp, (1, 4)).reshape(-1)
    keep = parts[node] != rank
    n_parts = int(parts.max()) + 1
    key = np.unique(node[keep] * n_parts + rank[keep])
    return np.stack([key // n_parts, key % n_parts], axis=1)


@dataclass
class LocalLayout:
    """Index maps of one rank (see the module doc); ``*_g`` arrays hold global ids."""

    rank: int
    n_parts: int
    owned_g: np.ndarray  # (n_own,) global particle ids
    ghost_g: np.ndarray  # (n_ghost,)
    tets_g: np.ndarray  # (n_tets_local,) interior then boundary
    n_interior: int  # local tets [0, n_interior) need no ghost data
    facets_g: np.ndarray  # (12 n_tets_local,)
    tet_nodes: np.ndarray  # (n_tets_local, 4) local particle ids
    facet_particles: np.ndarray  # (12 n_tets_local, 2) local particle ids
    tet_owned: np.ndarray  # (n_tets_local,) bool: this rank keeps the record
    csr_ptr: np.ndarray  # (n_own + 1,) int64
    csr_entries: np.ndarray  # 2 k_local + side, ascending global facet per particle
    send: dict  # rank q -> local owned ids whose kinematics q needs
    recv: dict  # rank q -> local ghost ids (n_own + i) owned by q

    @property
    def n_own(self) -> int:
        return int(self.owned_g.size)

    @property
    def n_local(self) -> int:
        return int(self.owned_g.size + self.ghost_g.size)

    @classmethod
    def build(
        cls,
        parts: np.ndarray,
        tet_nodes: np.ndarray,
        facet_particles: np.ndarray,
        rank: int,
        pairs: np.ndarray | None = None,
    ) -> LocalLayout:
        parts = np.asarray(parts)
        tn = np.asarray(tet_nodes, dtype=np.int64)
        n_parts = int(parts.max()) + 1
        n_p = parts.size
        if pairs is None:
            pairs = ghost_pairs(parts, tn)
        owned_g = np.flatnonzero(parts == rank)
        mine = parts[tn] == rank
        computes = mine.any(axis=1)
        interior = mine.all(axis=1)
        t_int = np.flatnonzero(interior)
        t_bnd = np.flatnonzero(computes & ~interior)
        tets_g = np.concatenate([t_int, t_bnd])
        ghost_g = pairs[pairs[:, 1] == rank, 0]
        g2l = np.full(n_p, -1, dtype=np.int64)
        g2l[owned_g] = np.arange(owned_g.size)
        g2l[ghost_g] = owned_g.size + np.arange(ghost_g.size)
        tnl = g2l[tn[tets_g]]
        if (tnl < 0).any():
            raise AssertionError("a computed tet has a node that is neither owned nor a ghost")
        facets_g = (12 * tets_g[:, None] + np.arange(12)).reshape(-1)
        fpl = g2l[np.asarray(facet_particles, dtype=np.int64)[facets_g]]
        # CSR of the owned particles, each particle's facets in ascending global order
        side = np.tile(np.array([0, 1]), facets_g.size)
        p_of = fpl.reshape(-1)
        key_g = 2 * np.repeat(facets_g, 2) + side
        val_l = 2 * np.repeat(np.arange(facets_g.size), 2) + side
        own = p_of < owned_g.size
        p_of, key_g, val_l = p_of[own], key_g[own], val_l[own]
        order = np.lexsort((key_g, p_of))
        ptr = np.zeros(owned_g.size + 1, dtype=np.int64)
        np.cumsum(np.bincount(p_of, minlength=owned_g.size), out=ptr[1:])
        send, recv = {}, {}
        for q in range(n_parts):
            if q == rank:
                continue
            r_ids = ghost_g[parts[ghost_g] == q]
            if r_ids.size:
                recv[q] = np.ascontiguousarray(g2l[r_ids])
            s_ids = pairs[(pairs[:, 1] == q) & (parts[pairs[:, 0]] == rank), 0]
            if s_ids.size:
                send[q] = np.ascontiguousarray(g2l[s_ids])
        return cls(
            rank=rank,
            n_parts=n_parts,
            owned_g=owned_g,
            ghost_g=ghost_g,
            tets_g=tets_g,
            n_interior=int(t_int.size),
            facets_g=facets_g,
            tet_nodes=np.ascontiguousarray(tnl),
            facet_particles=np.ascontiguousarray(fpl.astype(np.int64)),
            tet_owned=parts[tn[tets_g, 0]] == rank,
            csr_ptr=ptr,
            csr_entries=np.ascontiguousarray(val_l[order].astype(np.int64)),
            send=send,
            recv=recv,
        )


class Halo:
    """Nonblocking exchange of ghost kinematics: :meth:`start`, work, :meth:`finish`.

    Each neighbour pair posts one Irecv and one Isend of (n, 6) float64 per
    step; the buffers are allocated once. :attr:`bytes_per_step` counts what
    this rank receives.
    """

    def __init__(self, comm, layout: LocalLayout):
        self.comm = comm
        self.layout = layout
        self._sbuf = {q: np.empty((ids.size, 6)) for q, ids in layout.send.items()}
        self._rbuf = {q: np.empty((ids.size, 6)) for q, ids in layout.recv.items()}
        self._reqs: list = []
        self.bytes_per_step = 48 * sum(ids.size for ids in layout.recv.values())
        self.wait_seconds = 0.0

    def start(self, u: np.ndarray) -> None:
        """Post the receives of the ghosts and the sends of the owned kinematics in ``u``."""
        reqs = []
        for q, buf in self._rbuf.items():
            reqs.append(self.comm.Irecv(buf, source=q, tag=TAG_GHOST))
        for q, buf in self._sbuf.items():
            np.take(u, self.layout.send[q], axis=0, out=buf)
            reqs.append(self.comm.Isend(buf, dest=q, tag=TAG_GHOST))
        self._reqs = reqs

    def finish(self, u: np.ndarray) -> None:
        """Wait for the exchange and write the ghosts' rows of ``u``."""
        import time

        from mpi4py import MPI

        w0 = time.perf_counter()
        MPI.Request.Waitall(self._reqs)
        self.wait_seconds += time.perf_counter() - w0
        self._reqs = []
        for q, buf in self._rbuf.items():
            u[self.layout.recv[q]] = buf
