"""A SYNTHETIC connectome at the size of the full MANC, for scale tests: `generate_scaled_tables(scale, seed)`.

The small default (synthetic.py) is one pair of legs drawn as dense n x n random matrices; that does not
reach 23,000 neurons. This generator keeps its statistics and its file layout (neuPrint traced adjacencies:
`neurons.csv`, `connections.csv` with sub-threshold contacts, `roi-connections.csv`; read back by
`load_connectome`) and draws the graph block by block, so time and memory grow with the number of edges:

- six leg neuropils (T1-T3, left/right), each with the 50 motor neurons of `MN_POOLS` and
  `FULL_LEG_INTERNEURONS * scale` interneurons in the hemilineage mix, transmitter, inter-leg share, joint
  modules and lognormal propensities of synthetic.py (one template for all legs: serial homology). Each
  leg is one dense block (its own neurons plus the inter-leg neurons that reach it at
  `OTHER_LEG_PARTICIPATION`), drawn with synthetic.py's degree-corrected block model, pair coupling
  (reciprocity), near-sink motor neurons, weak 1-4 synapse contacts and weight shifts. The expected
  interneuron -> interneuron out-degree is held at `LEG_IN_IN_OUT_DEGREE` at every scale (so edges grow
  linearly with neurons); interneuron -> motor density is synthetic.py's;
- `FULL_OTHER_MODULES * scale` non-leg modules of `OTHER_MODULE_SIZE` neurons (descending, ascending,
  sensory and intrinsic neurons of the tectulum, abdominal and other neuropils), each a dense block with the
  same propensity statistics, plus sparse contacts between modules and between legs and modules (pre drawn
  by out-propensity, post by in-propensity; weights from the report's lognormal, so about 58% fall below 5
  synapses). A module neuron's synapses onto leg neurons are put in its own module's ROI (input arriving
  through the tracts), so that the annotation rules keep non-leg neurons out of the legs' local
  interneurons; leg -> module synapses sit in the leg's ROI.

At `scale=1`: 23,460 neurons, 3.18 million connections (1.59 million with >= 5 synapses), 3.87 million per-ROI
rows; generating and writing them takes ~15-25 s and ~0.8 GB on 2 cores (about 200 MB of CSV).
Deterministic in (scale, seed). Nothing in it is real: bodyIds start at `BODY_ID_BASE`, every instance ends
in "(synthetic)", the dataset column and `SYNTHETIC.md` say so.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from decentral.connectome.synthetic import (
    BODY_ID_BASE,
    DENSITY_IN_MN,
    IN_HEMILINEAGES,
    IN_MN_SHIFT,
    INTERLEG_PER_LEG,
    JOINT_FACTOR,
    JOINT_GROUPS,
    MN_IN_SIGMA,
    MN_OUTPUT_EDGES,
    MN_OUTPUT_SHIFT,
    MN_POOLS,
    MN_WITH_OUTPUTS,
    MODULE_FACTOR,
    MODULE_SHARE,
    NON_LEG_ROIS,
    ONE_WAY_SHIFT,
    OTHER_LEG_PARTICIPATION,
    OUT_IN_CORRELATION,
    OUT_SIGMA,
    IN_SIGMA,
    PAIR_COUPLING,
    PROPENSITY_CAP,
    RECIPROCAL_SHIFT,
    ROI_SPLIT_FRACTION,
    SYNTHETIC_VERSION,
    WEIGHT_MAX,
    WEIGHT_MIN,
    _lognormal_counts,
    _reach,
    leg_neuropils_for,
    roi_name,
)
from decentral.connectome.transmitters import hemilineage_transmitter
from decentral.errors import UserError
from decentral.io import atomic_write_text, atomic_write_with

SCALED_VERSION = 1
LEGS = 6
FULL_LEG_INTERNEURONS = 1300  # per leg at scale 1 (about 1,090 local, 210 inter-leg)
FULL_OTHER_MODULES = 24
OTHER_MODULE_SIZE = 640
LEG_IN_IN_OUT_DEGREE = 24.0  # expected >= 5-synapse IN -> IN edges per interneuron inside its leg
MAX_BLOCK_DENSITY = 0.5  # a small scale must not ask for a denser leg than this
OTHER_OUT_DEGREE = 40.0  # expected >= 5-synapse edges per module neuron inside its module
OTHER_BETWEEN_CONTACTS = 70.0  # contacts (any weight) per module neuron onto other modules' neurons
LEG_TO_OTHER_CONTACTS = 20.0  # per leg interneuron, onto module neurons
OTHER_TO_LEG_CONTACTS = 15.0  # per module neuron, onto leg neurons
OTHER_CLASSES = (  # (class, type prefix, share of a module)
    ("descending neuron", "DN", 0.08),
    ("ascending neuron", "AN", 0.15),
    ("sensory neuron", "SN", 0.30),
    ("intrinsic neuron", "INm", 0.47),
)
OTHER_ROIS = ("IntTct", "LTct", "ANm", "NTct(UTct-T1)(L)", "NTct(UTct-T1)(R)", "WTct(UTct-T2)(L)",
              "WTct(UTct-T2)(R)", "HTct(UTct-T3)(L)", "HTct(UTct-T3)(R)", "Ov(L)", "Ov(R)", "mVAC(T1)(L)")
OTHER_TRANSMITTERS = (("acetylcholine", 0.37), ("gaba", 0.39), ("glutamate", 0.22), ("", 0.02))
OTHER_BODY_ID_BASE = BODY_ID_BASE + 100_000


def check_scale(scale: float) -> float:
    try:
        value = float(scale)
    except (TypeError, ValueError):
        raise UserError(f"scale {scale!r} is not a number") from None
    if not (0.02 <= value <= 1.0):
        raise UserError(f"scale {scale!r} must be in [0.02, 1] (1 = the full MANC's size, 23,460 neurons)")
    return value


def scaled_dataset_label(scale: float, seed: int) -> str:
    return f"synthetic MANC-like at scale {scale:g} (decentral v{SYNTHETIC_VERSION}.{SCALED_VERSION}, seed {seed}, {LEGS} legs)"


@dataclass(frozen=True)
class ScaledTables:
    neurons: pd.DataFrame
    connections: pd.DataFrame
    roi_connections: pd.DataFrame
    scale: float
    seed: int

    @property
    def dataset(self) -> str:
        return scaled_dataset_label(self.scale, self.seed)


def _propensities(rng: np.random.Generator, n_in: int, n_mn: int) -> tuple[np.ndarray, np.ndarray]:
    """(out, in) propensities of n_in interneurons then n_mn motor neurons, as in synthetic._template."""
    cov = [[OUT_SIGMA**2, OUT_IN_CORRELATION * OUT_SIGMA * IN_SIGMA],
           [OUT_IN_CORRELATION * OUT_SIGMA * IN_SIGMA, IN_SIGMA**2]]
    log_out_in = rng.multivariate_normal([0.0, 0.0], cov, size=n_in)
    out_p, in_p = np.zeros(n_in + n_mn), np.zeros(n_in + n_mn)
    out_p[:n_in], in_p[:n_in] = np.exp(log_out_in[:, 0]), np.exp(log_out_in[:, 1])
    in_p[n_in:] = np.exp(rng.normal(0.0, MN_IN_SIGMA, size=n_mn))
    for values in (out_p[:n_in], in_p[:n_in]):  # views: capped like synthetic.py's short upper tail
        values /= values.mean()
        np.minimum(values, PROPENSITY_CAP, out=values)
        values /= values.mean()
    if n_mn:
        in_p[n_in:] /= in_p[n_in:].mean()
    return out_p, in_p


def _scaled_counts(counts: dict[str, int], total: int) -> dict[str, int]:
    """Largest-remainder scaling of a count table to `total`."""
    names = list(counts)
    raw = np.array([counts[k] for k in names], dtype=float) * total / sum(counts.values())
    out = np.floor(raw).astype(int)
    out[np.argsort(-(raw - out), kind="stable")[: total - out.sum()]] += 1
    return dict(zip(names, out.tolist()))


def _leg_template(rng: np.random.Generator, n_in: int) -> pd.DataFrame:
    """One leg's neurons (interneurons first, then motor neurons), shared by all six legs."""
    hl_counts = _scaled_counts(IN_HEMILINEAGES, n_in)
    hemilineages = np.array([hl for hl, n in hl_counts.items() for _ in range(n)], dtype=object)
    hemilineages = hemilineages[rng.permutation(n_in)]
    interleg = np.zeros(n_in, dtype=bool)
    interleg[rng.choice(n_in, int(round(n_in * INTERLEG_PER_LEG / sum(IN_HEMILINEAGES.values()))), replace=False)] = True
    modules = rng.choice(len(JOINT_GROUPS), size=n_in, p=MODULE_SHARE)
    counter = pd.Series(hemilineages).groupby(hemilineages).cumcount().to_numpy() + 1
    mn_types = [t for t, _, count in MN_POOLS for _ in range(count)]
    mn_groups = [g for _, g, count in MN_POOLS for _ in range(count)]
    n_mn = len(mn_types)
    out_p, in_p = _propensities(rng, n_in, n_mn)
    order = np.cumsum(interleg)
    template = pd.DataFrame({
        "kind": np.concatenate([np.where(interleg, "interleg", "local"), np.full(n_mn, "mn")]),
        "type": [f"IN{hl}{k:03d}" for hl, k in zip(hemilineages, counter)] + mn_types,
        "hemilineage": [("" if hl == "XXX" else hl) for hl in hemilineages] + [""] * n_mn,
        "group": [JOINT_GROUPS[m] for m in modules] + mn_groups,
        "out_p": out_p,
        "in_p": in_p,
        "interleg_kind": np.concatenate([np.where(interleg, np.where(order % 2 == 1, "contralateral", "intersegmental"), ""),
                                         np.full(n_mn, "")]),
        "both_neighbours": np.concatenate([interleg & (order % 7 == 0), np.zeros(n_mn, dtype=bool)]),
    })
    return template


