"""The suite's ``report.html``: one self-contained page (every figure an embedded base64 PNG, no
external URL, no script) made from the content of ``suite.json`` and the traces of the runs.

It reads only what :func:`actuator_bench.runs.suite.suite_document` wrote and, for the trace figures,
each cell's min/max envelope (``time`` [s], ``error_min``/``error_max`` [rad], ``u_min``/``u_max``
[N*m], ...): this module never runs a simulation and never imports the run machinery.

The page holds

* the ranking table: per kind, the count of physically unacceptable tasks and, beside it and never
  merged with it, the geo-mean of rms_error / pd's rms_error over the physically acceptable tasks;
  the kinds not ranked (a task cut short) listed apart with the reason;
* a figure of the same two numbers (unacceptable count against geo-mean), one point per kind;
* the per-task heat map: log10(rms_vs_pd) of each (kind, task), the physically unacceptable cells
  crossed out, the cells cut short grey;
* per kind, the traces of its worst task (``score[kind]["worst_task"]``: a physically unacceptable one
  first) next to pd's on the same task;
* the tasks (name, category, what each tests, the command that reproduces it) and the timing.

Example
-------
>>> import base64
>>> from actuator_bench.outputs.figures.common import _new_figure
>>> uri = png_data_uri(_new_figure(1.0, 1.0))
>>> uri.startswith("data:image/png;base64,") and base64.b64decode(uri.split(",", 1)[1])[:4] == b"\\x89PNG"
True
"""

from __future__ import annotations

import base64
import html
import io
import math
import textwrap
from collections.abc import Mapping
from typing import Any

import numpy as np

from .figures.common import _RC, DPI, _new_figure

#: the figure ids of the page, in the order they appear (one ``worst_<kind>`` per kind after them)
FIGURE_IDS = ("score", "heatmap")


