"""Per-neuron attributes the selection needs: motor or not, transmitter, and which legs it serves.

Exports disagree on where this information lives, so each attribute is read from the first source
that has it, and the source is recorded (`transmitter_source`, `neuropil_source`) so a summary can
say how much of the wiring rests on which column.

Leg neuropils of a neuron (its *legs*), first source that names at least one leg neuropil:
1. the per-ROI connection table: leg ROIs holding >= `min_weight` of the neuron's output synapses
   (a motor neuron's outputs leave the nerve cord, so its *input* synapses are counted instead);
2. `outputRois` (motor neurons: `inputRois`, then `outputRois`), list-valued or `;`/`,`-joined;
3. `roiInfo` JSON (`{"LegNp(T1)(L)": {"downstream": n, "upstream": m, ...}}`): ROIs with >= `min_weight`
   output (motor: input) synapses, `pre`/`post` counts when the up/downstream counts are absent;
4. `seed_rois` (`;`-joined, as in the shared T1-left excerpt);
5. `target`, when it names a leg neuropil;
6. `somaNeuromere` + `somaSide` (motor neurons: `rootSide` first): `T1` + `LHS` -> `LegNpT1_L`.

A non-motor neuron with two or more legs is *inter-leg*. The *home* neuropil is the only leg, or,
for several, the soma's leg if it is among them, else the one with most synapses, else the first.
"""

from __future__ import annotations

import json
import re

import numpy as np
import pandas as pd

from decentral.connectome.transmitters import (
    hemilineage_from_type,
    hemilineage_transmitter,
    normalise_hemilineage,
    normalise_transmitter,
)

_LEG_ROI = re.compile(r"^LegNp\(?T([123])\)?[_(]?([LR])\)?$")
_SIDES = {"l": "L", "lhs": "L", "left": "L", "r": "R", "rhs": "R", "right": "R"}


def leg_neuropil(roi: object) -> str | None:
    """`LegNp(T1)(L)` or `LegNpT1_L` -> `LegNpT1_L`; None for any other ROI."""
    if not isinstance(roi, str):
        return None
    match = _LEG_ROI.match(roi.strip())
    return f"LegNpT{match.group(1)}_{match.group(2)}" if match else None


def leg_neuropil_sort_key(name: str) -> tuple[int, str]:
    """T1_L, T1_R, T2_L, ... : segment first, then side."""
    match = _LEG_ROI.match(name)
    return (int(match.group(1)), match.group(2)) if match else (9, name)


def _is_missing(value: object) -> bool:
    if value is None:
        return True
    if isinstance(value, float) and np.isnan(value):
        return True
    return isinstance(value, str) and value.strip() == ""


def roi_list(value: object) -> list[str]:
    """A list-valued ROI cell: a list/array (feather), or a `;`/`,`-joined or `['a', 'b']` string."""
    if isinstance(value, (list, tuple, np.ndarray)):
        return [str(v).strip() for v in value if not _is_missing(v)]
    if _is_missing(value) or not isinstance(value, str):
        return []
    text = value.strip().strip("[]")
    return [part.strip().strip("'\"") for part in re.split(r"[;,]", text) if part.strip().strip("'\"")]


def is_motor_neuron(cell_class: object, cell_type: object) -> bool:
    """MANC class `motor neuron` (any class mentioning "motor"), or a type containing `MN`."""
    if isinstance(cell_class, str) and "motor" in cell_class.lower():
        return True
    return isinstance(cell_type, str) and "MN" in cell_type


def _soma_neuropil(neuromere: object, side: object) -> str | None:
    if not isinstance(neuromere, str) or not isinstance(side, str):
        return None
    segment = neuromere.strip().upper()
    side = _SIDES.get(side.strip().lower())
    if segment not in ("T1", "T2", "T3") or side is None:
        return None
    return f"LegNp{segment}_{side}"


def _roi_table_counts(roi_edges: pd.DataFrame | None, key: str) -> dict[int, dict[str, float]]:
    """{bodyId: {leg neuropil: synapses}} from per-ROI rows, grouped on `key` (pre or post side)."""
    if roi_edges is None or roi_edges.empty:
        return {}
    # A full export has millions of per-ROI rows but a few hundred ROI names: parse each name once.
    roi_codes, roi_names = pd.factorize(roi_edges["roi"])
    leg_names = sorted({leg for leg in map(leg_neuropil, roi_names) if leg is not None}, key=leg_neuropil_sort_key)
    leg_code = {leg: i for i, leg in enumerate(leg_names)}
    leg_of_roi = np.array([leg_code.get(leg_neuropil(name), -1) for name in roi_names] + [-1], dtype=np.int64)
    row_leg = leg_of_roi[roi_codes]  # factorize gives -1 for a missing ROI, which indexes the final -1
    keep = row_leg >= 0
    rows = pd.DataFrame({"body": roi_edges[key].to_numpy()[keep], "leg": row_leg[keep],
                         "weight": roi_edges["weight"].to_numpy()[keep]})
    sums = rows.groupby(["body", "leg"], sort=False)["weight"].sum()
    counts: dict[int, dict[str, float]] = {}
    for (body, leg), weight in zip(sums.index.tolist(), sums.to_numpy().tolist()):
        counts.setdefault(int(body), {})[leg_names[leg]] = float(weight)
    return counts


