"""Find, read and validate connectome tables: neurons, connections, per-ROI connections.

Three real layouts reach us (each a `TableLayout` registered with `register_table_layout`, which is all a new
layout needs), and all become the same three pandas tables with neuPrint column names
(`bodyId`; `bodyId_pre`, `bodyId_post`, `weight`; plus `roi` for per-ROI rows):

- neuPrint "traced adjacencies" (neuprint-python's `fetch_traced_adjacencies`: `traced-neurons.csv`,
  `traced-total-connections.csv`, `traced-roi-connections.csv`), the shorter `neurons.csv` /
  `connections.csv` / `roi-connections.csv` used by excerpts and by the synthetic generator, and the
  MANC v1.0 flat export (`traced-neurons.csv`, `traced-connections.csv`,
  `traced-connections-per-roi.csv`, with properties in `manc-v1.0-neuron-properties.feather`);
- the MANC v1.0 Neo4j-style feather export (`Neuprint_Neurons_manc_v1.ftr`,
  `Neuprint_Neuron_Connections_manc_v1.ftr`): columns such as `:ID(Body-ID)`, `type:string`,
  `:START_ID(Body-ID)`, `weight:int`, `weightHR:int`, whose type suffixes are stripped;
- any of these as CSV, feather or parquet.

Every check raises `UserError` with one line naming the file, column, line/row and value, because a
silently mangled connectome would train a controller on wiring that does not exist.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from decentral.errors import UserError

TABLE_SUFFIXES = (".csv", ".csv.gz", ".tsv", ".feather", ".ftr", ".parquet", ".pq")

ROLES = ("neurons", "edges", "roi_edges")


@dataclass(frozen=True)
class TableLayout:
    """One export's file names: lower-cased file stems (without the table suffix) per role, or their prefixes."""

    name: str
    """Shown as the connectome's `layout` in summaries."""
    names: dict[str, tuple[str, ...]]
    """Role (`neurons`, `edges`, `roi_edges`) -> exact file stems."""
    prefixes: dict[str, tuple[str, ...]] = field(default_factory=dict)
    """Role -> stem prefixes (`Neuprint_Neurons_manc_v1.ftr`); a file matched by prefix names this layout."""
    properties_suffix: str | None = None
    """Stem suffix of an extra neuron-property table joined on bodyId (searched beside the folder too)."""
    summary: str = ""
    """One line for the docs' list of accepted formats."""


TABLE_LAYOUTS: dict[str, TableLayout] = {}
"""Every table layout `discover` recognises, in registration order (the docs' formats list reads it)."""


def register_table_layout(layout: TableLayout) -> TableLayout:
    """Make `discover` recognise `layout`'s file names: a new export layout is one call of this."""
    if layout.name in TABLE_LAYOUTS:
        raise ValueError(f"table layout {layout.name!r} registered twice")
    unknown = (set(layout.names) | set(layout.prefixes)) - set(ROLES)
    if unknown:
        raise ValueError(f"table layout {layout.name!r}: unknown roles {sorted(unknown)}; expected {ROLES}")
    TABLE_LAYOUTS[layout.name] = layout
    return layout


def _role_names(role: str) -> list[str]:
    """Every layout's exact stems for `role`, first registered first (the order messages list them in)."""
    return list(dict.fromkeys(name for layout in TABLE_LAYOUTS.values() for name in layout.names.get(role, ())))


NEUPRINT = register_table_layout(TableLayout(
    "neuPrint traced-adjacency tables",
    names={"neurons": ("neurons", "traced-neurons"),
           "edges": ("connections", "total-connections", "traced-total-connections"),
           "roi_edges": ("roi-connections", "traced-roi-connections")},
    summary="neuprint-python's `fetch_traced_adjacencies` output, and the shorter names of excerpts and of the "
            "synthetic generator"))
register_table_layout(TableLayout(
    "MANC flat export (traced adjacencies + neuron properties)",
    names={"neurons": ("traced-neurons",), "edges": ("traced-connections",),
           "roi_edges": ("traced-connections-per-roi", "connections-per-roi")},
    properties_suffix="neuron-properties",  # manc-v1.0-neuron-properties.feather
    summary="the MANC v1.0 flat export; its `manc-v1.0-neuron-properties.feather` may sit beside the adjacency "
            "folder (the traced-neuron list decides which neurons exist, the property table adds their columns)"))
