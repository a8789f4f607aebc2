"""Ablation files: a base config, a budget, seeds, and named variants that are config overlays.

```yaml
base: configs/default.yaml        # relative to this file's folder or the working directory
budget: 300000                    # env steps per run
seeds: 3
threshold: 100.0                  # return that counts as "reached" for steps-to-threshold
jobs: 1                           # runs trained in parallel
variants:
  full: {}
  no_coordination: {brain.coordination: none}
```
Each overlay maps `section.key` to a value, exactly like `--set`; before anything trains, every run's config
is loaded with its overlay and seed (keys and values) and every variant's controller is built once, so a
misspelt key or a bad value fails at once.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, field
from pathlib import Path

from decentral.config import Config, check_folder_name, load_config, quote, read_yaml
from decentral.errors import UserError

KEYS = ("base", "budget", "seeds", "threshold", "jobs", "variants")
#: Upper limits, checked before any config is built (`seeds: 1e8` would otherwise build configs for hours).
LIMITS = {"budget": 10**12, "seeds": 1000, "jobs": 1024}


@dataclass
class AblationSpec:
    path: Path
    base: Path
    budget: int
    seeds: int
    threshold: float
    jobs: int
    variants: dict[str, dict[str, object]] = field(default_factory=dict)

    def overrides(self, variant: str, seed: int) -> list[str]:
        sets = [f"{key}={_yaml_scalar(value)}" for key, value in self.variants[variant].items()]
        return sets + [f"run.seed={seed}", f"brain.seed={seed}"]

    def config(self, variant: str, seed: int) -> Config:
        config = load_config(self.base, self.overrides(variant, seed))
        config.run.iterations = self.iterations(config)
        from decentral.schedule_phases import resolve_phase_starts

        # Phases given as fractions of the budget resolve anew for its iterations (two may now coincide).
        resolve_phase_starts(config.schedule.phases, config.env.num_envs * config.ppo.num_steps_per_env,
                             config.run.iterations, f"{self.base} (budget {self.budget:,} env steps)")
        return config

    def iterations(self, config: Config) -> int:
        return max(1, math.ceil(self.budget / (config.env.num_envs * config.ppo.num_steps_per_env)))


def _yaml_scalar(value: object) -> str:
    import yaml

    return yaml.safe_dump(value, default_flow_style=True).strip().removesuffix("...").strip()


def load_ablation(path: Path, seeds: int | None = None, budget: int | None = None,
                  variants: list[str] | None = None, jobs: int | None = None) -> AblationSpec:
    """Read and check an ablation file; `seeds`, `budget`, `jobs` override it, `variants` selects some."""
    data = read_yaml(path)
    if not isinstance(data, dict):
        raise UserError(f"{path} must hold a mapping with keys {', '.join(KEYS)}")
    for key in data:
        if key not in KEYS:
            close = difflib.get_close_matches(str(key), KEYS, n=1)
            raise UserError(f"unknown key `{key}` in {path}" + (f"; did you mean `{close[0]}`?" if close else ""))
    base = Path(str(data.get("base", "configs/default.yaml")))
    if not base.is_file() and (Path(path).parent / base).is_file():
        base = Path(path).parent / base
    file_variants = data.get("variants")
    if not isinstance(file_variants, dict) or not file_variants:
        raise UserError(f"`variants` in {path} must be a non-empty mapping of name -> overlay")
    for name, overlay in file_variants.items():
        check_folder_name(name, f"variant name in {path}")
        if overlay is None:
            file_variants[name] = {}
        elif not isinstance(overlay, dict):
            raise UserError(f"`variants.{name}` in {path} must be a mapping of section.key -> value")

    def number(key, default, kind):
        value = data.get(key, default)
        if (isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value)
                or (kind is int and value != int(value))):
            raise UserError(f"`{key}` in {path} expects a finite {kind.__name__}, got {quote(value)}")
        return kind(value)

    spec = AblationSpec(path=Path(path), base=base,
                        budget=budget if budget is not None else number("budget", 300_000, int),
                        seeds=seeds if seeds is not None else number("seeds", 3, int),
                        threshold=number("threshold", 100.0, float), jobs=number("jobs", 1, int),
                        variants={str(k): dict(v or {}) for k, v in file_variants.items()})
    if jobs is not None:
        spec.jobs = jobs
    if spec.seeds < 1 or spec.budget < 1 or spec.jobs < 1:
        raise UserError(f"`seeds`, `budget` and `jobs` in {path} must be >= 1")
    for key, limit in LIMITS.items():
        if getattr(spec, key) > limit:
            raise UserError(f"`{key}` of {path} is {getattr(spec, key):,}, above the limit of {limit:,}")
    if variants:
        unknown = [v for v in variants if v not in spec.variants]
        if unknown:
            raise UserError(f"unknown variant(s) {', '.join(unknown)}; {path} has {', '.join(spec.variants)}")
        spec.variants = {v: spec.variants[v] for v in variants}
    check_variants(spec)
    return spec


def check_variants(spec: AblationSpec) -> None:
    """Every run's config loads (keys and values, through `decentral.config`'s loader with the overlay and the
    seed applied), and every variant's controller, reference gait and PPO config can be built, before anything
    trains: a mistake fails at once, not hours into the sweep."""
    from decentral.assembly.parts import assemble

    for name in spec.variants:
        try:
            configs = [spec.config(name, seed) for seed in range(spec.seeds)]
        except UserError as error:
            raise UserError(f"variant `{name}` of {spec.path}: {error}") from None
        try:
            assemble(configs[0]).reference  # the controller and PPO config are built; the gait is read here
        except UserError as error:
            raise UserError(f"variant `{name}` of {spec.path}: {error}") from None
        except Exception as error:  # a value only the builder rejects: still one line, naming the variant
            raise UserError(f"variant `{name}` of {spec.path}: its controller cannot be built: "
                            f"{type(error).__name__}: {error}") from None