def _roi_info_counts(value: object, motor: bool) -> dict[str, float]:
    if _is_missing(value):
        return {}
    try:
        info = json.loads(value) if isinstance(value, str) else dict(value)
    except (ValueError, TypeError):
        return {}
    counts: dict[str, float] = {}
    for roi, entry in info.items():
        leg = leg_neuropil(roi)
        if leg is None or not isinstance(entry, dict):
            continue
        keys = ("upstream", "post") if motor else ("downstream", "pre")
        count = next((entry[k] for k in keys if k in entry), 0)
        counts[leg] = counts.get(leg, 0.0) + float(count or 0)
    return counts


def _legs_of(row: dict, motor: bool, min_weight: float, out_counts: dict, in_counts: dict) -> tuple[list[str], str, dict]:
    body = row["bodyId"]
    counts = (in_counts if motor else out_counts).get(body, {})
    legs = [leg for leg, n in counts.items() if n >= min_weight]
    if legs:
        return legs, "roi-connections", counts
    for column in ("inputRois", "outputRois") if motor else ("outputRois",):
        legs = [leg for leg in map(leg_neuropil, roi_list(row.get(column))) if leg]
        if legs:
            return legs, column, {}
    info = _roi_info_counts(row.get("roiInfo"), motor)
    legs = [leg for leg, n in info.items() if n >= min_weight]
    if legs:
        return legs, "roiInfo", info
    legs = [leg for leg in map(leg_neuropil, roi_list(row.get("seed_rois"))) if leg]
    if legs:
        return legs, "seed_rois", {}
    leg = leg_neuropil(row.get("target"))
    if leg:
        return [leg], "target", {}
    sides = ("rootSide", "somaSide") if motor else ("somaSide", "rootSide")
    for side in sides:
        leg = _soma_neuropil(row.get("somaNeuromere"), row.get(side))
        if leg:
            return [leg], f"somaNeuromere+{side}", {}
    return [], "none", {}


def annotate_neurons(neurons: pd.DataFrame, roi_edges: pd.DataFrame | None, min_weight: float) -> pd.DataFrame:
    """Add the standard columns (see module docstring) to a validated neuron table, indexed by bodyId."""
    out_counts = _roi_table_counts(roi_edges, "bodyId_pre")
    in_counts = _roi_table_counts(roi_edges, "bodyId_post")
    records = []
    for row in neurons.to_dict("records"):
        cell_type = row.get("type")
        cell_type = "" if _is_missing(cell_type) else str(cell_type).strip()
        motor = is_motor_neuron(row.get("class"), cell_type)

        hemilineage = normalise_hemilineage(row.get("hemilineage")) or hemilineage_from_type(cell_type)
        transmitter, source = normalise_transmitter(row.get("predictedNt")), "predictedNt"
        if transmitter == "unknown":
            transmitter, source = normalise_transmitter(row.get("nt_hemilineage")), "nt_hemilineage"
        if transmitter == "unknown":
            transmitter, source = hemilineage_transmitter(hemilineage), "hemilineage table"
        if transmitter == "unknown":
            source = "none"

        legs, leg_source, counts = _legs_of(row, motor, min_weight, out_counts, in_counts)
        legs = sorted(set(legs), key=leg_neuropil_sort_key)
        if len(legs) == 1:
            home = legs[0]
        elif legs:
            soma = _soma_neuropil(row.get("somaNeuromere"), row.get("rootSide" if motor else "somaSide"))
            if soma in legs:
                home = soma
            elif counts:
                home = max(legs, key=lambda leg: (counts.get(leg, 0.0), -legs.index(leg)))
            else:
                home = legs[0]
        else:
            home = ""
        records.append({
            "type": cell_type,
            "is_motor": motor,
            "transmitter": transmitter,
            "transmitter_source": source,
            "hemilineage": hemilineage,
            "leg_neuropils": tuple(legs),
            "neuropil_source": leg_source,
            "home_neuropil": home,
            "is_interleg": (not motor) and len(legs) >= 2,
        })
    derived = pd.DataFrame.from_records(records, index=neurons.index)
    base = neurons.drop(columns=[c for c in derived.columns if c in neurons.columns])
    table = pd.concat([base, derived], axis=1)
    return table.set_index("bodyId", drop=False).rename_axis(None)
