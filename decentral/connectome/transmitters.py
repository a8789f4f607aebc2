"""Neurotransmitter labels: normalise what exports write, and infer it from the hemilineage.

MANC's `predictedNt` is the best source, but excerpts often lack it (the shared T1-left excerpt
does). Ventral-nerve-cord neurons of one hemilineage share their fast transmitter (Lacin et al.
2019, eLife 8:e43701), and MANC type names carry the hemilineage (`IN19A003` -> 19A), so the
hemilineage is a reasonable fallback. Only the three fast transmitters matter for a rate
model's signs; anything else (monoamines, "unclear") becomes "unknown".
"""

from __future__ import annotations

import re

TRANSMITTERS = ("acetylcholine", "gaba", "glutamate", "unknown")

# Hemilineage -> fast transmitter, from Lacin et al. 2019 (Fig. 2 summary, as tabulated by
# Lesser, Azevedo et al. 2023). Hemilineages Lacin et al. could not assign are absent on purpose.
HEMILINEAGE_TRANSMITTER: dict[str, str] = {
    **{hl: "acetylcholine" for hl in (
        "01A", "03A", "04B", "07B", "08B", "10B", "11A", "12A", "17A", "18B", "19B", "20A", "22A", "23B",
    )},
    **{hl: "gaba" for hl in ("00A", "01B", "03B", "05B", "06A", "06B", "09A", "11B", "12B", "13A", "13B", "19A")},
    **{hl: "glutamate" for hl in ("02A", "08A", "09B", "14A", "15B", "16B", "21A", "24B")},
}

_ALIASES = {
    "acetylcholine": "acetylcholine", "ach": "acetylcholine", "cholinergic": "acetylcholine",
    "gaba": "gaba", "gabaergic": "gaba",
    "glutamate": "glutamate", "glu": "glutamate", "glut": "glutamate", "glutamatergic": "glutamate",
}

_TYPE_HEMILINEAGE = re.compile(r"^IN(\d{1,2}[AB](?:\.\d{1,2}[AB])*)\d")
_ONE_HEMILINEAGE = re.compile(r"^(\d{1,2})([AB])$")


def normalise_transmitter(value: object) -> str:
    """Map an export's transmitter label to one of TRANSMITTERS ("unknown" for anything else)."""
    if not isinstance(value, str):
        return "unknown"
    return _ALIASES.get(value.strip().lower(), "unknown")


def normalise_hemilineage(value: object) -> str:
    """`19a` -> `19A`, `3A` -> `03A`, `20A.22A` stays; "" for missing or undetermined (XXX, TBD)."""
    if not isinstance(value, str):
        return ""
    parts = []
    for part in value.strip().upper().split("."):
        match = _ONE_HEMILINEAGE.match(part)
        if not match:
            return ""
        parts.append(f"{int(match.group(1)):02d}{match.group(2)}")
    return ".".join(parts)


def hemilineage_from_type(cell_type: object) -> str:
    """Parse the hemilineage out of a MANC interneuron type (`IN20A.22A001` -> `20A.22A`)."""
    if not isinstance(cell_type, str):
        return ""
    match = _TYPE_HEMILINEAGE.match(cell_type.strip())
    return normalise_hemilineage(match.group(1)) if match else ""


def hemilineage_transmitter(hemilineage: str) -> str:
    """Transmitter of a (possibly compound, `20A.22A`) hemilineage; "unknown" if unknown or mixed."""
    if not hemilineage:
        return "unknown"
    found = {HEMILINEAGE_TRANSMITTER.get(part, "unknown") for part in hemilineage.split(".")}
    return found.pop() if len(found) == 1 else "unknown"