def png_data_uri(fig: Any) -> str:
    """``fig`` as a ``data:image/png;base64,...`` URI (no metadata naming a URL)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI, metadata={"Software": None})
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def _e(x: Any) -> str:
    return html.escape(str(x), quote=True)


def _fmt(x: Any, digits: int = 3) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    if isinstance(x, float):
        return f"{x:.{digits}g}"
    return str(x)


def _order(doc: Mapping[str, Any]) -> list[str]:
    """The kinds in ranking order, the kinds not ranked after them."""
    ranked = list(doc.get("ranking", []))
    return ranked + [k for k in doc["results"] if k not in ranked]


def _cell_state(cell: Mapping[str, Any]) -> str:
    """``acceptable``, ``unacceptable`` or ``cut`` (interrupted: no verdict)."""
    if cell.get("status") not in ("ok", "diverged", "controller_error"):
        return "cut"
    return "acceptable" if cell.get("acceptable") is True else "unacceptable"


# ------------------------------------------------------------------------------------------------ figures

def score_figure(doc: Mapping[str, Any]) -> Any:
    """Each kind's count of physically unacceptable tasks (x) against its geo-mean rms/pd over the
    acceptable ones (y, log): the two numbers of the score side by side, the kinds not ranked hollow."""
    import matplotlib

    kinds = _order(doc)
    with matplotlib.rc_context(_RC):
        fig = _new_figure(6.4, 4.0)
        ax = fig.add_subplot(1, 1, 1)
        ranked = set(doc.get("ranking", []))
        placed: list[tuple[float, float]] = []   # (x, log10 y) of the labels so far: a close one is moved down
        for k in kinds:
            s = doc["score"][k]
            g = s.get("geo_mean_rms_vs_pd")
            if g is None:
                continue
            x = s["unacceptable"]
            style = {"color": "C0"} if k in ranked else {"facecolors": "none", "edgecolors": "C3"}
            ax.scatter([x], [g], s=30, **style)
            near = sum(1 for px, py in placed if px == x and abs(py - math.log10(g)) < 0.06)
            placed.append((x, math.log10(g)))
            ax.annotate(k + ("" if k in ranked else " (not ranked)"), (x, g), textcoords="offset points",
                        xytext=(4, 3 - 9 * near), fontsize=7)
        ax.set_yscale("log")
        n = max((doc["score"][k]["tasks"] for k in kinds), default=0)
        ax.set_xlim(-0.5, n + 0.5)
        ax.set_xlabel(f"physically unacceptable tasks (of {n})")
        ax.set_ylabel("geo-mean rms_error / pd's over the acceptable tasks [-]")
        ax.set_title("suite score: both numbers, never merged (lower left is better)")
        ax.axhline(1.0, color="0.5", lw=0.8, ls="--")
        ax.grid(True, alpha=0.3, which="both")
    return fig


def heatmap_figure(doc: Mapping[str, Any]) -> Any:
    """log10(rms_vs_pd) of every (kind, task): blue better than pd, red worse; a physically
    unacceptable cell crossed out (its number still shown), a cell cut short grey."""
    import matplotlib

    kinds = _order(doc)
    tasks = [t["name"] for t in doc["tasks"]]
    z = np.full((len(kinds), len(tasks)), np.nan)
    for i, k in enumerate(kinds):
        for j, t in enumerate(tasks):
            r = doc["results"][k][t].get("rms_vs_pd")
            if r is not None and r > 0:
                z[i, j] = math.log10(r)
    lim = max(0.5, float(np.nanmax(np.abs(z)))) if np.isfinite(z).any() else 1.0
    with matplotlib.rc_context(_RC):
        fig = _new_figure(max(6.0, 0.55 * len(tasks) + 2.5), max(2.5, 0.38 * len(kinds) + 2.2))
        ax = fig.add_subplot(1, 1, 1)
        cmap = matplotlib.colormaps["RdBu_r"].with_extremes(bad="0.85")
        im = ax.imshow(np.ma.masked_invalid(z), cmap=cmap, vmin=-lim, vmax=lim, aspect="auto")
        for i, k in enumerate(kinds):
            for j, t in enumerate(tasks):
                cell = doc["results"][k][t]
                state = _cell_state(cell)
                if state == "cut":
                    ax.text(j, i, "cut", ha="center", va="center", fontsize=6, color="0.3")
                    continue
                ax.text(j, i, _fmt(cell.get("rms_vs_pd"), 2), ha="center", va="center", fontsize=6, zorder=3,
                        bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.8})
                if state == "unacceptable":
                    ax.plot([j - 0.45, j + 0.45], [i - 0.45, i + 0.45], color="0.15", lw=0.7, alpha=0.7)
                    ax.plot([j - 0.45, j + 0.45], [i + 0.45, i - 0.45], color="0.15", lw=0.7, alpha=0.7)
        ax.set_xticks(range(len(tasks)), tasks, rotation=60, ha="right")
        ax.set_yticks(range(len(kinds)), kinds)
        ax.set_title("rms_error / pd's per task\n(crossed: physically unacceptable; grey: cut short or no pd run)")
        fig.colorbar(im, ax=ax, label="log10(rms_error / pd's) [-]", shrink=0.9)
    return fig


def _band(ax: Any, trace: Mapping[str, Any], name: str, label: str, color: str) -> bool:
    lo, hi = trace.get(name + "_min"), trace.get(name + "_max")
    if lo is None or hi is None or "time" not in trace or len(trace["time"]) == 0:
        return False
    t = np.asarray(trace["time"], dtype=float)
    ax.fill_between(t, np.asarray(lo, dtype=float), np.asarray(hi, dtype=float), step="post", color=color,
                    alpha=0.55, lw=0.4, label=label)
    return True


def worst_figure(doc: Mapping[str, Any], kind: str, task: str, traces: Mapping[str, Mapping[str, Any]]) -> Any:
    """The tracking error [rad] and the command u [N*m] of ``kind`` on ``task`` (min/max per bin), pd's
    on the same task beside it; ``traces[label]`` is that label's envelope on ``task``."""
    import matplotlib

    cell = doc["results"][kind][task]
    with matplotlib.rc_context(_RC):
        fig = _new_figure(7.5, 4.2)
        axs = fig.subplots(2, 1, sharex=True)
        for ax, name, unit in ((axs[0], "error", "tracking error [rad]"), (axs[1], "u", "command u [N*m]")):
            drawn = False
            base = doc["baseline"]
            if kind != base and base in traces:
                drawn |= _band(ax, traces[base], name, base, "0.6")
            drawn |= _band(ax, traces.get(kind, {}), name, kind, "C0" if cell.get("acceptable") else "C3")
            ax.set_ylabel(unit)
            ax.grid(True, alpha=0.3)
            if drawn:
                ax.legend(loc="best", fontsize=7)
            else:
                ax.text(0.5, 0.5, "no trace recorded", transform=ax.transAxes, ha="center")
        axs[1].set_xlabel("time t [s]")
        verdict = "physically acceptable" if cell.get("acceptable") else "physically UNACCEPTABLE"
        why = "; ".join(str(v) for v in cell.get("violations") or [])
        title = f"{kind}: worst task {task} (rms/pd {_fmt(cell.get('rms_vs_pd'))}, {verdict})" + (f": {why}" if why else "")
        fig.suptitle("\n".join(textwrap.wrap(title, 120)[:3]), fontsize=8)
    return fig


