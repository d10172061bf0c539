"""YAML in and out: the safe loader and dumper every scenario, ``--set`` value and ``--nominal`` file goes through.

The loader (:class:`Loader`) constructs no Python objects: a tag that would (``!!python/...``,
``!!timestamp``, ``!!binary``, ``!!set``, ...) is refused in one line, as are a duplicate key, a
recursive alias, an alias bomb (more than :data:`MAX_YAML_NODES` nodes once expanded), nesting the
parser cannot hold, integers of more than 4300 digits, NUL and lone surrogates in a string; a plain
date is a string, ``1e4`` a float (YAML 1.2 style). :class:`Dumper` writes what it reads back.
A scenario file is at most :data:`MAX_SCENARIO_BYTES` long.

Example
-------
>>> yaml_load("{duration: 1e-3, day: 2026-12-23}")
{'duration': 0.001, 'day': '2026-12-23'}
"""

from __future__ import annotations

import dataclasses
import functools
import re
from collections.abc import Callable
from typing import Any

import yaml

from ..errors import ScenarioError

__all__ = ["MAX_SCENARIO_BYTES", "MAX_YAML_NODES", "YAMLInputError", "Loader", "Dumper", "parse_yaml", "yaml_load",
           "yaml_text", "refuse_bad_text", "dump_section"]

#: largest scenario file read [bytes]; a scenario is a few kB, anything this big is not one
MAX_SCENARIO_BYTES = 1 << 20
#: largest number of YAML nodes a document may expand to once aliases are resolved (a scenario has
#: about 100; the cap stops an "alias bomb" before anything walks or copies the expanded structure)
MAX_YAML_NODES = 100_000



class YAMLInputError(yaml.YAMLError):
    """Text that is not a YAML document this loader accepts: the key it concerns (a dotted path,
    or None for the whole text), what is allowed (one line, with the line number) and, when it
    names one, the offending value."""

    def __init__(self, expected: str, key: str | None = None, value: Any = None) -> None:
        super().__init__(expected)
        self.expected = expected
        self.key = key
        self.value = value


class Loader(yaml.SafeLoader):
    """YAML safe loader (no tags that construct Python objects) that also reads ``1e4`` and
    ``1.0e-5`` as floats (YAML 1.2 style), and refuses a duplicate key in a mapping at any depth,
    a recursive alias and a document that expands to more than :data:`MAX_YAML_NODES` nodes.

    >>> yaml.load("a:\\n  b: 1\\n  b: 2", Loader=Loader)
    Traceback (most recent call last):
    ...
    actuator_bench.config.yamlio.YAMLInputError: each key once in a mapping (line 3 repeats the key of line 2)
    """

    def construct_document(self, node: yaml.Node) -> Any:
        self._check_tree(node)
        return super().construct_document(node)

    def _check_tree(self, root: yaml.Node) -> None:
        """Walk the composed document once: duplicate keys (named by their dotted path), recursion
        through aliases, and the expanded size (aliased nodes counted once per use)."""
        sizes: dict[int, int] = {}
        active: set[int] = set()

        def visit(node: yaml.Node, path: str) -> int:
            nid = id(node)
            if nid in sizes:
                return sizes[nid]
            if nid in active:
                raise YAMLInputError(f"no recursive alias (line {node.start_mark.line + 1} refers to a node that contains it)",
                                     path or None)
            active.add(nid)
            size = 1
            if isinstance(node, yaml.MappingNode):
                seen: dict[Any, int] = {}
                for key_node, value_node in node.value:
                    if key_node.tag == "tag:yaml.org,2002:merge":
                        size += visit(value_node, path)
                        continue
                    key: Any = key_node.value if isinstance(key_node, yaml.ScalarNode) else None
                    if isinstance(key_node, yaml.ScalarNode):
                        key = self.construct_object(key_node, deep=True)
                    kpath = f"{path}.{key}" if path else str(key)
                    if key is not None and isinstance(key, (str, int, float, bool)):
                        if key in seen:
                            raise YAMLInputError(f"each key once in a mapping (line {key_node.start_mark.line + 1} "
                                                 f"repeats the key of line {seen[key]})", kpath,
                                                 value_node.value if isinstance(value_node, yaml.ScalarNode) else None)
                        seen[key] = key_node.start_mark.line + 1
                    size += visit(key_node, kpath) + visit(value_node, kpath)
            elif isinstance(node, yaml.SequenceNode):
                for i, item in enumerate(node.value):
                    size += visit(item, f"{path}[{i}]")
            active.discard(nid)
            if size > MAX_YAML_NODES:
                raise YAMLInputError(f"at most {MAX_YAML_NODES} YAML nodes once aliases are expanded (line "
                                     f"{node.start_mark.line + 1} expands to more: an alias bomb?)", path or None)
            sizes[nid] = size
            return size

        visit(root, "")


