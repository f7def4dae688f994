"""Composing YAML with bounds: whatever a config file holds, reading it takes well under a second.

PyYAML's composer recurses once per level of nesting (20,000 levels exhaust Python's stack), a
recursive alias makes any walk of the tree endless, and aliases are shared nodes that every walk
expands: nine levels of nine aliases each are 387 million values from a 300-byte file. Here the
parser's events (libyaml's when it is installed; it is ~40 times faster) are composed into the same
node tree without recursion, and the composition stops at the first event that nests deeper than
:data:`MAX_DEPTH`, makes the tree expand to more than :data:`MAX_VALUES` values counting every
alias in full, or names an anchor still being defined.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

import yaml
from yaml.events import (
    AliasEvent,
    CollectionEndEvent,
    CollectionStartEvent,
    DocumentStartEvent,
    Event,
    MappingStartEvent,
    ScalarEvent,
    StreamEndEvent,
)
from yaml.nodes import CollectionNode, MappingNode, Node, ScalarNode, SequenceNode

#: Levels of nesting a config may have (the session config's deepest key is 5 levels down).
MAX_DEPTH = 32
#: Values (scalars, lists and mappings) a config may expand to, aliases counted in full.
MAX_VALUES = 10_000

_Loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_EARLIER = "an alias of an anchor completed before it"
#: What YAML 1.1 does not allow in a stream (control characters, lone surrogates, U+FFFE/U+FFFF).
_NOT_PRINTABLE = re.compile("[^\t\n\r\x20-\x7e\x85\xa0-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")


class YamlBoundsError(yaml.MarkedYAMLError):
    """A YAML document over a bound, or with an alias that cannot be expanded.

    ``problem`` says what, ``allowed`` what the bound is (``None``: no bound, e.g. a recursive alias).
    """

    def __init__(self, problem: str, mark: Any, allowed: str | None = None):
        super().__init__(problem=problem, problem_mark=mark)
        self.allowed = allowed


@dataclass
class _Open:
    """A sequence or mapping whose end event has not come yet."""

    node: CollectionNode
    anchor: str | None
    values: int = 1  # this node and everything under it, aliases expanded
    height: int = 1  # levels of nesting from this node down, aliases expanded
    key: Node | None = None  # a mapping's key waiting for its value


@dataclass(frozen=True)
class _Size:
    values: int
    height: int


def _start(event: Any) -> Any:
    """Where an event starts (a pure-Python or a libyaml mark: the same fields, not the same type)."""
    return event.start_mark


def _end(event: Any) -> Any:
    return event.end_mark


class _Composer:
    def __init__(self, text: str):
        self.loader = _Loader(text)
        self.stack: list[_Open] = []
        self.anchors: dict[str, tuple[Node, _Size | None]] = {}  # None: still being defined
        self.values = 0
        self.root: Node | None = None

    def compose(self) -> Node | None:
        try:
            documents = 0
            while True:
                event = self.loader.get_event()
                if isinstance(event, StreamEndEvent):
                    return self.root
                if isinstance(event, DocumentStartEvent):
                    documents += 1
                    if documents > 1:
                        raise YamlBoundsError("more than one document", _start(event), "one document")
                self.feed(event)
        finally:
            self.loader.dispose()

    def feed(self, event: Event) -> None:
        if isinstance(event, ScalarEvent):
            tag = event.tag
            if tag is None or tag == "!":
                tag = self.loader.resolve(ScalarNode, event.value, event.implicit)
            node = ScalarNode(tag, event.value, _start(event), _end(event), style=event.style)
            self.define(event, node, _Size(1, 0))
            self.attach(node, _Size(1, 0), event)
        elif isinstance(event, CollectionStartEvent):
            self.open(event)
        elif isinstance(event, CollectionEndEvent):
            self.close(event)
        elif isinstance(event, AliasEvent):
            found = self.anchors.get(event.anchor or "")
            if found is None:
                raise YamlBoundsError(f"alias *{event.anchor} names no anchor", _start(event), _EARLIER)
            target, size = found
            if size is None:
                raise YamlBoundsError(
                    f"alias *{event.anchor} is inside its own anchor", _start(event), _EARLIER
                )
            self.attach(target, size, event)

    def open(self, event: CollectionStartEvent) -> None:
        is_map = isinstance(event, MappingStartEvent)
        kind: type[CollectionNode] = MappingNode if is_map else SequenceNode
        tag = event.tag
        if tag is None or tag == "!":
            tag = self.loader.resolve(kind, None, event.implicit)
        node = kind(tag, [], _start(event), None, flow_style=event.flow_style)
        self.count(1, len(self.stack) + 1, event)
        self.define(event, node, None)
        self.stack.append(_Open(node, event.anchor))

    def close(self, event: Event) -> None:
        done = self.stack.pop()
        done.node.end_mark = _end(event)
        size = _Size(done.values, done.height)
        if done.anchor is not None:
            self.anchors[done.anchor] = (done.node, size)
        self.attach(done.node, size, event, counted=True)

    def define(self, event: Event, node: Node, size: _Size | None) -> None:
        anchor = getattr(event, "anchor", None)
        if anchor is None:
            return
        if anchor in self.anchors:
            raise YamlBoundsError(f"anchor &{anchor} given twice", _start(event), "each anchor once")
        self.anchors[anchor] = (node, size)

    def count(self, values: int, depth: int, event: Event) -> None:
        self.values += values
        if self.values > MAX_VALUES:
            raise YamlBoundsError(
                f"expands to more than {MAX_VALUES} values (aliases counted in full)",
                _start(event),
                f"at most {MAX_VALUES} values",
            )
        if depth > MAX_DEPTH:
            raise YamlBoundsError(f"nested {depth} levels deep", _start(event), f"at most {MAX_DEPTH} levels")

    def attach(self, node: Node, size: _Size, event: Event, counted: bool = False) -> None:
        """Put a finished ``node`` into the collection being built (or make it the root)."""
        if not counted:  # a collection was counted when it opened; its contents as they came
            self.count(size.values, len(self.stack) + size.height, event)
        if not self.stack:
            self.root = node
            return
        parent = self.stack[-1]
        parent.values += size.values
        parent.height = max(parent.height, size.height + 1)
        if isinstance(parent.node, SequenceNode):
            parent.node.value.append(node)
        elif parent.key is None:
            parent.key = node
        else:
            parent.node.value.append((parent.key, node))
            parent.key = None


def compose_bounded(text: str) -> Node | None:
    """The node tree of the one YAML document in ``text`` (``None`` for an empty stream).

    Raises :class:`YamlBoundsError` for a document over the bounds, and PyYAML's errors for text
    that is not YAML.
    """
    bad = _NOT_PRINTABLE.search(text)
    if bad is not None:
        at = bad.start()
        line = text.count("\n", 0, at)
        mark = yaml.Mark("<text>", at, line, at - (text.rfind("\n", 0, at) + 1), None, 0)
        raise YamlBoundsError(
            f"character U+{ord(bad.group()):04X} is not allowed in YAML", mark, "printable text"
        )
    return _Composer(text).compose()