# ------------------------------------------------------------------------------------------------ the page

_CSS = """
body{font-family:sans-serif;max-width:1200px;margin:1em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:.5em 0 1.5em 0;font-size:90%}
th,td{border:1px solid #bbb;padding:3px 7px;text-align:left;vertical-align:top}
th{background:#eee} td.num{text-align:right;font-variant-numeric:tabular-nums}
.bad{color:#b00020;font-weight:bold} .cut{color:#777} figure{margin:1em 0} img{max-width:100%}
figcaption{font-size:85%;color:#444} .note{font-size:90%;color:#444}
"""


def _ranking_table(doc: Mapping[str, Any]) -> str:
    rows = []
    n = len(doc["tasks"])
    for i, k in enumerate(doc.get("ranking", [])):
        s = doc["score"][k]
        bad = ", ".join(s["unacceptable_tasks"]) or "-"
        rows.append(f"<tr><td class=num>{i + 1}</td><td>{_e(k)}</td>"
                    f"<td class=num>{s['unacceptable']} of {n}</td>"
                    f"<td class=num>{_fmt(s['geo_mean_rms_vs_pd'])}</td>"
                    f"<td class=num>{s['acceptable']}</td><td>{_e(bad)}</td></tr>")
    out = ("<table id=ranking><tr><th>rank</th><th>kind</th><th>physically unacceptable in</th>"
           "<th>geo-mean rms/pd over the acceptable tasks</th><th>acceptable tasks</th>"
           "<th>unacceptable tasks</th></tr>" + "".join(rows) + "</table>")
    why = doc.get("not_ranked", {})
    if why:
        out += ("<p class=cut><b>Not ranked</b> (a task cut short has no verdict; its kind is never ranked as if "
                "finished):</p><ul>" + "".join(f"<li class=cut>{_e(k)}: {_e(v)}</li>" for k, v in why.items()) + "</ul>")
    return out


def _results_table(doc: Mapping[str, Any]) -> str:
    tasks = [t["name"] for t in doc["tasks"]]
    head = "<tr><th>kind</th>" + "".join(f"<th>{_e(t)}</th>" for t in tasks) + "</tr>"
    rows = []
    for k in _order(doc):
        cells = []
        for t in tasks:
            c = doc["results"][k][t]
            state = _cell_state(c)
            if state == "cut":
                cells.append("<td class=cut>cut</td>")
            else:
                title = _e("; ".join(str(v) for v in c.get("violations") or []) or "physically acceptable")
                cls = "num bad" if state == "unacceptable" else "num"
                mark = " &#10007;" if state == "unacceptable" else ""
                cells.append(f"<td class='{cls}' title='{title}'>{_fmt(c.get('rms_vs_pd'))}{mark}</td>")
        rows.append(f"<tr><td>{_e(k)}</td>" + "".join(cells) + "</tr>")
    return "<table id=results>" + head + "".join(rows) + "</table>"


