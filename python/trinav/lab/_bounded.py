"""YAML and JSON documents read within limits: nesting depth and, for YAML, the size a
document expands to once its aliases are resolved. The limits are checked while parsing, so
a hostile file (a billion laughs, ten thousand nested lists) is refused before it costs
time or memory. The file size limit is the caller's (:func:`trinav.lab.scenarios.load`).

YAML: the event stream of PyYAML's C parser (``yaml.CSafeLoader``; the pure-Python
``yaml.SafeLoader`` where PyYAML was built without libyaml) is turned into Python objects by
the small non-recursive builder below, with ``SafeLoader``'s own tag resolution and scalar
constructors. PyYAML's composer would first build a node per value (with two position marks
each: about 400 bytes a value, and the constructor then recurses once per level of nesting);
building from the events directly keeps only the result. A document reads as
``yaml.load(text, Loader=yaml.CSafeLoader)`` (``safe_load`` with libyaml's parser) reads it,
merge keys ``<<`` included, except that

* nesting deeper than `max_depth` lists and mappings is refused;
* a document that expands to more than `max_nodes` values (scalars, lists and mappings, an
  alias counted as a copy of what it names) is refused as soon as it gets there;
* an alias to a list or mapping that is still open (a self-containing structure) is refused;
* the collection tags ``!!set``, ``!!omap`` and ``!!pairs`` are refused (a scenario has no
  use for them), as are unknown tags (as ``safe_load`` does);
* an integer beyond Python's limit for converting decimal strings (4300 digits) reads as
  ``inf`` or ``-inf`` (its value as a float), where ``safe_load`` raises a plain ValueError;
  an explicit tag that does not fit its value (``!!float abc``) is a YAML error, not a
  ValueError.

JSON: ``json.loads`` (C), with the same depth limit and the same reading of huge integers.
"""

from __future__ import annotations

import importlib
import json
import math
from typing import Any

from .._validate import short
from ..errors import ScenarioError

__all__ = ["read_yaml", "read_json"]

_TAG = "tag:yaml.org,2002:"
_STR, _FLOAT, _INT, _MERGE, _VALUE = (_TAG + t for t in ("str", "float", "int", "merge", "value"))
_SEQ_TAGS = (None, "!", _TAG + "seq")
_MAP_TAGS = (None, "!", _TAG + "map")
#: Scalar tags and the SafeConstructor methods that build them.
_SCALARS = {
    _TAG + "null": "construct_yaml_null",
    _TAG + "bool": "construct_yaml_bool",
    _INT: "construct_yaml_int",
    _FLOAT: "construct_yaml_float",
    _STR: "construct_yaml_str",
    _TAG + "binary": "construct_yaml_binary",
    _TAG + "timestamp": "construct_yaml_timestamp",
}
#: Most places of a sexagesimal integer (``1:30:00``); older PyYAML has no such limit, and
#: each place multiplies an ever larger integer.
_BASE60_PLACES = 32


class _Frame:
    """A list or mapping being built."""

    __slots__ = ("value", "is_map", "anchor", "size", "key", "has_key", "merge_key", "merges")

    def __init__(self, value: Any, is_map: bool, anchor: str | None):
        self.value = value
        self.is_map = is_map
        self.anchor = anchor
        self.size = 1
        self.key: Any = None
        self.has_key = False
        self.merge_key = False
        self.merges: list[dict[Any, Any]] | None = None


def _yaml() -> Any:
    # Imported lazily (and untyped: PyYAML ships no stubs) so `import trinav` stays light.
    return importlib.import_module("yaml")


def read_yaml(text: str, max_depth: int, max_nodes: int) -> Any:
    """The Python value of the one YAML document in `text` (None for an empty stream).

    Raises :class:`~trinav.errors.ScenarioError` for a document beyond the limits and
    ``yaml.YAMLError`` for one that is not valid YAML (as ``yaml.safe_load``).
    """
    yaml = _yaml()
    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)(text)
    try:
        return _build(yaml, loader, max_depth, max_nodes)
    finally:
        loader.dispose()