register_table_layout(TableLayout(
    "MANC Neo4j feather export",
    names={},
    prefixes={"neurons": ("neuprint_neurons",), "edges": ("neuprint_neuron_connections",)},
    summary="the MANC v1.0 Neo4j-style export (type suffixes stripped, the connections' `roiInfo` JSON gives the "
            "per-ROI weights)"))

# Canonical column -> accepted aliases (compared case-insensitively, after stripping Neo4j suffixes).
# Earlier aliases win when several are present (weight before weightHR before weightHP).
NEURON_ALIASES = {
    "bodyId": ("bodyId", "body_id", "bodyid", "id"),
    "type": ("type", "cell_type", "celltype"),
    "instance": ("instance",),
    "class": ("class", "neuron_class"),
    "predictedNt": ("predictedNt", "predicted_nt", "consensusNt", "neurotransmitter", "nt"),
    "hemilineage": ("hemilineage",),
    "somaNeuromere": ("somaNeuromere", "soma_neuromere"),
    "somaSide": ("somaSide", "soma_side"),
    "rootSide": ("rootSide", "root_side"),
    "target": ("target",),
    "inputRois": ("inputRois", "input_rois"),
    "outputRois": ("outputRois", "output_rois"),
    "roiInfo": ("roiInfo", "roi_info"),
    "label": ("label",),
}
EDGE_ALIASES = {
    "bodyId_pre": ("bodyId_pre", "body_pre", "pre", "pre_id", "source"),
    "bodyId_post": ("bodyId_post", "body_post", "post", "post_id", "target"),
    "weight": ("weight", "weightHR", "weightHP", "synapses", "syn_count", "count"),
    "roiInfo": ("roiInfo",),
}
ROI_EDGE_ALIASES = {
    "bodyId_pre": EDGE_ALIASES["bodyId_pre"],
    "bodyId_post": EDGE_ALIASES["bodyId_post"],
    "roi": ("roi", "roiName", "neuropil"),
    "weight": EDGE_ALIASES["weight"],
}

_NEO4J_ID = re.compile(r"^:(ID|START_ID|END_ID)\((?P<space>[^)]*)\)$")
_NEO4J_TYPED = re.compile(r"^(?P<name>[^:]+):(?P<type>[A-Za-z]+(\[\])?(\{[^}]*\})?)$")


@dataclass(frozen=True)
class TableFiles:
    """Which files hold which table; `properties` is an extra neuron-property table joined on bodyId."""

    neurons: Path
    edges: Path
    roi_edges: Path | None = None
    properties: Path | None = None
    layout: str = "neuPrint tables"


def _stem(path: Path) -> str:
    name = path.name.lower()
    for suffix in sorted(TABLE_SUFFIXES, key=len, reverse=True):
        if name.endswith(suffix):
            return name[: -len(suffix)]
    return name


def role_of(path: Path) -> str | None:
    """`neurons`, `edges`, `roi_edges` or `properties` from a file name; None if it names none."""
    stem = _stem(path)
    if any(layout.properties_suffix and stem.endswith(layout.properties_suffix) for layout in TABLE_LAYOUTS.values()):
        return "properties"
    for role in ROLES:
        for layout in TABLE_LAYOUTS.values():
            if stem in layout.names.get(role, ()) or stem.startswith(layout.prefixes.get(role, ()) or ("\0",)):
                return role
    return None


def layout_of(neurons: Path, edges: Path, properties: Path | None) -> str:
    """The layout's name: one whose prefix names the neuron or edge file; else, when a property table was found,
    the layout that has one; else one (without a property table) whose names include the edge file; else
    neuPrint's (files given explicitly under other names)."""
    stems = {"neurons": _stem(neurons), "edges": _stem(edges)}
    layouts = list(TABLE_LAYOUTS.values())
    for layout in layouts:
        if any(stem.startswith(layout.prefixes.get(role, ()) or ("\0",)) for role, stem in stems.items()):
            return layout.name
    if properties is not None:
        for layout in layouts:
            if layout.properties_suffix and _stem(properties).endswith(layout.properties_suffix):
                return layout.name
    for layout in layouts:
        if stems["edges"] in layout.names.get("edges", ()) and not layout.properties_suffix:
            return layout.name
    return NEUPRINT.name


