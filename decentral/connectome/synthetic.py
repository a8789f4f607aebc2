"""A deterministic, SYNTHETIC MANC-like connectome: the default when no real export is at hand.

It is written in exactly the neuPrint traced-adjacency layout (`neurons.csv`, `connections.csv`,
`roi-connections.csv`) and read back by the same loader as real data, so the default path through
the project exercises the real-data path. Nothing in it is real: bodyIds start at 900,000,000,
every `instance` ends in "(synthetic)", the `dataset` column and a `SYNTHETIC.md` file say so.

Structure, per leg neuropil (a left/right pair of T1 by default; T1-T3 with `legs=6`), modelled on
the shared MANC T1-left "standard leg" excerpt and its statistics (`shared/connectome/STATS.md`):
- 50 motor neurons in the real pools and counts (thorax-coxa 8, coxa-trochanter 19,
  trochanter-femur 6, femur-tibia 17) with MANC type names (`Sternal anterior rotator MN`, ...);
- 93 interneurons with hemilineage-style types (`IN19A004`) in the observed hemilineage mix, each
  with its hemilineage's transmitter as `predictedNt` (two `INXXX` neurons stay unassigned, as in
  MANC); 15 of them are inter-leg: contralateral (other side, same segment) or, with six legs, also
  intersegmental (same side, neighbouring segment), with outputs in every leg neuropil they reach;
- serial homology: every leg uses the same neuron template (types, propensities), with
  independently drawn edges.

Edges come from a degree-corrected block model: each interneuron has correlated out/in
propensities (lognormal) and a preferred joint module; interneuron->interneuron edges are likelier
within a module, interneuron->motor edges likelier onto the module's own joint; reciprocity comes
from coupling the two directions of a pair. Motor neurons are near-sinks (9 of 50 per leg have a
few outputs). Synapse counts follow the report's discrete-truncated lognormal:
w = round(exp(N(mu, sigma))), mu = 1.152, sigma = 1.805, keeping w >= 5 (w > 1000 redrawn), with
reciprocal edges shifted up and one-way edges down so reciprocal pairs are stronger, as in MANC.
The files also hold sub-threshold contacts (1-4 synapses, about as many as real edges, as in a raw
export); the loader's default `min_weight=5` drops them. Calibration targets and tolerances are in
`CALIBRATION` (checked by tests/connectome/test_connectome_synthetic.py).
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from decentral.connectome.sources import SYNTHETIC, ConnectomeRequest, register_connectome_source
from decentral.connectome.transmitters import hemilineage_transmitter
from decentral.errors import UserError
from decentral.io import atomic_write_text, atomic_write_with

SYNTHETIC_VERSION = 1
BODY_ID_BASE = 900_000_000

# (MANC type, joint group, neurons per leg): the standard-leg MN table in STATS.md.
MN_POOLS = (
    ("Sternal anterior rotator MN", "thorax-coxa", 2),
    ("Sternal posterior rotator MN", "thorax-coxa", 4),
    ("Pleural remotor/abductor MN", "thorax-coxa", 2),
    ("Tergotr. MN", "coxa-trochanter", 4),
    ("Sternotrochanter MN", "coxa-trochanter", 2),
    ("Tr extensor MN", "coxa-trochanter", 2),
    ("Tr flexor MN", "coxa-trochanter", 8),
    ("Acc. tr flexor MN", "coxa-trochanter", 3),
    ("Fe reductor MN", "trochanter-femur", 6),
    ("Ti extensor MN", "femur-tibia", 2),
    ("Ti flexor MN", "femur-tibia", 5),
    ("Acc. ti flexor MN", "femur-tibia", 10),
)
JOINT_GROUPS = ("thorax-coxa", "coxa-trochanter", "trochanter-femur", "femur-tibia")
MODULE_SHARE = (0.26, 0.30, 0.14, 0.30)  # interneurons' preferred joint, roughly by MN share
# Interneuron hemilineages per leg (STATS.md: standard_leg hemilineage counts; "XXX" = undetermined).
IN_HEMILINEAGES = {
    "03A": 20, "19A": 17, "13A": 13, "21A": 10, "16B": 7, "01A": 5, "09A": 3, "08A": 3, "17A": 3,
    "19B": 2, "20A.22A": 2, "13B": 2, "04B": 2, "14A": 1, "03B": 1, "XXX": 2,
}
INTERLEG_PER_LEG = 15  # standard_leg: 15 of 93 interneurons have outputs in a second leg neuropil
OTHER_LEG_PARTICIPATION = 0.6  # an inter-leg neuron's connection propensity outside its home leg
NON_LEG_ROIS = ("IntTct", "LTct")

# Model parameters (fitted once by hand against STATS.md; see CALIBRATION for the results' bounds).
WEIGHT_MU, WEIGHT_SIGMA, WEIGHT_MIN, WEIGHT_MAX = 1.152, 1.805, 5, 600
RECIPROCAL_SHIFT, ONE_WAY_SHIFT, IN_MN_SHIFT, MN_OUTPUT_SHIFT = 0.9, -0.45, -0.15, -0.6
DENSITY_IN_IN, DENSITY_IN_MN = 0.128, 0.114
OUT_SIGMA, IN_SIGMA, OUT_IN_CORRELATION, MN_IN_SIGMA = 0.7, 0.45, 0.75, 0.6
PROPENSITY_CAP = 2.6  # x mean: real out-degrees have a short upper tail (max 46 of 142)
MODULE_FACTOR, JOINT_FACTOR = 2.0, 3.0
PAIR_COUPLING = 0.40  # probability that a pair's two directions share one uniform draw
MN_WITH_OUTPUTS, MN_OUTPUT_EDGES = 9, 15
ROI_SPLIT_FRACTION = 0.3

# Statistic -> (STATS.md standard_leg value, tolerance) for one leg's home view (143 neurons).
CALIBRATION = {
    "density": (0.0800, 0.012),
    "reciprocity": (0.287, 0.05),
    "in_in_reciprocity": (0.421, 0.07),
    "in_in_density": (0.126, 0.02),
    "in_mn_density": (0.112, 0.02),
    "mn_with_outputs": (9, 3),
    "mn_output_edges": (15, 6),
    "out_degree_median": (7, 3),
    "in_degree_median": (10, 3),
    "out_degree_max": (46, 15),
    "in_degree_max": (35, 12),
    "zero_out_degree": (43, 5),
    "zero_in_degree": (6, 6),  # loose on purpose: the model gives 0-3 (MANC's 6 come from the excerpt's cut)
    "mn_in_degree_mean": (10.5, 2.0),
    "mn_in_degree_max": (31, 12),
    "spearman_in_out": (0.37, 0.15),
    "weight_median": (13, 3),
    "weight_q90": (75.7, 25),
    "weight_mean": (32.2, 9),
    "reciprocal_to_one_way_weight_ratio": (45.5 / 26.8, 0.45),
    "in_in_synapse_share": (36825 / 52288, 0.06),
    "ks_vs_truncated_lognormal": (0.0, 0.06),
    "gaba_fraction": (36 / 93, 0.02),
    "acetylcholine_fraction": (34 / 93, 0.02),
    "glutamate_fraction": (21 / 93, 0.02),
}


def leg_neuropils_for(legs: int) -> list[tuple[str, str]]:
    """(segment, side) per leg: `legs=2` -> T1 left/right; `legs=6` -> T1..T3 x left/right."""
    if legs == 2:
        return [("T1", "L"), ("T1", "R")]
    if legs == 6:
        return [(f"T{s}", side) for s in (1, 2, 3) for side in ("L", "R")]
    raise UserError(f"legs {legs!r}: the synthetic connectome has 2 or 6 legs")


def roi_name(segment: str, side: str) -> str:
    """neuPrint/MANC spelling of a leg neuropil ROI: `LegNp(T1)(L)`."""
    return f"LegNp({segment})({side})"


@dataclass(frozen=True)
class SyntheticTables:
    """The generated tables, in the neuPrint layout the files use (before any threshold)."""

    neurons: pd.DataFrame
    connections: pd.DataFrame
    roi_connections: pd.DataFrame
    seed: int
    legs: int

    @property
    def dataset(self) -> str:
        return dataset_label(self.seed, self.legs)


def dataset_label(seed: int, legs: int) -> str:
    """The `dataset` column value; the loader marks a connectome synthetic when it sees it."""
    return f"synthetic MANC-like (decentral v{SYNTHETIC_VERSION}, seed {seed}, {legs} legs)"


def _check_seed(seed: int) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise UserError(f"seed {seed!r} must be an integer >= 0")
    return int(seed)


def _template(rng: np.random.Generator) -> pd.DataFrame:
    """One leg's neurons (shared by every leg: serial homologs)."""
    rows = []
    for cell_type, group, count in MN_POOLS:
        rows += [{"kind": "mn", "type": cell_type, "hemilineage": "", "group": group}] * count
    hemilineages = np.array([hl for hl, n in IN_HEMILINEAGES.items() for _ in range(n)], dtype=object)
    hemilineages = hemilineages[rng.permutation(len(hemilineages))]
    interleg = np.zeros(len(hemilineages), dtype=bool)
    interleg[rng.choice(len(hemilineages), INTERLEG_PER_LEG, replace=False)] = True
    modules = rng.choice(len(JOINT_GROUPS), size=len(hemilineages), p=MODULE_SHARE)
    counters: dict[str, int] = {}
    for hl, is_interleg, module in zip(hemilineages, interleg, modules):
        counters[hl] = counters.get(hl, 0) + 1
        rows.append({
            "kind": "interleg" if is_interleg else "local",
            "type": f"IN{hl}{counters[hl]:03d}",
            "hemilineage": "" if hl == "XXX" else hl,
            "group": JOINT_GROUPS[module],
        })
    template = pd.DataFrame(rows)
    n_in = int((template["kind"] != "mn").sum())
    cov = [[OUT_SIGMA**2, OUT_IN_CORRELATION * OUT_SIGMA * IN_SIGMA],
           [OUT_IN_CORRELATION * OUT_SIGMA * IN_SIGMA, IN_SIGMA**2]]
    log_out_in = rng.multivariate_normal([0.0, 0.0], cov, size=n_in)
    out_p = np.zeros(len(template))
    in_p = np.zeros(len(template))
    is_in = (template["kind"] != "mn").to_numpy()
    out_p[is_in] = np.exp(log_out_in[:, 0])
    in_p[is_in] = np.exp(log_out_in[:, 1])
    in_p[~is_in] = np.exp(rng.normal(0.0, MN_IN_SIGMA, size=int((~is_in).sum())))
    for values in (out_p, in_p):
        values[is_in] /= values[is_in].mean()
        values[is_in] = np.minimum(values[is_in], PROPENSITY_CAP)
        values[is_in] /= values[is_in].mean()
    in_p[~is_in] /= in_p[~is_in].mean()
    template["out_p"], template["in_p"] = out_p, in_p
    # Inter-leg neurons: alternate contralateral / intersegmental (the latter only with six legs).
    order = np.cumsum(template["kind"] == "interleg")
    template["interleg_kind"] = np.where(
        template["kind"] == "interleg", np.where(order % 2 == 1, "contralateral", "intersegmental"), ""
    )
    template["both_neighbours"] = (template["kind"] == "interleg") & (order % 7 == 0)
    return template


