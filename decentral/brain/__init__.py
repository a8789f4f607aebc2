"""Connectome-constrained recurrent networks ("BrainRNN", report section 3.1) and their one-pass union.

A `BrainRNN` has one node per neuron of a connectome subgraph and one trainable weight per synaptic edge.
The nodes are split into layers with no edge inside a layer (`color_layers`: greedy colouring of the
undirected graph, motor neurons last). Update rule, one tick t -> t+1: the layers update in order, and a node
of layer i takes the activation of its bias, its observation input, its optional external drive, the
current-tick states of its presynaptic nodes in layers < i (forward and skip edges) and the previous-tick
states of its presynaptic nodes in layers >= i (recurrent edges, self-loops included); the action is a
trainable linear readout of the output (by default motor) nodes. Weights exist only on edges, so a non-edge
weight is exactly zero forever.

`BrainRNNUnion` evaluates several BrainRNNs (one per joint plus a coordination network) as one
block-structured network per tick, with optional one-tick-delayed edges between them, and gives the same
result as evaluating them one by one.

Modules: `layering` (colouring), `init` (weight schemes), `core` (compiled layered tick, dense and sparse
backends, hand-written backward through time), `fused` (the tick and its backward as one C++ call, built at
first use), `kernels` (the pure-PyTorch tick, the reference), `brain_rnn`, `union`.
"""

from decentral.brain.brain_rnn import BrainRNN
from decentral.brain.init import INIT_SCHEMES
from decentral.brain.layering import color_layers
from decentral.brain.union import BrainRNNUnion

__all__ = ["BrainRNN", "BrainRNNUnion", "color_layers", "INIT_SCHEMES"]
