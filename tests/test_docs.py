"""The docs site builds with `mkdocs build --strict` (a broken link, a missing anchor, a page left out of the
navigation, a missing included results file or a config key that no longer exists fails), its generated pages
are complete, and the README's links into the docs resolve."""

from __future__ import annotations

import dataclasses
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