def _is_table(path: Path) -> bool:
    return path.is_file() and path.name.lower().endswith(TABLE_SUFFIXES)


def discover(path: str | Path, neurons=None, edges=None, roi_edges=None) -> TableFiles:
    """Pick the table files for a directory (or for a file, its directory); explicit paths win.

    A MANC flat export keeps its neuron properties beside the adjacency folder, so the parent
    directory is searched for a `*neuron-properties.*` file when the folder itself has none.
    """
    path = Path(path)
    if not path.exists():
        raise UserError(f"{path}: no such file or directory")
    forced: dict[str, Path] = {}
    if path.is_file():
        role = role_of(path)
        if role is None or role == "properties":
            if role == "properties":
                forced["neurons"] = path
            else:
                raise UserError(
                    f"{path}: cannot tell which table this is; name it neurons.csv / connections.csv / "
                    "roi-connections.csv (or .feather/.parquet), or pass the directory"
                )
        else:
            forced[role] = path
        directory = path.parent
    else:
        directory = path
    for role, given in (("neurons", neurons), ("edges", edges), ("roi_edges", roi_edges)):
        if given is not None:
            given = Path(given)
            if not given.is_file():
                raise UserError(f"{given}: no such file")
            forced[role] = given

    found: dict[str, list[Path]] = {"neurons": [], "edges": [], "roi_edges": [], "properties": []}
    for candidate in sorted(directory.iterdir()):
        if _is_table(candidate) and (role := role_of(candidate)) is not None:
            found[role].append(candidate)
    if not found["properties"] and directory.parent != directory:
        for candidate in sorted(directory.parent.iterdir()):
            if _is_table(candidate) and role_of(candidate) == "properties":
                found["properties"].append(candidate)

    def pick(role: str, required: bool) -> Path | None:
        if role in forced:
            return forced[role]
        options = found[role]
        if len(options) > 1:
            raise UserError(
                f"{directory}: several {role.replace('_', '-')} tables ({', '.join(p.name for p in options)}); "
                "keep one or pass the file explicitly"
            )
        if not options and required:
            looked = ", ".join(f"{name}.csv" for name in _role_names(role))
            raise UserError(f"{directory}: no {role.replace('_', ' ')} table (looked for {looked}, also .feather/.parquet)")
        return options[0] if options else None

    neuron_file = pick("neurons", required=False)
    properties = pick("properties", required=False)
    if neuron_file is None and properties is None:
        pick("neurons", required=True)  # raises the "no neurons table" error
    if neuron_file is None:
        neuron_file, properties = properties, None
    if properties is not None and properties == neuron_file:
        properties = None
    edge_file = pick("edges", required=True)
    roi_file = pick("roi_edges", required=False)
    return TableFiles(neuron_file, edge_file, roi_file, properties, layout_of(neuron_file, edge_file, properties))


def read_table(path: Path) -> pd.DataFrame:
    """Read CSV/TSV, feather or parquet by suffix; a reader failure becomes a one-line UserError."""
    name = path.name.lower()
    try:
        if name.endswith((".csv", ".csv.gz")):
            frame = pd.read_csv(path, low_memory=False)
        elif name.endswith(".tsv"):
            frame = pd.read_csv(path, sep="\t", low_memory=False)
        elif name.endswith((".feather", ".ftr")):
            frame = pd.read_feather(path)
        elif name.endswith((".parquet", ".pq")):
            frame = pd.read_parquet(path)
        else:
            raise UserError(f"{path}: unknown table format (expected {', '.join(TABLE_SUFFIXES)})")
    except UserError:
        raise
    except FileNotFoundError:
        raise UserError(f"{path}: no such file") from None
    except Exception as error:  # pandas/pyarrow raise many types; the user needs the file and reason
        reason = " ".join(str(error).split()) or type(error).__name__
        raise UserError(f"{path}: cannot read table: {reason}") from None
    return frame.reset_index(drop=True)


