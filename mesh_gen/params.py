"""The ``[mesh]`` section of a case file, validated (see docs/case-mesh.md).

Every error names the file, the key and the fix (:class:`mldpm_case.CaseError`) and is
raised before any work starts. Lengths are metres; a value outside its plausible
range (e.g. ``d_max = 20``, millimetres written for metres) is refused as a
unit-scale mistake.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import asdict, dataclass
from pathlib import Path

from mesh_gen import sieve
from mesh_gen.geometry import HollowCylinder, Prism
from mesh_gen.mesh import MESH_FORMAT_VERSION
from mldpm_case import Case, CaseError, register_section

#: bump when a change of the generator changes the mesh made from the same case
GENERATOR_VERSION = 1
GEOMETRIES = ("prism", "hollow_cylinder", "cylinder")
#: bound on the volume fraction of the spheres inflated by the minimum-distance factor,
#: delta^3 v_a0, above which placement is refused before it starts: it is near random
#: close packing (0.64), out of reach of random sequential addition (whose saturation
#: is ~0.38 for equal spheres, somewhat more for a size range). Below it placement is
#: tried and fails with the same key named if it gets stuck.
MAX_PACKABLE_FRACTION = 0.6
LENGTH_TYPICAL = (1e-4, 100.0)  # [m]
#: environment variable naming the folder of the paper's decks (``[mesh] deck``)
DECKS_ENV = "MLDPM_DECKS"
#: bump when a change of the deck importer changes the mesh made from the same deck
DECK_IMPORTER_VERSION = 3
AGGREGATE_TYPICAL = (1e-5, 0.5)  # [m]
#: bytes of mesh arrays per node (aggregates + boundary nodes), measured: 13.9 kB on the
#: demo column (223 nodes), 16.7 kB on terzaghi_mode1 (1183), 19.2 kB on a 7915-node prism
MESH_BYTES_PER_NODE = 19e3
#: peak memory of building a mesh over its arrays: 658 MB RSS for 152 MB of arrays on the
#: 7915-node prism, less the ~200 MB interpreter; each solver then holds its own copy
RUN_MEMORY_FACTOR = 3.0


@dataclass(frozen=True)
class MeshParams:
    """Normalized generation parameters (defaults filled in, SI)."""

    geometry: str
    seed: int
    #: prism: (Lx, Ly, Lz); cylinders: (r_i, r_o, thickness) with r_i = 0 for "cylinder" [m]
    dims: tuple[float, ...]
    d_min: float
    d_max: float
    n_F: float
    #: total aggregate volume fraction v_a (all sizes) [-]
    volume_fraction: float
    #: simulated fraction (d >= d_min) v_a0 = (1 - F(d_min)) v_a [-]
    simulated_fraction: float
    min_distance_factor: float
    surface_offset: float
    boundary_spacing: float
    #: the mix design if given, else None
    mix: dict | None = None

    @property
    def domain(self):
        if self.geometry == "prism":
            return Prism(tuple(self.dims))
        return HollowCylinder(*self.dims)

    def as_dict(self) -> dict:
        return asdict(self)

    def digest(self) -> str:
        """Hash that identifies the mesh these parameters make (cache key)."""
        blob = json.dumps(
            {
                "params": self.as_dict(),
                "format": MESH_FORMAT_VERSION,
                "generator": GENERATOR_VERSION,
            },
            sort_keys=True,
        )
        return hashlib.sha256(blob.encode()).hexdigest()


def decks_dir() -> Path:
    """The decks folder: ``$MLDPM_DECKS`` or, by default,
    ``<repo>/../shared/external/mldpm-abaqus-benchmarks`` (read there, never copied)."""
    env = os.environ.get(DECKS_ENV)
    if env:
        return Path(env).expanduser()
    return (
        Path(__file__).resolve().parents[1].parent
        / "shared"
        / "external"
        / "mldpm-abaqus-benchmarks"
    )


@dataclass(frozen=True)
class DeckMeshParams:
    """``[mesh] deck = ...``: the mesh imported from an M-LDPM Abaqus deck."""

    #: absolute path of the deck's LDPM ``.inp``
    deck: str
    #: sha256 of the files the mesh is made from (the ``.inp`` and ``_particles.dat``)
    content: str
    #: "deck" (its VU4 tets) or "delaunay" (ours, for a fragment without them)
    tets: str = "deck"
    importer_version: int = DECK_IMPORTER_VERSION
    geometry: str = "deck"

    def as_dict(self) -> dict:
        """What identifies the mesh (the path is recorded apart, in ``metadata["deck"]``)."""
        return {
            "geometry": self.geometry,
            "content": self.content,
            "tets": self.tets,
            "importer_version": self.importer_version,
        }

    def digest(self) -> str:
        """Cache key: the deck's content (not its path), tet source, format and importer."""
        blob = json.dumps(
            {
                "deck_content": self.content,
                "tets": self.tets,
                "format": MESH_FORMAT_VERSION,
                "importer": self.importer_version,
            },
            sort_keys=True,
        )
        return hashlib.sha256(blob.encode()).hexdigest()


