"""The documentation holds together: README.md is a front door (at most 300 lines) whose set-up commands
are the ones CI runs, every relative link and anchor of README.md and docs/*.md resolves (on GitHub and
on the mkdocs site, whose heading anchors are made by two different rules), every page is in the site's
navigation, and the README's own controller example runs and helps.

Links are read outside code (fenced blocks and inline code spans are skipped); a link's anchor must name
a heading of its target page under both slug rules, so the same link works in the repository's view of
the file and on the site (``mkdocs build --strict`` checks the site's side again, with everything else).
"""

from __future__ import annotations

import re
import sys
import unicodedata
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = ROOT / "docs"
PAGES = [README, *sorted(DOCS.glob("*.md"))]

#: the README's length limit (issue: a front door, not a lab notebook)
MAX_README_LINES = 300

_FENCE = re.compile(r"^\s*(```|~~~)")
_CODE_SPAN = re.compile(r"(`+)(.+?)\1")
_LINK = re.compile(r"!?\[(?:[^\[\]]|\[[^\]]*\])*\]\(([^()\s]+(?:\([^()]*\))?)(?:\s+\"[^\"]*\")?\)")
_HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*#*\s*$")


def prose_lines(text: str, blank_code: bool = True) -> list[tuple[int, str]]:
    """(line number, line) of the Markdown outside fenced code blocks, inline code spans blanked
    (unless ``blank_code`` is false)."""
    out, fenced = [], False
    for no, line in enumerate(text.splitlines(), 1):
        if _FENCE.match(line):
            fenced = not fenced
            continue
        if not fenced:
            out.append((no, _CODE_SPAN.sub(lambda m: " " * len(m.group(0)), line) if blank_code else line))
    return out


def links(path: Path) -> list[tuple[int, str]]:
    """(line number, target) of every Markdown link and image of ``path``, outside code."""
    return [(no, m.group(1)) for no, line in prose_lines(path.read_text(encoding="utf-8")) for m in _LINK.finditer(line)]


def _heading_text(raw: str) -> str:
    """A heading's text as rendered: code spans kept as their content, links as their text, emphasis gone."""
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", raw)
    text = re.sub(r"(`+)(.+?)\1", r"\2", text)
    return re.sub(r"[*_]{1,3}([^*_]+)[*_]{1,3}", r"\1", text)


def github_slug(text: str) -> str:
    """GitHub's heading anchor: lower case, punctuation dropped (letters, digits, ``_``, ``-`` and
    spaces kept), each space a hyphen."""
    text = _heading_text(text).strip().lower()
    return "".join(c for c in text if c.isalnum() or c in "_- ").replace(" ", "-")


def mkdocs_slug(text: str) -> str:
    """Python-Markdown's ``toc`` anchor (mkdocs' default): ASCII-folded, punctuation dropped, lower case,
    each run of spaces and hyphens one hyphen."""
    text = unicodedata.normalize("NFKD", _heading_text(text)).encode("ascii", "ignore").decode("ascii")
    text = re.sub(r"[^\w\s-]", "", text).strip().lower()
    return re.sub(r"[-\s]+", "-", text)


def anchors(path: Path, slug) -> set[str]:
    """The heading anchors of ``path`` under ``slug`` (a repeated heading's later anchors are not
    linked to here, so they are left out)."""
    return {slug(m.group(2)) for _, line in prose_lines(path.read_text(encoding="utf-8"), blank_code=False)
            if (m := _HEADING.match(line))}


def test_slug_rules_against_known_anchors():
    # the two rules on headings where they differ, as GitHub and Python-Markdown 3.x make them
    assert github_slug("Section IV - control and stability") == "section-iv---control-and-stability"
    assert mkdocs_slug("Section IV - control and stability") == "section-iv-control-and-stability"
    assert github_slug("Identify → compensate (`actuator-bench identify`)") == "identify--compensate-actuator-bench-identify"
    assert mkdocs_slug("Identify → compensate (`actuator-bench identify`)") == "identify-compensate-actuator-bench-identify"
    assert github_slug("What the paper's method buys, one change at a time") == "what-the-papers-method-buys-one-change-at-a-time"
    assert mkdocs_slug("`pid` at 3.2 Hz") == github_slug("`pid` at 3.2 Hz") == "pid-at-32-hz"
    # the link pattern reads a link and an image, not a code span's brackets
    assert [t for _, t in links_of_text("see [a](b.md#c) and ![i](img/x.png), not `[d](e.md)`")] == ["b.md#c", "img/x.png"]


