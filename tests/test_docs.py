"""The docs site builds with `mkdocs build --strict` (a broken link, a missing anchor, a page left out of the
navigation, a missing included results file or a config key that no longer exists fails), its generated pages
are complete, and the README's links into the docs resolve."""

from __future__ import annotations

import contextlib
import dataclasses
import io
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

pytest.importorskip("mkdocs")
pytest.importorskip("mkdocstrings")
pytest.importorskip("material")


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("site")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]),
           "NO_MKDOCS_2_WARNING": "1"}
    result = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--config-file",
                             str(REPO / "mkdocs.yml"), "--site-dir", str(out)],
                            cwd=REPO, env=env, capture_output=True, text=True, timeout=300)
    log = result.stdout + result.stderr
    assert result.returncode == 0, log
    assert "WARNING" not in log, log
    return out


def test_every_config_key_is_on_the_built_config_page(site):
    from decentral.config import Config

    html = (site / "reference" / "config" / "index.html").read_text()

    def keys(prefix, values):
        for f in dataclasses.fields(values):
            value = getattr(values, f.name)
            yield from keys(f"{prefix}.{f.name}", value) if dataclasses.is_dataclass(value) else [f"{prefix}.{f.name}"]

    for section in dataclasses.fields(Config):
        for key in keys(section.name, getattr(Config(), section.name)):
            assert f"<code>{key}</code>" in html, key


def test_the_cli_page_has_every_sub_command(site):
    import argparse

    from decentral.cli import build_parser

    html = (site / "reference" / "cli" / "index.html").read_text()
    progs = []

    def walk(parser):
        progs.append(parser.prog)
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for sub in action.choices.values():
                    walk(sub)

    walk(build_parser())
    assert len(progs) > 9  # decentral, its 7 commands, and the sub-commands of connectome and reference
    for prog in progs:
        assert f"<code>{prog}</code>" in html, prog
    assert "--checkpoint best|latest|N|PATH" in html


def test_the_variants_page_has_every_registered_variant(site):
    from decentral.controller.coordination_variants import COORDINATION_VARIANTS

    html = (site / "reference" / "coordination-variants" / "index.html").read_text()
    for name in COORDINATION_VARIANTS:
        assert f"<code>{name}</code>" in html, name


def test_results_tables_and_figures_come_from_benchmarks_results(site):
    html = (site / "results" / "ablation-coordination" / "index.html").read_text()
    first_row = next(line for line in (REPO / "benchmarks/results/ablation_coordination/ablation.md").read_text()
                     .splitlines() if line.startswith("| full |"))
    assert first_row.split("|")[3].strip() in html  # the included table, not a copy
    assert 'src="../data/ablation_coordination/ablation.png"' in html
    figure = site / "results" / "data" / "ablation_coordination" / "ablation.png"
    assert figure.read_bytes() == (REPO / "benchmarks/results/ablation_coordination/ablation.png").read_bytes()


def test_readme_is_short_and_its_links_resolve():
    readme = (REPO / "README.md").read_text()
    # A first screen (issue 38): what it is, the two commands, the shipped controllers and the headline, the CLI,
    # links; experiment tables live on the results pages.
    assert len(readme.encode()) <= 8_000
    links = re.findall(r"\]\(([^)\s]+)\)", readme)
    local = [link for link in links if "://" not in link]
    assert any(link.startswith("docs/") for link in local)
    for link in local:
        path, _, anchor = link.partition("#")
        target = REPO / path
        assert target.is_file(), link
        if anchor:
            slugs = {re.sub(r"[^\w\- ]", "", h.strip("# ").lower()).replace(" ", "-")
                     for h in target.read_text().splitlines() if h.startswith("#")}
            assert anchor in slugs, link



# -- hand-kept lists name everything they list ------------------------------------------------------------

def _table_first_cells(page: Path) -> list[str]:
    return [line.split("|")[1] for line in page.read_text().splitlines()
            if line.startswith("|") and not set(line) <= set("|-: ")]


def test_the_cli_guide_lists_every_benchmark_script():
    from decentral.commands.bench import discover

    scripts = discover()
    assert "learning" in scripts and len(scripts) >= 17
    listed = {cell.strip().strip("`") for cell in _table_first_cells(REPO / "docs" / "guides" / "cli.md")}
    missing = sorted(set(scripts) - listed)
    assert not missing, f"docs/guides/cli.md's benchmark table lacks {missing}"