def _reach(legs: list[tuple[str, str]], home: int, kind: str, both_neighbours: bool) -> list[int]:
    """Leg indices an inter-leg neuron projects to (home first)."""
    segment, side = legs[home]
    index = {leg: i for i, leg in enumerate(legs)}
    if kind == "contralateral" or len(legs) == 2:
        return [home, index[(segment, "R" if side == "L" else "L")]]
    number = int(segment[1])
    neighbours = [n for n in (number - 1, number + 1) if 1 <= n <= 3]
    if not both_neighbours:
        neighbours = neighbours[:1] if number != 2 else [neighbours[home % 2]]
    return [home] + [index[(f"T{n}", side)] for n in neighbours]


def _lognormal_counts(rng: np.random.Generator, shift: np.ndarray, low: int, high: int) -> np.ndarray:
    """round(exp(N(mu + shift, sigma))) conditioned on low <= w <= high, by redrawing."""
    out = np.zeros(len(shift), dtype=np.int64)
    todo = np.arange(len(shift))
    while len(todo):
        draw = np.round(np.exp(rng.normal(WEIGHT_MU + shift[todo], WEIGHT_SIGMA))).astype(np.int64)
        ok = (draw >= low) & (draw <= high)
        out[todo[ok]] = draw[ok]
        todo = todo[~ok]
    return out


