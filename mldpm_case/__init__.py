"""The case schema's owner: parse a case file (TOML, SI units) once, refuse old
spellings, validate every section through the reader its package registered, and
hand out one typed, frozen :class:`CaseConfig` (docs/case-format.md).

- :mod:`mldpm_case.document`: the parsed TOML and the checked key readers
  (:class:`Case`, :class:`Section`, :class:`CaseError`);
- :mod:`mldpm_case.history`: :class:`History`, the one time function of every section;
- :mod:`mldpm_case.config`: :class:`CaseConfig`, :func:`register_section`, :func:`load`;
- :mod:`mldpm_case.spelling`: old spellings and the error naming the new one;
- :mod:`mldpm_case.writer`: TOML text of a case (comments kept).
"""

from .config import (
    MODES,
    ORDER,
    CaseConfig,
    as_config,
    biot_of,
    from_text,
    load,
    read_config,
    register_section,
    registered,
    require,
)
from .document import INT_LIMIT, MAGNITUDE_LIMIT, UNRANGED_LIMIT, Case, CaseError, Section
from .history import History
from .sweep import Sweep, Variant, read_sweep

__all__ = [
    "Case",
    "CaseConfig",
    "CaseError",
    "History",
    "INT_LIMIT",
    "MAGNITUDE_LIMIT",
    "MODES",
    "ORDER",
    "Section",
    "UNRANGED_LIMIT",
    "as_config",
    "biot_of",
    "from_text",
    "load",
    "read_config",
    "register_section",
    "registered",
    "require",
    "Sweep",
    "Variant",
    "read_sweep",
]
