"""Drained virtual tests on a mesh's elastic lattice: the measured constants H, K, G, E, nu, b.

Every test is a linear problem on :class:`~coupler_cli.calibrate.stiffness.Lattice`:
some dofs prescribed, the others free and in equilibrium,
``K_ff d_f = f_f - K_fp d_p``, solved once by a sparse LU of ``K_ff`` (one
factorisation serves all tests with the same prescribed dofs). This is the exact
quasi-static end state that a damped explicit run of the same test approaches
(``tests/test_calibrate_measure.py`` compares both on a small prism).

The tests (small strain, elastic law, mechanics only, drained):

* **kinematic** (the constants): every surface node (a node of a boundary face)
  follows the affine motion ``u = eps (x - x_c)``, ``theta = 0``; the interior
  particles relax. Six unit strains (three uniaxial strains, three engineering
  shears) give the 6 x 6 apparent stiffness ``C`` (Voigt order xx yy zz yz xz xy)
  from the volume-average stress of :meth:`Lattice.mean_stress`. A uniform
  boundary motion is the stiff end of the boundary conditions of a finite
  specimen (it bounds the effective stiffness from above); what it leaves out is
  stated in ``docs/calibration.md``.
* **oedometer** (prisms with faces ``left right front back bottom top``): uniaxial
  strain along one axis between rigid frictionless platens and rollers, as a
  Terzaghi column: on each face the face-normal displacement and the rotations are
  prescribed (rotations held, as the shipped Terzaghi cases and the paper's deck
  hold them on every surface node), the tangential motion is free.
  ``H_i = sigma_ii / eps_ii``. On the 10-20 mm Terzaghi prism (seed 1) this
  ``H_z`` predicts the static settlement of the case's own column (pressure on the
  top, mean of the top nodes) to 0.1 %.
* **biot**: a free specimen (one particle held against rigid motion, which a
  self-equilibrated load does not load) under a uniform pore pressure ``p``
  acting on the facets as ``-b p n`` (Eq. 8); the volume-average volumetric
  strain of the tets gives the effective Biot coefficient ``b_eff = K e_V / p``
  with the lattice's measured drained bulk modulus ``K``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import scipy.sparse.linalg as spla

from mech_solver.kinematics import tet_volumetric_strain

from .stiffness import Lattice

#: Voigt order of the 6 x 6 stiffness (engineering shear strains)
VOIGT = ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))
VOIGT_NAMES = ("xx", "yy", "zz", "yz", "xz", "xy")
#: the prism's face node sets, low and high side of each axis
PRISM_FACES = (("left", "right"), ("front", "back"), ("bottom", "top"))
#: strain amplitude of the virtual tests [-]; the problems are linear, so only its
#: size relative to round-off matters (results are per unit strain)
EPS = 1.0e-4


def voigt_strain(j: int, eps: float = EPS) -> np.ndarray:
    """(3, 3) symmetric strain of Voigt column ``j`` (engineering shear ``gamma = eps``)."""
    e = np.zeros((3, 3))
    a, b = VOIGT[j]
    if a == b:
        e[a, a] = eps
    else:
        e[a, b] = e[b, a] = eps / 2.0
    return e


def to_voigt(s: np.ndarray) -> np.ndarray:
    """(6,) Voigt vector of a (3, 3) stress."""
    return np.array([s[a, b] for a, b in VOIGT])


class LinearTest:
    """Equilibrium of the lattice with a fixed set of prescribed dofs, factorised once.

    Parameters
    ----------
    K : (n, n) sparse stiffness
    prescribed : (n_p,) int, dofs with given values; the others are free
    """

    def __init__(self, K, prescribed: np.ndarray):
        n = K.shape[0]
        mask = np.zeros(n, dtype=bool)
        mask[prescribed] = True
        self.p = np.flatnonzero(mask)
        self.f = np.flatnonzero(~mask)
        self.n = n
        K = K.tocsc()
        self.K_fp = K[self.f][:, self.p]
        self.lu = spla.splu(K[self.f][:, self.f].tocsc())

    def solve(self, values: np.ndarray, load: np.ndarray | None = None) -> np.ndarray:
        """All dofs (n,) or (n, k): ``values`` at the prescribed dofs, equilibrium elsewhere.

        values : (n_p,) or (n_p, k), in the order of the sorted prescribed dofs
        load : optional (n,) or (n, k) external forces (only the free rows are used)
        """
        rhs = -(self.K_fp @ values)
        if load is not None:
            rhs = rhs + load[self.f]
        d = np.zeros((self.n,) + np.shape(values)[1:])
        d[self.p] = values
        d[self.f] = self.lu.solve(np.asarray(rhs))
        return d


def affine_dofs(coords: np.ndarray, strain: np.ndarray) -> np.ndarray:
    """(n_p, 6) dofs of the affine motion ``u = eps (x - x_c)``, ``theta = 0``."""
    d = np.zeros((coords.shape[0], 6))
    d[:, :3] = (coords - coords.mean(axis=0)) @ strain.T
    return d


def surface_nodes(mesh) -> np.ndarray:
    """Sorted ids of the nodes of the boundary faces."""
    return np.unique(mesh.boundary_faces.nodes)


def kinematic_stiffness(
    mesh, lat: Lattice, E0: float, alpha: float, K=None
) -> tuple[np.ndarray, np.ndarray]:
    """(C relaxed, C affine), (6, 6) [Pa], from uniform boundary motion (module docstring)."""
    if K is None:
        K = lat.stiffness(E0, alpha)
    nodes = surface_nodes(mesh)
    dofs = (6 * nodes[:, None] + np.arange(6)).ravel()
    test = LinearTest(K, dofs)
    aff = np.stack([affine_dofs(lat.coords, voigt_strain(j)).ravel() for j in range(6)], axis=1)
    d = test.solve(aff[test.p])
    C = np.empty((6, 6))
    C_aff = np.empty((6, 6))
    n_p = lat.coords.shape[0]
    for j in range(6):
        C[:, j] = to_voigt(lat.mean_stress(d[:, j].reshape(n_p, 6), E0, alpha)) / EPS
        C_aff[:, j] = to_voigt(lat.mean_stress(aff[:, j].reshape(n_p, 6), E0, alpha)) / EPS
    return 0.5 * (C + C.T), C_aff


def is_prism(mesh) -> bool:
    """Whether the mesh has the six face node sets of :data:`PRISM_FACES`."""
    return all(s in mesh.node_sets for pair in PRISM_FACES for s in pair)


def oedometer_dofs(mesh) -> np.ndarray:
    """Sorted dofs held by the oedometer: each face's normal component and rotations."""
    dofs = []
    for a, pair in enumerate(PRISM_FACES):
        for name in pair:
            nodes = mesh.node_sets[name]
            dofs.append((6 * nodes[:, None] + np.array([a, 3, 4, 5])).ravel())
    return np.unique(np.concatenate(dofs))


