"""`run.init_checkpoint`: a fresh PPO run whose actor starts from a checkpoint's actor weights.

What is taken: every actor tensor (the networks, the coordination edges, the observation normalisers and their
counts) but the action std, which stays the run's own `ppo.init_noise_std`: how much PPO explores around the
cloned gait is this run's choice. The critic and the optimiser start fresh (a cloned checkpoint has neither).
The controller must be the one this run builds (same controller spec: connectome selection, wiring, brain keys),
compared whole, since two wirings can share every tensor shape. A resumed run ignores the key: its own checkpoint
holds everything.
"""

from __future__ import annotations

from pathlib import Path

from decentral.errors import UserError

KEY = "run.init_checkpoint"


def init_checkpoint_path(config) -> Path | None:
    """The checkpoint file `run.init_checkpoint` names (a run folder: its newest checkpoint), None when unset;
    a one-line error for a missing file or a folder without checkpoints."""
    text = config.run.init_checkpoint
    if not text:
        return None
    path = Path(text)
    if path.is_dir():
        from decentral.assembly.checkpoint import latest_checkpoint

        found = latest_checkpoint(path)
        if found is None:
            raise UserError(f"{KEY} {path} is a folder without checkpoints/model_N.pt (clone or train into it "
                            f"first, or name a checkpoint file)")
        return found
    if not path.is_file():
        raise UserError(f"{KEY} {path}: checkpoint file not found (write one with `decentral clone --out DIR`, "
                        f"then pass DIR/checkpoints/model_0.pt)")
    return path


def read_init_checkpoint(config) -> tuple[Path, dict] | None:
    """(path, payload) of `run.init_checkpoint`, checked as a decentral checkpoint of this run's controller kind."""
    from decentral.assembly.checkpoint import load_checkpoint

    path = init_checkpoint_path(config)
    if path is None:
        return None
    payload = load_checkpoint(path)
    if payload["controller_kind"] != config.brain.controller:
        raise UserError(f"{KEY} {path} holds a `{payload['controller_kind']}` controller, but this run trains a "
                        f"`{config.brain.controller}` one")
    return path, payload


def load_initial_actor(actor, config, controller_spec, apply: bool = True) -> str | None:
    """Copy `run.init_checkpoint`'s actor weights into `actor` (see the module docstring); returns a line saying
    what was loaded, None when the key is unset. `apply=False` only checks that they fit."""
    import torch

    from decentral.controller.spec import controller_spec_from_dict
    from decentral.assembly.checkpoint import check_state_dict

    found = read_init_checkpoint(config)
    if found is None:
        return None
    path, payload = found
    own = None if controller_spec is None else controller_spec.to_dict()
    try:
        stored = payload["controller_spec"]
        theirs = None if stored is None else controller_spec_from_dict(stored).to_dict()
    except (KeyError, TypeError, ValueError) as error:
        raise UserError(f"{KEY} {path}: `controller_spec` cannot be read ({type(error).__name__})") from None
    if theirs != own:
        raise UserError(f"{KEY} {path} holds a controller wired differently from this run's (another connectome "
                        f"selection, brain.seed or brain.* setting); clone or train it with this run's "
                        f"connectome and brain keys")
    state = payload["algorithm"]["actor_state_dict"]
    check_state_dict(path, actor, state, "actor_state_dict")
    if not apply:
        return None
    own_state = actor.state_dict()
    # The action std stays this run's (ppo.init_noise_std): exploration around the loaded policy is PPO's setting.
    kept = {name for name in own_state if name.startswith("distribution.")}
    merged = {name: (own_state[name] if name in kept else state[name].to(own_state[name].dtype))
              for name in own_state}
    with torch.no_grad():
        actor.load_state_dict(merged)
    cloned = payload.get("cloning") or {}
    what = (f", cloned by DAgger: held-out action MSE {cloned['heldout_teacher_mse']:.4f}"
            if isinstance(cloned, dict) and isinstance(cloned.get("heldout_teacher_mse"), float) else "")
    return f"actor initialised from {path} (iteration {payload['iteration']}{what}); critic and optimiser fresh"


def frozen_start_note(config) -> str | None:
    """A note when the first schedule phase freezes agents: a frozen agent plays the reference's action, not its
    loaded network, until its phase comes (a one-phase `learn: [all]` schedule keeps every loaded network acting)."""
    if not config.run.init_checkpoint:
        return None
    from decentral.controller.registry import is_single_agent

    if is_single_agent(config.brain.controller):
        return None
    from decentral.assembly.schedule import RewardSchedule

    if RewardSchedule.for_config(config).learning(0).all():
        return None
    learn = config.schedule.phases[0].learn
    return (f"note: {KEY} is set, but schedule phase 0 learns only {', '.join(sorted(learn))}: the other agents "
            f"play the reference gait's actions, not their loaded networks, until a later phase (use "
            f"configs/cloned_ppo.yaml's one-phase schedule to keep every loaded network acting)")
