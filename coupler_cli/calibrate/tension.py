"""Virtual direct tension test on a small prism of a case's mesostructure: ft and GF.

A prism ``a x a x h`` (``a = across d_max``, ``h = height d_max``) with the case's
aggregate grading (d_min, d_max, n_F, volume fraction, minimum distance factor) and a
seed of its own is pulled apart by the explicit :class:`~mech_solver.solver.MechSolver`
with the case's full facet law: the bottom face fixed, the top face moved in z at a
constant velocity (x, y and rotations held), the lateral faces free, mass-proportional
damping. It runs until complete separation (the bottom reaction below ``1 %`` of its
peak after the peak).

* ``ft`` = peak of the bottom reaction / ``a^2``. The bottom nodes do not move, so their
  reaction carries no damping or inertia force of their own (the top one carries the
  damping of the part that moves with the platen).
* ``GF`` = energy dissipated by the facets / ``a^2``: the sum of the facets' ``W - U``
  (:func:`mech_solver.law.dissipated_density`), which excludes the damping's work and
  the kinetic energy. It is the work of fracture of the whole specimen (the crack and
  the damage around it), per nominal ligament area.

Why direct tension and not a notched beam: it needs no notch geometry the mesh
generator does not make, its nominal stress is the tensile strength itself (no
size-effect or bending conversion), and the ligament is the cross-section. Its crack
is free to choose its plane, so ``GF`` includes the crack's tortuosity, as a
notched test's does over its ligament.

Quasi-static by construction and by measurement: the top velocity reaches the peak
strain ``sigma_t / E0`` over ``transits`` wave transits of the specimen,
``v = sigma_t c / (E0 transits)``, ``c = sqrt(E0 / rho_s)``; the damping is a fraction
of the specimen's fundamental frequency, ``c_m = damping_ratio pi c / h``. The result
reports the largest kinetic energy over the external work and the difference of top
and bottom reactions at the peak (docs/calibration.md gives the measured values).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

#: specimen cross-section and height in units of d_max
ACROSS = 3.5
HEIGHT = 5.0
#: wave transits of the specimen until the peak strain is reached (docs/calibration.md:
#: at 20, 40, 80 GF was 133, 117.5, 115.8 J/m^2 and ft 3.4407, 3.4423, 3.4430 MPa)
TRANSITS = 40.0
#: mass damping over the fundamental angular frequency pi c / h [-]
DAMPING_RATIO = 0.25
#: separated when the bottom reaction falls below this fraction of its peak
SEPARATED = 0.01
#: the longest run, in units of the peak-strain displacement sigma_t h / E0 (a run to
#: separation took 9 to 35 on the 10-20 mm grading at GF = 80 J/m^2, ft = 3 MPa; with
#: r_s = 0 a facet sliding in shear never softens, and a crack bridged by such facets
#: keeps a few % of the peak force: such a run stops here and is not a result)
MAX_STRETCH = 40.0
#: records of the reaction per peak-strain displacement
RECORDS_PER_PEAK = 25


@dataclass(frozen=True)
class Specimen:
    """The virtual specimen: a prism of the case's aggregate grading."""

    d_min: float
    d_max: float
    n_F: float
    volume_fraction: float
    min_distance_factor: float
    seed: int
    across: float = ACROSS
    height: float = HEIGHT

    @property
    def size(self) -> tuple[float, float, float]:
        a = self.across * self.d_max
        return (a, a, self.height * self.d_max)

    @property
    def area(self) -> float:
        """Nominal ligament (cross-section) area [m^2]."""
        return self.size[0] * self.size[1]


def specimen_of(mesh_params, seed: int, across: float = ACROSS, height: float = HEIGHT) -> Specimen:
    """The specimen with a case's ``[mesh]`` grading (a generated mesh's MeshParams)."""
    if not hasattr(mesh_params, "d_max"):
        raise ValueError(
            "the tension test cuts its specimen from the case's [mesh.aggregates] "
            "(d_min, d_max, grading); a deck mesh has none: give a case with a "
            "generated [mesh]"
        )
    return Specimen(
        d_min=float(mesh_params.d_min),
        d_max=float(mesh_params.d_max),
        n_F=float(mesh_params.n_F),
        volume_fraction=float(mesh_params.volume_fraction),
        min_distance_factor=float(mesh_params.min_distance_factor),
        seed=int(seed),
        across=across,
        height=height,
    )


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    return repr(float(v))