def deck_content_digest(inp: Path) -> str:
    """sha256 over the ``.inp`` and its ``_particles.dat`` (what the mesh is made of)."""
    h = hashlib.sha256()
    for p in (inp, inp.with_name(f"{inp.stem}_particles.dat")):
        h.update(p.name.encode())
        h.update(b"\0")
        if p.is_file():
            with open(p, "rb") as f:
                for chunk in iter(lambda f=f: f.read(1 << 20), b""):
                    h.update(chunk)
        h.update(b"\0")
    return h.hexdigest()


def _read_deck_params(case: Case, sec) -> DeckMeshParams:
    v = sec.get_str("deck")
    tets = sec.get_str("tets", "deck", choices=("deck", "delaunay"))
    other = [k for k in sec.keys() if k not in ("deck", "tets")]
    if other:
        raise sec.error(
            other[0],
            "does not go with [mesh] deck (the deck fixes the whole mesh); "
            "remove it, or remove deck to generate a mesh",
        )
    p = Path(v).expanduser()
    if not p.is_absolute():
        folder = decks_dir()
        if not folder.is_dir():
            raise sec.error(
                "deck",
                f"{v!r} is relative to the decks folder {folder}, which does "
                f"not exist; set ${DECKS_ENV} to the folder holding the paper's decks "
                "(e.g. .../mldpm-abaqus-benchmarks) or give an absolute path",
            )
        p = folder / p
    if p.suffix.lower() != ".inp":
        raise sec.error("deck", f"expected the deck's LDPM .inp file, got {str(p)!r}")
    if not p.is_file():
        raise sec.error(
            "deck",
            f"{p} not found (decks folder: {decks_dir()}, from "
            f"${DECKS_ENV} or the default); check the path",
        )
    if not p.with_name(f"{p.stem}_particles.dat").is_file():
        raise sec.error(
            "deck",
            f"{p}: its particle file {p.stem}_particles.dat is not beside it; a deck needs both",
        )
    p = p.resolve()
    return DeckMeshParams(deck=str(p), content=deck_content_digest(p), tets=tets)