def links_of_text(text: str) -> list[tuple[int, str]]:
    return [(no, m.group(1)) for no, line in prose_lines(text) for m in _LINK.finditer(line)]


def test_readme_is_a_front_door():
    n = len(README.read_text(encoding="utf-8").splitlines())
    assert n <= MAX_README_LINES, f"README.md has {n} lines (at most {MAX_README_LINES}: move the rest into docs/)"


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_and_anchor_resolves(page):
    bad = []
    for no, target in links(page):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target):       # http:, https:, mailto:
            continue
        file_part, _, anchor = target.partition("#")
        dest = (page.parent / file_part).resolve() if file_part else page
        if not dest.exists():
            bad.append(f"{page.name}:{no}: {target}: no such file")
            continue
        if anchor:
            if dest.suffix != ".md":
                bad.append(f"{page.name}:{no}: {target}: an anchor into a file that is not Markdown")
                continue
            for rule, slug in (("GitHub", github_slug), ("mkdocs", mkdocs_slug)):
                if anchor not in anchors(dest, slug):
                    bad.append(f"{page.name}:{no}: {target}: no heading with the {rule} anchor #{anchor}")
    assert not bad, "\n".join(bad)


def test_readme_links_stay_inside_docs():
    # on the site the README is docs/index.md with its docs/ prefix dropped (scripts/docs_hooks.py): a
    # link anywhere else would resolve in the repository and not on the site
    outside = [f"README.md:{no}: {t}" for no, t in links(README)
               if not re.match(r"^[a-z][a-z0-9+.-]*:", t) and not t.startswith(("docs/", "#"))]
    assert not outside, "\n".join(outside)


def test_ci_runs_the_readme_set_up_commands_word_for_word():
    text = README.read_text(encoding="utf-8")
    block = re.search(r"^## Set-up\n.*?^```bash\n(.*?)^```", text, re.S | re.M)
    assert block, "README.md: no ```bash block under '## Set-up'"
    commands = [line for line in block.group(1).splitlines() if line.strip()]
    assert len(commands) == 2, commands
    assert '".[test,dask,gym,docs,tune]"' in commands[0] and "-c constraints.txt" in commands[0]
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    for command in commands:
        assert command in ci, f".ci/run does not run the README's command word for word: {command}"
    assert re.search(r"^mkdocs build --strict$", ci, re.M), ".ci/run does not build the docs site strictly"


def test_every_page_is_in_the_site_navigation():
    config = yaml.safe_load((ROOT / "mkdocs.yml").read_text(encoding="utf-8"))

    def files(nav):
        for item in nav:
            if isinstance(item, str):
                yield item
            elif isinstance(item, dict):
                for value in item.values():
                    yield from ([value] if isinstance(value, str) else files(value))

    nav = list(files(config["nav"]))
    assert len(nav) == len(set(nav)), "a page twice in mkdocs.yml's nav"
    assert "index.md" in nav                      # the README (scripts/docs_hooks.py)
    pages = {p.name for p in DOCS.glob("*.md")}
    assert set(nav) - {"index.md"} == pages, (sorted(pages - set(nav)), sorted(set(nav) - pages - {"index.md"}))


def test_readme_controller_example_runs_and_its_feed_forward_helps(tmp_path, monkeypatch):
    # the README's my_controller.py, as written, on the bench through the public API: at the same PD gains
    # as the scenario's pd (kp 10, kd 5) the Coulomb feed-forward of the nominal friction (8 N*m) takes
    # over part of the friction the PD alone can only fight with its error, so the error is smaller
    import actuator_bench as ab

    text = README.read_text(encoding="utf-8")
    source = next(b for b in re.findall(r"```python\n(.*?)```", text, re.S) if b.startswith("# my_controller.py"))
    (tmp_path / "my_controller.py").write_text(source, encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "path", [str(tmp_path), *sys.path])     # restored afterwards (the file plug-in appends too)
    monkeypatch.delitem(sys.modules, "my_controller", raising=False)
    try:
        from my_controller import FrictionFF  # type: ignore[import-not-found]

        mine = ab.run("paper_simulation", FrictionFF, overrides=["sim.duration=5"])
        pd = ab.run("paper_simulation", overrides=["sim.duration=5"])
        assert mine.acceptable, mine.violations
        assert mine.metrics["rms_error"] < pd.metrics["rms_error"]
        by_kind = ab.run("paper_simulation", "./my_controller.py:FrictionFF", overrides=["sim.duration=5"])
        assert by_kind.metrics["rms_error"] == mine.metrics["rms_error"]    # the plug-in path: the same run
    finally:
        sys.modules.pop("my_controller", None)    # docs/api.md's own my_controller (tests/test_api.py) must not meet this one


