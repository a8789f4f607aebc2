"""`load_connectome`: tables on disk -> validated, thresholded, annotated `Connectome`.

The one thing dropped on purpose is an edge with fewer than `min_weight` synapses (default 5, the
report's threshold: MANC's weakest contacts are the least reliable); the counts of dropped edges,
synapses and per-ROI rows are kept in `Connectome.dropped`. Everything else that looks wrong
(missing column, bad or negative weight, unknown bodyId, duplicate edge) is an error.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from decentral.connectome.annotate import annotate_neurons
from decentral.connectome.model import Connectome
from decentral.connectome.sources import ConnectomeRequest, register_connectome_source
from decentral.connectome.tables import (
    EDGE_ALIASES,
    NEURON_ALIASES,
    ROI_EDGE_ALIASES,
    canonical_columns,
    check_known,
    check_unique,
    discover,
    integer_ids,
    read_table,
    require_columns,
    synapse_counts,
    where,
)
from decentral.errors import UserError

DEFAULT_MIN_WEIGHT = 5


def check_min_weight(min_weight: float) -> float:
    try:
        value = float(min_weight)
    except (TypeError, ValueError):
        raise UserError(f"min_weight {min_weight!r} is not a number") from None
    if not np.isfinite(value) or value < 1:
        raise UserError(f"min_weight {min_weight!r} must be a synapse count >= 1")
    return value


def check_edges_left(edges: pd.DataFrame, keep: np.ndarray, path: Path, min_weight: float) -> None:
    """No edges at all, or none at `min_weight` or above, is said here rather than as a later selection error."""
    if len(edges) == 0:
        raise UserError(f"{path}: the edge table has no rows (only a header?); a connectome needs connections")
    if not keep.any():
        strongest = edges["weight"].max()
        raise UserError(f"{path}: all {len(edges):,} edges are below min_weight {min_weight:g} synapses (the "
                        f"strongest has {strongest:g}); lower min_weight (connectome.min_weight, --min-weight)")


def _read_neurons(path: Path) -> pd.DataFrame:
    frame = canonical_columns(read_table(path), NEURON_ALIASES)
    require_columns(frame, path, ("bodyId",), NEURON_ALIASES)
    frame["bodyId"] = integer_ids(frame, "bodyId", path)
    check_unique(frame[["bodyId"]], ["bodyId"], path, "bodyId")
    return frame


def _merge_properties(neurons: pd.DataFrame, properties: pd.DataFrame) -> pd.DataFrame:
    """The traced-neuron list decides which neurons exist; the property table adds their columns."""
    merged = neurons.merge(properties, on="bodyId", how="left", suffixes=("", "__prop"))
    for column in [c for c in merged.columns if c.endswith("__prop")]:
        base = column[: -len("__prop")]
        merged[base] = merged[column].where(merged[column].notna(), merged[base])
        merged = merged.drop(columns=column)
    return merged


def _edge_table(path: Path, aliases: dict, key: tuple[str, ...], known: np.ndarray, neuron_file: Path) -> pd.DataFrame:
    frame = canonical_columns(read_table(path), aliases)
    require_columns(frame, path, key + ("weight",), aliases)
    parsed = pd.DataFrame({
        "bodyId_pre": integer_ids(frame, "bodyId_pre", path),
        "bodyId_post": integer_ids(frame, "bodyId_post", path),
    })
    if "roi" in key:
        roi = frame["roi"]
        stripped = roi.astype(str).str.strip()
        empty = roi.isna().to_numpy() | (stripped == "").to_numpy()
        if empty.any():
            i = int(np.flatnonzero(empty)[0])
            raise UserError(f"{path}: column 'roi', {where(path, i)}: ROI name is empty")
        # `.array`, not `.to_numpy()`: millions of ROI names stay one string array instead of becoming Python objects
        parsed["roi"] = stripped.array
    parsed["weight"] = synapse_counts(frame, "weight", path)
    for column in ("bodyId_pre", "bodyId_post"):
        check_known(parsed[column].to_numpy(), known, column, path, neuron_file)
    check_unique(parsed, list(key), path, "edge" if "roi" not in key else "ROI row for edge")
    if "roiInfo" in frame.columns and "roi" not in key:
        parsed["roiInfo"] = frame["roiInfo"].to_numpy()
    return parsed


def _pair_keys(frame: pd.DataFrame, neuron_index: pd.Index) -> np.ndarray:
    """One int64 per (pre, post) row: pre's and post's positions in the neuron table, combined.

    Every bodyId was checked to be in the neuron table (`check_known`), so the positions are >= 0 and
    the key is unique per pair; one int64 hash lookup replaces a two-level `MultiIndex.isin` on millions
    of rows."""
    pre = neuron_index.get_indexer(frame["bodyId_pre"].to_numpy()).astype(np.int64)
    post = neuron_index.get_indexer(frame["bodyId_post"].to_numpy()).astype(np.int64)
    return pre * len(neuron_index) + post


def _as_counts(weights: pd.Series) -> pd.Series:
    values = weights.to_numpy()
    if len(values) and np.all(values == np.round(values)):
        return weights.astype(np.int64)
    return weights


def _roi_rows_from_info(edges: pd.DataFrame, path: Path) -> pd.DataFrame:
    """Per-ROI rows out of a Neo4j connection table's `roiInfo` JSON (`post` = synapses in that ROI)."""
    records = []
    for i, (pre, post, info) in enumerate(edges[["bodyId_pre", "bodyId_post", "roiInfo"]].itertuples(index=False)):
        if info is None or (isinstance(info, float) and np.isnan(info)) or info == "":
            continue
        try:
            entries = json.loads(info) if isinstance(info, str) else dict(info)
        except (ValueError, TypeError):
            raise UserError(f"{path}: column 'roiInfo', edge {pre} -> {post}: not valid JSON: {str(info)[:60]!r}") from None
        for roi, entry in entries.items():
            count = entry.get("post", entry.get("weight", 0)) if isinstance(entry, dict) else entry
            if count:
                records.append((pre, post, str(roi), float(count)))
    frame = pd.DataFrame.from_records(records, columns=["bodyId_pre", "bodyId_post", "roi", "weight"])
    frame["weight"] = _as_counts(frame["weight"])
    return frame