def read_mesh_params(case: Case) -> MeshParams | DeckMeshParams:
    """Validate ``[mesh]`` of ``case`` and return the normalized parameters
    (:class:`DeckMeshParams` for the ``deck = ...`` form)."""
    sec = case.section("mesh")
    if sec.has("deck"):
        return _read_deck_params(case, sec)
    if not sec.has("geometry"):
        raise sec.error(
            "geometry",
            f"missing; give geometry = one of {', '.join(map(repr, GEOMETRIES))} "
            'to generate a mesh, or deck = "<folder>/<deck>.inp" to import one',
        )
    geometry = sec.get_str("geometry", choices=GEOMETRIES)
    seed = sec.get_int("seed", min=0, max=2**63 - 1)
    if geometry == "prism":
        size = sec.get_list("size", length=3)
        lengths: list[float] = []
        for i, v in enumerate(size):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or v <= 0:
                raise sec.error("size", f"entry {i} must be a positive number in m, got {v!r}")
            if not LENGTH_TYPICAL[0] <= v <= LENGTH_TYPICAL[1]:
                raise sec.error(
                    "size",
                    f"{v:g} m is outside the plausible range "
                    f"{LENGTH_TYPICAL[0]:g}..{LENGTH_TYPICAL[1]:g} m; case files are "
                    "SI (m): check the unit scale (mm vs m)",
                )
            lengths.append(float(v))
        dims: tuple[float, ...] = tuple(lengths)
        smallest = min(dims)
    elif geometry == "hollow_cylinder":
        ri = sec.get_float("inner_radius", min_exclusive=0.0, typical=LENGTH_TYPICAL, unit="m")
        ro = sec.get_float("outer_radius", min_exclusive=0.0, typical=LENGTH_TYPICAL, unit="m")
        t = sec.get_float("thickness", min_exclusive=0.0, typical=LENGTH_TYPICAL, unit="m")
        if ro <= ri:
            raise sec.error(
                "outer_radius", f"must be larger than inner_radius ({ri:g} m), got {ro:g} m"
            )
        dims = (ri, ro, t)
        smallest = min(ro - ri, t)
    else:
        ro = sec.get_float("radius", min_exclusive=0.0, typical=LENGTH_TYPICAL, unit="m")
        t = sec.get_float("thickness", min_exclusive=0.0, typical=LENGTH_TYPICAL, unit="m")
        dims = (0.0, ro, t)
        smallest = min(2 * ro, t)

    agg = sec.subsection("aggregates", required=True)
    d_min = agg.get_float("d_min", min_exclusive=0.0, typical=AGGREGATE_TYPICAL, unit="m")
    d_max = agg.get_float("d_max", min_exclusive=0.0, typical=AGGREGATE_TYPICAL, unit="m")
    if d_min >= d_max:
        raise agg.error(
            "d_min",
            f"must be smaller than d_max ({d_max:g} m), got {d_min:g} m; "
            "swap them or widen the size range",
        )
    n_F = agg.get_float("n_F", 0.5, min_exclusive=0.0, max=2.9)
    delta = agg.get_float("min_distance_factor", 1.1, min=1.0, max=3.0)
    mix = None
    if agg.has("mix"):
        if agg.has("volume_fraction"):
            raise agg.error(
                "volume_fraction", "give either volume_fraction or [mesh.aggregates.mix], not both"
            )
        m = agg.subsection("mix")
        c = m.get_float("c", min_exclusive=0.0, typical=(50.0, 2000.0), unit="kg/m^3")
        w_c = m.get_float("w_c", min_exclusive=0.0, typical=(0.1, 3.0))
        a_c = m.get_float("a_c", None, min_exclusive=0.0, typical=(0.3, 30.0))
        rho_c = m.get_float(
            "rho_c", 3150.0, min_exclusive=0.0, typical=(500.0, 10000.0), unit="kg/m^3"
        )
        rho_w = m.get_float(
            "rho_w", 1000.0, min_exclusive=0.0, typical=(500.0, 2000.0), unit="kg/m^3"
        )
        v_air = m.get_float("v_air", 0.035, min=0.0, max=0.5)
        m.reject_unknown()
        v_a = sieve.aggregate_fraction_from_mix(c, w_c, rho_c, rho_w, v_air)
        if v_a <= 0.0:
            raise m.error(
                "c",
                f"the mix leaves no room for aggregate (v_a = 1 - c/rho_c - "
                f"w/rho_w - v_air = {v_a:.3f}); lower c or w_c",
            )
        mix = {"c": c, "w_c": w_c, "a_c": a_c, "rho_c": rho_c, "rho_w": rho_w, "v_air": v_air}
        if a_c is not None:
            mix["concrete_density"] = c * (1.0 + w_c + a_c)
        frac_key, frac_sec = "c", m
    else:
        v_a = agg.get_float("volume_fraction", min_exclusive=0.0, max_exclusive=1.0)
        frac_key, frac_sec = "volume_fraction", agg
    v_a0 = sieve.simulated_fraction(v_a, d_min, d_max, n_F)
    if delta**3 * v_a0 > MAX_PACKABLE_FRACTION:
        raise frac_sec.error(
            frac_key,
            f"asks for a simulated aggregate volume fraction "
            f"(d >= d_min) of {v_a0:.3f}, i.e. {delta**3 * v_a0:.3f} with the "
            f"min_distance_factor {delta:g}, beyond what can be packed "
            f"(< {MAX_PACKABLE_FRACTION}); lower it or raise d_min",
        )
    agg.reject_unknown()

    offset = sec.get_float(
        "surface_offset", 0.5 * d_min, min=0.0, typical=AGGREGATE_TYPICAL, unit="m"
    )
    spacing = sec.get_float(
        "boundary_spacing", 2.0 * d_min, min_exclusive=0.0, typical=AGGREGATE_TYPICAL, unit="m"
    )
    if spacing < 0.25 * d_min:
        raise sec.error(
            "boundary_spacing",
            f"{spacing:g} m is far below d_min ({d_min:g} m): "
            "surface nodes would crowd the smallest aggregates; use >= 0.25 d_min",
        )
    sec.reject_unknown()
    if d_max * delta + 2.0 * offset >= smallest:
        raise agg.error(
            "d_max",
            f"{d_max:g} m (with the surface offset {offset:g} m) does not "
            f"fit in the specimen's smallest dimension {smallest:g} m",
        )
    params = MeshParams(
        geometry=geometry,
        seed=seed,
        dims=dims,
        d_min=d_min,
        d_max=d_max,
        n_F=n_F,
        volume_fraction=v_a,
        simulated_fraction=v_a0,
        min_distance_factor=delta,
        surface_offset=offset,
        boundary_spacing=spacing,
        mix=mix,
    )
    _check_memory(sec, params)
    return params


