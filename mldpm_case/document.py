"""The case file (TOML, SI units): loading and the checks every section uses.

A case file is the whole truth of a run. Each package validates its own
section (``[mesh]`` in ``mesh_gen``, ``[mech]`` in ``mech_solver``, ``[flow]`` in
``flow_solver``, ``[coupling]`` in ``ipc.schedule``); ``coupler_cli`` composes
them. Every error names the file, the key and the fix, and is raised before any
work starts.

Usage inside a package::

    sec = case.section("mech.material")
    E0 = sec.get_float("E0", min_exclusive=0.0, typical=(1e8, 1e12), unit="Pa")
    sec.reject_unknown()          # after all keys were read
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tomllib


class CaseError(ValueError):
    """Bad input in a case file; the message names the file, the key and the fix."""


#: no input of the model is anywhere near this in SI units (E0 ~ 1e10 Pa, kappa ~ 1e-18 m^2);
#: a larger magnitude is a slip, refused anywhere in the document
MAGNITUDE_LIMIT = 1e30
#: a number read without a plausible range or an upper bound must stay below this [SI]
UNRANGED_LIMIT = 1e15
#: an integer read without an upper bound (a count) must stay at or below this
INT_LIMIT = 10**6
#: deepest nesting of tables and arrays a case may have (the schema needs 4)
MAX_DEPTH = 16


def _check_values(data: dict, path: str) -> None:
    """Refuse, anywhere in the document, NaN, an infinite list entry, a magnitude
    above :data:`MAGNITUDE_LIMIT` and nesting deeper than :data:`MAX_DEPTH`.

    A scalar ``inf`` is left to its key's reader (``K_f = inf`` means incompressible;
    :meth:`Section.get_float` refuses it elsewhere). Iterative, so that a deep document
    gives a CaseError, not a RecursionError.
    """
    stack: list[tuple[str, Any, int, bool]] = [("", data, 0, False)]
    while stack:
        where, node, depth, in_list = stack.pop()
        if depth > MAX_DEPTH:
            raise CaseError(
                f"{path}: {where or 'the document'}: nested deeper than {MAX_DEPTH} "
                "levels; a case has tables of numbers, strings and short lists"
            )
        if isinstance(node, dict):
            stack.extend(
                (f"{where}.{k}" if where else str(k), v, depth + 1, False) for k, v in node.items()
            )
        elif isinstance(node, list):
            stack.extend((f"{where}[{i}]", v, depth + 1, True) for i, v in enumerate(node))
        elif isinstance(node, float):
            if math.isnan(node) or (in_list and math.isinf(node)):
                raise CaseError(
                    f"{path}: {where}: {node} is not a usable number; give a finite "
                    "value in SI units"
                )
            if math.isfinite(node) and abs(node) > MAGNITUDE_LIMIT:
                raise CaseError(
                    f"{path}: {where}: {node:g} is beyond any plausible value "
                    f"(|x| <= {MAGNITUDE_LIMIT:g} in SI units); check the unit scale"
                )


@dataclass
class Case:
    #: the parsed TOML document
    data: dict
    #: where it came from (for messages); "<string>" for in-memory cases
    path: str = "<string>"
    #: the raw text, recorded in results
    text: str = ""

    @classmethod
    def load(cls, path: str | Path) -> Case:
        p = Path(path)
        if not p.is_file():
            raise CaseError(f"{p}: case file not found")
        try:
            text = p.read_bytes().decode("utf-8")
        except UnicodeDecodeError as exc:
            raise CaseError(
                f"{p}: not UTF-8 text (byte {exc.start}); save the case as UTF-8"
            ) from None
        except OSError as exc:
            raise CaseError(f"{p}: cannot read the case file ({exc.strerror})") from None
        return cls.from_text(text, str(p))

    @classmethod
    def from_text(cls, text: str, path: str = "<string>") -> Case:
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise CaseError(f"{path}: not valid TOML: {exc}") from None
        except RecursionError:
            raise CaseError(
                f"{path}: not a usable case: arrays or tables nested too deeply"
            ) from None
        _check_values(data, path)
        return cls(data=data, path=path, text=text)

    def has(self, dotted: str) -> bool:
        node: Any = self.data
        for part in dotted.split("."):
            if not isinstance(node, dict) or part not in node:
                return False
            node = node[part]
        return True

    def section(self, dotted: str, required: bool = True) -> Section:
        node: Any = self.data
        for part in dotted.split("."):
            if not isinstance(node, dict) or part not in node:
                if required:
                    raise CaseError(
                        f"{self.path}: missing section [{dotted}]; add it (see docs/case-format.md)"
                    )
                node = {}
                break
            node = node[part]
        if not isinstance(node, dict):
            raise CaseError(f"{self.path}: [{dotted}] must be a table, got {type(node).__name__}")
        return Section(self, dotted, node)

    def sections(self, dotted: str) -> list[Section]:
        """An array of tables such as ``[[mech.bc]]``; empty list if absent."""
        node: Any = self.data
        for part in dotted.split("."):
            if not isinstance(node, dict) or part not in node:
                return []
            node = node[part]
        if isinstance(node, dict):
            node = [node]
        if not isinstance(node, list) or not all(isinstance(x, dict) for x in node):
            raise CaseError(f"{self.path}: [[{dotted}]] must be an array of tables")
        return [Section(self, f"{dotted}[{i}]", x) for i, x in enumerate(node)]


_MISSING = object()


@dataclass
class Section:
    case: Case
    name: str
    data: dict
    _read: set = field(default_factory=set)

    def _where(self, key: str) -> str:
        return f"{self.case.path}: [{self.name}] {key}"

    def error(self, key: str, msg: str) -> CaseError:
        return CaseError(f"{self._where(key)}: {msg}")

    def has(self, key: str) -> bool:
        return key in self.data

    def keys(self) -> list[str]:
        """The keys the case gives in this table (read or not)."""
        return list(self.data)

    def raw(self, key: str, default: Any = _MISSING) -> Any:
        self._read.add(key)
        if key not in self.data:
            if default is _MISSING:
                raise self.error(key, "missing; add it to the section")
            return default
        return self.data[key]

    def subsection(self, key: str, required: bool = False) -> Section:
        self._read.add(key)
        v = self.data.get(key, None)
        if v is None:
            if required:
                raise CaseError(f"{self.case.path}: missing section [{self.name}.{key}]")
            v = {}
        if not isinstance(v, dict):
            raise self.error(key, "must be a table")
        return Section(self.case, f"{self.name}.{key}", v)

    def get_float(
        self,
        key: str,
        default: Any = _MISSING,
        *,
        min: float | None = None,
        max: float | None = None,
        min_exclusive: float | None = None,
        max_exclusive: float | None = None,
        typical: tuple[float, float] | None = None,
        unit: str = "",
    ) -> float:
        """A finite number; ``typical`` is the range outside of which a value is taken
        as a unit-scale mistake (e.g. MPa written where Pa is required). A key with
        neither ``typical`` nor an upper bound must stay within
        +-:data:`UNRANGED_LIMIT`."""
        v = self.raw(key, default)
        if v is None:
            return v
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise self.error(key, f"must be a number{' in ' + unit if unit else ''}, got {v!r}")
        v = float(v)
        if not math.isfinite(v):
            raise self.error(
                key, f"must be a finite number{' in ' + unit if unit else ''}, got {v}"
            )
        if min is not None and v < min:
            raise self.error(key, f"must be >= {min:g}, got {v:g}")
        if max is not None and v > max:
            raise self.error(key, f"must be <= {max:g}, got {v:g}")
        if min_exclusive is not None and v <= min_exclusive:
            raise self.error(key, f"must be > {min_exclusive:g}, got {v:g}")
        if max_exclusive is not None and v >= max_exclusive:
            raise self.error(key, f"must be < {max_exclusive:g}, got {v:g}")
        if typical is not None and v != 0.0 and not (typical[0] <= abs(v) <= typical[1]):
            raise self.error(
                key,
                f"{v:g} {unit} is outside the plausible range {typical[0]:g}..{typical[1]:g} {unit}; "
                f"case files are SI ({unit}): check the unit scale (e.g. MPa vs Pa, mm vs m)",
            )
        if typical is None and max is None and max_exclusive is None and abs(v) > UNRANGED_LIMIT:
            raise self.error(
                key,
                f"{v:g} {unit} is beyond any plausible value (|x| <= "
                f"{UNRANGED_LIMIT:g}); case files are SI: check the unit scale",
            )
        return v

    def get_int(
        self, key: str, default: Any = _MISSING, *, min: int | None = None, max: int = INT_LIMIT
    ) -> int:
        """An integer in ``[min, max]``; counts above :data:`INT_LIMIT` are refused as a
        slip unless the key's reader allows them with ``max``."""
        v = self.raw(key, default)
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.error(key, f"must be an integer, got {v!r}")
        if min is not None and v < min:
            raise self.error(key, f"must be >= {min}, got {v}")
        if v > max:
            raise self.error(key, f"must be <= {max}, got {v}")
        return v

    def get_bool(self, key: str, default: Any = _MISSING) -> bool:
        v = self.raw(key, default)
        if not isinstance(v, bool):
            raise self.error(key, f"must be true or false, got {v!r}")
        return v

    def get_str(self, key: str, default: Any = _MISSING, *, choices: tuple | None = None) -> str:
        v = self.raw(key, default)
        if not isinstance(v, str):
            raise self.error(key, f"must be a string, got {v!r}")
        if choices is not None and v not in choices:
            raise self.error(key, f"must be one of {', '.join(map(repr, choices))}, got {v!r}")
        return v

    def get_list(self, key: str, default: Any = _MISSING, *, length: int | None = None) -> list:
        v = self.raw(key, default)
        if not isinstance(v, list):
            raise self.error(key, f"must be a list, got {v!r}")
        if length is not None and len(v) != length:
            raise self.error(key, f"must have {length} entries, got {len(v)}")
        return v

    def get_path(self, key: str, default: Any = _MISSING) -> Path:
        """A path, relative to the case file's folder unless absolute."""
        v = self.get_str(key, default)
        p = Path(v).expanduser()
        if not p.is_absolute() and self.case.path != "<string>":
            p = Path(self.case.path).parent / p
        return p

    def reject_unknown(self, allowed_extra: tuple[str, ...] = ()) -> None:
        """Refuse keys that were never read: a typo must not be silently ignored.

        A key that looks like a known one (a typo) is named first, whatever the
        order in the file, so that ``histroy = "ramp"`` is reported as itself and not
        as the ``rise_time`` it left unread."""
        known = self._read | set(allowed_extra)
        unknown = [k for k in self.data if k not in known]
        if not unknown:
            return
        close = {k: difflib.get_close_matches(k, sorted(known), n=1) for k in unknown}
        unknown.sort(key=lambda k: not close[k])
        key = unknown[0]
        hint = f"; did you mean {close[key][0]!r}?" if close[key] else ""
        others = f" (also not used here: {', '.join(unknown[1:])})" if unknown[1:] else ""
        raise self.error(key, f"unknown key{hint}{others}")