def generate_synthetic_tables(seed: int = 0, legs: int = 2) -> SyntheticTables:
    """Build the synthetic connectome's tables in memory (deterministic in seed and legs)."""
    seed = _check_seed(seed)
    leg_list = leg_neuropils_for(legs)
    rng = np.random.default_rng([SYNTHETIC_VERSION, seed, legs])
    template = _template(rng)
    n_t, n_legs = len(template), len(leg_list)
    n = n_t * n_legs

    leg_of = np.repeat(np.arange(n_legs), n_t)
    t_index = np.tile(np.arange(n_t), n_legs)
    kind = template["kind"].to_numpy()[t_index]
    group = template["group"].to_numpy()[t_index]
    out_p = template["out_p"].to_numpy()[t_index]
    in_p = template["in_p"].to_numpy()[t_index]
    is_mn = kind == "mn"
    is_in = ~is_mn
    body_ids = BODY_ID_BASE + leg_of * 1000 + t_index

    participation = np.zeros((n, n_legs))
    participation[np.arange(n), leg_of] = 1.0
    reach: dict[int, list[int]] = {}
    for i in np.flatnonzero(kind == "interleg"):
        row = template.iloc[t_index[i]]
        reach[i] = _reach(leg_list, int(leg_of[i]), row["interleg_kind"], bool(row["both_neighbours"]))
        participation[i, reach[i][1:]] = OTHER_LEG_PARTICIPATION

    # Connection propensities, scaled so one leg's expected block densities hit the targets.
    t_in = (template["kind"] != "mn").to_numpy()
    t_mod = template["group"].to_numpy()
    t_out, t_inp = template["out_p"].to_numpy(), template["in_p"].to_numpy()
    ii = np.outer(t_out[t_in], t_inp[t_in]) * np.where(t_mod[t_in][:, None] == t_mod[t_in][None, :], MODULE_FACTOR, 1.0)
    np.fill_diagonal(ii, np.nan)
    im = np.outer(t_out[t_in], t_inp[~t_in]) * np.where(t_mod[t_in][:, None] == t_mod[~t_in][None, :], JOINT_FACTOR, 1.0)
    c_ii, c_im = DENSITY_IN_IN / np.nanmean(ii), DENSITY_IN_MN / im.mean()

    overlap_all = participation[:, None, :] * participation[None, :, :]  # (n, n, legs)
    overlap = overlap_all.max(axis=2)
    same = group[:, None] == group[None, :]
    q = np.zeros((n, n))
    block_ii = is_in[:, None] & is_in[None, :]
    block_im = is_in[:, None] & is_mn[None, :]
    base = np.outer(out_p, in_p) * overlap
    q[block_ii] = (c_ii * base * np.where(same, MODULE_FACTOR, 1.0))[block_ii]
    q[block_im] = (c_im * base * np.where(same, JOINT_FACTOR, 1.0))[block_im]
    np.fill_diagonal(q, 0.0)
    q = np.minimum(q, 0.95)

    uniform = rng.random((n, n))
    coupled = np.triu(rng.random((n, n)) < PAIR_COUPLING, 1)
    uniform.T[coupled] = uniform[coupled]
    strong = uniform < q

    # Motor neurons as near-sinks: a few MNs per leg get one to three outputs within their leg.
    for leg in range(n_legs):
        mns = np.flatnonzero(is_mn & (leg_of == leg))
        senders = rng.choice(mns, MN_WITH_OUTPUTS, replace=False)
        counts = np.ones(MN_WITH_OUTPUTS, dtype=int) + rng.multinomial(MN_OUTPUT_EDGES - MN_WITH_OUTPUTS, [1 / MN_WITH_OUTPUTS] * MN_WITH_OUTPUTS)
        for sender, count in zip(senders, np.minimum(counts, 3)):
            pool = np.flatnonzero((leg_of == leg) & (np.arange(n) != sender) & ~strong[sender])
            strong[sender, rng.choice(pool, count, replace=False)] = True

    weak_q = np.where(strong, 0.0, q * 1.0 / np.maximum(1.0 - q, 0.05))
    weak = (rng.random((n, n)) < weak_q) & ~strong

    pre, post = np.nonzero(strong)
    reciprocal = strong[post, pre]
    shift = np.where(reciprocal, RECIPROCAL_SHIFT, ONE_WAY_SHIFT)
    shift[is_mn[post]] = IN_MN_SHIFT
    shift[is_mn[pre]] = MN_OUTPUT_SHIFT
    weights = _lognormal_counts(rng, shift, WEIGHT_MIN, WEIGHT_MAX)
    w_pre, w_post = np.nonzero(weak)
    weak_weights = _lognormal_counts(rng, np.zeros(len(w_pre)), 1, WEIGHT_MIN - 1)

    all_pre = np.concatenate([pre, w_pre])
    all_post = np.concatenate([post, w_post])
    all_w = np.concatenate([weights, weak_weights])
    # Extra outputs so every inter-leg neuron has >= WEIGHT_MIN synapses in each leg it reaches.
    roi_leg = _edge_rois(participation, leg_of, all_pre, all_post)
    extra_pre, extra_post, extra_w = [], [], []
    has_edge = strong | weak
    for i, legs_reached in reach.items():
        for leg in legs_reached:
            in_leg = (all_pre == i) & (roi_leg == leg) & (all_w >= WEIGHT_MIN)
            if all_w[in_leg].sum() >= WEIGHT_MIN:
                continue
            targets = np.flatnonzero((leg_of == leg) & (kind == "local") & ~has_edge[i])
            j = int(rng.choice(targets))
            extra_pre.append(i), extra_post.append(j)
            extra_w.append(int(_lognormal_counts(rng, np.zeros(1), WEIGHT_MIN, WEIGHT_MAX)[0]))
            has_edge[i, j] = True
    all_pre = np.concatenate([all_pre, np.array(extra_pre, dtype=np.int64)])
    all_post = np.concatenate([all_post, np.array(extra_post, dtype=np.int64)])
    all_w = np.concatenate([all_w, np.array(extra_w, dtype=np.int64)])
    roi_leg = _edge_rois(participation, leg_of, all_pre, all_post)

    connections = pd.DataFrame({
        "bodyId_pre": body_ids[all_pre], "bodyId_post": body_ids[all_post], "weight": all_w,
    })
    roi_rows = _roi_rows(rng, connections, [roi_name(*leg_list[k]) for k in roi_leg])
    neurons = _neuron_table(template, leg_list, leg_of, t_index, body_ids, seed, legs)
    connections = connections.sort_values(["bodyId_pre", "bodyId_post"]).reset_index(drop=True)
    return SyntheticTables(neurons, connections, roi_rows, seed, legs)


