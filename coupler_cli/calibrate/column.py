"""The drained constants of a supported column (the Terzaghi reference's H and b).

Two linear problems on the elastic lattice with the case's own ``[[mech.bc]]`` (every
listed component held at zero: they are supports) and one sparse LU:

* **load**: a pressure ``p`` on the top face set, as the mechanical solver applies it
  (:func:`mech_solver.loads.load_basis`); the mean settlement ``s`` of the top face's
  nodes (the post-processor's measure) gives the column's drained oedometric modulus
  ``H = p L / s``;
* **pore pressure**: a uniform ``p`` acting on every facet as ``-b p n`` (Eq. 8); the
  mean rise ``r`` of the top nodes gives the column's mechanical Biot coefficient
  ``b_m = H r / (p L)``, which a 1-D continuum would give as ``b`` itself.

Both are what the explicit solver would settle to (the same operator, tested in
``tests/test_calibrate_measure.py``); they differ from the isotropic projection of the
kinematic test (:mod:`.virtual`) by the lattice's anisotropy and by the supports.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from mech_solver.loads import bc_dofs, load_basis
from mech_solver.settings import LoadSpec

from .stiffness import Lattice, lattice
from .virtual import LinearTest


@dataclass(frozen=True)
class ColumnConstants:
    """The supported column's drained response [Pa, -]."""

    #: p L / s: drained oedometric modulus along the column [Pa]
    H: float
    #: H r / (p L): mechanical Biot coefficient of the column [-] (0 if b = 0)
    b_m: float
    #: the input b of the facets [-]
    b: float
    L: float
    #: mean top settlement under p [m] and mean top rise under the pore pressure p [m]
    settlement: float
    rise: float
    pressure: float
    seconds: float

    def as_dict(self) -> dict:
        return asdict(self)


def column_constants(
    mesh,
    bcs,
    top: str,
    normal: np.ndarray,
    L: float,
    top_nodes: np.ndarray,
    E0: float,
    alpha: float,
    b: float,
    lat: Lattice | None = None,
    p: float = 1.0e6,
) -> ColumnConstants:
    """H and b_m of the column of the module docstring.

    bcs : the case's ``[[mech.bc]]`` (:class:`mech_solver.settings.BCSpec`), held at zero
    top : face set of the loaded top; ``normal`` its outward unit normal, ``L`` the
        column length [m], ``top_nodes`` the nodes whose mean is the settlement
    """
    import time

    t0 = time.perf_counter()
    if lat is None:
        lat = lattice(mesh)
    if top not in mesh.face_sets:
        raise ValueError(f"no face set {top!r} in the mesh; it has {sorted(mesh.face_sets)}")
    dof, _ = bc_dofs(mesh, tuple(bcs))
    if dof.size == 0:
        raise ValueError(
            "the column has no supports ([[mech.bc]]): its drained response is a rigid motion"
        )
    n_p = lat.coords.shape[0]
    f_top = load_basis(
        mesh,
        LoadSpec(
            name="column test", kind="pressure", set=top, value=p, vector=np.zeros(3), history=None
        ),
    ).ravel()
    t = np.zeros((lat.weight.shape[0], 3))
    t[:, 0] = lat.weight * p  # b = 1 here; scaled by b below
    f_pore = lat.B.T @ t.ravel()
    test = LinearTest(lat.stiffness(E0, alpha), dof)
    d = test.solve(np.zeros((dof.size, 2)), np.stack([f_top, f_pore], axis=1))
    u = d.reshape(n_p, 6, 2)[top_nodes, :3, :]
    s = float(np.mean(-(u[:, :, 0] @ normal)))
    r = float(np.mean(u[:, :, 1] @ normal)) * b
    if not s > 0.0:
        raise ValueError(
            f"the column does not settle under a pressure on {top!r} "
            f"(mean top displacement {s:g} m): the supports do not hold it"
        )
    H = p * L / s
    return ColumnConstants(
        H=H,
        b_m=H * r / (p * L),
        b=b,
        L=L,
        settlement=s,
        rise=r,
        pressure=p,
        seconds=time.perf_counter() - t0,
    )
