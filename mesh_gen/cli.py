"""``mldpm-mesh``: make mesh.h5 from a case file's ``[mesh]`` section (or an M-LDPM deck).

Examples::

    mldpm-mesh cases/terzaghi.toml -o mesh.h5
    mldpm-mesh cases/terzaghi.toml -o mesh.h5 --xdmf        # + mesh.xdmf for ParaView
    mldpm-mesh --from-deck external/.../Terzaghi.inp -o mesh.h5 --case-out terzaghi.toml
    mldpm-mesh --from-deck .../grasslDisk-fracture.inp --deck-tets delaunay -o mesh.h5
"""

from __future__ import annotations

import logging
import sys
import time
from pathlib import Path

import click
import numpy as np

from ipc import log
from mesh_gen.io import MeshFileError, write_mesh
from mesh_gen.mesh import Mesh
from mldpm_case import CaseError, load

_log = logging.getLogger(__name__)


class _Progress:
    """Step messages with the elapsed time (info: ``--quiet`` hides them)."""

    def __init__(self) -> None:
        self.t0 = time.perf_counter()

    def __call__(self, msg: str) -> None:
        _log.info(f"[{time.perf_counter() - self.t0:7.2f} s] {msg}")


def summary(mesh: Mesh, seconds: float) -> str:
    """Counts, volume check and time, as printed by the command."""
    c = mesh.counts
    vol = float(mesh.tets.volume.sum())
    lines = [
        f"particles       {c['particles']:>9d}  ({mesh.metadata.get('n_aggregates', '?')} aggregates"
        f" + {int(np.sum(mesh.particles.diameter == 0.0))} boundary nodes)",
        f"tets            {c['tets']:>9d}",
        f"facets          {c['facets']:>9d}",
        f"boundary faces  {c['boundary_faces']:>9d}",
        f"flow nodes      {c['flow_nodes']:>9d}",
        f"flow elements   {c['flow_elements']:>9d}",
    ]
    exact = mesh.metadata.get("domain_volume")
    cells = float(mesh.particles.cell_volume.sum())
    flow = float(mesh.flow.volume.sum())
    if exact:
        bound = mesh.metadata.get("volume_error_bound", 0.0)
        lines.append(
            f"volume          {vol:.6e} m^3 (domain {exact:.6e}, rel. diff "
            f"{(vol - exact) / exact:+.2e}, chordal bound {bound / exact:.1e})"
        )
    else:
        lines.append(f"volume          {vol:.6e} m^3")
    lines.append(
        f"cells / flow    rel. diff {(cells - vol) / vol:+.1e} / {(flow - vol) / vol:+.1e}"
        " from the tet volume"
    )
    sets = ", ".join(f"{k} {len(v)}" for k, v in mesh.face_sets.items())
    lines.append(f"face sets       {sets}")
    deck_names = mesh.metadata.get("deck_set_names")
    if deck_names:
        loaded = mesh.metadata.get("loaded_set")
        names = ", ".join(
            f"{k} <- {v}" + (" (loaded)" if k == loaded else "") for k, v in deck_names.items()
        )
        lines.append(f"deck sets       {names}")
    un = mesh.metadata.get("unassigned_boundary_faces", 0)
    if un:
        lines.append(f"WARNING         {un} boundary faces belong to no named set")
    lines.append(f"fingerprint     {mesh.fingerprint}")
    lines.append(f"seconds         {seconds:.2f}")
    return "\n".join(lines)


@click.command(context_settings={"help_option_names": ["-h", "--help"]})
@click.argument("case", required=False, type=click.Path(dir_okay=False, path_type=Path))
@click.option(
    "-o",
    "--output",
    type=click.Path(dir_okay=False, path_type=Path),
    default=Path("mesh.h5"),
    show_default=True,
    help="mesh file to write",
)
@click.option(
    "--from-deck",
    "deck",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="build the mesh from an M-LDPM Abaqus deck (.inp) instead",
)
@click.option(
    "--case-out",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="with --from-deck: also write the deck's case file here",
)
@click.option(
    "--deck-tets",
    type=click.Choice(["deck", "delaunay"]),
    default="deck",
    show_default=True,
    help="with --from-deck: the deck's VU4 tets, or our Delaunay of its particles "
    "(for a fragment without tets)",
)
@click.option(
    "--xdmf/--no-xdmf", default=False, help="also write <output>.xdmf (+ .vis.h5) for ParaView"
)
@click.option("-q", "--quiet", is_flag=True, help="no progress messages")
def main(
    case: Path | None,
    output: Path,
    deck: Path | None,
    case_out: Path | None,
    deck_tets: str,
    xdmf: bool,
    quiet: bool,
) -> None:
    """Generate the LDPM mesh (particles, tets, facets, flow lattice) of CASE into OUTPUT."""
    log.setup(logging.WARNING if quiet else logging.INFO)
    progress = _Progress()
    t0 = time.perf_counter()
    try:
        if deck is not None:
            if case is not None:
                raise click.UsageError("give either CASE or --from-deck, not both")
            from mesh_gen import decks  # only needed for decks

            progress(f"importing deck {deck}")
            deck_data = decks.read_deck(deck, tets=deck_tets) if case_out is not None else None
            mesh = decks.import_deck(deck, tets=deck_tets, deck=deck_data)
            if case_out is not None:
                from mesh_gen.params import decks_dir
                from mldpm_case.deck import case_toml

                case_out.write_text(
                    case_toml(deck_data, mesh_path=str(deck), decks_folder=decks_dir())
                )
                progress(f"wrote {case_out}")
        else:
            if case is None:
                raise click.UsageError("missing CASE (a case .toml) or --from-deck PATH.inp")
            if case_out is not None or deck_tets != "deck":
                raise click.UsageError("--case-out and --deck-tets only go with --from-deck")
            from mesh_gen.build import build_mesh

            mesh = build_mesh(load(case, ("mesh",)), progress=progress)
        progress(f"writing {output}")
        write_mesh(mesh, output)
        if xdmf:
            from mesh_gen.xdmf import write_xdmf

            written = write_xdmf(mesh, output.with_suffix(".xdmf"))
            progress(f"wrote {written}")
    except (CaseError, MeshFileError, ValueError, OSError) as exc:
        _log.error(f"mldpm-mesh: error: {exc}")
        sys.exit(2)
    click.echo(summary(mesh, time.perf_counter() - t0))
    click.echo(f"wrote {output}")


if __name__ == "__main__":  # pragma: no cover
    main()