def _edge_rois(participation: np.ndarray, leg_of: np.ndarray, pre: np.ndarray, post: np.ndarray) -> np.ndarray:
    """Leg where an edge's synapses sit: the shared leg with most overlap, ties -> the post's home."""
    score = participation[pre] * participation[post]
    score[np.arange(len(post)), leg_of[post]] += 1e-9
    return score.argmax(axis=1)


def _roi_rows(rng: np.random.Generator, connections: pd.DataFrame, rois: list[str]) -> pd.DataFrame:
    """Per-ROI rows: all synapses in the leg ROI, except that some edges put a few in a tract ROI."""
    w = connections["weight"].to_numpy()
    split = (rng.random(len(w)) < ROI_SPLIT_FRACTION) & (w >= 2)
    moved = np.where(split, np.maximum(1, np.floor(w * rng.uniform(0.05, 0.25, len(w)))).astype(np.int64), 0)
    extra_roi = np.array(NON_LEG_ROIS, dtype=object)[rng.integers(0, len(NON_LEG_ROIS), len(w))]
    main = pd.DataFrame({
        "bodyId_pre": connections["bodyId_pre"], "bodyId_post": connections["bodyId_post"],
        "roi": rois, "weight": w - moved,
    })
    extra = pd.DataFrame({
        "bodyId_pre": connections["bodyId_pre"][split], "bodyId_post": connections["bodyId_post"][split],
        "roi": extra_roi[split], "weight": moved[split],
    })
    rows = pd.concat([main, extra], ignore_index=True)
    return rows.sort_values(["bodyId_pre", "bodyId_post", "roi"]).reset_index(drop=True)