def oedometer_moduli(mesh, lat: Lattice, E0: float, alpha: float, K=None) -> np.ndarray | None:
    """(3,) H_x, H_y, H_z [Pa] between frictionless platens and rollers; None if not a prism.

    One factorisation: the held dofs are the same for the three axes, only the
    platen displacements ``eps (x_a - x_c,a)`` on the two faces normal to axis ``a``
    differ.
    """
    if not is_prism(mesh):
        return None
    if K is None:
        K = lat.stiffness(E0, alpha)
    x = lat.coords
    xc = x.mean(axis=0)
    n_p = x.shape[0]
    test = LinearTest(K, oedometer_dofs(mesh))
    values = np.zeros((6 * n_p, 3))
    for axis, pair in enumerate(PRISM_FACES):
        for name in pair:
            nodes = mesh.node_sets[name]
            values[6 * nodes + axis, axis] = EPS * (x[nodes, axis] - xc[axis])
    d = test.solve(values[test.p])
    return np.array(
        [lat.mean_stress(d[:, a].reshape(n_p, 6), E0, alpha)[a, a] / EPS for a in range(3)]
    )


def biot_free_expansion(
    mesh, lat: Lattice, E0: float, alpha: float, b: float, p: float = 1.0e6, K=None
) -> dict:
    """Free drained specimen under a uniform pore pressure ``p`` [Pa] (module docstring).

    Returns the volume-average tet volumetric strain ``e_V`` [-] and the axial
    strains of the least-squares affine fit of all nodes' displacements [-].
    """
    if K is None:
        K = lat.stiffness(E0, alpha)
    n_p = lat.coords.shape[0]
    # virtual work of the normal traction -b p over every facet: K d = B_N^T (A ell b p)
    t = np.zeros((lat.weight.shape[0], 3))
    t[:, 0] = lat.weight * b * p
    load = lat.B.T @ t.ravel()
    anchor = int(np.argmin(np.linalg.norm(lat.coords - lat.coords.mean(axis=0), axis=1)))
    test = LinearTest(K, 6 * anchor + np.arange(6))
    d = test.solve(np.zeros(6), load).reshape(n_p, 6)
    ev = tet_volumetric_strain(mesh, d)
    vol = mesh.tets.volume
    A = np.c_[lat.coords, np.ones(n_p)]
    grad = np.linalg.lstsq(A, d[:, :3], rcond=None)[0][:3]
    return {
        "volumetric_strain": float(vol @ ev / vol.sum()),
        "axial_strain": np.diag(grad).tolist(),
        "dofs": d,
    }