def _block_weights(rng, reciprocal: np.ndarray, mn_post: np.ndarray, mn_pre: np.ndarray) -> np.ndarray:
    """synthetic.py's weights: reciprocal edges stronger, one-way weaker, motor-neuron edges shifted."""
    shift = np.where(reciprocal, RECIPROCAL_SHIFT, ONE_WAY_SHIFT)
    shift[mn_post] = IN_MN_SHIFT
    shift[mn_pre] = MN_OUTPUT_SHIFT
    return _lognormal_counts(rng, shift, WEIGHT_MIN, WEIGHT_MAX)


def _sample_block(rng: np.random.Generator, q: np.ndarray, is_mn: np.ndarray, mn_output_rows: np.ndarray | None,
                  allowed_mn_targets: np.ndarray | None):
    """One dense block: strong edges (coupled pairs -> reciprocity), near-sink MN outputs, weak contacts.

    Returns (pre, post, weight) in block-local indices. `mn_output_rows`: the block's own motor neurons,
    `allowed_mn_targets`: a mask of block nodes they may synapse onto (their own leg)."""
    n = len(q)
    uniform = rng.random((n, n))
    coupled = np.triu(rng.random((n, n)) < PAIR_COUPLING, 1)
    uniform.T[coupled] = uniform[coupled]
    strong = uniform < q
    del uniform, coupled
    if mn_output_rows is not None:
        senders = rng.choice(mn_output_rows, MN_WITH_OUTPUTS, replace=False)
        counts = np.ones(MN_WITH_OUTPUTS, dtype=int) + rng.multinomial(
            MN_OUTPUT_EDGES - MN_WITH_OUTPUTS, [1 / MN_WITH_OUTPUTS] * MN_WITH_OUTPUTS)
        for sender, count in zip(senders, np.minimum(counts, 3)):
            pool = np.flatnonzero(allowed_mn_targets & (np.arange(n) != sender) & ~strong[sender])
            strong[sender, rng.choice(pool, count, replace=False)] = True
    weak_q = np.where(strong, 0.0, q / np.maximum(1.0 - q, 0.05))
    weak = (rng.random((n, n)) < weak_q) & ~strong
    pre, post = np.nonzero(strong)
    weights = _block_weights(rng, strong[post, pre], is_mn[post], is_mn[pre])
    w_pre, w_post = np.nonzero(weak)
    weak_w = _lognormal_counts(rng, np.zeros(len(w_pre)), 1, WEIGHT_MIN - 1)
    return np.concatenate([pre, w_pre]), np.concatenate([post, w_post]), np.concatenate([weights, weak_w])