def specimen_case_text(
    spec: Specimen, material, transits: float = TRANSITS, damping_ratio: float = DAMPING_RATIO
) -> str:
    """The case text of the test (``material`` a MaterialParams; its ``b`` is not used)."""
    mat = replace(material, elastic_only=False)
    a, _, h = (float(x) for x in spec.size)
    c = math.sqrt(mat.E0 / mat.rho_s)
    rate = float(mat.sigma_t * c / (mat.E0 * transits))
    u_max = float(MAX_STRETCH * mat.sigma_t * h / mat.E0)
    keys = {k: v for k, v in mat.as_dict().items() if k != "b"}
    material_lines = "\n".join(f"{k} = {_toml_value(v)}" for k, v in keys.items())
    damping = float(damping_ratio * math.pi * c / h)
    pull = (
        f'name = "top", set = "top", components = ["uz"], kind = "displacement", '
        f'value = {u_max!r}, history = "ramp", rise_time = {u_max / rate!r}'
    )
    return f"""[case]
name = "tension_seed{spec.seed}"
description = "virtual direct tension test (mldpm-calibrate)"

[mesh]
geometry = "prism"
seed = {spec.seed}
size = [{a!r}, {a!r}, {h!r}]

[mesh.aggregates]
d_min = {spec.d_min!r}
d_max = {spec.d_max!r}
n_F = {spec.n_F!r}
volume_fraction = {spec.volume_fraction!r}
min_distance_factor = {spec.min_distance_factor!r}

[mech]
time = {{ mass_damping = {damping!r} }}
output = {{ facets = false, xdmf = false }}
bc = [
  {{ name = "bottom", set = "bottom", components = ["all"] }},
  {{ name = "top_guide", set = "top", components = ["ux", "uy", "r"] }},
  {{ {pull} }},
]

[mech.material]
{material_lines}
"""


@dataclass(frozen=True)
class TensionResult:
    #: peak nominal stress (bottom reaction / area) [Pa]
    ft: float
    #: facet dissipation / area [J/m^2]
    GF: float
    #: top displacement [m] and bottom reaction [N] at each record
    u: np.ndarray
    force: np.ndarray
    #: kinetic energy over the external work at the peak [-]
    kinetic_ratio: float
    #: (top - bottom reaction) / bottom reaction at the peak [-]
    dynamic_ratio: float
    #: the last bottom reaction over the peak [-] (< SEPARATED: separated)
    residual_force: float
    seconds: float
    steps: int
    particles: int
    facets: int
    #: (n_facets,) energy dissipated by each facet [J]
    facet_dissipation: np.ndarray | None = None


def build_specimen_mesh(spec: Specimen, material):
    """The specimen's mesh (it depends on the grading and the seed, not on the law)."""
    from mesh_gen import build_mesh
    from mldpm_case import Case

    return build_mesh(Case.from_text(specimen_case_text(spec, material), "tension.toml"))


def tension_test(
    spec: Specimen,
    material,
    mesh=None,
    transits: float = TRANSITS,
    damping_ratio: float = DAMPING_RATIO,
) -> TensionResult:
    """Pull the specimen to separation; ft [Pa], GF [J/m^2] and the quasi-static checks."""
    import numba

    threads = numba.get_num_threads()
    # a small specimen (~8k facets) runs ~5 times faster on one thread than on two
    # on a shared machine: a step is too short to pay for the parallel regions
    numba.set_num_threads(1)
    try:
        return _pull(spec, material, mesh, transits, damping_ratio)
    finally:
        numba.set_num_threads(threads)


def _pull(spec, material, mesh, transits, damping_ratio) -> TensionResult:
    from mech_solver.law import dissipated_density
    from mech_solver.solver import MechSolver
    from mldpm_case import Case

    text = specimen_case_text(spec, material, transits, damping_ratio)
    case = Case.from_text(text, f"tension_seed{spec.seed}.toml")
    if mesh is None:
        from mesh_gen import build_mesh

        mesh = build_mesh(case)
    t0 = time.perf_counter()
    s = MechSolver(case, mesh, None)
    s.initialize()
    mat = s.material
    h = spec.size[2]
    load = s.settings.bcs[-1]
    u_max, rise = load.value, u_max_rise(s)
    du = mat.sigma_t * h / mat.E0 / RECORDS_PER_PEAK
    n_max = int(math.ceil(u_max / du))
    u, f_bot, f_top, ke = [], [], [], []
    peak, k_peak = 0.0, -1
    for k in range(1, n_max + 1):
        s.advance_to(rise * k / n_max)
        r = s.reactions()
        fb, ft_ = -float(r["bottom"][2]), float(r["top"][2])
        e = s.state.energies
        u.append(u_max * k / n_max)
        f_bot.append(fb)
        f_top.append(ft_)
        ke.append(e.kinetic / max(abs(e.external), 1e-300))
        if fb > peak:
            peak, k_peak = fb, len(u) - 1
        if k_peak >= 0 and len(u) - 1 > k_peak + 5 and fb < SEPARATED * peak:
            break
    seconds = time.perf_counter() - t0
    f = mesh.facets
    D_f = dissipated_density(s.history, s.params) * f.projected_area * f.edge_length
    D = float(D_f.sum())
    area = spec.area
    return TensionResult(
        ft=peak / area,
        GF=D / area,
        u=np.asarray(u),
        force=np.asarray(f_bot),
        kinetic_ratio=float(ke[k_peak]) if peak > 0 else 0.0,
        dynamic_ratio=float(f_top[k_peak] / peak - 1.0) if peak > 0 else 0.0,
        residual_force=float(f_bot[-1] / peak) if peak > 0 else 1.0,
        seconds=seconds,
        steps=s.state.step,
        particles=mesh.particles.n,
        facets=f.n,
        facet_dissipation=D_f,
    )


def u_max_rise(solver) -> float:
    """The ramp's rise time [s] of the top displacement."""
    return solver.settings.bcs[-1].history.times[-1]
