"""Case-file pieces the tests (and benchmarks/mech_mpi_scaling.py) share, as TOML text.

A test composes its case from these (``prism_mesh_toml(...) + mech_material_toml(...) +
mech_bcs_toml(...)``) and adds its own tables as text; written by the project's TOML writer
(:func:`mldpm_case.writer.dumps`), so every value is the one passed in.
"""

from __future__ import annotations

from mldpm_case.writer import dumps


def prism_mesh_toml(
    size, seed: int, d_min: float, d_max: float, volume_fraction: float = 0.5, **aggregates
) -> str:
    """``[mesh]`` of a prism ``size`` [m] with aggregates ``d_min``..``d_max`` [m] (and any
    other ``[mesh.aggregates]`` key, e.g. ``n_F``)."""
    return "\n" + dumps(
        {
            "mesh": {
                "geometry": "prism",
                "seed": seed,
                "size": [float(s) for s in size],
                "aggregates": {
                    "d_min": d_min,
                    "d_max": d_max,
                    "volume_fraction": volume_fraction,
                    **aggregates,
                },
            }
        }
    )


def prism_mesh(size, seed: int, d_min: float, d_max: float, volume_fraction: float = 0.5):
    """The mesh of :func:`prism_mesh_toml` (built, not cached)."""
    from mesh_gen.build import build_mesh
    from mldpm_case import Case

    return build_mesh(Case.from_text(prism_mesh_toml(size, seed, d_min, d_max, volume_fraction)))


def mech_material_toml(E0: float, alpha: float, rho_s: float = 2400.0, **more) -> str:
    """``[mech.material]``: ``rho_s`` [kg/m^3], ``E0`` [Pa], ``alpha`` [-] and any other key
    (``sigma_t``, ``l_t``, ``r_st``, ``elastic_only``, ...) in the order given."""
    return dumps({"mech": {"material": {"rho_s": rho_s, "E0": E0, "alpha": alpha, **more}}})


def mech_bcs_toml(*bcs: dict) -> str:
    """``[[mech.bc]]`` tables, one a dict (``name``, ``set``, ``components``, ...)."""
    return dumps({"mech": {"bc": list(bcs)}})


def fixed(set_name: str, components=("all",), name: str | None = None) -> dict:
    """A ``[[mech.bc]]`` holding ``components`` of ``set_name`` at zero."""
    return {"name": name or set_name, "set": set_name, "components": list(components)}


def pulled(
    set_name: str, component: str, value: float, rise_time: float, name: str | None = None
) -> dict:
    """A ``[[mech.bc]]`` ramping ``component`` of ``set_name`` to ``value`` [m] over
    ``rise_time`` [s], then holding it."""
    return {
        **fixed(set_name, (component,), name),
        "kind": "displacement",
        "value": value,
        "history": "ramp",
        "rise_time": rise_time,
    }


#: rollers on the four sides of an oedometer column (normal displacement and rotations)
ROLLERS = (
    fixed("left", ("ux", "r"), "roller_x"),
    fixed("right", ("ux", "r"), "roller_x2"),
    fixed("front", ("uy", "r"), "roller_y"),
    fixed("back", ("uy", "r"), "roller_y2"),
)
