"""decentral: connectome-constrained, decentralised controllers trained with shared-critic PPO.

Data flow, one sub-package per stage:
connectome tables (`decentral.connectome`) -> selected subgraphs -> BrainRNN modules (`decentral.brain`)
-> decentral controller (`decentral.controller`) -> PPO (`decentral.algorithms`, `decentral.storage`)
-> runs (`decentral.runners`).
"""

__version__ = "0.1.0"