def _tasks_table(doc: Mapping[str, Any]) -> str:
    rows = "".join(f"<tr><td>{_e(t['name'])}</td><td>{_e(t['category'])}</td><td>{_e(t['description'])}</td>"
                   f"<td><code>{_e(t['command'])}</code></td></tr>" for t in doc["tasks"])
    return ("<table id=tasks><tr><th>task</th><th>category</th><th>what it tests</th>"
            "<th>reproduce (K: the kind)</th></tr>" + rows + "</table>")


def _figure(fig_id: str, uri: str, caption: str) -> str:
    return (f"<figure id='fig-{_e(fig_id)}'><img alt='{_e(caption)}' src='{uri}'>"
            f"<figcaption>{_e(caption)}</figcaption></figure>")


def report_html(doc: Mapping[str, Any], traces: Mapping[str, Mapping[str, Mapping[str, Any]]]) -> str:
    """The page (module docstring) of the suite document ``doc``; ``traces[label][task]``: the
    envelope of each cell that ran (a missing one is drawn as "no trace"). A kind's trace figure shows
    its ``score[label]["worst_task"]`` (none when that is null: nothing of it finished)."""
    names = [t["name"] for t in doc["tasks"]]
    figs = [_figure("score", png_data_uri(score_figure(doc)),
                    "Each kind's count of physically unacceptable tasks against its geo-mean rms/pd over the "
                    "acceptable ones (the dashed line: pd). Hollow: not ranked."),
            _figure("heatmap", png_data_uri(heatmap_figure(doc)),
                    "rms_error / pd's rms_error of each kind on each task; crossed cells are physically "
                    "unacceptable (their precision is not a score).")]
    for k in _order(doc):
        t = doc["score"][k].get("worst_task")
        if t is None:
            continue
        per = {label: traces.get(label, {}).get(t, {}) for label in (doc["baseline"], k)}
        figs.append(_figure(f"worst_{k}", png_data_uri(worst_figure(doc, k, t, per)),
                            f"{k}: its worst task, {t} (a physically unacceptable one first, else its largest "
                            f"rms/pd), with pd's run of the same task in grey; min/max per bin of the traces."))
    timing = doc.get("timing", {})
    load = timing.get("load_average")
    status = doc.get("status", "ok")
    head = (f"<h1>actuator-bench suite {_e(doc['version'])}</h1>"
            f"<p>{len(names)} tasks in {len(doc.get('categories', []))} categories, {len(doc['results'])} kinds; "
            f"status <b class='{'bad' if status != 'ok' else ''}'>{_e(status)}</b>"
            + ("" if doc.get("complete", True) else " (a subset of the suite's tasks: not comparable with a full suite)")
            + f". Wall time {_fmt(timing.get('wall_s'))} s, CPU {_fmt(timing.get('cpu_s'))} s on "
            f"{_e(timing.get('cpus'))} CPUs ({_e(timing.get('executor'))})"
            + (f", load average {', '.join(f'{x:.2f}' for x in load)}" if load else "") + ".</p>"
            "<p class=note><b>Physically acceptable</b> is the judge's verdict (bounded, no sustained hunting, "
            "chatter or growth; see docs/judge.md), <i>not</i> a grade of precision: a kind that is acceptable "
            "everywhere may still track badly, and its precision (rms_error / pd's) is only scored over the "
            "tasks where it is acceptable. " + _e(doc.get("ranking_rule", "")) + ".</p>")
    body = (head + "<h2>Ranking</h2>" + _ranking_table(doc) + "".join(figs[:1])
            + "<h2>Per task</h2>" + "".join(figs[1:2]) + _results_table(doc)
            + "<h2>The worst task of each kind</h2>" + "".join(figs[2:])
            + "<h2>Tasks</h2>" + _tasks_table(doc))
    return ("<!DOCTYPE html>\n<html lang=en><head><meta charset='utf-8'>"
            f"<title>actuator-bench suite {_e(doc['version'])}</title><style>{_CSS}</style></head>"
            f"<body>{body}</body></html>\n")