def test_the_configuration_guide_lists_every_config():
    configs = sorted(path.name for path in (REPO / "configs").glob("*.yaml"))
    assert "default.yaml" in configs and "local.yaml" in configs
    cells = " ".join(_table_first_cells(REPO / "docs" / "guides" / "configuration.md"))
    missing = [name for name in configs if f"`configs/{name}`" not in cells]
    assert not missing, f"docs/guides/configuration.md's config tables lack {missing}"


def test_the_walker_guide_names_every_info_key():
    """Every key of `parallel_env`'s per-agent infos is in the guide's `infos[agent]` line, and every key of the
    batched path's infos in the guide, with every gait term on (so each term's signal is reported)."""
    import numpy as np

    from envs.declarations import GAIT_TERMS
    from envs.joint_walker import AGENTS, JointWalkerVecEnv, parallel_env
    from envs.joint_walker.body import BodyRanges

    weights = {term.name: 0.1 for term in GAIT_TERMS}
    env = parallel_env(reward_weights=weights)
    env.reset(seed=0)
    _, _, _, _, infos = env.step({agent: np.zeros(1, np.float32) for agent in AGENTS})
    agent_keys = set(infos["hip_0"])
    assert {f"reward_{term.signal}" for term in GAIT_TERMS} <= agent_keys
    vec = JointWalkerVecEnv(num_envs=2, seed=0, reward_weights=weights, body=BodyRanges(friction=(0.9, 1.1)))
    vec.reset()
    vec_keys = set(vec.step(np.zeros((2, len(AGENTS)), np.float32))[-1]) | {"episode_body"}
    vec.close()

    text = (REPO / "docs" / "guides" / "walker.md").read_text()
    line = re.search(r"^- `infos\[agent\]`:(.*?)(?=^\S|^- )", text, re.MULTILINE | re.DOTALL).group(1)
    named = set(re.findall(r"`([A-Za-z_]+)`", line))
    assert not agent_keys - named, f"docs/guides/walker.md's infos[agent] line lacks {sorted(agent_keys - named)}"
    everywhere = set(re.findall(r"`(?:infos\[\")?([A-Za-z_]+)", text))
    assert not vec_keys - everywhere, f"docs/guides/walker.md does not name {sorted(vec_keys - everywhere)}"


# -- the Python quickstart runs as written ---------------------------------------------------------------

QUICKSTART = REPO / "docs" / "guides" / "python.md"
FENCE = re.compile(r"^```(\w*)\n(.*?)^```[ \t]*$", re.MULTILINE | re.DOTALL)


def page_snippets(page: Path) -> list[tuple[str, str | None]]:
    """Every ```python block of `page` in order, with the ```text block right after it (its printed output;
    None when there is none)."""
    text = page.read_text()
    fences = list(FENCE.finditer(text))
    snippets = []
    for k, fence in enumerate(fences):
        if fence.group(1) != "python":
            continue
        following = fences[k + 1] if k + 1 < len(fences) else None
        shown = (following.group(2) if following is not None and following.group(1) == "text"
                 and not text[fence.end():following.start()].strip() else None)
        snippets.append((fence.group(2), shown))
    return snippets


def run_snippets(page: Path) -> list[tuple[str, str | None, str]]:
    """Run the page's ```python blocks in order in one namespace, from the repository root: (code, shown output,
    printed output) per block."""
    namespace: dict = {"__name__": "__quickstart__"}
    ran = []
    previous = Path.cwd()
    os.chdir(REPO)
    try:
        for n, (code, shown) in enumerate(page_snippets(page), 1):
            printed = io.StringIO()
            with contextlib.redirect_stdout(printed):
                exec(compile(code, f"{page.relative_to(REPO)}, python block {n}", "exec"), namespace)
            ran.append((code, shown, printed.getvalue()))
    finally:
        os.chdir(previous)
    return ran


def test_the_python_quickstart_runs_and_prints_what_it_shows():
    """Each block of docs/guides/python.md runs, in order, and prints exactly the text block under it. To update
    the page after a deliberate change: `.venv/bin/python tests/test_docs.py` prints every block's output."""
    ran = run_snippets(QUICKSTART)
    assert len(ran) >= 6
    for n, (code, shown, printed) in enumerate(ran, 1):
        assert shown is not None, f"python block {n} has no ```text block with its output right after it"
        assert printed == shown, f"python block {n} printed:\n{printed}\nthe page shows:\n{shown}"


if __name__ == "__main__":  # print each quickstart block's output, to paste under it
    for n, (_, _, printed) in enumerate(run_snippets(QUICKSTART), 1):
        print(f"--- block {n}\n{printed}", end="")