def _neuron_table(template, leg_list, leg_of, t_index, body_ids, seed, legs) -> pd.DataFrame:
    dataset = dataset_label(seed, legs)
    rows = []
    for body, leg, t in zip(body_ids, leg_of, t_index):
        spec = template.iloc[t]
        segment, side = leg_list[leg]
        motor = spec["kind"] == "mn"
        nt = "" if motor else hemilineage_transmitter(spec["hemilineage"])
        rows.append({
            "bodyId": int(body),
            "instance": f"{spec['type']}_{segment}_{side} (synthetic)",
            "type": spec["type"],
            "class": "motor neuron" if motor else "intrinsic neuron",
            "hemilineage": spec["hemilineage"],
            "predictedNt": "" if nt == "unknown" else nt,
            "somaNeuromere": segment,
            "somaSide": f"{side}HS",
            "rootSide": f"{side}HS" if motor else "",
            "target": "" if motor else roi_name(segment, side),
            "dataset": dataset,
        })
    return pd.DataFrame(rows)


SYNTHETIC_NOTE = """# SYNTHETIC connectome (not real data)

Generated by `decentral connectome synth` ({dataset}).
Nothing here is a real neuron: the bodyIds (from {base}), the edges and the synapse counts are random
draws from a MANC-like model calibrated against summary statistics of MANC v1.0's T1-left
"standard leg" premotor circuit. Type names follow MANC's naming scheme only so that the same
selection rules apply as for real exports.

Files (neuPrint traced-adjacency layout): neurons.csv, connections.csv (bodyId_pre, bodyId_post,
weight, including sub-threshold 1-4 synapse contacts), roi-connections.csv (per-ROI split).
"""