def _script(name: str):
    import importlib.util

    spec = importlib.util.spec_from_file_location(f"_docs_{name}", ROOT / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_site_home_page_is_the_readme_with_its_links_made_relative_to_docs():
    pytest.importorskip("mkdocs")
    hooks = _script("docs_hooks")
    index = hooks.readme_as_index(README.read_text(encoding="utf-8"))
    assert "](docs/" not in index
    # every link of the README, read as the site's docs/index.md, resolves there
    for _, target in links_of_text(index):
        if not re.match(r"^[a-z][a-z0-9+.-]*:|#", target):
            assert (DOCS / target.partition("#")[0]).exists(), target
    # a page's link to the README is the home page on the site; other links are left alone
    page = "the [README](../README.md), its [set-up](../README.md#set-up), [plant](plant.md)"
    site = "the [README](index.md), its [set-up](index.md#set-up), [plant](plant.md)"
    assert hooks.on_page_markdown(page, None, None, None) == site


def test_site_architecture_page_gets_the_rooms_table_where_its_marker_stands(monkeypatch):
    """scripts/docs_hooks.py puts scripts/rooms_table.py's table (tested in tests/test_architecture.py) in the
    place of docs/architecture.md's one marker line; that page without the marker fails the build."""
    pytest.importorskip("mkdocs")
    hooks = _script("docs_hooks")
    text = (DOCS / "architecture.md").read_text(encoding="utf-8")
    assert text.count(hooks.ROOMS_MARKER) == 1
    monkeypatch.setattr(hooks, "_rooms_table", lambda: "| layer | room | holds | imports |\n|---|---|---|---|\n")
    page = type("Page", (), {"file": type("File", (), {"src_uri": hooks.ROOMS_PAGE})()})()
    site = hooks.on_page_markdown(text, page, None, None)
    assert hooks.ROOMS_MARKER not in site and "\n\n| layer | room | holds | imports |\n|---|---|---|---|\n\n" in site
    with pytest.raises(ValueError, match="rooms-table"):
        hooks.on_page_markdown(text.replace(hooks.ROOMS_MARKER, ""), page, None, None)


def test_site_docstring_roles_become_links_only_to_what_the_reference_documents():
    pytest.importorskip("griffe")
    ext = _script("docs_griffe")
    ids, names = ext.documented()
    assert {"actuator_bench.api.run", "actuator_bench.api.Result", "actuator_bench.control.sensors.Measurement",
            "actuator_bench.control.base.ControllerContext", "actuator_bench.errors.ScenarioError"} <= ids
    text = (":class:`~actuator_bench.api.Result`, :func:`run`, :mod:`actuator_bench.runs.compare`, "
            ":func:`actuator_bench.runs.compare.safe_labels`, :attr:`CompareResult.status`")
    assert ext.markdown_roles(text, ids, names) == ("[`Result`][actuator_bench.api.Result], [`run`][actuator_bench.api.run], "
                                                  "`actuator_bench.runs.compare`, `actuator_bench.runs.compare.safe_labels`, "
                                                  "`CompareResult.status`")


def test_site_docstring_units_keep_their_multiplication_signs():
    pytest.importorskip("griffe")
    ext = _script("docs_griffe")
    text = "torque [N*m], inertia [kg*m^2], (a)*(b), ``a*b``, **bold**, 2 * 3\n>>> x = a*b\n... y = c*d"
    assert ext.markdown_units(text) == ("torque [N\\*m], inertia [kg\\*m^2], (a)\\*(b), ``a*b``, **bold**, 2 * 3\n"
                                        ">>> x = a*b\n... y = c*d")