# ------------------------------------------------------------------------------------------------ Markdown

#: the lines between which ``scripts/suite_table.py --write`` replaces the tables of docs/suite.md
MARKDOWN_BEGIN = "<!-- suite-table:begin (scripts/suite_table.py writes what follows, up to the end marker) -->"
MARKDOWN_END = "<!-- suite-table:end -->"


def markdown_tables(doc: Mapping[str, Any]) -> str:
    """The scorecard of ``doc`` (suite.json's content) as Markdown: the ranking (the unacceptable count
    beside the geo-mean, never merged), every cell's rms/pd (a physically unacceptable one marked
    ``✗``, a cut one ``cut``), and the timing with the machine's CPUs and load."""
    n = len(doc["tasks"])
    lines = [f"Suite {doc['version']}, {n} tasks in {len(doc['categories'])} categories, status {doc['status']}"
             + ("" if doc.get("complete") else " (a subset of the tasks)") + ".", "",
             "| rank | kind | physically unacceptable in | geo-mean rms/pd over the acceptable tasks | unacceptable tasks |",
             "|---:|---|---:|---:|---|"]
    for i, k in enumerate(doc["ranking"]):
        s = doc["score"][k]
        lines.append(f"| {i + 1} | `{k}` | {s['unacceptable']} of {n} | {_fmt(s['geo_mean_rms_vs_pd'])} | "
                     f"{', '.join(s['unacceptable_tasks']) or '-'} |")
    for k, why in doc["not_ranked"].items():
        lines.append(f"| - | `{k}` | not ranked: {why} | | |")
    tasks = [t["name"] for t in doc["tasks"]]
    lines += ["", "rms_error / pd's rms_error per task (✗: physically unacceptable, its number is no score):", "",
              "| kind | " + " | ".join(tasks) + " |", "|---|" + "---:|" * len(tasks)]
    for k in _order(doc):
        cells = []
        for t in tasks:
            c = doc["results"][k][t]
            state = _cell_state(c)
            cells.append("cut" if state == "cut" else _fmt(c.get("rms_vs_pd"), 2) + (" ✗" if state == "unacceptable" else ""))
        lines.append(f"| `{k}` | " + " | ".join(cells) + " |")
    lines += ["", "The tasks (`actuator-bench run BASE --set ... --set controller.kind=K` reproduces a cell: "
              "suite.json's `tasks[].command`):", "", "| task | category | base | what it tests |", "|---|---|---|---|"]
    lines += [f"| `{t['name']}` | {t['category']} | {t['scenario']} | {t['description']} |" for t in doc["tasks"]]
    tm = doc.get("timing", {})
    load = tm.get("load_average")
    at_end = f", load average (1, 5, 15 min) at the end {', '.join(f'{x:.1f}' for x in load)}" if load else ""
    lines += ["", f"Wall time {_fmt(tm.get('wall_s'), 4)} s, CPU time {_fmt(tm.get('cpu_s'), 4)} s, {tm.get('cpus')} CPUs, "
              f"executor {tm.get('executor')}{at_end}."]
    return "\n".join(lines)


def replace_markdown_block(page: str, block: str) -> str:
    """``page`` with the text between :data:`MARKDOWN_BEGIN` and :data:`MARKDOWN_END` replaced by ``block``
    (ValueError when the markers are missing)."""
    i, j = page.find(MARKDOWN_BEGIN), page.find(MARKDOWN_END)
    if i < 0 or j < i:
        raise ValueError(f"no {MARKDOWN_BEGIN!r} ... {MARKDOWN_END!r} block in the page")
    return page[:i + len(MARKDOWN_BEGIN)] + "\n\n" + block.strip("\n") + "\n\n" + page[j:]