def estimated_nodes(params: MeshParams) -> float:
    """About how many nodes the mesh will have: aggregates (the volume to place over
    the mean particle volume) plus boundary nodes (the bounding box's surface over
    ``boundary_spacing^2``): 209, 1173, 7992 for the 223, 1183, 7915 nodes measured."""
    domain = params.domain
    n_agg = (
        params.simulated_fraction
        * domain.volume
        / sieve.mean_particle_volume(params.d_min, params.d_max, params.n_F)
    )
    lo, hi = domain.bbox
    a, b, c = (float(x) for x in hi - lo)
    return n_agg + 2.0 * (a * b + b * c + a * c) / params.boundary_spacing**2


def machine_memory() -> int:
    """Physical memory of this machine [bytes] (0 if unknown)."""
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return 0


def _check_memory(sec, params: MeshParams) -> None:
    """Refuse, before any allocation, a mesh that cannot fit in this machine's memory."""
    nodes = estimated_nodes(params)
    need = nodes * MESH_BYTES_PER_NODE * RUN_MEMORY_FACTOR
    have = machine_memory()
    if have and need > have:
        key = "size" if params.geometry == "prism" else "thickness"
        raise sec.error(
            key,
            f"this mesh would have about {nodes:.3g} nodes and need about "
            f"{need / 1e9:.3g} GB of memory; the machine has {have / 1e9:.3g} GB: "
            "shrink the specimen (lengths are in m) or raise [mesh.aggregates] d_min",
        )


def validate_case(case: Case) -> MeshParams | DeckMeshParams:
    """Check the ``[mesh]`` section before any work (alias of :func:`read_mesh_params`)."""
    return read_mesh_params(case)


def _read_section(case: Case, sections) -> MeshParams | DeckMeshParams:
    return read_mesh_params(case)


register_section("mesh", _read_section, "docs/case-mesh.md")

__all__ = [
    "MeshParams",
    "DeckMeshParams",
    "read_mesh_params",
    "validate_case",
    "decks_dir",
    "CaseError",
    "GEOMETRIES",
]
