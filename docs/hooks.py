"""mkdocs hooks (`hooks:` in mkdocs.yml): the pages that are generated at build time, and the results files.

- A hand-written page holds a marker comment `<!-- generated: NAME -->`; the build replaces it with the
  generated markdown of NAME (`GENERATORS`): the config table (`decentral.config.describe_config`), the CLI
  reference (every sub-command's `--help`, from `decentral.cli.build_parser`), the coordination-variants
  table (`decentral.controller.coordination_variants.COORDINATION_VARIANTS`) and the connectome formats list
  (`decentral.connectome.sources.formats_markdown`, from the source and table-layout registries). So these
  pages cannot go stale, and on GitHub the page still exists (with the marker left as a comment).
- Every file under `benchmarks/results/` is added to the site as `results/data/<path>` (nothing is copied
  into `docs/`), and a page's markdown link into `benchmarks/results/` (relative to the page's file, as
  GitHub resolves it) is rewritten to that copy. Tables are included with pymdownx.snippets instead.
- A hand-written page that names a config key `section.key` in backticks that does not exist is a warning,
  so `mkdocs build --strict` fails on a stale key.

The generators import only the standard library and `decentral`, so tests call them without mkdocs.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import os
import posixpath
import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
RESULTS = REPO / "benchmarks" / "results"
RESULTS_URI = "results/data"
MARKER = re.compile(r"<!-- generated: ([a-z-]+) -->")
LINK = re.compile(r"(\]\()([^)\s]+)(\))")
CONFIG_KEY = re.compile(r"`(connectome|brain|env|reward|schedule|ppo|run)\.([a-z_]+)")
#: Key names the docs spell wrong on purpose (an error message that suggests the right one).
MISSPELT_ON_PURPOSE = {"ppo.lerning_rate"}
HELP_WIDTH = "100"

log = logging.getLogger("mkdocs.plugins.decentral")


# -- generated pages ------------------------------------------------------------------------------------

def config_reference() -> str:
    from decentral.config import describe_config

    return describe_config()


def cli_reference() -> str:
    """Every command's and sub-command's `--help`, in the parser's order, at a fixed width."""
    from decentral.cli import build_parser

    # argparse wraps to the terminal width and (Python >= 3.14) colours help on a terminal: fix both so the page
    # is the same wherever it is built.
    saved = {name: os.environ.get(name) for name in ("COLUMNS", "NO_COLOR")}
    os.environ.update(COLUMNS=HELP_WIDTH, NO_COLOR="1")
    try:
        sections: list[str] = []

        def walk(parser: argparse.ArgumentParser, level: int) -> None:
            sections.append(f"{'#' * level} `{parser.prog}`\n\n```text\n{parser.format_help().rstrip()}\n```\n")
            for action in parser._actions:
                if isinstance(action, argparse._SubParsersAction):
                    for sub in action.choices.values():
                        walk(sub, level + 1)

        walk(build_parser(), 2)
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value
    return "\n".join(sections)


def coordination_variants_table() -> str:
    from decentral.controller.coordination_variants import COORDINATION_VARIANTS

    def cell(text: str) -> str:
        return " ".join(text.split()).replace("|", "\\|")

    rows = ["| `brain.coordination` | function | keeps | destroys |", "|---|---|---|---|"]
    for variant in COORDINATION_VARIANTS.values():
        rows.append(f"| `{variant.name}` | `{variant.apply.__name__}` | {cell(variant.keeps)} | "
                    f"{cell(variant.destroys)} |")
    return "\n".join(rows)


def connectome_formats() -> str:
    from decentral.connectome.sources import formats_markdown

    return formats_markdown()


GENERATORS = {"config": config_reference, "cli": cli_reference, "coordination-variants": coordination_variants_table,
              "connectome-formats": connectome_formats}


def expand_markers(markdown: str, where: str) -> str:
    """`markdown` with every `<!-- generated: NAME -->` replaced by NAME's generated text."""
    def replace(match: re.Match) -> str:
        name = match.group(1)
        if name not in GENERATORS:
            raise ValueError(f"{where}: unknown generated section {name!r}; expected one of {', '.join(GENERATORS)}")
        return GENERATORS[name]()

    return MARKER.sub(replace, markdown)


def config_keys() -> set[str]:
    from decentral.config import Config

    return {f"{section.name}.{f.name}" for section in dataclasses.fields(Config)
            for f in dataclasses.fields(getattr(Config(), section.name))}


def unknown_config_keys(markdown: str) -> list[str]:
    known = config_keys() | MISSPELT_ON_PURPOSE
    return sorted({f"{a}.{b}" for a, b in CONFIG_KEY.findall(markdown)} - known)


# -- results files --------------------------------------------------------------------------------------

def results_link(target: str, page_src: str) -> str | None:
    """The site link that replaces `target` (a page's link into benchmarks/results/), or None to leave it."""
    if "://" in target or target.startswith(("#", "/", "mailto:")):
        return None
    path, _, anchor = target.partition("#")
    resolved = (REPO / "docs" / posixpath.dirname(page_src) / path).resolve()
    try:
        inside = resolved.relative_to(RESULTS)
    except ValueError:
        return None
    new = posixpath.relpath(f"{RESULTS_URI}/{inside.as_posix()}", posixpath.dirname(page_src) or ".")
    return new + (f"#{anchor}" if anchor else "")


def rewrite_results_links(markdown: str, page_src: str) -> str:
    def replace(match: re.Match) -> str:
        new = results_link(match.group(2), page_src)
        return match.group(0) if new is None else match.group(1) + new + match.group(3)

    return LINK.sub(replace, markdown)


# -- mkdocs events ----------------------------------------------------------------------------------------

def on_files(files, config):
    from mkdocs.structure.files import File

    for path in sorted(RESULTS.rglob("*")):
        if path.is_file() and path.suffix != ".md":  # .md results are included as snippets, not pages
            files.append(File.generated(config, f"{RESULTS_URI}/{path.relative_to(RESULTS).as_posix()}",
                                        abs_src_path=str(path)))
    return files


def on_page_markdown(markdown, page, config, files):
    where = page.file.src_uri
    for key in unknown_config_keys(markdown):
        log.warning(f"{where} names the config key `{key}`, which decentral.config does not have")
    return rewrite_results_links(expand_markers(markdown, where), where)