@dataclass(frozen=True)
class Constants:
    """Macroscopic drained elastic constants [Pa, -]; per-axis tuples in x, y, z order."""

    E: float
    nu: float
    K: float
    G: float
    H: float
    E_axis: tuple[float, float, float]
    #: nu_yz-style pairs: nu[i] for loading along axis i, the mean of its two lateral ratios
    nu_axis: tuple[float, float, float]
    #: H_i = C_ii (uniaxial strain along axis i)
    H_axis: tuple[float, float, float]
    #: G_yz, G_xz, G_xy
    G_axis: tuple[float, float, float]

    def as_dict(self) -> dict:
        return asdict(self)


def constants_from_stiffness(C: np.ndarray) -> Constants:
    """Isotropic projection and per-axis constants of a 6 x 6 Voigt stiffness.

    ``K = sum_{i,j<3} C_ij / 9`` (the hydrostatic test is the sum of the three
    uniaxial strains), ``G = (C_ijij - 3 K) / 10`` with the tensor trace
    ``C_ijij = C11 + C22 + C33 + 2 (C44 + C55 + C66)``; ``E = 9 K G / (3 K + G)``,
    ``nu = (3 K - 2 G) / (2 (3 K + G))``, ``H = K + 4 G / 3``. Per axis from the
    compliance ``S = C^-1``: ``E_i = 1 / S_ii``, ``nu_ij = -S_ij / S_ii``.
    """
    K = C[:3, :3].sum() / 9.0
    G = (np.trace(C[:3, :3]) + 2.0 * np.trace(C[3:, 3:]) - 3.0 * K) / 10.0
    S = np.linalg.inv(C)
    E_axis = 1.0 / np.diag(S)[:3]
    nu_axis = [-(S[i, (i + 1) % 3] + S[i, (i + 2) % 3]) / (2.0 * S[i, i]) for i in range(3)]
    return Constants(
        E=9 * K * G / (3 * K + G),
        nu=(3 * K - 2 * G) / (2 * (3 * K + G)),
        K=K,
        G=G,
        H=K + 4.0 * G / 3.0,
        E_axis=tuple(E_axis.tolist()),
        nu_axis=tuple(float(v) for v in nu_axis),
        H_axis=tuple(np.diag(C)[:3].tolist()),
        G_axis=tuple(np.diag(C)[3:].tolist()),
    )