def strip_neo4j_suffix(column: str) -> str:
    """`:ID(Body-ID)` -> `bodyId`, `:START_ID(Body-ID)` -> `bodyId_pre`, `type:string` -> `type`."""
    column = str(column).strip()
    match = _NEO4J_ID.match(column)
    if match:
        return {"ID": "bodyId", "START_ID": "bodyId_pre", "END_ID": "bodyId_post"}[match.group(1)]
    if column == ":LABEL":
        return "label"
    match = _NEO4J_TYPED.match(column)
    return match.group("name") if match else column


def canonical_columns(frame: pd.DataFrame, aliases: dict[str, tuple[str, ...]]) -> pd.DataFrame:
    """Rename to canonical names; keep unknown columns as they are (after suffix stripping).

    When several columns map to one name (`:ID(Body-ID)` and `bodyId:long`; `weight` and
    `weightHR`), the earliest alias wins and the others keep their stripped names.
    """
    stripped = {column: strip_neo4j_suffix(column) for column in frame.columns}
    by_lower: dict[str, list[str]] = {}
    for original, name in stripped.items():
        by_lower.setdefault(name.lower(), []).append(original)
    rename: dict[str, str] = {original: name for original, name in stripped.items()}
    taken: set[str] = set()
    for canonical, names in aliases.items():
        for alias in names:
            originals = by_lower.get(alias.lower(), [])
            # Prefer a column whose stripped name is spelled exactly like the alias (bodyId:long over :ID).
            originals = sorted(originals, key=lambda o: (strip_neo4j_suffix(o) != alias, o.startswith(":")))
            if originals:
                rename[originals[0]] = canonical
                taken.add(originals[0])
                break
    for original in frame.columns:  # a non-winning column must not keep a canonical name
        if original not in taken and rename[original] in aliases:
            rename[original] = f"{rename[original]}__unused"
    return frame.rename(columns=rename)


def where(path: Path, row: int) -> str:
    """`line N` for text tables (header is line 1), `row N` for binary ones."""
    return f"line {row + 2}" if path.name.lower().endswith((".csv", ".csv.gz", ".tsv")) else f"row {row + 1}"


def require_columns(frame: pd.DataFrame, path: Path, columns: tuple[str, ...], aliases: dict) -> None:
    for column in columns:
        if column not in frame.columns:
            accepted = ", ".join(aliases.get(column, (column,)))
            have = ", ".join(map(str, frame.columns)) or "none"
            raise UserError(f"{path}: missing column '{column}' (accepted names: {accepted}; have: {have})")


def _first_bad(mask: np.ndarray) -> int:
    return int(np.flatnonzero(mask)[0])


INT64_MAX = int(np.iinfo(np.int64).max)


def _shown(value) -> str:
    """A table cell as the user wrote it: `-12`, `nan`, `'abc'`, never `np.int64(-12)`."""
    if isinstance(value, np.generic):
        value = value.item()
    return repr(value)


def _outside_int64(values: pd.Series) -> np.ndarray:
    """Which numeric values do not fit an int64 (uint64 columns and floats beyond +-2**63)."""
    if values.dtype.kind == "u":
        return values.to_numpy() > INT64_MAX
    if values.dtype.kind == "i":
        return np.zeros(len(values), dtype=bool)
    as_float = values.to_numpy(dtype=np.float64)
    return (as_float >= 2.0**63) | (as_float < -(2.0**63))


def integer_ids(frame: pd.DataFrame, column: str, path: Path) -> np.ndarray:
    """A bodyId column as int64; names the first empty, non-numeric or fractional value."""
    raw = frame[column]
    values = pd.to_numeric(raw, errors="coerce")
    bad = values.isna().to_numpy()
    if bad.any():
        i = _first_bad(bad)
        shown = raw.iloc[i]
        empty = pd.isna(shown) or str(shown).strip() == ""
        what = "the value is empty" if empty else f"{_shown(shown)} is not an integer bodyId"
        raise UserError(f"{path}: column '{column}', {where(path, i)}: {what}")
    as_float = values.to_numpy(dtype=np.float64)
    fractional = as_float != np.round(as_float)
    if fractional.any():
        i = _first_bad(fractional)
        raise UserError(f"{path}: column '{column}', {where(path, i)}: {_shown(raw.iloc[i])} is not an integer bodyId")
    too_large = _outside_int64(values)
    if too_large.any():  # casting would wrap it to another (negative) bodyId
        i = _first_bad(too_large)
        raise UserError(f"{path}: column '{column}', {where(path, i)}: bodyId {_shown(raw.iloc[i])} is outside "
                        f"the 64-bit integer range (at most {INT64_MAX})")
    return values.to_numpy().astype(np.int64)


