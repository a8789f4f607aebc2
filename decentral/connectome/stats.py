"""Graph statistics in the conventions of `shared/connectome/STATS.md`, to compare graphs with it.

Edges are entries A[i, j] > 0 (rows presynaptic), degrees are binary, reciprocity is the fraction
of edges whose reverse edge exists, and the weight model is the discrete-truncated lognormal
w = round(exp(N(mu, sigma))) with w >= 5.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from decentral.connectome.model import Connectome

STATS_MU, STATS_SIGMA = 1.152, 1.805  # STATS.md, standard_leg, discrete-truncated MLE


def home_view(connectome: Connectome, neuropil: str) -> np.ndarray:
    """BodyIds whose home is `neuropil`: the analogue of the standard-leg excerpt for one leg."""
    neurons = connectome.neurons
    return neurons.loc[neurons["home_neuropil"] == neuropil, "bodyId"].to_numpy(dtype=np.int64)


def truncated_lognormal_cdf(k: np.ndarray, mu: float = STATS_MU, sigma: float = STATS_SIGMA, low: int = 5) -> np.ndarray:
    """P(W <= k) for W = round(exp(N(mu, sigma))) conditioned on W >= low."""
    phi = np.vectorize(lambda x: 0.5 * (1.0 + math.erf(x / math.sqrt(2.0))))
    start = phi((math.log(low - 0.5) - mu) / sigma)
    return (phi((np.log(np.asarray(k, dtype=float) + 0.5) - mu) / sigma) - start) / (1.0 - start)


def ks_distance(weights: np.ndarray, mu: float = STATS_MU, sigma: float = STATS_SIGMA, low: int = 5) -> float:
    """Kolmogorov-Smirnov distance between integer weights (>= low) and the truncated model."""
    weights = np.sort(np.asarray(weights, dtype=np.int64))
    support = np.arange(low, int(weights.max()) + 1)
    empirical = np.searchsorted(weights, support, side="right") / len(weights)
    model = truncated_lognormal_cdf(support, mu, sigma, low)
    below = np.concatenate([[0.0], empirical[:-1]])  # CDF just before each support point
    model_below = np.concatenate([[0.0], model[:-1]])
    return float(max(np.abs(empirical - model).max(), np.abs(below - model_below).max()))


def _spearman(x: np.ndarray, y: np.ndarray) -> float:
    rx, ry = pd.Series(x).rank().to_numpy(), pd.Series(y).rank().to_numpy()
    return float(np.corrcoef(rx, ry)[0, 1])


def graph_statistics(adjacency: np.ndarray, is_motor: np.ndarray, transmitters: list[str] | None = None) -> dict:
    """The STATS.md rows for one graph (keys match `synthetic.CALIBRATION`)."""
    a = np.asarray(adjacency, dtype=np.float64)
    mn = np.asarray(is_motor, dtype=bool)
    inn = ~mn
    n = len(a)
    edge = a > 0
    e = int(edge.sum())
    out_deg, in_deg = edge.sum(1), edge.sum(0)
    recip = edge & edge.T
    weights = a[edge]
    ii = edge[np.ix_(inn, inn)]
    n_in, n_mn = int(inn.sum()), int(mn.sum())
    stats = {
        "nodes": n,
        "edges": e,
        "density": e / (n * (n - 1)),
        "reciprocity": recip.sum() / e,
        "in_in_reciprocity": (ii & ii.T).sum() / max(ii.sum(), 1),
        "in_in_density": ii.sum() / max(n_in * (n_in - 1), 1),
        "in_mn_density": edge[np.ix_(inn, mn)].sum() / max(n_in * n_mn, 1),
        "mn_with_outputs": int((out_deg[mn] > 0).sum()),
        "mn_output_edges": int(edge[mn].sum()),
        "out_degree_mean": float(out_deg.mean()),
        "out_degree_median": float(np.median(out_deg)),
        "in_degree_median": float(np.median(in_deg)),
        "out_degree_max": int(out_deg.max()),
        "in_degree_max": int(in_deg.max()),
        "mn_in_degree_mean": float(in_deg[mn].mean()) if n_mn else float("nan"),
        "mn_in_degree_max": int(in_deg[mn].max()) if n_mn else 0,
        "zero_out_degree": int((out_deg == 0).sum()),
        "zero_in_degree": int((in_deg == 0).sum()),
        "spearman_in_out": _spearman(in_deg, out_deg),
        "weight_median": float(np.median(weights)),
        "weight_q90": float(np.quantile(weights, 0.9)),
        "weight_mean": float(weights.mean()),
        "weight_max": float(weights.max()),
        "reciprocal_to_one_way_weight_ratio": float(a[recip].mean() / a[edge & ~recip].mean()),
        "in_in_synapse_share": float(a[np.ix_(inn, inn)].sum() / a.sum()),
        "ks_vs_truncated_lognormal": ks_distance(weights) if weights.min() >= 5 else float("nan"),
    }
    if transmitters is not None:
        nts = np.asarray(transmitters, dtype=object)[inn]
        for nt in ("gaba", "acetylcholine", "glutamate"):
            stats[f"{nt}_fraction"] = float((nts == nt).mean())
    return {k: (float(v) if isinstance(v, (np.floating, np.integer)) else v) for k, v in stats.items()}


def view_statistics(connectome: Connectome, neuropil: str) -> dict:
    ids = home_view(connectome, neuropil)
    rows = connectome.neurons.loc[ids]
    return graph_statistics(connectome.adjacency(ids), rows["is_motor"].to_numpy(), list(rows["transmitter"]))
