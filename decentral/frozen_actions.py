"""What a frozen agent does: its fixed action, in place of the policy's.

One function for the training environment (`decentral.adapters.rsl_vec_env`) and for evaluation
(`decentral.assembly.policy`), so a frozen agent acts the same in both; numpy only, so neither has to import
the training algorithms (`decentral.algorithms.frozen` keeps a frozen agent's parameters still during an update).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


def hold_frozen_actions(actions: np.ndarray, learning: np.ndarray, frozen_action: str,
                        reference_actions: Callable[[], np.ndarray]) -> np.ndarray:
    """Actions (..., A) with every frozen agent's replaced by its fixed one, in training and in evaluation alike.

    `frozen_action` is `schedule.frozen_action`: "reference" (the reference gait's action at the current phase,
    from `reference_actions()`, asked only when an agent is frozen) or "zero".
    """
    learning = np.asarray(learning, dtype=bool)
    if learning.all():
        return actions
    fixed = reference_actions() if frozen_action == "reference" else np.zeros_like(actions)
    actions = np.array(actions, copy=True)
    actions[..., ~learning] = np.asarray(fixed)[..., ~learning]
    return actions
