"""MkDocs hooks (mkdocs.yml ``hooks:``): the site's home page is README.md itself, and the Rooms table of
docs/architecture.md is generated from the package's import graph.

The README is written for the repository's front page, so its links into the documentation start with
``docs/`` (``docs/plant.md``, ``docs/img/...``); as the site's ``index.md``, which lives in ``docs/``, they
lose that prefix. The pages of ``docs/`` link the README as ``../README.md`` (right on GitHub and in a
checkout); on the site that is ``index.md``. Nothing else is rewritten: a README link outside ``docs/``
would not resolve on the site (``tests/test_docs.py`` refuses one, and ``mkdocs build --strict`` would
fail on it).

Where a page has the line ``<!-- rooms-table -->`` (docs/architecture.md), the table
``scripts/rooms_table.py`` prints is put in its place at build; a room without a description there (or a
description of no module) raises, and the build fails.
"""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path
from typing import Any

from mkdocs.structure.files import File, Files

#: a Markdown link or image target into docs/, in the README: ``](docs/...)``
_DOCS_LINK = re.compile(r"\]\(docs/")
#: a link to the README from a page of docs/: ``](../README.md`` (with or without an anchor)
_README_LINK = re.compile(r"\]\(\.\./README\.md(?=[)#])")
#: the line of docs/architecture.md the generated Rooms table replaces
ROOMS_MARKER = "<!-- rooms-table -->"
#: the page that must hold :data:`ROOMS_MARKER` (the build fails if it does not)
ROOMS_PAGE = "architecture.md"


def _rooms_table() -> str:
    """``scripts/rooms_table.py``'s table (the script beside this one, loaded by path as MkDocs loads hooks)."""
    spec = importlib.util.spec_from_file_location("_rooms_table", Path(__file__).with_name("rooms_table.py"))
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.rooms_table()


def with_rooms_table(markdown: str) -> str:
    """``markdown`` with its :data:`ROOMS_MARKER` line replaced by the generated Rooms table."""
    return markdown.replace(ROOMS_MARKER, "\n" + _rooms_table() + "\n", 1) if ROOMS_MARKER in markdown else markdown


def readme_as_index(text: str) -> str:
    """The README's text with its ``docs/`` link targets made relative to ``docs/``."""
    return _DOCS_LINK.sub("](", text)


def on_files(files: Files, config: Any) -> Files:
    """Add README.md (from beside mkdocs.yml) to the site as ``index.md``."""
    readme = Path(config.config_file_path).parent / "README.md"
    files.append(File.generated(config, "index.md", content=readme_as_index(readme.read_text(encoding="utf-8"))))
    return files


def on_page_markdown(markdown: str, page: Any, config: Any, files: Files) -> str:
    """A page's links to ``../README.md`` point at the site's home page; the Rooms table is generated where
    its marker stands (:data:`ROOMS_PAGE` without the marker is an error)."""
    if getattr(getattr(page, "file", None), "src_uri", None) == ROOMS_PAGE and ROOMS_MARKER not in markdown:
        raise ValueError(f"docs/{ROOMS_PAGE} has no {ROOMS_MARKER!r} line for the generated Rooms table")
    return with_rooms_table(_README_LINK.sub("](index.md", markdown))
