# The documentation site: `mkdocs serve` (live preview) or `mkdocs build --strict` (what tests/test_docs.py runs).
# Needs the docs extra: pip install -e '.[docs]'. Run from the repository root.
site_name: decentral
site_description: Connectome-constrained, decentralised controllers for a per-joint BipedalWalker
docs_dir: docs
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.indexes
    - navigation.top
    - content.code.copy
    - search.suggest

hooks:
  - docs/hooks.py

# A broken link, a missing anchor or a page left out of the navigation is a warning, so --strict fails on it.
validation:
  nav:
    omitted_files: warn
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn

exclude_docs: |
  hooks.py
  __pycache__/

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: !relative $config_dir   # the repository root: pages include benchmarks/results/ tables
      check_paths: true                  # a missing included file fails the build

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
            show_submodules: false

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Guides:
      - Python quickstart: guides/python.md
      - CLI and run folders: guides/cli.md
      - Configuration: guides/configuration.md
      - Connectomes: guides/connectomes.md
      - The per-joint walker: guides/walker.md
      - Evaluation, inspect, ONNX, live: guides/evaluation.md
      - Robustness and lesions: guides/robustness.md
      - Ablations: guides/ablations.md
      - Reward schedules: guides/schedules.md
      - Behaviour cloning: guides/cloning.md
  - Concepts:
      - BrainRNN: concepts/brainrnn.md
      - Shared-critic PPO: concepts/ppo.md
  - Results:
      - results/index.md
      - Headline (default vs MLP): results/headline.md
      - The training recipe: results/recipe.md
      - Gait and the gait reward: results/gait.md
      - A changing body and lesions: results/changing-body.md
      - The shipped controller: results/shipped-controller.md
      - Coordination ablation: results/ablation-coordination.md
      - Coordination, legs blind: results/coordination-local.md
      - Schedule ablation: results/ablation-schedule.md
      - Real wiring: results/real-wiring.md
      - Chunked BPTT: results/bptt.md
      - Throughput: results/throughput.md
      - Connectome scale: results/connectome-scale.md
  - Extending: extending.md
  - Reference:
      - Configuration keys: reference/config.md
      - Command line: reference/cli.md
      - Coordination variants: reference/coordination-variants.md
      - API:
          - reference/api/index.md
          - decentral.brain: reference/api/brain.md
          - decentral.connectome: reference/api/connectome.md
          - decentral.controller: reference/api/controller.md
          - decentral.algorithms and storage: reference/api/algorithms.md
          - decentral.assembly: reference/api/assembly.md
          - decentral.runners: reference/api/runners.md
          - decentral.evaluation: reference/api/evaluation.md
          - decentral.ablation: reference/api/ablation.md
          - decentral.statistics: reference/api/statistics.md
          - decentral.config: reference/api/config.md
          - envs.joint_walker: reference/api/joint_walker.md