def affine_constants(E0: float, alpha: float) -> Constants:
    """The uniform-strain estimate E = E0 (2 + 3 a)/(4 + a), nu = (1 - a)/(4 + a) (DESIGN.md)."""
    E = E0 * (2.0 + 3.0 * alpha) / (4.0 + alpha)
    nu = (1.0 - alpha) / (4.0 + alpha)
    K = E / (3.0 * (1.0 - 2.0 * nu))
    G = E / (2.0 * (1.0 + nu))
    H = K + 4.0 * G / 3.0
    return Constants(
        E=E,
        nu=nu,
        K=K,
        G=G,
        H=H,
        E_axis=(E,) * 3,
        nu_axis=(nu,) * 3,
        H_axis=(H,) * 3,
        G_axis=(G,) * 3,
    )


@dataclass(frozen=True)
class Measurement:
    """All virtual tests of one mesh and material: what ``mldpm-calibrate measure`` reports."""

    E0: float
    alpha: float
    b: float
    #: the uniform-strain estimate of E0, alpha
    affine: Constants
    #: relaxed lattice, uniform boundary motion
    measured: Constants
    #: (6, 6) relaxed and affine stiffness [Pa], Voigt order :data:`VOIGT_NAMES`
    stiffness: np.ndarray
    stiffness_affine: np.ndarray
    #: H_x, H_y, H_z [Pa] of the oedometer test, or None (not a prism)
    oedometer: tuple[float, float, float] | None
    #: volume-average e_V [-] of the free specimen under the pore pressure biot_pressure
    biot_volumetric_strain: float
    biot_axial_strain: tuple[float, float, float]
    biot_pressure: float
    #: wall time of the tests [s]
    seconds: float

    @property
    def biot_effective(self) -> float:
        """b_eff = K e_V / p with the measured drained K [-] (b itself when K = E0/3)."""
        return self.measured.K * self.biot_volumetric_strain / self.biot_pressure

    def as_dict(self) -> dict:
        return {
            "material": {"E0": self.E0, "alpha": self.alpha, "b": self.b},
            "affine": self.affine.as_dict(),
            "measured": self.measured.as_dict(),
            "stiffness_voigt": {
                "order": list(VOIGT_NAMES),
                "relaxed": self.stiffness.tolist(),
                "affine": self.stiffness_affine.tolist(),
            },
            "oedometer": None if self.oedometer is None else {"H_axis": list(self.oedometer)},
            "biot": {
                "b": self.b,
                "b_eff": self.biot_effective,
                "pressure": self.biot_pressure,
                "volumetric_strain": self.biot_volumetric_strain,
                "volumetric_strain_at_E0_over_3": self.b * self.biot_pressure / (self.E0 / 3.0),
                "axial_strain": list(self.biot_axial_strain),
            },
            "seconds": self.seconds,
        }


def measure(
    mesh,
    E0: float,
    alpha: float,
    b: float,
    lat: Lattice | None = None,
    p: float = 1.0e6,
    biot: bool = True,
    oedometer: bool = True,
) -> Measurement:
    """Run the virtual tests of the module docstring on ``mesh`` for E0 [Pa], alpha, b."""
    import time

    from .stiffness import lattice

    t0 = time.perf_counter()
    if lat is None:
        lat = lattice(mesh)
    K = lat.stiffness(E0, alpha)
    C, C_aff = kinematic_stiffness(mesh, lat, E0, alpha, K)
    H = oedometer_moduli(mesh, lat, E0, alpha, K) if oedometer else None
    if biot:
        bi = biot_free_expansion(mesh, lat, E0, alpha, b if b > 0.0 else 1.0, p, K)
        scale = 1.0 if b > 0.0 else 0.0  # b = 0: no expansion, b_eff = 0
        ev, ax = scale * bi["volumetric_strain"], [scale * a for a in bi["axial_strain"]]
    else:
        ev, ax = float("nan"), [float("nan")] * 3
    return Measurement(
        E0=E0,
        alpha=alpha,
        b=b,
        affine=affine_constants(E0, alpha),
        measured=constants_from_stiffness(C),
        stiffness=C,
        stiffness_affine=C_aff,
        oedometer=None if H is None else tuple(H.tolist()),
        biot_volumetric_strain=ev,
        biot_axial_strain=tuple(ax),
        biot_pressure=p,
        seconds=time.perf_counter() - t0,
    )
