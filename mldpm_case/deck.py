"""The case file of an imported M-LDPM deck: the deck's values in our schema.

The deck reader (:mod:`mesh_gen.decks`) knows the Abaqus keywords and the ``.dat``
files; what a case file says is the case package's, so the writing is here:
:func:`case_dict` maps a read deck onto ``[case]``, ``[biot]``, ``[mesh]``,
``[mech]``, ``[flow]`` and ``[coupling]``, :func:`case_toml` writes it with the deck
values we have no key for kept as comments.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .config import read_config, registered
from .document import Case
from .writer import dumps_commented

#: the ``[mech.material]`` keys a deck's LDPM parameter block fills
MECH_MATERIAL_KEYS = (
    "rho_s",
    "E0",
    "alpha",
    "sigma_t",
    "l_t",
    "r_st",
    "n_t",
    "sigma_c0",
    "H_c0",
    "H_c1",
    "kappa_c0",
    "kappa_c1",
    "kappa_c2",
    "mu_0",
    "mu_inf",
    "sigma_N0",
    "r_s",
    "k_t",
    "k_d",
    "beta",
)

_COMPONENTS = ("ux", "uy", "uz", "rx", "ry", "rz")


def _sync(deck) -> tuple[dict, list[str]]:
    """``[coupling]`` t_sim, k_time and the sync points from the deck, and notes."""
    k_time = float(
        deck.material.get("k_time") or (deck.flow.properties["k_time"] if deck.flow else 1.0)
    )
    out: dict = {"t_sim": deck.t_sim, "k_time": k_time}
    notes: list[str] = []
    t = deck.exchange_times
    if t is None:
        notes.append("no exchange-times file: one coupling step; set n_sync")
        return out, notes
    t_m = t / k_time  # exchange times are flow time
    n = len(t_m)
    h = t_m[0]
    if n > 1 and np.allclose(np.diff(t_m), h, rtol=1e-5, atol=0.0):
        # equally spaced interior points of [0, span] (the decks write ~7 digits)
        span = float(f"{t_m[-1] + (t_m[-1] - t_m[0]) / (n - 1):.7g}")
        if deck.t_sim is None:
            notes.append(
                f"the deck has no *Dynamic, Explicit step: t_sim = {span:g} s from the "
                "exchange file"
            )
        elif not math.isclose(span, deck.t_sim, rel_tol=1e-6):
            notes.append(
                f"the exchange file spans {span:g} s (mech time; {span * k_time:g} s "
                f"of flow time), the *Dynamic, Explicit period is {deck.t_sim:g} s: "
                "t_sim follows the exchange file"
            )
        out["t_sim"] = float(span)
        out["n_sync"] = n + 1
        notes.append(
            f"{n} exchanges at equal steps of {h:.6g} s (mech time) = the deck's "
            f"{n} exchange times / k_time"
        )
    else:
        if deck.t_sim is None:
            out["t_sim"] = float(t_m[-1])
        keep = t_m[t_m < out["t_sim"] * (1 + 1e-9)]
        if len(keep) < n:
            notes.append(f"{n - len(keep)} exchange times after the step period dropped")
        out["sync_times"] = [float(x) for x in keep]
    return out, notes


def _bcs(deck) -> list[dict]:
    by_set: dict[str, list[int]] = {}
    for name, a, _e in deck.fixed_dofs:
        by_set.setdefault(name, []).append(a)
    return [
        {
            "set": name,
            "components": [_COMPONENTS[d - 1] for d in sorted(set(dofs))],
            "kind": "fixed",
        }
        for name, dofs in by_set.items()
    ]


def case_dict(deck, mesh_path: str | None = None, decks_folder: Path | None = None) -> dict:
    """The deck's values as a case document (nested dicts, SI units).

    ``deck`` is a :class:`mesh_gen.decks.Deck` (read by ``mesh_gen.decks.read_deck``).
    ``[mesh] deck`` names the deck (relative to ``decks_folder`` when it lies
    in it); ``[biot] b`` is the LDPM block's BiotCoefficient; ``[mech]`` takes the LDPM parameter block, the explicit step, the
    ``*Boundary`` fixities (our frame and set names), the ``*Dsload`` pressure
    on the skin's set with the ``*Amplitude`` as a table; ``[flow]`` (when the
    deck has its ``-edgeEle.inp``) the ``*UEL PROPERTY`` values, the
    ``*Heat Transfer`` increment and the pressure boundaries; ``[coupling]``
    the time-scaling factor and the exchange times. Deck values we have no key
    for are kept as comments.
    """
    p = Path(mesh_path or deck.path).resolve()
    try:
        rel = str(p.relative_to(Path(decks_folder).resolve())) if decks_folder else str(p)
    except ValueError:
        rel = str(p)
    two_way = deck.flow is not None
    mat = {k: float(deck.material[k]) for k in MECH_MATERIAL_KEYS if k in deck.material}
    mat["elastic_only"] = bool(deck.material.get("elastic_only", 0.0))
    others = {k: v for k, v in deck.material.items() if k not in mat and k not in ("k_time", "b")}
    mat["#"] = ["from the deck's *PARAMETER block, SI units"] + [
        f"deck value without a key here: {k} = {v:g}" for k, v in others.items()
    ]
    b = float(deck.material.get("b", 0.0))
    coupling, notes = _sync(deck)
    doc: dict = {
        "case": {
            "name": deck.stem,
            "mode": "two-way" if two_way else "mech",
            "description": f"imported from the M-LDPM deck {Path(deck.path).name} "
            "(Yin et al. 2024) by mldpm-mesh --from-deck; SI units",
            "#": []
            if two_way
            else [
                f"no {deck.stem}-edgeEle.inp beside the deck: no [flow] values, so mode = "
                '"mech"; add [flow] for a coupled run'
            ],
        },
        "biot": {"b": b, "#": "the deck's BiotCoefficient, shared by [mech] and [flow]"},
        "mesh": {"deck": rel}
        if deck.tets_source == "deck"
        else {
            "deck": rel,
            "tets": "delaunay",
            "#": "the deck has no tets: ours, from the Delaunay tetrahedralization of its "
            "_particles.dat",
        },
        "mech": {
            "material": mat,
            "time": {
                "dt": deck.dt,
                "#": "the deck's *Dynamic, Explicit increment [s]; "
                "Abaqus bulk viscosity is not modelled",
            }
            if deck.dt
            else {"#": "the deck has no *Dynamic, Explicit step: dt from our stable estimate"},
        },
        "coupling": dict(coupling, **{"#": notes}),
    }
    if deck.fixed_dofs:
        doc["mech"]["bc"] = _bcs(deck)
    else:
        doc["mech"]["#"] = "the deck has no *Boundary: add [[mech.bc]] entries"
    if deck.loaded_set is not None:
        load = {
            "set": deck.loaded_set,
            "kind": "pressure",
            "value": deck.surface_pressure,
            "#": "the deck's *Dsload on its S3R skin, applied to the face set directly "
            "(on the paper's decks the skin's triangles are the set's, so the nodal "
            "forces are the same; the skin's shell stiffness is not modelled: "
            "docs/interop.md)",
        }
        if deck.amplitude is not None:
            load.update(
                history="table",
                times=[float(x) for x in deck.amplitude[:, 0]],
                values=[float(x) for x in deck.amplitude[:, 1]],
            )
        doc["mech"]["load"] = [load]
    if two_way:
        f = deck.flow.properties
        fm = {k: float(f[k]) for k in ("rho_f", "mu_f", "K_f", "kappa_0", "M_b", "p_0")}
        fm["#"] = ["from the flow deck's *UEL PROPERTY, SI units; b is [biot] b"]
        if not math.isclose(f["b"], b):
            fm["#"].append(
                f"the flow deck has b = {f['b']:g}; a coupled run needs one value: "
                f"[biot] b is the LDPM deck's BiotCoefficient ({b:g})"
            )
        doc["flow"] = {"material": fm}
        if deck.flow.dt:
            doc["flow"]["time"] = {
                "dt": float(deck.flow.dt),
                "#": "the *Heat Transfer initial increment [s, flow time]",
            }
        if deck.flow.pressure_bcs:
            doc["flow"]["bc"] = [
                {"set": name, "kind": "pressure", "value": float(v)}
                for name, v in deck.flow.pressure_bcs
            ]
    return doc


def case_toml(deck, mesh_path: str | None = None, decks_folder: Path | None = None) -> str:
    """The deck's values as an editable TOML case file (SI units), checked: the text
    is read back through :func:`mldpm_case.read_config` (the sections whose readers
    are registered) before it is returned, so an importer never writes a case our
    solvers refuse."""
    text = dumps_commented(
        case_dict(deck, mesh_path, decks_folder),
        header=f"# Case from the M-LDPM deck {deck.path}\n"
        "# Written by mldpm-mesh --from-deck; SI units; edit freely.",
    )
    read_config(
        Case.from_text(text, f"<case of {Path(deck.path).name}>"),
        tuple(s for s in ("coupling", "mech", "flow") if s in registered()),
    )
    return text