SYNTHETIC_FILES = ("neurons.csv", "connections.csv", "roi-connections.csv", "SYNTHETIC.md")


def refuse_existing_tables(out_dir: Path, overwrite: bool) -> None:
    """One-line error unless `out_dir` can take new tables: a folder (or nothing yet) holding no tables (a file of
    any suffix the loader reads, `tables.TABLE_SUFFIXES`: .csv, .tsv, .feather, ...; or one of the files written
    here), or `overwrite` (`--force`): they may be a real export, and tables beside it would make it unreadable."""
    from decentral.connectome.tables import TABLE_SUFFIXES

    if out_dir.exists() and not out_dir.is_dir():
        raise UserError(f"{out_dir}: exists and is not a directory")
    if out_dir.is_dir() and not overwrite:
        tables = {p.name for p in out_dir.iterdir() if p.name.lower().endswith(TABLE_SUFFIXES)}
        present = sorted(tables | {n for n in SYNTHETIC_FILES if (out_dir / n).exists()})
        if present:
            raise UserError(f"{out_dir} already holds tables ({', '.join(present[:4])}"
                            f"{' and more' if len(present) > 4 else ''}); pass --force to overwrite them, or "
                            f"another --out")


def write_synthetic_connectome(out_dir: str | Path, seed: int = 0, legs: int = 2, overwrite: bool = False) -> Path:
    """Write the synthetic connectome's files into `out_dir` (created if needed); returns out_dir.

    A folder that already holds tables (any `.csv`, or one of the files written here) is refused unless
    `overwrite`: they may be a real export."""
    out_dir = Path(out_dir)
    refuse_existing_tables(out_dir, overwrite)
    tables = generate_synthetic_tables(seed, legs)
    out_dir.mkdir(parents=True, exist_ok=True)
    for name, frame in (("neurons.csv", tables.neurons), ("connections.csv", tables.connections),
                        ("roi-connections.csv", tables.roi_connections)):
        atomic_write_with(out_dir / name, lambda tmp, frame=frame: frame.to_csv(tmp, index=False, lineterminator="\n"))
    atomic_write_text(out_dir / "SYNTHETIC.md", SYNTHETIC_NOTE.format(dataset=tables.dataset, base=f"{BODY_ID_BASE:,}"))
    return out_dir


def synthetic_connectome(seed: int = 0, legs: int = 2, min_weight: float = 5):
    """Generate, write to a temporary directory and load back through `load_connectome`."""
    from decentral.connectome.loader import load_connectome

    with tempfile.TemporaryDirectory(prefix="decentral-synthetic-") as tmp:
        write_synthetic_connectome(tmp, seed=seed, legs=legs)
        return load_connectome(tmp, min_weight=min_weight, source=f"synthetic MANC-like connectome (seed {seed}, {legs} legs)")


@register_connectome_source(SYNTHETIC, summary="the embedded, deterministic MANC-like default "
                                               "(`connectome.synthetic_seed`, `connectome.synthetic_legs`)")
def _synthetic_source(request: ConnectomeRequest):
    return synthetic_connectome(seed=request.synthetic_seed, legs=request.synthetic_legs,
                                min_weight=request.min_weight)
