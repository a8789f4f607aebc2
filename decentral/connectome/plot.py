"""Pictures of the selected wiring, so a user can see what each controller network is built from.

Two views of one `WalkerWiring`:
- "adjacency": every selected neuron once, grouped by network (hip_0, knee_0, ..., coordination),
  log-scaled synapse counts; diagonal blocks are each network's recurrent wiring, the blocks
  between a joint and coordination are the interface edges, and joint-to-joint blocks are empty
  unless `hip_knee="delayed"` keeps a leg's hip-knee edges (the controller's delayed edges).
- "graph": one cluster of nodes per network (legs side by side, coordination in the middle);
  colour = transmitter, squares = motor neurons, coloured lines = interface edges.

Uses matplotlib's object API (no pyplot state), so it is safe in tests and headless runs.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from decentral.connectome.selection import COORDINATION, WalkerWiring
from decentral.errors import UserError
from decentral.io import atomic_write_with

VIEWS = ("adjacency", "graph")
TRANSMITTER_COLOURS = {"acetylcholine": "#2b8cbe", "gaba": "#e34a33", "glutamate": "#31a354", "unknown": "#969696"}


def _title(wiring: WalkerWiring) -> str:
    legs = ", ".join(f"leg {k} = {v}" for k, v in wiring.leg_neuropils.items())
    prefix = "SYNTHETIC connectome - " if wiring.synthetic else ""
    mirrored = "".join(f" (leg {k} mirrors leg {v}: assumes bilateral symmetry)" for k, v in wiring.mirrored.items())
    return (f"{prefix}{wiring.source}\n{legs}{mirrored}; k_hops {wiring.k_hops}, min_weight {wiring.min_weight:g}, "
            f"hip-knee edges {wiring.hip_knee}")


def _full_matrix(wiring: WalkerWiring) -> tuple[np.ndarray, list[tuple[str, int, int]]]:
    networks = wiring.networks()
    offsets, spans, start = {}, [], 0
    for name, sub in networks.items():
        offsets[name] = start
        spans.append((name, start, start + sub.n_nodes))
        start += sub.n_nodes
    matrix = np.zeros((start, start), dtype=np.float32)
    for name, sub in networks.items():
        o = offsets[name]
        matrix[o:o + sub.n_nodes, o:o + sub.n_nodes] = sub.adjacency
    for e in wiring.delayed_edges():
        matrix[offsets[e.src_net] + e.src_index, offsets[e.dst_net] + e.dst_index] = e.weight
    return matrix, spans


def _draw_adjacency(fig, wiring: WalkerWiring) -> None:
    matrix, spans = _full_matrix(wiring)
    ax = fig.add_subplot(1, 1, 1)
    shown = np.ma.masked_equal(np.log10(1.0 + matrix), 0.0)
    image = ax.imshow(shown, cmap="viridis", interpolation="nearest")
    for _, lo, hi in spans[1:]:
        ax.axhline(lo - 0.5, color="black", lw=0.6)
        ax.axvline(lo - 0.5, color="black", lw=0.6)
    centres = [(lo + hi - 1) / 2 for _, lo, hi in spans]
    ax.set_xticks(centres, [name for name, _, _ in spans], rotation=45, ha="right", fontsize=8)
    ax.set_yticks(centres, [name for name, _, _ in spans], fontsize=8)
    motor = np.concatenate([sub.is_motor for sub in wiring.networks().values()])
    ax.scatter(np.flatnonzero(motor), np.full(motor.sum(), -1.5), marker="|", s=12, color="black", clip_on=False)
    ax.set_xlabel("postsynaptic (ticks above: motor neurons)")
    ax.set_ylabel("presynaptic")
    fig.colorbar(image, ax=ax, label="log10(1 + synapses)", shrink=0.8)
    ax.set_title(_title(wiring), fontsize=9)


def _layout(wiring: WalkerWiring) -> dict[str, tuple[float, float]]:
    """Cluster centres: walker legs as columns, hip above knee, coordination in the middle row."""
    legs = sorted(wiring.leg_neuropils)
    centres = {}
    for column, leg in enumerate(legs):
        x = column * 4.0
        centres[f"hip_{leg}"] = (x, 4.0)
        centres[f"knee_{leg}"] = (x, -4.0)
    centres[COORDINATION] = ((len(legs) - 1) * 2.0, 0.0)
    return centres


def _draw_graph(fig, wiring: WalkerWiring) -> None:
    ax = fig.add_subplot(1, 1, 1)
    centres = _layout(wiring)
    positions: dict[str, np.ndarray] = {}
    for name, sub in wiring.networks().items():
        n = max(sub.n_nodes, 1)
        angle = np.linspace(0, 2 * np.pi, n, endpoint=False)
        radius = 0.6 + 0.12 * np.sqrt(n)
        cx, cy = centres[name]
        positions[name] = np.column_stack([cx + radius * np.cos(angle), cy + radius * 0.8 * np.sin(angle)])
    from matplotlib.collections import LineCollection

    inner = []
    for name, sub in wiring.networks().items():
        pos = positions[name]
        rows, cols = np.nonzero(sub.adjacency)
        inner += [(pos[r], pos[c]) for r, c in zip(rows, cols)]
    ax.add_collection(LineCollection(inner, colors="#bbbbbb", linewidths=0.3, zorder=1))
    for down, colour in ((False, "#fd8d3c"), (True, "#756bb1")):
        segments = [(positions[e.src_net][e.src_index], positions[e.dst_net][e.dst_index])
                    for e in wiring.interface_edges if (e.src_net == COORDINATION) == down]
        ax.add_collection(LineCollection(segments, colors=colour, linewidths=0.3, alpha=0.5, zorder=2))
    for name, sub in wiring.networks().items():
        pos = positions[name]
        colours = [TRANSMITTER_COLOURS.get(t, TRANSMITTER_COLOURS["unknown"]) for t in sub.transmitters]
        colours = np.array(colours, dtype=object)
        for motor, marker, size in ((False, "o", 18), (True, "s", 30)):
            mask = sub.is_motor == motor
            if mask.any():
                ax.scatter(pos[mask, 0], pos[mask, 1], c=list(colours[mask]), marker=marker, s=size,
                           edgecolors="black", linewidths=0.3, zorder=3)
        cx, cy = centres[name]
        half_height = (0.6 + 0.12 * np.sqrt(max(sub.n_nodes, 1))) * 0.8
        above = not name.startswith("knee")
        ax.text(cx, cy + (half_height + 0.25 if above else -half_height - 0.25), f"{name} ({sub.n_nodes})",
                ha="center", va="bottom" if above else "top", fontsize=8)
    handles = [ax.scatter([], [], color=c, label=t) for t, c in TRANSMITTER_COLOURS.items()]
    handles += [ax.plot([], [], color="#fd8d3c", label="joint -> coordination")[0],
                ax.plot([], [], color="#756bb1", label="coordination -> joint")[0]]
    fig.legend(handles=handles, fontsize=7, loc="outside lower center", ncols=3, frameon=False)
    ax.set_axis_off()
    ax.set_aspect("equal")
    ax.set_title(_title(wiring) + "\nsquares: motor neurons", fontsize=9)


def plot_wiring(wiring: WalkerWiring, out: str | Path, view: str = "adjacency") -> Path:
    """Draw `wiring` in one of VIEWS and save it as an image (format from the suffix, e.g. .png)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if view not in VIEWS:
        raise UserError(f"unknown plot view {view!r} (expected one of: {', '.join(VIEWS)})")
    out = Path(out)
    if out.suffix.lower() not in (".png", ".pdf", ".svg"):
        raise UserError(f"{out}: plot file must end in .png, .pdf or .svg")
    size = (9, 8) if view == "adjacency" else (3.5 * max(len(wiring.leg_neuropils), 2) + 2, 9)
    fig = Figure(figsize=size, dpi=120, layout="constrained")
    FigureCanvasAgg(fig)
    (_draw_adjacency if view == "adjacency" else _draw_graph)(fig, wiring)
    atomic_write_with(out, lambda tmp: fig.savefig(tmp, format=out.suffix.lstrip(".").lower()))
    return out
