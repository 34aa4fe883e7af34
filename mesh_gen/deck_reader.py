"""Read the paper's Abaqus M-LDPM decks (Yin et al. 2024): keywords, ``.dat`` files, the deck.

A deck is a family of files sharing one stem, as written by the M-LDPM mesh
generation tool for Abaqus (lengths in mm, stresses in MPa, time in s, density
in tonne/mm^3):

``<stem>.inp``
    the LDPM (Abaqus/Explicit, ``VUEL``) deck: the ``*PARAMETER`` block with the
    material, time-scaling and poroelastic values, ``*Node``,
    ``*Element, type=VU4`` (the LDPM tets), the ``S3R`` skin elements carrying
    the applied pressure, ``*NSET`` boundary node sets, ``*Amplitude``,
    ``*Boundary``, the ``*Dynamic, Explicit`` step and ``*Dsload``.
``<stem>_particles.dat``
    ``n x y z d`` per node; ``d = 0`` marks a boundary node.
``<stem>_facetMP.dat``
    per tet, the flow-lattice node id seen by each of its 12 facets.
``<stem>_faceFacets.dat``
    per boundary sub-triangle ``n  x_n  e  f`` (node, edge point, face point).
``<stem>-edgeEle.inp``
    the flow lattice (Abaqus/Standard, ``UEL``): flow nodes, ``U1`` two-node
    elements, the flow ``*UEL PROPERTY`` (rho_f, mu_f, K_f, kappa_0, M_b, b, p_0,
    k_time[, fracture flag]) and the ``*Heat Transfer`` step.
``<stem>-edgeEle-exchangeMP.dat``
    the data-exchange (synchronization) times, in flow (physical) time.

Every parser here raises :class:`DeckError` naming the file, the line and what
was expected. :func:`read_deck` gathers the files of one deck into a
:class:`Deck` in SI units, in our frame and with our set names
(:mod:`mesh_gen.deck_geometry`). :func:`mesh_gen.deck_import.import_deck` builds our
mesh from it, :func:`mesh_gen.deck_check.cross_check` compares that mesh with the
deck's own geometry files, and :mod:`mldpm_case.deck` writes its case file.
The token helpers :func:`deck_error`, :func:`parse_float`, :func:`parse_int` and
:func:`read_lines` are public for the other readers of this format
(:mod:`mesh_gen.ldpm_preprocessor`). See ``docs/interop.md``.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mesh_gen.deck_geometry import (  # noqa: F401  (PRISM_SETS, DISK_SETS: part of this API)
    DISK_SETS,
    PRISM_SETS,
    _our_dofs,
    _our_frame,
    _our_names,
    delaunay_tets,
    infer_sets,
    surface_of,
)

# ---------------------------------------------------------------------------
# units: the decks use the consistent Abaqus set (mm, MPa, s, tonne)

MM = 1.0e-3  #: [m] per mm
MPA = 1.0e6  #: [Pa] per MPa
TONNE_PER_MM3 = 1.0e12  #: [kg/m^3] per tonne/mm^3
MPA_S = 1.0e6  #: [Pa s] per MPa s
MM2 = 1.0e-6  #: [m^2] per mm^2

#: deck *PARAMETER name -> (our key, factor to SI, SI unit). Keys follow the
#: symbols of the paper's Tables 1-3 and Cusatis et al. 2011 (Part I, Table 1);
#: those in :data:`mldpm_case.deck.MECH_MATERIAL_KEYS` are the ``[mech.material]`` keys.
LDPM_PARAMETERS: dict[str, tuple[str, float, str]] = {
    "Density1": ("rho_s", TONNE_PER_MM3, "kg/m^3"),
    "ElasticModulus1": ("E0", MPA, "Pa"),
    "Alpha1": ("alpha", 1.0, "-"),
    "TensileStrength1": ("sigma_t", MPA, "Pa"),
    "TensileCharacteristicLength1": ("l_t", MM, "m"),
    "ShearStrengthRatio1": ("r_st", 1.0, "-"),
    "SofteningExponent1": ("n_t", 1.0, "-"),
    "CompressiveYieldingStrength1": ("sigma_c0", MPA, "Pa"),
    "InitialHardeningModulusRatio1": ("H_c0", 1.0, "-"),
    "TransitionalStrainRatio1": ("kappa_c0", 1.0, "-"),
    "DeviatoricStrainThresholdRatio1": ("kappa_c1", 1.0, "-"),
    "DeviatoricDamageParameter1": ("kappa_c2", 1.0, "-"),
    "InitialFriction1": ("mu_0", 1.0, "-"),
    "AsymptoticFriction1": ("mu_inf", 1.0, "-"),
    "TransitionalStress1": ("sigma_N0", MPA, "Pa"),
    "DensificationRatio1": ("k_d", 1.0, "-"),
    "VolumetricDeviatoricCoupling1": ("beta", 1.0, "-"),
    "TensileUnloading1": ("k_t", 1.0, "-"),
    "ShearUnloading1": ("k_s", 1.0, "-"),
    "CompressiveUnloading1": ("k_c", 1.0, "-"),
    "ShearSoftening1": ("r_s", 1.0, "-"),
    "FinalHardeningModulusRatio1": ("H_c1", 1.0, "-"),
    "ElasticAnalysisFlag1": ("elastic_only", 1.0, "flag"),
    "TimeScalingFlag": ("time_scaling", 1.0, "flag"),
    "TimeScalingFactor1": ("k_time", 1.0, "-"),
    "ImposedStressFlag": ("pore_pressure_coupling", 1.0, "flag"),
    "BiotCoefficient": ("b", 1.0, "-"),
}

#: the flow deck's *UEL PROPERTY values, in order (the FLM UEL's props 1-9)
FLOW_PROPERTIES: tuple[tuple[str, float, str], ...] = (
    ("rho_f", TONNE_PER_MM3, "kg/m^3"),
    ("mu_f", MPA_S, "Pa s"),
    ("K_f", MPA, "Pa"),
    ("kappa_0", MM2, "m^2"),
    ("M_b", MPA, "Pa"),
    ("b", 1.0, "-"),
    ("p_0", MPA, "Pa"),
    ("k_time", 1.0, "-"),
    ("fracture", 1.0, "flag"),
)


def deck_dir() -> Path:
    """The folder holding the paper's decks: ``$MLDPM_DECKS`` or, by default,
    ``<repo>/../shared/external/mldpm-abaqus-benchmarks`` (never copied here);
    see :func:`mesh_gen.params.decks_dir`."""
    from mesh_gen.params import decks_dir

    return decks_dir()


#: the three benchmark decks of the paper, relative to :func:`deck_dir`
PAPER_DECKS = {
    "terzaghi": "1DTerzaghi/prism_100mmx500mm.inp",
    "radial_expansion": "RadialExpansion/grasslDisk-nu01-b0.inp",
    "hydrofrac": "HydraulicFracturing/grasslDisk-fracture.inp",
}


class DeckError(ValueError):
    """A deck file is missing, truncated or malformed; the message names the
    file, the line and what was expected there."""


def deck_error(path, line: int | None, msg: str) -> DeckError:
    where = f"{path}:{line}" if line is not None else f"{path}"
    return DeckError(f"{where}: {msg}")


def parse_float(tok: str, path, line: int, what: str) -> float:
    try:
        return float(tok)
    except ValueError:
        raise deck_error(path, line, f"expected {what} (a number), got {tok.strip()!r}") from None


def parse_int(tok: str, path, line: int, what: str) -> int:
    t = tok.strip()
    try:
        return int(t)
    except ValueError:
        pass
    try:
        v = float(t)
    except ValueError:
        v = math.nan
    if v.is_integer():
        return int(v)
    raise deck_error(path, line, f"expected {what} (an integer), got {t!r}")


def read_lines(path) -> list[str]:
    p = Path(path)
    if not p.is_file():
        raise DeckError(f"{p}: file not found")
    return p.read_text(errors="replace").splitlines()


# ---------------------------------------------------------------------------
# Abaqus keyword files


@dataclass
class Keyword:
    """One ``*Keyword, option=value, flag`` block and its data lines."""

    #: keyword, lowercase, single spaces (e.g. "dynamic" or "element")
    name: str
    #: options, keys lowercase; flags map to ""; the first option of
    #: "*Dynamic, Explicit" is the flag "explicit"
    options: dict[str, str]
    #: 1-based line number of the keyword line
    line: int
    #: (line number, text) of each data line
    data: list[tuple[int, str]] = field(default_factory=list)


def read_keywords(path, headless_parameters: bool = False) -> list[Keyword]:
    """Split an Abaqus input file into keyword blocks; ``**`` lines are comments.

    With ``headless_parameters``, ``name = value`` lines before the first
    keyword are taken as a ``*PARAMETER`` block (a deck fragment that starts
    inside it, as the public HydraulicFracturing deck does)."""
    blocks: list[Keyword] = []
    for i, raw in enumerate(read_lines(path), start=1):
        s = raw.strip()
        if not s or s.startswith("**"):
            continue
        if (
            headless_parameters
            and not s.startswith("*")
            and (not blocks or blocks[0].options.get("headless") == "")
            and len(blocks) <= 1
            and re.fullmatch(r"[A-Za-z_]\w*\s*=.*", s)
        ):
            if not blocks:
                blocks.append(Keyword("parameter", {"headless": ""}, i))
            blocks[-1].data.append((i, s))
            continue
        if s.startswith("*"):
            parts = [p.strip() for p in s[1:].split(",")]
            opts: dict[str, str] = {}
            for p in parts[1:]:
                if not p:
                    continue
                if "=" in p:
                    k, v = p.split("=", 1)
                    opts[k.strip().lower()] = v.strip()
                else:
                    opts[p.lower()] = ""
            blocks.append(Keyword(" ".join(parts[0].lower().split()), opts, i))
        elif blocks:
            blocks[-1].data.append((i, s))
        else:
            hint = (
                ": the file starts inside a *PARAMETER block (truncated at the top?)"
                if re.fullmatch(r"[A-Za-z_]\w*\s*=.*", s)
                else ""
            )
            raise deck_error(
                path,
                i,
                f"expected an Abaqus keyword line (*...) before any data, got {s[:40]!r}{hint}",
            )
    return blocks


def _split_data(text: str) -> list[str]:
    return [t for t in (x.strip() for x in text.split(",")) if t]


def parse_parameters(path, block: Keyword) -> dict[str, tuple[float, int]]:
    """The ``*PARAMETER`` block: ``name = value`` per line -> {name: (value, line)}."""
    out: dict[str, tuple[float, int]] = {}
    for ln, s in block.data:
        m = re.fullmatch(r"([A-Za-z_][A-Za-z0-9_]*)\s*=\s*(\S+)", s)
        if not m:
            raise deck_error(
                path, ln, f"expected 'name = value' in the *PARAMETER block, got {s[:60]!r}"
            )
        name, tok = m.group(1), m.group(2)
        if name in out:
            raise deck_error(
                path, ln, f"parameter {name} defined twice (first at line {out[name][1]})"
            )
        out[name] = (parse_float(tok, path, ln, f"the value of {name}"), ln)
    return out


def parse_nodes(path, block: Keyword, ncoord: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """``*Node``: ``id, x, y, z`` -> (ids (n,), coords (n, 3)) in file units."""
    ids = np.empty(len(block.data), dtype=np.int64)
    xyz = np.empty((len(block.data), ncoord))
    for k, (ln, s) in enumerate(block.data):
        toks = _split_data(s)
        if len(toks) != ncoord + 1:
            raise deck_error(
                path,
                ln,
                f"expected a *Node line 'id, x, y, z' ({ncoord + 1} fields), "
                f"got {len(toks)} fields",
            )
        ids[k] = parse_int(toks[0], path, ln, "a node id")
        for j in range(ncoord):
            xyz[k, j] = parse_float(toks[j + 1], path, ln, "a node coordinate")
    return ids, xyz


def parse_elements(path, block: Keyword, nnode: int) -> tuple[np.ndarray, np.ndarray]:
    """``*Element``: ``id, n1, ..., n_nnode`` -> (ids (n,), connectivity (n, nnode))."""
    ids = np.empty(len(block.data), dtype=np.int64)
    conn = np.empty((len(block.data), nnode), dtype=np.int64)
    kind = block.options.get("type", "?")
    for k, (ln, s) in enumerate(block.data):
        toks = _split_data(s)
        if len(toks) != nnode + 1:
            raise deck_error(
                path,
                ln,
                f"expected an *Element, type={kind} line 'id' + {nnode} node "
                f"ids ({nnode + 1} fields), got {len(toks)} fields",
            )
        ids[k] = parse_int(toks[0], path, ln, "an element id")
        for j in range(nnode):
            conn[k, j] = parse_int(toks[j + 1], path, ln, "a node id")
    return ids, conn


def parse_id_set(path, block: Keyword) -> np.ndarray:
    """``*NSET``/``*ELSET`` data, plain id lists or ``generate`` triples -> sorted ids."""
    generate = "generate" in block.options
    out: list[int] = []
    for ln, s in block.data:
        toks = _split_data(s)
        if generate:
            if len(toks) not in (2, 3):
                raise deck_error(
                    path, ln, f"expected 'first, last[, step]' after generate, got {s!r}"
                )
            a, b = (
                parse_int(toks[0], path, ln, "the first id"),
                parse_int(toks[1], path, ln, "the last id"),
            )
            st = parse_int(toks[2], path, ln, "the step") if len(toks) == 3 else 1
            if st <= 0 or b < a:
                raise deck_error(path, ln, f"expected first <= last and step > 0, got {s!r}")
            out.extend(range(a, b + 1, st))
        else:
            out.extend(parse_int(t, path, ln, "a node id") for t in toks)
    if not out:
        raise deck_error(path, block.line, "expected at least one id in the set, found none")
    return np.unique(np.asarray(out, dtype=np.int64))


def _numbers(path, block: Keyword, n: int | None, what: str) -> list[float]:
    vals: list[float] = []
    for ln, s in block.data:
        vals.extend(parse_float(t, path, ln, what) for t in _split_data(s))
    if n is not None and len(vals) != n:
        raise deck_error(
            path, block.line, f"expected {n} values ({what}) under *{block.name}, got {len(vals)}"
        )
    return vals


# ---------------------------------------------------------------------------
# the .dat companions


@dataclass
class ParticleData:
    #: (n,) node ids as written (1-based, consecutive)
    ids: np.ndarray
    #: (n, 3) coordinates [mm]
    coords: np.ndarray
    #: (n,) aggregate diameters [mm]; 0 for boundary nodes
    diameter: np.ndarray
    #: header counts "Number of Nodes" and "Number of Aggregates" (None if absent)
    n_nodes_header: int | None
    n_aggregates_header: int | None


def read_particles_dat(path) -> ParticleData:
    """``*_particles.dat``: header comments, then ``n x y z d`` per node [mm]."""
    lines = read_lines(path)
    nn = na = None
    ids, xyz, dia = [], [], []
    for i, raw in enumerate(lines, start=1):
        s = raw.strip()
        if not s:
            continue
        if s.startswith("#"):
            m = re.search(r"Number of Nodes:\s*(\S+)", s)
            if m:
                nn = parse_int(m.group(1), path, i, "the number of nodes")
            m = re.search(r"Number of Aggregates:\s*(\S+)", s)
            if m:
                na = parse_int(m.group(1), path, i, "the number of aggregates")
            continue
        toks = s.split()
        if len(toks) != 5:
            raise deck_error(path, i, f"expected 'n x y z d' (5 numbers), got {len(toks)} fields")
        n = parse_int(toks[0], path, i, "a node number")
        if n != len(ids) + 1:
            raise deck_error(
                path, i, f"expected node number {len(ids) + 1} (consecutive from 1), got {n}"
            )
        ids.append(n)
        xyz.append([parse_float(t, path, i, "a coordinate") for t in toks[1:4]])
        d = parse_float(toks[4], path, i, "a diameter")
        if not d >= 0.0:
            raise deck_error(path, i, f"expected a diameter >= 0, got {d}")
        dia.append(d)
    last = len(lines)
    if not ids:
        raise deck_error(path, last, "expected particle lines 'n x y z d', found none")
    if nn is not None and nn != len(ids):
        raise deck_error(
            path,
            last,
            f"expected {nn} nodes (header 'Number of Nodes'), file ends "
            f"after {len(ids)}: truncated?",
        )
    dia_a = np.asarray(dia)
    if na is not None and na != int((dia_a > 0).sum()):
        raise deck_error(
            path,
            last,
            f"expected {na} aggregates (header), found {int((dia_a > 0).sum())} nodes with d > 0",
        )
    return ParticleData(np.asarray(ids, dtype=np.int64), np.asarray(xyz), dia_a, nn, na)


def read_exchange_times(path) -> np.ndarray:
    """``*-exchangeMP.dat``: the count of exchange times, then the times [s]
    (comma and/or whitespace separated; header lines with or without ``#``)."""
    lines = read_lines(path)
    count = None
    vals: list[float] = []
    for i, raw in enumerate(lines, start=1):
        s = raw.strip().lstrip("#").strip()
        if not s or re.search(r"[A-DF-Za-df-z\[\]]", s):
            continue  # header text such as "Number of time points" or "[t1 t2 ... tn]"
        toks = [t for t in re.split(r"[,\s]+", s) if t]
        if count is None:
            if len(toks) != 1:
                raise deck_error(
                    path, i, f"expected the number of exchange times alone on a line, got {s!r}"
                )
            count = parse_int(toks[0], path, i, "the number of exchange times")
            if count <= 0:
                raise deck_error(
                    path, i, f"expected a positive number of exchange times, got {count}"
                )
            continue
        vals.extend(parse_float(t, path, i, "an exchange time") for t in toks)
    if count is None:
        raise deck_error(path, len(lines), "expected the number of exchange times, found none")
    if len(vals) != count:
        raise deck_error(
            path,
            len(lines),
            f"expected {count} exchange times (header), got {len(vals)}"
            + (": truncated?" if len(vals) < count else ""),
        )
    t = np.asarray(vals)
    if np.any(t <= 0) or np.any(np.diff(t) <= 0):
        k = int(np.argmax(np.diff(np.r_[0.0, t]) <= 0))
        raise deck_error(
            path,
            None,
            f"expected positive, strictly increasing exchange times; "
            f"time #{k + 1} = {t[k]} breaks it",
        )
    return t


def read_facet_mp(path) -> np.ndarray:
    """``*_facetMP.dat`` -> (n_tets, 12) flow-node id of each facet of each tet."""
    lines = read_lines(path)
    n_tets = None
    rows: list[list[int]] = []
    cur: list[int] | None = None
    cur_line = 0
    for i, raw in enumerate(lines, start=1):
        s = raw.strip()
        if not s or s.startswith("#"):
            continue
        m = re.fullmatch(r"Number of LDPM tets:\s*(\S+)", s)
        if m:
            n_tets = parse_int(m.group(1), path, i, "the number of tets")
            continue
        m = re.fullmatch(r"Tet index:\s*(\S+)", s)
        if m:
            if n_tets is None:
                raise deck_error(path, i, "expected 'Number of LDPM tets: N' before the first tet")
            if cur is not None and len(cur) != 12:
                raise deck_error(
                    path, i, f"expected 12 facet lines for tet {len(rows)}, got {len(cur)}"
                )
            k = parse_int(m.group(1), path, i, "a tet index")
            if k != len(rows) + 1:
                raise deck_error(path, i, f"expected 'Tet index: {len(rows) + 1}', got {k}")
            cur = []
            rows.append(cur)
            cur_line = i
            continue
        if cur is None:
            raise deck_error(path, i, f"expected 'Tet index: 1', got {s[:40]!r}")
        if len(cur) == 12:
            raise deck_error(
                path,
                i,
                f"expected 'Tet index: {len(rows) + 1}' after 12 facet lines "
                f"of tet {len(rows)}, got {s[:40]!r}",
            )
        cur.append(parse_int(s, path, i, "a flow node id"))
    last = len(lines)
    if n_tets is None:
        raise deck_error(path, last, "expected 'Number of LDPM tets: N', found none")
    if cur is not None and len(cur) != 12:
        raise deck_error(
            path,
            last,
            f"expected 12 facet lines for tet {len(rows)} (from line "
            f"{cur_line}), file ends after {len(cur)}: truncated?",
        )
    if len(rows) != n_tets:
        raise deck_error(
            path, last, f"expected {n_tets} tets (header), got {len(rows)}: truncated?"
        )
    return np.asarray(rows, dtype=np.int64).reshape(-1, 12)


def read_face_facets(path) -> tuple[np.ndarray, np.ndarray]:
    """``*_faceFacets.dat`` -> (node ids (m,), sub-triangles (m, 3, 3) [mm]).

    Each line ``n nx ny nz ex ey ez fx fy fz`` is one boundary sub-triangle:
    tet node ``n`` at ``x_n``, an edge point ``e`` and the face point ``f``.
    Six sub-triangles tile one boundary tet face."""
    lines = read_lines(path)
    ids, tri = [], []
    for i, raw in enumerate(lines, start=1):
        s = raw.strip()
        if not s or s.startswith("#"):
            continue
        toks = s.split()
        if len(toks) != 10:
            raise deck_error(
                path,
                i,
                f"expected 'n nx ny nz ex ey ez fx fy fz' (10 numbers), got {len(toks)} fields",
            )
        ids.append(parse_int(toks[0], path, i, "a node number"))
        tri.append([parse_float(t, path, i, "a coordinate") for t in toks[1:]])
    if not ids:
        raise deck_error(path, len(lines), "expected sub-triangle lines, found none")
    if len(ids) % 6:
        raise deck_error(
            path,
            len(lines),
            f"expected 6 sub-triangles per boundary face, got "
            f"{len(ids)} lines (not a multiple of 6): truncated?",
        )
    return np.asarray(ids, dtype=np.int64), np.asarray(tri).reshape(-1, 3, 3)


# ---------------------------------------------------------------------------
# the flow-lattice deck (-edgeEle.inp)


@dataclass
class FlowDeck:
    path: str
    #: (n, 3) flow node coordinates [m], row k is deck node k + 1
    node_coords: np.ndarray
    #: (n_u1, 2) U1 element connectivity, 0-based flow node ids
    elements: np.ndarray
    #: flow material in SI: rho_f, mu_f, K_f, kappa_0, M_b, b, p_0, k_time[, fracture]
    properties: dict[str, float]
    #: *Heat Transfer step: initial increment and period [s, flow time]
    dt: float | None
    period: float | None
    #: amplitude table (t [s], factor) of the first *Amplitude, or None
    amplitude: np.ndarray | None
    #: (set name, value [Pa]) of each pressure (dof 11) *Boundary line
    pressure_bcs: list[tuple[str, float]]
    #: flow node sets, lowercase names -> sorted 0-based ids
    node_sets: dict[str, np.ndarray]


def read_flow_deck(path) -> FlowDeck:
    """The flow-lattice deck ``<stem>-edgeEle.inp`` in SI units."""
    blocks = read_keywords(path)
    nodes = [b for b in blocks if b.name == "node"]
    u1 = [b for b in blocks if b.name == "element" and b.options.get("type", "").upper() == "U1"]
    if not nodes:
        raise deck_error(path, None, "expected a *Node block (flow nodes), found none")
    if not u1:
        raise deck_error(
            path, None, "expected an *ELEMENT, TYPE=U1 block (flow elements), found none"
        )
    ids, xyz = parse_nodes(path, nodes[0])
    _check_consecutive(path, nodes[0], ids, "node")
    _, conn = parse_elements(path, u1[0], 2)
    bad = (conn < 1) | (conn > len(ids))
    if bad.any():
        k = int(np.argwhere(bad.any(axis=1))[0, 0])
        raise deck_error(
            path,
            u1[0].data[k][0],
            f"expected flow node ids in 1..{len(ids)}, got {conn[k].tolist()}",
        )
    props: dict[str, float] = {}
    uel = [b for b in blocks if b.name == "uel property"]
    if not uel:
        raise deck_error(path, None, "expected a *UEL PROPERTY block (flow material), found none")
    vals = _numbers(path, uel[0], None, "a flow property")
    if len(vals) < 8:
        raise deck_error(
            path,
            uel[0].line,
            f"expected at least 8 flow properties (rho_f, mu_f, K_f, "
            f"kappa_0, M_b, b, p_0, k_time), got {len(vals)}",
        )
    for (key, fac, _unit), v in zip(FLOW_PROPERTIES, vals, strict=False):
        props[key] = v * fac
    dt = period = None
    ht = [b for b in blocks if b.name == "heat transfer"]
    if ht:
        v = _numbers(path, ht[0], None, "a step time")
        if len(v) < 2:
            raise deck_error(
                path,
                ht[0].line,
                f"expected 'initial increment, time period' under "
                f"*Heat Transfer, got {len(v)} values",
            )
        dt, period = v[0], v[1]
    amp = _amplitude(path, blocks)
    bcs = []
    for b in blocks:
        if b.name != "boundary":
            continue
        for ln, s in b.data:
            t = _split_data(s)
            if len(t) >= 4 and t[1] == "11":
                bcs.append((_set_name(t[0]), parse_float(t[3], path, ln, "a pressure") * MPA))
    sets = {}
    for b in blocks:
        if b.name == "nset":
            sets[_set_name(b.options.get("nset", ""))] = parse_id_set(path, b) - 1
    return FlowDeck(str(path), xyz * MM, conn - 1, props, dt, period, amp, bcs, sets)


def _amplitude(path, blocks: list[Keyword]) -> np.ndarray | None:
    amp = [b for b in blocks if b.name == "amplitude"]
    if not amp:
        return None
    v = _numbers(path, amp[0], None, "an amplitude value")
    if len(v) % 2 or not v:
        raise deck_error(
            path, amp[0].line, f"expected (time, value) pairs under *Amplitude, got {len(v)} values"
        )
    return np.asarray(v).reshape(-1, 2)


def _check_consecutive(path, block: Keyword, ids: np.ndarray, what: str) -> None:
    bad = np.flatnonzero(ids != np.arange(1, len(ids) + 1))
    if bad.size:
        k = int(bad[0])
        raise deck_error(
            path, block.data[k][0], f"expected {what} id {k + 1} (consecutive from 1), got {ids[k]}"
        )


def _set_name(deck_name: str) -> str:
    """Deck set name -> ours: ``LeftNodes`` -> ``left``, ``InnerNodes_LDPM`` ->
    ``inner``, ``MonitoringNodes-1_LDPM`` -> ``monitoring_1``."""
    s = re.sub(r"_ldpm$", "", deck_name.strip(), flags=re.IGNORECASE)
    s = re.sub(r"nodes", "", s, flags=re.IGNORECASE)
    s = re.sub(r"[^0-9A-Za-z]+", "_", s).strip("_").lower()
    return s or deck_name.lower()


# ---------------------------------------------------------------------------
# the whole deck


@dataclass
class Deck:
    """One M-LDPM deck in SI units (see the module docstring for its files)."""

    #: the LDPM .inp file
    path: str
    #: deck stem (the .inp name without suffix)
    stem: str
    #: (n, 3) particle (node) coordinates [m] in our frame: ``coords[:, i] =
    #: deck_xyz[:, axes[i]] * 1e-3 - shift[i]``
    coords: np.ndarray
    #: (n,) aggregate diameters [m]; 0 for boundary nodes
    diameter: np.ndarray
    #: our axis i is the deck's axis ``axes[i]`` (a cyclic permutation: a proper
    #: rotation bringing a cylinder's axis to z); identity for a prism
    axes: tuple[int, int, int]
    #: [m] subtracted after the permutation (box corner / axial base at 0)
    shift: np.ndarray
    #: (n_tets, 4) 0-based LDPM tet connectivity as in the deck (or our Delaunay)
    tets: np.ndarray
    #: "deck" (the .inp's VU4 elements) or "delaunay" (ours, for a deck fragment)
    tets_source: str
    #: boundary and monitoring node sets, our names -> sorted 0-based ids. A set on
    #: a face is named by its position in our frame as our generated meshes are
    #: (prism: left/right x = 0/Lx, front/back y, bottom/top z; disk: inner/outer,
    #: bottom/top z), so the 1DTerzaghi deck's ``LeftNodes`` (z = 500 mm, loaded)
    #: is our ``top``; others keep the deck's name lowercased (``monitoring_1``).
    #: A boundary set is completed to every node on its surface (:func:`surface_of`)
    node_sets: dict[str, np.ndarray]
    #: the node sets exactly as the deck lists them (0-based)
    deck_node_sets: dict[str, np.ndarray]
    #: our set name -> the surface it was recognised on, e.g. "plane y = 0.1 m"
    surfaces: dict[str, str]
    #: our set name -> the deck's name (e.g. "top" -> "LeftNodes")
    set_names: dict[str, str]
    #: LDPM material and coupling values in SI (keys of LDPM_PARAMETERS)
    material: dict[str, float]
    #: every *PARAMETER value as written (deck units), for the record
    raw_parameters: dict[str, float]
    #: *Dynamic, Explicit: fixed increment and step period [s, mechanical time]
    #: (None for a fragment without the step)
    dt: float | None
    t_sim: float | None
    #: (m, 2) *Amplitude table of the LDPM deck (t [s], factor), or None
    amplitude: np.ndarray | None
    #: pressure load of *Dsload [Pa] (0 when none) and its amplitude name
    surface_pressure: float
    surface_pressure_amplitude: str | None
    #: our name of the node set carrying the S3R skin (the loaded surface), or None
    loaded_set: str | None
    #: (m, 3) 0-based node ids of the S3R skin triangles (the ``*Dsload`` surface),
    #: (0, 3) when the deck has no skin
    skin_triangles: np.ndarray
    #: skin (S3R) elastic modulus [Pa] and Poisson's ratio of the *Material, name=Skin
    skin_elastic: tuple[float, float] | None
    #: mechanical *Boundary lines, one per dof: (our set name, dof, dof), dofs in
    #: our frame (1-3 displacements x, y, z; 4-6 rotations)
    fixed_dofs: list[tuple[str, int, int]]
    #: exchange times from <stem>-edgeEle-exchangeMP.dat [s, flow time], or None
    exchange_times: np.ndarray | None
    #: the flow-lattice deck, or None when <stem>-edgeEle.inp is absent
    flow: FlowDeck | None
    #: header counts of the particles file
    n_aggregates: int
    #: companion files found, by role
    files: dict[str, str]


def deck_files(inp_path) -> dict[str, Path]:
    """The companion files of a deck, by role, that exist beside its ``.inp``."""
    p = Path(inp_path)
    stem, d = p.stem, p.parent
    cand = {
        "inp": p,
        "particles": d / f"{stem}_particles.dat",
        "facet_mp": d / f"{stem}_facetMP.dat",
        "face_facets": d / f"{stem}_faceFacets.dat",
        "flow_inp": d / f"{stem}-edgeEle.inp",
        "exchange": d / f"{stem}-edgeEle-exchangeMP.dat",
    }
    return {k: v for k, v in cand.items() if v.is_file()}


def read_deck(inp_path, tets: str = "deck") -> Deck:
    """Read an M-LDPM deck (its ``.inp`` and companions) into SI units.

    Parameters
    ----------
    tets : "deck" or "delaunay"
        "deck" (default): the tets are the ``.inp``'s ``*Element, type=VU4``,
        the sets its ``*NSET``; anything missing is an error. "delaunay": for a
        deck fragment without them (the public HydraulicFracturing deck): the
        ``.inp`` may start inside its ``*PARAMETER`` block, the tets are the
        Delaunay tetrahedralization of ``_particles.dat`` (the hole of a hollow
        cylinder removed, surface slivers peeled as for a generated mesh) and
        the boundary sets are found from the geometry (:func:`infer_sets`).

    Raises
    ------
    DeckError
        a file is missing, truncated or malformed (names file, line, expectation).
    """
    if tets not in TET_SOURCES:
        raise ValueError(f"tets must be one of {TET_SOURCES}, got {tets!r}")
    path = Path(inp_path)
    if not path.is_file():
        raise DeckError(f"{path}: deck not found")
    files = deck_files(path)
    if "particles" not in files:
        raise DeckError(
            f"{path}: expected the particle file {path.stem}_particles.dat beside "
            f"the deck (node coordinates and diameters), not found"
        )
    own_tets = tets == "deck"
    blocks = read_keywords(path, headless_parameters=not own_tets)
    nlines = len(read_lines(path))

    param_blocks = [b for b in blocks if b.name == "parameter"]
    raw: dict[str, tuple[float, int]] = {}
    for b in param_blocks:
        raw.update(parse_parameters(path, b))
    node_b = [b for b in blocks if b.name == "node"]
    tet_b = [
        b for b in blocks if b.name == "element" and b.options.get("type", "").upper() == "VU4"
    ]
    if own_tets and (not node_b or not tet_b):
        missing = " and ".join(
            n for n, bl in (("*Node", node_b), ("*Element, type=VU4", tet_b)) if not bl
        )
        last = blocks[-1].name if blocks else "nothing"
        raise deck_error(
            path,
            nlines,
            f"expected {missing} (the LDPM particles and tets); the file "
            f"ends at line {nlines} after *{last}: truncated deck? (a fragment with a "
            f'complete _particles.dat can be tetrahedralized: [mesh] tets = "delaunay")',
        )
    pd = read_particles_dat(files["particles"])
    if node_b:
        ids, xyz = parse_nodes(path, node_b[0])
        _check_consecutive(path, node_b[0], ids, "node")
    else:
        ids, xyz = pd.ids, pd.coords
    conn = None
    if tet_b and own_tets:
        _, conn = parse_elements(path, tet_b[0], 4)
        bad = (conn < 1) | (conn > len(ids))
        if bad.any():
            k = int(np.argwhere(bad.any(axis=1))[0, 0])
            raise deck_error(
                path,
                tet_b[0].data[k][0],
                f"expected node ids in 1..{len(ids)}, got {conn[k].tolist()}",
            )
        conn = conn - 1

    if pd.coords.shape != xyz.shape:
        raise DeckError(
            f"{files['particles']}: expected {len(ids)} particles (as the *Node "
            f"block of {path.name}), got {len(pd.ids)}"
        )
    dev = np.abs(pd.coords - xyz).max()
    if dev > 1e-9 * max(1.0, np.abs(xyz).max()):
        k = int(np.argmax(np.abs(pd.coords - xyz).max(axis=1)))
        raise DeckError(
            f"{files['particles']}: node {k + 1} at {pd.coords[k].tolist()} differs "
            f"from *Node {k + 1} of {path.name} at {xyz[k].tolist()}; expected the "
            f"same nodes"
        )

    # node sets (the assembly's, instance-qualified), in the deck's naming
    raw_sets: dict[str, np.ndarray] = {}
    raw_names: dict[str, str] = {}
    for b in blocks:
        if b.name != "nset":
            continue
        deck_name = b.options.get("nset", "")
        ids_set = parse_id_set(path, b)
        if ids_set.min() < 1 or ids_set.max() > len(ids):
            raise deck_error(path, b.line, f"expected node ids in 1..{len(ids)} in set {deck_name}")
        if len(ids_set) == len(ids):
            continue  # "all nodes" is not a boundary set
        raw_sets[_set_name(deck_name)] = ids_set - 1
        raw_names[_set_name(deck_name)] = deck_name
    if not raw_sets and not own_tets:
        raw_sets, raw_names = infer_sets(xyz * MM, pd.diameter), {}
    # our frame (z the axis of a cylinder) and our names (by position)
    axes, shift = _our_frame(xyz * MM, raw_sets)
    coords_m = xyz[:, list(axes)] * MM - shift
    rename = _our_names(coords_m, raw_sets)
    node_sets = {rename[k]: v for k, v in raw_sets.items()}
    set_names = {rename[k]: raw_names.get(k, "(from the geometry)") for k in raw_sets}
    deck_sets = {k: v.copy() for k, v in node_sets.items()}
    surfaces: dict[str, str] = {}
    for name, s_ in deck_sets.items():
        found = surface_of(coords_m, s_)
        if found is not None:
            desc, on = found
            node_sets[name] = np.union1d(s_, on)
            surfaces[name] = desc
    loaded = None
    skin_tri = np.zeros((0, 3), dtype=np.int64)
    skin = [b for b in blocks if b.name == "element" and b.options.get("type", "").upper() == "S3R"]
    if skin:
        _, tri = parse_elements(path, skin[0], 3)
        skin_tri = tri.astype(np.int64) - 1
        skin_nodes = np.unique(skin_tri)
        for name, s in node_sets.items():
            if np.isin(skin_nodes, s).all():
                loaded = name
                break

    material: dict[str, float] = {}
    for deck_name, (key, fac, _unit) in LDPM_PARAMETERS.items():
        if deck_name in raw:
            material[key] = raw[deck_name][0] * fac

    dyn = [b for b in blocks if b.name == "dynamic" and "explicit" in b.options]
    dt = t_sim = None
    if not dyn and own_tets:
        raise deck_error(path, nlines, "expected a *Dynamic, Explicit step, found none")
    if dyn:
        v = _numbers(path, dyn[0], None, "a step time")
        if len(v) != 2 or v[0] <= 0 or v[1] <= 0:
            raise deck_error(
                path,
                dyn[0].line + 1,
                f"expected 'time increment, time period' (two "
                f"positive numbers) under *Dynamic, Explicit, got {v}",
            )
        dt, t_sim = v

    pressure, amp_name = 0.0, None
    for b in blocks:
        if b.name == "dsload":
            for ln, s in b.data:
                t = _split_data(s)
                if len(t) != 3:
                    raise deck_error(
                        path, ln, f"expected 'surface, P, magnitude' under *Dsload, got {s!r}"
                    )
                pressure = parse_float(t[2], path, ln, "a pressure magnitude") * MPA
            amp_name = b.options.get("amplitude")
    fixed = []
    for b in blocks:
        if b.name == "boundary":
            for ln, s in b.data:
                t = _split_data(s)
                if len(t) < 2:
                    raise deck_error(path, ln, f"expected 'set, first dof[, last dof]', got {s!r}")
                a = parse_int(t[1], path, ln, "a dof")
                e = parse_int(t[2], path, ln, "a dof") if len(t) > 2 else a
                if not 1 <= a <= e <= 6:
                    raise deck_error(path, ln, f"expected dofs 1 <= first <= last <= 6, got {s!r}")
                name = rename.get(_set_name(t[0]), _set_name(t[0]))
                fixed.extend((name, d, d) for d in _our_dofs(range(a, e + 1), axes))
    skin_el = None
    for k, b in enumerate(blocks):
        if b.name == "elastic" and k > 0:
            vals = _numbers(path, b, 2, "E, nu of the skin")
            skin_el = (vals[0] * MPA, vals[1])

    flow = read_flow_deck(files["flow_inp"]) if "flow_inp" in files else None
    if flow is not None:
        flow.node_coords = flow.node_coords[:, list(axes)] - shift
        flow.node_sets = {rename.get(k, k): v for k, v in flow.node_sets.items()}
        flow.pressure_bcs = [(rename.get(k, k), v) for k, v in flow.pressure_bcs]
    exch = read_exchange_times(files["exchange"]) if "exchange" in files else None
    return Deck(
        path=str(path),
        stem=path.stem,
        coords=coords_m,
        diameter=pd.diameter * MM,
        axes=tuple(int(a) for a in axes),
        shift=shift,
        tets=conn if conn is not None else delaunay_tets(coords_m, node_sets),
        tets_source="deck" if conn is not None else "delaunay",
        node_sets=node_sets,
        deck_node_sets=deck_sets,
        surfaces=surfaces,
        set_names=set_names,
        material=material,
        raw_parameters={k: v for k, (v, _) in raw.items()},
        dt=dt,
        t_sim=t_sim,
        amplitude=_amplitude(path, blocks),
        surface_pressure=pressure,
        surface_pressure_amplitude=amp_name,
        loaded_set=loaded,
        skin_triangles=skin_tri,
        skin_elastic=skin_el,
        fixed_dofs=fixed,
        exchange_times=exch,
        flow=flow,
        n_aggregates=int((pd.diameter > 0).sum()),
        files={k: str(v) for k, v in files.items()},
    )


#: where the tets of an imported deck come from (``[mesh] tets``)
TET_SOURCES = ("deck", "delaunay")
