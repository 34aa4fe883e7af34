"""Restart checkpoints of a coupled run: ``RUN_DIR/checkpoint/<role>-<k>.h5``.

Every ``[coupling] checkpoint_every`` completed windows each side writes its
whole state (the solver's :meth:`save_state` arrays, the scheme's position and
acceleration history) and the number of result frames written so far::

    /solver/<name>   arrays of solver.save_state()
    /scheme/<name>   arrays of scheme.state()
    attrs: role, k (sync point), t (mech time), frames, case_sha256, format

A file is written as ``<name>.tmp`` and renamed onto its name (atomic on POSIX),
so a kill at any moment leaves either the previous complete file or the new
one; the two newest per role are kept, since the peer may die between its own
write and ours. ``mldpm-run CASE --resume RUN_DIR`` restarts both sides from
the newest sync point both have (:func:`latest_common`).
"""

from __future__ import annotations

import hashlib
import os
import re
from pathlib import Path

import h5py
import numpy as np

FORMAT = "mldpm-checkpoint-1"
KEEP = 2
_NAME = re.compile(r"^(mech|flow)-(\d{8})\.h5$")


def case_digest(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()


def path_for(folder: Path, role: str, k: int) -> Path:
    return Path(folder) / f"{role}-{k:08d}.h5"


def write(
    folder: Path,
    role: str,
    k: int,
    t: float,
    solver_state: dict,
    scheme_state: dict,
    frames: int,
    case_text: str,
) -> tuple[Path, int]:
    """Write one checkpoint atomically; return (path, bytes)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True, mode=0o755)
    final = path_for(folder, role, k)
    tmp = final.with_name(final.name + ".tmp")
    with h5py.File(tmp, "w") as f:
        f.attrs.update(
            {
                "format": FORMAT,
                "role": role,
                "k": int(k),
                "t": float(t),
                "frames": int(frames),
                "case_sha256": case_digest(case_text),
            }
        )
        for group, data in (("solver", solver_state), ("scheme", scheme_state)):
            g = f.create_group(group)
            for name, value in data.items():
                g.create_dataset(name, data=np.asarray(value))
    with open(tmp, "rb") as fh:
        os.fsync(fh.fileno())
    os.replace(tmp, final)
    for old in sorted(_steps(folder, role))[:-KEEP]:
        path_for(folder, role, old).unlink(missing_ok=True)
    return final, final.stat().st_size


def _steps(folder: Path, role: str) -> list[int]:
    out = []
    if Path(folder).is_dir():
        for p in Path(folder).iterdir():
            m = _NAME.match(p.name)
            if m and m.group(1) == role:
                out.append(int(m.group(2)))
    return out


def _readable(path: Path) -> bool:
    try:
        with h5py.File(path, "r") as f:
            return f.attrs.get("format") == FORMAT and "solver" in f and "scheme" in f
    except (OSError, KeyError):
        return False


def latest_common(folder: Path) -> int | None:
    """The newest sync point with a complete checkpoint of both sides (None if none)."""
    both = set(_steps(folder, "mech")) & set(_steps(folder, "flow"))
    for k in sorted(both, reverse=True):
        if all(_readable(path_for(folder, r, k)) for r in ("mech", "flow")):
            return k
    return None


def read(folder: Path, role: str, k: int) -> tuple[dict, dict, dict]:
    """(solver state, scheme state, attrs) of one checkpoint."""
    with h5py.File(path_for(folder, role, k), "r") as f:
        solver = {n: d[()] for n, d in f["solver"].items()}
        scheme = {n: d[()] for n, d in f["scheme"].items()}
        attrs = dict(f.attrs)
    return solver, scheme, attrs


def carry_frames(old_path: Path, new: h5py.File, n_frames: int) -> None:
    """Copy the first ``n_frames`` frames of every growing dataset of ``old_path`` into
    the freshly created results file ``new`` (same layout), dropping later frames.

    A growing dataset is one whose first axis is unlimited (the writers' frame axis)."""
    with h5py.File(old_path, "r") as old:

        def visit(name, obj):
            if not isinstance(obj, h5py.Dataset) or obj.maxshape[:1] != (None,):
                return
            if name not in new:
                return
            dst = new[name]
            n = min(n_frames, obj.shape[0])
            dst.resize(n, axis=0)
            if n:
                dst[:n] = obj[:n]

        old.visititems(visit)
    new.flush()