def _build(yaml: Any, loader: Any, max_depth: int, max_nodes: int) -> Any:
    ev = yaml.events
    scalar_ev, alias_ev = ev.ScalarEvent, ev.AliasEvent
    seq_start, seq_end = ev.SequenceStartEvent, ev.SequenceEndEvent
    map_start, map_end = ev.MappingStartEvent, ev.MappingEndEvent
    doc_start, stream_end = ev.DocumentStartEvent, ev.StreamEndEvent
    error = yaml.constructor.ConstructorError
    implicit = type(loader).yaml_implicit_resolvers
    wildcard = list(implicit.get(None, []))
    resolvers = {k: list(v) + wildcard for k, v in implicit.items() if k is not None}
    safe = yaml.constructor.SafeConstructor

    def scalar(e: Any) -> tuple[Any, bool]:
        """The value of a scalar event, and whether it is a merge key ``<<``."""
        value, tag = e.value, e.tag
        if tag is None or tag == "!":
            tag = _STR
            if e.implicit[0]:
                for t, regexp in resolvers.get(value[:1], wildcard):
                    if regexp.match(value):
                        tag = t
                        break
            if tag == _STR:
                return value, False
            # The resolver matched, so these are well-formed: plain decimal forms convert
            # as SafeConstructor converts them.
            if tag == _FLOAT and "_" not in value and ":" not in value and value[-1] not in "fFnN":
                return float(value), False
            if tag == _INT and value.lstrip("+-")[:1] != "0":
                if "_" not in value and ":" not in value:
                    return _int(value), False
        if tag == _MERGE:
            return value, True
        if tag == _VALUE:  # '=' as a key: SafeConstructor makes it a string
            return value, False
        if tag not in _SCALARS:
            raise error(
                None,
                None,
                f"could not determine a constructor for the tag {short(tag)}",
                e.start_mark,
            )
        if tag == _INT and value.count(":") >= _BASE60_PLACES:
            raise error(
                None,
                None,
                f"a sexagesimal int with more than {_BASE60_PLACES} places",
                e.start_mark,
            )
        node = yaml.ScalarNode(tag, value, e.start_mark, e.end_mark, e.style)
        try:
            return getattr(safe, _SCALARS[tag])(loader, node), False
        except yaml.YAMLError:
            raise
        except ValueError:
            if tag == _INT and value.lstrip("+-").replace("_", "").isdigit():
                # Beyond the int-string limit: far beyond float range too.
                return (-math.inf if value.startswith("-") else math.inf), False
            raise error(None, None, f"{short(value)} is no {tag}", e.start_mark) from None
        except Exception as exc:  # e.g. !!bool maybe (a KeyError), !!float '' (an IndexError)
            raise error(
                None, None, f"{short(value)} is no {tag} ({short(exc)})", e.start_mark
            ) from None

    def refuse(what: str, e: Any) -> ScenarioError:
        m = e.start_mark
        return ScenarioError(f"YAML document {what} (line {m.line + 1}, column {m.column + 1})")

    anchors: dict[str, tuple[Any, int, Any]] = {}  # name -> (value, expanded size, mark)
    opened: set[str] = set()
    stack: list[_Frame] = []
    total = 0
    root: Any = None
    documents = 0
    get_event = loader.get_event
    while True:
        e = get_event()
        kind = type(e)
        merge_key = False
        if kind is scalar_ev:
            total += 1
            value, merge_key = scalar(e)
            size = 1
            anchor = e.anchor
        elif kind is seq_start or kind is map_start:
            total += 1
            if len(stack) >= max_depth:
                raise refuse(f"nests lists and mappings deeper than {max_depth} levels", e)
            is_map = kind is map_start
            if e.tag not in (_MAP_TAGS if is_map else _SEQ_TAGS):
                raise error(
                    None,
                    None,
                    f"the tag {short(e.tag)} is not supported in scenario files",
                    e.start_mark,
                )
            if e.anchor is not None:
                if e.anchor in anchors or e.anchor in opened:
                    raise error(
                        None, None, f"found duplicate anchor {short(e.anchor)}", e.start_mark
                    )
                opened.add(e.anchor)
            stack.append(_Frame({} if is_map else [], is_map, e.anchor))
            if total > max_nodes:
                raise refuse(f"holds more than {max_nodes} values", e)
            continue
        elif kind is seq_end or kind is map_end:
            frame = stack.pop()
            value, size, anchor = frame.value, frame.size, frame.anchor
            if frame.merges is not None:
                merged: dict[Any, Any] = {}
                for m in frame.merges:
                    merged.update(m)
                merged.update(value)
                value = merged
            if anchor is not None:
                opened.discard(anchor)
                anchors[anchor] = (value, size, e.start_mark)
                anchor = None
        elif kind is alias_ev:
            if e.anchor in opened:
                raise refuse(f"refers to {short(e.anchor)} inside itself (a recursive alias)", e)
            if e.anchor not in anchors:
                raise error(None, None, f"found undefined alias {short(e.anchor)}", e.start_mark)
            value, size, _ = anchors[e.anchor]
            total += size
            anchor = None
        elif kind is doc_start:
            documents += 1
            if documents > 1:
                raise error(None, None, "expected a single document in the stream", e.start_mark)
            continue
        elif kind is stream_end:
            return root
        else:  # stream start, document end
            continue
        if total > max_nodes:
            raise refuse(
                f"expands to more than {max_nodes} values (aliases counted at their expanded size)",
                e,
            )
        if anchor is not None:  # an anchored scalar
            if anchor in anchors or anchor in opened:
                raise error(None, None, f"found duplicate anchor {short(anchor)}", e.start_mark)
            anchors[anchor] = (value, 1, e.start_mark)
        if not stack:
            root = value
            continue
        parent = stack[-1]
        parent.size += size
        if not parent.is_map:
            if merge_key:
                raise error(None, None, "a merge key '<<' outside a mapping", e.start_mark)
            parent.value.append(value)
        elif not parent.has_key:
            try:
                hash(value)
            except TypeError:
                raise error(None, None, "found unhashable key", e.start_mark) from None
            parent.key, parent.has_key, parent.merge_key = value, True, merge_key
        else:
            parent.has_key = False
            if merge_key:
                raise error(None, None, "a merge key '<<' as a value", e.start_mark)
            if not parent.merge_key:
                parent.value[parent.key] = value
                continue
            # `<<: mapping` or `<<: [mapping, ...]`: entries the mapping's own keys override,
            # earlier mappings of a list overriding later ones (as SafeConstructor).
            if isinstance(value, dict):
                sources = [value]
            elif isinstance(value, list) and all(isinstance(v, dict) for v in value):
                sources = value[::-1]
            else:
                raise error(
                    None,
                    None,
                    "expected a mapping or list of mappings for merging, but found "
                    f"{type(value).__name__}",
                    e.start_mark,
                )
            parent.merges = (parent.merges or []) + sources


def _int(value: str) -> Any:
    try:
        return int(value)
    except ValueError:  # beyond the int-string limit: beyond float range too
        return -math.inf if value.startswith("-") else math.inf


def read_json(text: str, max_depth: int) -> Any:
    """The Python value of the JSON document `text` (NaN and Infinity accepted, as
    ``json.loads``). Raises :class:`~trinav.errors.ScenarioError` for nesting deeper than
    `max_depth` and ``json.JSONDecodeError`` for text that is not JSON."""
    too_deep = f"JSON document nests lists and objects deeper than {max_depth} levels"
    try:
        data = json.loads(text, parse_int=_int)
    except RecursionError:  # the C decoder checks the interpreter's recursion limit
        raise ScenarioError(too_deep) from None
    level = [data] if type(data) in _CONTAINERS else []
    depth = 0
    while level:  # level by level, no recursion: the depth is what is being checked
        depth += 1
        if depth > max_depth:
            raise ScenarioError(too_deep)
        level = [
            v
            for c in level
            for v in (c.values() if type(c) is dict else c)
            if type(v) in _CONTAINERS
        ]
    return data


_CONTAINERS = (dict, list)  # what json.loads makes