#: YAML 1.1 tags whose SafeLoader constructors build Python objects no scenario value is (dates and
#: times, bytes, sets, ordered pairs): refused in one line rather than passed on as a strange type
_OBJECT_TAGS = ("timestamp", "binary", "set", "omap", "pairs")


def _refuse_object_tag(loader: yaml.SafeLoader, node: yaml.Node) -> Any:
    tag = str(node.tag).replace("tag:yaml.org,2002:", "!!")
    raise YAMLInputError(f"YAML without the tag {tag} (line {node.start_mark.line + 1}: a scenario value is a number, "
                         "a string, true/false, null, a list or a mapping)",
                         value=node.value if isinstance(node, yaml.ScalarNode) else None)


for _tag in _OBJECT_TAGS:
    Loader.add_constructor(f"tag:yaml.org,2002:{_tag}", _refuse_object_tag)
# YAML 1.2 style (as for floats below): a date or time written plainly, 2026-12-23 or
# 2001-12-14t21:59:43.10-05:00, is a string, not a datetime (an explicit !!timestamp is refused above)
Loader.yaml_implicit_resolvers = {first: [(tag, rx) for tag, rx in resolvers if tag != "tag:yaml.org,2002:timestamp"]
                                   for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()}

_FLOAT_RE = re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
    |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
    |\.[0-9_]+(?:[eE][-+][0-9]+)?
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$""", re.X)
Loader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_RE, list("-+0123456789."))


class Dumper(yaml.SafeDumper):
    """Safe dumper that knows the loader's extra float form, so it quotes a string such as '1e4'
    (which :class:`Loader` would read back as a float)."""


Dumper.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_RE, list("-+0123456789."))


def _yaml_refusal(exc: BaseException) -> YAMLInputError:
    """The one-line refusal of text the loader did not accept (PyYAML's messages span several lines)."""
    if isinstance(exc, YAMLInputError):
        return exc
    if isinstance(exc, RecursionError):
        return YAMLInputError("valid YAML nested less deeply (the parser's recursion limit was reached)")
    if isinstance(exc, yaml.constructor.ConstructorError) and "constructor for the tag" in str(exc.problem):
        mark = exc.problem_mark
        tag = str(exc.problem).split("tag", 1)[1].strip(" '").replace("tag:yaml.org,2002:", "!!")
        return YAMLInputError(f"YAML without tags ({tag} at line {mark.line + 1 if mark else '?'}: the safe loader "
                              "constructs no Python objects)")
    if isinstance(exc, yaml.YAMLError):
        mark = getattr(exc, "problem_mark", None)
        problem = " ".join(str(getattr(exc, "problem", "") or exc).split())
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        return YAMLInputError(f"valid YAML ({problem}{where})")
    if isinstance(exc, ValueError) and "integer string conversion" in str(exc):
        return YAMLInputError("valid YAML with integers of at most 4300 digits")
    if isinstance(exc, (KeyError, TypeError, AttributeError, IndexError)):
        return YAMLInputError(f"valid YAML (a tagged value its tag cannot read: {type(exc).__name__} "
                              f"{' '.join(str(exc).split())})")
    return YAMLInputError(f"valid YAML ({type(exc).__name__}: {' '.join(str(exc).split())})")


def _unshared(obj: Any) -> Any:
    """A copy of a parsed document in which no two places share a dict or list (YAML aliases do):
    an override of one use must not change another. Size bounded by :data:`MAX_YAML_NODES`."""
    if isinstance(obj, dict):
        return {k: _unshared(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_unshared(v) for v in obj]
    return obj


def refuse_bad_text(data: Any, path: str) -> None:
    """Refuse strings no file name, terminal or YAML dump can carry: NUL and lone surrogates."""
    stack: list[tuple[Any, str]] = [(data, path)]
    while stack:
        obj, where = stack.pop()
        if isinstance(obj, str):
            if "\x00" in obj or any("\ud800" <= ch <= "\udfff" for ch in obj):
                raise ScenarioError(where or "scenario", obj, "text without NUL characters or lone surrogates")
        elif isinstance(obj, dict):
            for k, v in obj.items():
                kp = f"{where}.{k}" if where else str(k)
                stack.append((k, kp))
                stack.append((v, kp))
        elif isinstance(obj, list):
            stack.extend((v, f"{where}[{i}]") for i, v in enumerate(obj))


#: longest text whose parse is kept for the next identical text [characters]: a scenario is a few kB
_CACHED_TEXT = 1 << 16


@functools.lru_cache(maxsize=128)
def _parsed(text: str) -> Any:
    """:class:`Loader`'s document of ``text``, kept for the next identical text (a built-in scenario is read
    once per run, sweep variant, task...): never handed out itself, only as a copy (:func:`parse_yaml`);
    a refusal is not kept, it is raised again."""
    return yaml.load(text, Loader=Loader)  # noqa: S506 - a SafeLoader subclass


def parse_yaml(text: str) -> Any:
    """Parse with :class:`Loader`; every refusal is a :class:`YAMLInputError` with a one-line reason."""
    try:
        data = _parsed(text) if len(text) <= _CACHED_TEXT else yaml.load(text, Loader=Loader)  # noqa: S506
    except (yaml.YAMLError, ValueError, RecursionError, OverflowError, KeyError, TypeError, AttributeError,
            IndexError) as exc:   # the last four: a standard tag on a value it cannot read (!!bool maybe)
        raise _yaml_refusal(exc) from None
    return _unshared(data)


def yaml_load(text: str, key: str = "YAML") -> Any:
    """Parse YAML text with :class:`Loader`.

    Anything that is not an accepted YAML document (a syntax error, a tag, a duplicate key, an
    integer of more than 4300 digits, nesting too deep, an alias bomb, NUL or a lone surrogate in a
    string) raises :class:`ScenarioError` naming ``key``, with a one-line reason.

    >>> yaml_load("{duration: 1e-3}")
    {'duration': 0.001}
    >>> yaml_load("[1, 2", key="controller.kp")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    actuator_bench.errors.ScenarioError: controller.kp: expected valid YAML (expected ',' or ']', ...), got '[1, 2'
    """
    try:
        data = parse_yaml(text)
    except YAMLInputError as exc:
        shown = text if len(text) <= 80 else text[:60] + f"... ({len(text)} characters)"
        where = f"{key}.{exc.key}" if exc.key and key != "YAML" else exc.key or key
        raise ScenarioError(where, shown if exc.value is None else exc.value, exc.expected) from None
    refuse_bad_text(data, "" if key == "YAML" else key)
    return data



def yaml_text(value: Any) -> str:
    """``value`` as one line of YAML that :func:`yaml_load` reads back as the same value (a ``--set`` text)."""
    text = yaml.dump(value, Dumper=Dumper, default_flow_style=True, width=10_000, allow_unicode=True).strip()
    return text[:-3].strip() if text.endswith("...") else text



def dump_section(obj: Any, keep: Callable[[str], bool] = lambda key: True, indent: int = 0, prefix: str = "") -> str:
    """A section (a frozen dataclass, sub-sections nested) as YAML with the unit and meaning of each key as a comment.

    ``keep(key)`` (the dotted key) decides which keys and sub-sections are written. A float is written
    as its ``repr`` (it reads back as the same double); a list of sections as flow mappings.
    """
    lines: list[str] = []
    pad = "  " * indent
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        key = f"{prefix}{f.name}"
        if not keep(key):
            continue
        if dataclasses.is_dataclass(value):
            doc = (type(value).__doc__ or "").strip().splitlines()[0]
            lines.append(f"{pad}{f.name}:  # {doc}")
            lines.append(dump_section(value, keep, indent + 1, key + "."))
        elif isinstance(value, tuple) and value and dataclasses.is_dataclass(value[0]):
            lines.append(f"{pad}{f.name}:  # {f.metadata.get('doc', '')}")
            for item in value:
                text = yaml.safe_dump(dataclasses.asdict(item), default_flow_style=True, width=10_000, sort_keys=False)
                lines.append(f"{pad}  - {text.strip()}")
        else:
            text = yaml.dump(value, Dumper=Dumper, default_flow_style=True, width=10_000, sort_keys=False).strip()
            if text.endswith("\n..."):
                text = text[:-4].strip()
            if text.endswith("..."):
                text = text[:-3].strip()
            if isinstance(value, float):
                text = repr(value)
            unit = f.metadata.get("unit", "")
            comment = f.metadata.get("doc", "")
            unit_txt = f" [{unit}]" if unit and unit != "-" else ""
            lines.append(f"{pad}{f.name}: {text}  #{unit_txt} {comment}".rstrip())
    return "\n".join(lines) + ("\n" if indent == 0 else "")