def synapse_counts(frame: pd.DataFrame, column: str, path: Path) -> np.ndarray:
    """A weight column as float64; names the first empty, non-numeric, infinite or negative value."""
    raw = frame[column]
    values = pd.to_numeric(raw, errors="coerce").to_numpy(dtype=np.float64)
    bad = ~np.isfinite(values)
    if bad.any():
        i = _first_bad(bad)
        shown = raw.iloc[i]
        empty = pd.isna(shown) or str(shown).strip() == ""
        what = "the value is empty" if empty else f"{_shown(shown)} is not a number"
        raise UserError(f"{path}: column '{column}', {where(path, i)}: {what}")
    negative = values < 0
    if negative.any():
        i = _first_bad(negative)
        raise UserError(f"{path}: column '{column}', {where(path, i)}: {_shown(raw.iloc[i])} is negative "
                        f"(synapse counts are >= 0)")
    fractional = values != np.floor(values)
    if fractional.any():  # a count of synapses is whole; 2.5 means a wrong column or a normalised export
        i = _first_bad(fractional)
        raise UserError(f"{path}: column '{column}', {where(path, i)}: {_shown(raw.iloc[i])} is not a whole number "
                        f"(synapse counts are integers)")
    too_large = values >= 2.0**63
    if too_large.any():  # counts are stored as int64; a larger one would wrap to a negative count
        i = _first_bad(too_large)
        raise UserError(f"{path}: column '{column}', {where(path, i)}: synapse count {_shown(raw.iloc[i])} is "
                        f"outside the 64-bit integer range (at most {INT64_MAX})")
    return values


def check_unique(frame: pd.DataFrame, columns: list[str], path: Path, what: str) -> None:
    """Duplicate keys are an export error (summing them would hide it), so name both rows.

    `frame` holds the parsed key columns in file order, so row numbers match the file.
    """
    key = row_keys(frame, columns)
    second = pd.Series(key).duplicated(keep="first").to_numpy()
    if not second.any():
        return
    j = _first_bad(second)
    i = _first_bad(key == key[j])
    key = " -> ".join(str(frame[c].iloc[j]) for c in columns)
    raise UserError(
        f"{path}: {where(path, i)} and {where(path, j)} both give {what} {key} "
        f"({int(second.sum())} duplicate row(s); merge them before loading)"
    )


def row_keys(frame: pd.DataFrame, columns: list[str]) -> np.ndarray:
    """One int64 per row, equal exactly when the rows agree on every column of `columns`.

    A hash table over one int64 column is several times faster than pandas' multi-column `duplicated` /
    `MultiIndex.isin` on millions of rows. Each column is factorised (a missing value is code -1, shifted
    to 0) and mixed into the running key; the key is re-factorised first whenever mixing could overflow.
    """
    key, bound = np.zeros(len(frame), dtype=np.int64), 1  # 0 <= key < bound
    for column in columns:
        codes, uniques = pd.factorize(frame[column])
        base = len(uniques) + 1
        if bound * base >= 2**62:
            key = pd.factorize(key)[0].astype(np.int64)
            bound = int(key.max()) + 1 if len(key) else 1
        key = key * base + (codes.astype(np.int64) + 1)
        bound *= base
    return key


def check_known(ids: np.ndarray, known: np.ndarray, column: str, path: Path, neuron_file: Path) -> None:
    unknown = ~np.isin(ids, known)
    if unknown.any():
        i = _first_bad(unknown)
        raise UserError(
            f"{path}: column '{column}', {where(path, i)}: bodyId {ids[i]} is not in {neuron_file.name} "
            f"({int(unknown.sum())} row(s) name unknown neurons)"
        )