def _sparse_contacts(rng, n_contacts: int, pre_pool: np.ndarray, pre_p: np.ndarray, post_pool: np.ndarray,
                     post_p: np.ndarray, n_total: int) -> tuple[np.ndarray, np.ndarray]:
    """Distinct (pre, post) contacts: pre by out-propensity, post by in-propensity (Chung-Lu), no self-loops."""
    pre = pre_pool[rng.choice(len(pre_pool), n_contacts, p=pre_p / pre_p.sum())]
    post = post_pool[rng.choice(len(post_pool), n_contacts, p=post_p / post_p.sum())]
    keep = pre != post
    key = np.unique(pre[keep] * n_total + post[keep])
    return key // n_total, key % n_total


def generate_scaled_tables(scale: float = 1.0, seed: int = 0) -> ScaledTables:
    """The MANC-sized synthetic connectome's tables (module docstring); deterministic in (scale, seed)."""
    scale = check_scale(scale)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise UserError(f"seed {seed!r} must be an integer >= 0")
    rng = np.random.default_rng([SYNTHETIC_VERSION, SCALED_VERSION, int(seed), int(round(scale * 1e6))])
    leg_list = leg_neuropils_for(LEGS)
    n_in = max(20, int(round(FULL_LEG_INTERNEURONS * scale)))
    n_modules = max(1, int(round(FULL_OTHER_MODULES * scale)))
    template = _leg_template(rng, n_in)
    n_t = len(template)
    n_leg_total = n_t * LEGS
    n_other = n_modules * OTHER_MODULE_SIZE
    n = n_leg_total + n_other

    # Leg neurons: global index = leg * n_t + template index.
    t_kind = template["kind"].to_numpy()
    t_mn = t_kind == "mn"
    t_out, t_in = template["out_p"].to_numpy(), template["in_p"].to_numpy()
    t_group = template["group"].to_numpy()
    interleg_t = np.flatnonzero(t_kind == "interleg")
    reach_mask = np.zeros(n_leg_total, dtype=np.int64)  # bit l: the neuron has outputs in leg l
    for leg in range(LEGS):
        reach_mask[leg * n_t + np.arange(n_t)] = 1 << leg
        for t in interleg_t:
            row = template.iloc[t]
            for other in _reach(leg_list, leg, row["interleg_kind"], bool(row["both_neighbours"])):
                reach_mask[leg * n_t + t] |= 1 << other

    # Block-model constants from the template (expected densities of one leg's home neurons).
    ii = np.outer(t_out[~t_mn], t_in[~t_mn]) * np.where(t_group[~t_mn][:, None] == t_group[~t_mn][None, :], MODULE_FACTOR, 1.0)
    np.fill_diagonal(ii, np.nan)
    im = np.outer(t_out[~t_mn], t_in[t_mn]) * np.where(t_group[~t_mn][:, None] == t_group[t_mn][None, :], JOINT_FACTOR, 1.0)
    c_ii = min(LEG_IN_IN_OUT_DEGREE / (n_in - 1), MAX_BLOCK_DENSITY) / np.nanmean(ii)
    c_im = DENSITY_IN_MN / im.mean()
    del ii, im

    pieces_pre, pieces_post, pieces_w, pieces_roi = [], [], [], []
    for leg in range(LEGS):
        home = leg * n_t + np.arange(n_t)
        visitors = np.flatnonzero(((reach_mask >> leg) & 1).astype(bool) & (np.arange(n_leg_total) // n_t != leg))
        members = np.concatenate([home, visitors])
        t_of = members % n_t
        is_visitor = np.arange(len(members)) >= n_t
        part = np.where(is_visitor, OTHER_LEG_PARTICIPATION, 1.0)
        mn = t_mn[t_of]
        same = t_group[t_of][:, None] == t_group[t_of][None, :]
        base = np.outer(t_out[t_of] * part, t_in[t_of] * part)
        q = np.where(mn[None, :], c_im * np.where(same, JOINT_FACTOR, 1.0), c_ii * np.where(same, MODULE_FACTOR, 1.0)) * base
        q[mn, :] = 0.0  # motor neurons' few outputs are added by _sample_block
        np.fill_diagonal(q, 0.0)
        q[np.ix_(is_visitor, is_visitor)] = 0.0  # two visitors' synapses belong to no leg of theirs here
        # A home neuron -> visitor pair lives in the visitor's home leg when the home neuron reaches it (ties
        # go to the post's home, as in synthetic._edge_rois).
        visitor_home = members[is_visitor] // n_t
        reaches = ((reach_mask[home][:, None] >> visitor_home[None, :]) & 1).astype(bool)
        q[:n_t, n_t:][reaches] = 0.0
        q = np.minimum(q, 0.95)
        home_mns = np.flatnonzero(mn & ~is_visitor)
        pre, post, w = _sample_block(rng, q, mn, home_mns, ~is_visitor)
        del q, same, base
        pieces_pre.append(members[pre]), pieces_post.append(members[post]), pieces_w.append(w)
        pieces_roi.append(np.full(len(w), leg, dtype=np.int16))

    # Every inter-leg neuron gets >= WEIGHT_MIN synapses in each leg it reaches (as synthetic.py does).
    pre_all, roi_all, w_all = (np.concatenate(p) for p in (pieces_pre, pieces_roi, pieces_w))
    strong_sum = np.zeros((n_leg_total, LEGS))
    np.add.at(strong_sum, (pre_all[w_all >= WEIGHT_MIN], roi_all[w_all >= WEIGHT_MIN]), w_all[w_all >= WEIGHT_MIN])
    existing = set((np.concatenate(pieces_pre) * n + np.concatenate(pieces_post)).tolist()) if len(interleg_t) else set()
    extra_pre, extra_post, extra_w, extra_roi = [], [], [], []
    locals_of = {leg: leg * n_t + np.flatnonzero(t_kind == "local") for leg in range(LEGS)}
    for i in np.flatnonzero(t_kind[np.arange(n_leg_total) % n_t] == "interleg"):
        for leg in range(LEGS):
            if (reach_mask[i] >> leg) & 1 and strong_sum[i, leg] < WEIGHT_MIN:
                targets = [j for j in locals_of[leg] if i * n + j not in existing]
                j = int(rng.choice(targets))
                existing.add(i * n + j)
                extra_pre.append(i), extra_post.append(j), extra_roi.append(leg)
                extra_w.append(int(_lognormal_counts(rng, np.zeros(1), WEIGHT_MIN, WEIGHT_MAX)[0]))
    del existing
    pieces_pre.append(np.array(extra_pre, dtype=np.int64)), pieces_post.append(np.array(extra_post, dtype=np.int64))
    pieces_w.append(np.array(extra_w, dtype=np.int64)), pieces_roi.append(np.array(extra_roi, dtype=np.int16))

    # Non-leg modules: dense blocks with the same propensity statistics, one ROI each.
    other_out, other_in = np.zeros(n_other), np.zeros(n_other)
    for m in range(n_modules):
        out_p, in_p = _propensities(rng, OTHER_MODULE_SIZE, 0)
        members = n_leg_total + m * OTHER_MODULE_SIZE + np.arange(OTHER_MODULE_SIZE)
        other_out[members - n_leg_total], other_in[members - n_leg_total] = out_p, in_p
        base = np.outer(out_p, in_p)
        np.fill_diagonal(base, np.nan)
        q = (min(OTHER_OUT_DEGREE / (OTHER_MODULE_SIZE - 1), MAX_BLOCK_DENSITY) / np.nanmean(base)) * base
        np.fill_diagonal(q, 0.0)
        q = np.minimum(q, 0.95)
        pre, post, w = _sample_block(rng, q, np.zeros(OTHER_MODULE_SIZE, dtype=bool), None, None)
        pieces_pre.append(members[pre]), pieces_post.append(members[post]), pieces_w.append(w)
        pieces_roi.append(np.full(len(w), LEGS + m, dtype=np.int16))

    # Sparse contacts: module -> other modules, leg interneurons -> modules, modules -> leg neurons.
    other_ids = n_leg_total + np.arange(n_other)
    module_of = np.arange(n_other) // OTHER_MODULE_SIZE
    leg_ids = np.arange(n_leg_total)
    leg_in = ~t_mn[leg_ids % n_t]
    leg_out_p, leg_in_p = t_out[leg_ids % n_t], t_in[leg_ids % n_t]
    sparse = []
    if n_modules > 1:
        pre, post = _sparse_contacts(rng, int(round(n_other * OTHER_BETWEEN_CONTACTS)), other_ids, other_out,
                                     other_ids, other_in, n)
        keep = module_of[pre - n_leg_total] != module_of[post - n_leg_total]
        sparse.append((pre[keep], post[keep], LEGS + module_of[post[keep] - n_leg_total]))  # the post's ROI
    pre, post = _sparse_contacts(rng, int(round(leg_in.sum() * LEG_TO_OTHER_CONTACTS)), leg_ids[leg_in],
                                 leg_out_p[leg_in], other_ids, other_in, n)
    sparse.append((pre, post, pre // n_t))  # in the leg neuron's ROI
    pre, post = _sparse_contacts(rng, int(round(n_other * OTHER_TO_LEG_CONTACTS)), other_ids, other_out,
                                 leg_ids, leg_in_p, n)
    sparse.append((pre, post, LEGS + module_of[pre - n_leg_total]))  # in the module's ROI (see docstring)
    for pre, post, roi in sparse:
        pieces_pre.append(pre), pieces_post.append(post), pieces_roi.append(roi.astype(np.int16))
        pieces_w.append(_lognormal_counts(rng, np.zeros(len(pre)), 1, WEIGHT_MAX))

    pre, post = np.concatenate(pieces_pre), np.concatenate(pieces_post)
    weight, roi = np.concatenate(pieces_w), np.concatenate(pieces_roi)
    del pieces_pre, pieces_post, pieces_w, pieces_roi
    order = np.lexsort((post, pre))
    pre, post, weight, roi = pre[order], post[order], weight[order], roi[order]
    if np.any((pre[1:] == pre[:-1]) & (post[1:] == post[:-1])):
        raise AssertionError("scaled generator drew one pair twice")  # a bug here, not a user error

    body_ids = np.concatenate([BODY_ID_BASE + (leg_ids // n_t) * 10_000 + leg_ids % n_t,
                               OTHER_BODY_ID_BASE + np.arange(n_other)])
    connections = pd.DataFrame({"bodyId_pre": body_ids[pre], "bodyId_post": body_ids[post], "weight": weight})
    roi_names = [roi_name(*leg) for leg in leg_list] + [OTHER_ROIS[m % len(OTHER_ROIS)] for m in range(n_modules)]
    roi_rows = _roi_rows(rng, connections, roi, roi_names)
    neurons = _neuron_table(rng, template, leg_list, n_modules, body_ids, scale, seed)
    return ScaledTables(neurons, connections, roi_rows, scale, int(seed))


def _roi_rows(rng, connections: pd.DataFrame, roi_code: np.ndarray, roi_names: list[str]) -> pd.DataFrame:
    """As synthetic._roi_rows (some synapses of an edge moved to a tract ROI), on category codes."""
    w = connections["weight"].to_numpy()
    split = (rng.random(len(w)) < ROI_SPLIT_FRACTION) & (w >= 2)
    moved = np.where(split, np.maximum(1, np.floor(w * rng.uniform(0.05, 0.25, len(w)))).astype(np.int64), 0)
    names = sorted(set(roi_names) | set(NON_LEG_ROIS))
    code_of = {name: i for i, name in enumerate(names)}
    main_code = np.array([code_of[r] for r in roi_names], dtype=np.int16)[roi_code]
    extra_code = np.array([code_of[r] for r in NON_LEG_ROIS], dtype=np.int16)[rng.integers(0, len(NON_LEG_ROIS), len(w))]
    # A tract row that would repeat the edge's main ROI (a module in IntTct/LTct) adds to it instead.
    split &= extra_code != main_code
    moved = np.where(split, moved, 0)
    pre, post = connections["bodyId_pre"].to_numpy(), connections["bodyId_post"].to_numpy()
    all_pre = np.concatenate([pre, pre[split]])
    all_post = np.concatenate([post, post[split]])
    all_code = np.concatenate([main_code, extra_code[split]])
    all_w = np.concatenate([w - moved, moved[split]])
    order = np.lexsort((all_code, all_post, all_pre))  # names are sorted, so codes sort like names
    return pd.DataFrame({
        "bodyId_pre": all_pre[order], "bodyId_post": all_post[order],
        "roi": pd.Categorical.from_codes(all_code[order], categories=names), "weight": all_w[order],
    })


def _neuron_table(rng, template, leg_list, n_modules, body_ids, scale, seed) -> pd.DataFrame:
    dataset = scaled_dataset_label(scale, seed)
    n_t = len(template)
    motor = (template["kind"] == "mn").to_numpy()
    nt = np.array([("" if m else hemilineage_transmitter(h)) for h, m in zip(template["hemilineage"], motor)], dtype=object)
    nt[nt == "unknown"] = ""
    legs = []
    for segment, side in leg_list:
        legs.append(pd.DataFrame({
            "instance": [f"{t}_{segment}_{side} (synthetic)" for t in template["type"]],
            "type": template["type"].to_numpy(),
            "class": np.where(motor, "motor neuron", "intrinsic neuron"),
            "hemilineage": template["hemilineage"].to_numpy(),
            "predictedNt": nt,
            "somaNeuromere": segment,
            "somaSide": f"{side}HS",
            "rootSide": np.where(motor, f"{side}HS", ""),
            "target": np.where(motor, "", roi_name(segment, side)),
        }))
    counts = _scaled_counts({name: int(round(share * 1000)) for name, _, share in OTHER_CLASSES}, OTHER_MODULE_SIZE)
    classes = np.array([name for name, *_ in OTHER_CLASSES for _ in range(counts[name])], dtype=object)
    prefixes = {name: prefix for name, prefix, _ in OTHER_CLASSES}
    nt_names = [name for name, _ in OTHER_TRANSMITTERS]
    nt_p = [p for _, p in OTHER_TRANSMITTERS]
    for m in range(n_modules):
        k = np.arange(OTHER_MODULE_SIZE)
        types = [f"{prefixes[c]}{m:02d}_{i:03d}" for c, i in zip(classes, k)]
        legs.append(pd.DataFrame({
            "instance": [f"{t} (synthetic)" for t in types],
            "type": types,
            "class": classes,
            "hemilineage": "",
            "predictedNt": rng.choice(nt_names, OTHER_MODULE_SIZE, p=nt_p),
            "somaNeuromere": "",
            "somaSide": "",
            "rootSide": "",
            "target": OTHER_ROIS[m % len(OTHER_ROIS)],
        }))
    table = pd.concat(legs, ignore_index=True)
    table.insert(0, "bodyId", body_ids)
    table["dataset"] = dataset
    assert len(table) == n_t * LEGS + n_modules * OTHER_MODULE_SIZE
    return table


SCALED_NOTE = """# SYNTHETIC connectome (not real data), at the size of the full MANC

Generated by `decentral connectome synth --scale {scale:g}` ({dataset}).
Nothing here is a real neuron: the bodyIds (from {base}), the edges and the synapse counts are random draws
from the MANC-like model of decentral/connectome/synthetic_scaled.py (six leg neuropils plus non-leg modules),
which reuses the statistics of the small synthetic default. {neurons:,} neurons, {connections:,} connections
({strong:,} with >= 5 synapses), {roi_rows:,} per-ROI rows.
"""


def write_scaled_connectome(out_dir: str | Path, scale: float = 1.0, seed: int = 0,
                            overwrite: bool = False) -> ScaledTables:
    """Write the scaled tables into `out_dir` (each file atomically); returns the tables. A folder holding tables
    is refused unless `overwrite` (`synthetic.refuse_existing_tables`)."""
    from decentral.connectome.synthetic import refuse_existing_tables

    out_dir = Path(out_dir)
    refuse_existing_tables(out_dir, overwrite)
    tables = generate_scaled_tables(scale, seed)
    out_dir.mkdir(parents=True, exist_ok=True)
    for name, frame in (("neurons.csv", tables.neurons), ("connections.csv", tables.connections),
                        ("roi-connections.csv", tables.roi_connections)):
        atomic_write_with(out_dir / name, lambda tmp, frame=frame: frame.to_csv(tmp, index=False, lineterminator="\n"))
    strong = int((tables.connections["weight"] >= WEIGHT_MIN).sum())
    atomic_write_text(out_dir / "SYNTHETIC.md", SCALED_NOTE.format(
        scale=tables.scale, dataset=tables.dataset, base=f"{BODY_ID_BASE:,}", neurons=len(tables.neurons),
        connections=len(tables.connections), strong=strong, roi_rows=len(tables.roi_connections)))
    return tables