def load_connectome(
    path: str | Path,
    min_weight: float = DEFAULT_MIN_WEIGHT,
    *,
    neurons: str | Path | None = None,
    edges: str | Path | None = None,
    roi_edges: str | Path | None = None,
    source: str | None = None,
) -> Connectome:
    """Load a connectome export (directory, or one of its files) into a `Connectome`.

    `neurons`/`edges`/`roi_edges` override the files found by name. Edges below `min_weight`
    synapses are dropped and counted; `source` overrides the label shown in summaries.
    """
    min_weight = check_min_weight(min_weight)
    files = discover(path, neurons=neurons, edges=edges, roi_edges=roi_edges)
    neuron_frame = _read_neurons(files.neurons)
    if files.properties is not None:
        neuron_frame = _merge_properties(neuron_frame, _read_neurons(files.properties))
    known = neuron_frame["bodyId"].to_numpy()

    edge_frame = _edge_table(files.edges, EDGE_ALIASES, ("bodyId_pre", "bodyId_post"), known, files.neurons)
    keep = (edge_frame["weight"] >= min_weight).to_numpy()
    check_edges_left(edge_frame, keep, files.edges, min_weight)
    dropped = {
        "edges_below_min_weight": int((~keep).sum()),
        "synapses_below_min_weight": float(edge_frame["weight"].to_numpy()[~keep].sum()),
    }
    kept = edge_frame[keep].reset_index(drop=True)

    roi_frame = None
    if files.roi_edges is not None:
        rows = _edge_table(files.roi_edges, ROI_EDGE_ALIASES, ("bodyId_pre", "bodyId_post", "roi"), known, files.neurons)
        neuron_index = pd.Index(known)
        pair_rows = _pair_keys(rows, neuron_index)
        in_table = pd.Series(pair_rows).isin(_pair_keys(edge_frame, neuron_index)).to_numpy()
        if not in_table.all():
            i = int(np.flatnonzero(~in_table)[0])
            raise UserError(
                f"{files.roi_edges}: {where(files.roi_edges, i)}: edge {rows['bodyId_pre'].iloc[i]} -> "
                f"{rows['bodyId_post'].iloc[i]} is not in {files.edges.name}"
            )
        kept_rows = pd.Series(pair_rows).isin(_pair_keys(kept, neuron_index)).to_numpy()
        dropped["roi_rows_of_dropped_edges"] = int((~kept_rows).sum())
        roi_frame = rows[kept_rows].reset_index(drop=True)
        roi_frame["weight"] = _as_counts(roi_frame["weight"])
    elif "roiInfo" in kept.columns:
        roi_frame = _roi_rows_from_info(kept, files.edges)
    kept = kept[["bodyId_pre", "bodyId_post", "weight"]].copy()
    kept["weight"] = _as_counts(kept["weight"])

    annotated = annotate_neurons(neuron_frame, roi_frame, min_weight)
    synthetic = "dataset" in annotated.columns and annotated["dataset"].astype(str).str.contains("synthetic").any()
    file_map = {"neurons": str(files.neurons), "edges": str(files.edges)}
    if files.roi_edges is not None:
        file_map["roi_edges"] = str(files.roi_edges)
    if files.properties is not None:
        file_map["properties"] = str(files.properties)
    return Connectome(
        neurons=annotated,
        edges=kept,
        roi_edges=roi_frame,
        source=source or str(path),
        layout=files.layout,
        files=file_map,
        min_weight=min_weight,
        dropped=dropped,
        synthetic=bool(synthetic),
    )


@register_connectome_source("tables", takes_files=True, claims=lambda value: Path(value).expanduser().exists(),
                            summary="a directory of connectome tables, or one of its files (any existing path; "
                                    "the table layouts below), as CSV/TSV, feather or parquet")
def _table_source(request: ConnectomeRequest) -> Connectome:
    return load_connectome(Path(request.source).expanduser(), min_weight=request.min_weight,
                           neurons=request.neurons, edges=request.edges, roi_edges=request.roi_edges)
