"""The shipped Foxglove layout: current with its generator (Foxglove's own layout classes), and
reading only channels and fields the scene writes, in every recording and live view."""

from __future__ import annotations

import json
import re
from typing import Any

from runtime.scene import OWN_SCHEMAS, SCENE_SCHEMAS
from viewer.layout import LAYOUT_PATH, STOCK, render


def strings(node: Any) -> list[str]:
    if isinstance(node, dict):
        return [s for v in node.values() for s in strings(v)] + [k for k in node if isinstance(k, str)]
    if isinstance(node, list):
        return [s for v in node for s in strings(v)]
    return [node] if isinstance(node, str) else []


def test_the_shipped_layout_is_current() -> None:
    assert LAYOUT_PATH.read_text() == render(), "regenerate it: python -m viewer.layout --write"


def test_every_path_is_a_scene_channel_and_field() -> None:
    layout = json.loads(LAYOUT_PATH.read_text())
    assert layout["version"] == 1
    paths = [s for s in strings(layout) if s.startswith("/scene/")]
    panels = [s for s in strings(layout) if s in ("ThreeDee", "Plot", "StateTransitions", "RawMessages")]
    assert sorted(set(panels)) == ["Plot", "RawMessages", "StateTransitions", "ThreeDee"]
    for path in paths:
        topic, _, rest = re.match(r"(/scene/[a-z]+)(\{[^}]*\})?\.?(.*)", path).group(1, 2, 3)  # type: ignore[union-attr]
        assert topic in SCENE_SCHEMAS, path
        name = SCENE_SCHEMAS[topic]
        if not rest:
            continue
        schema = OWN_SCHEMAS[name]  # plots read our own channels' fields
        head, _, tail = rest.partition(".")
        assert head in schema["properties"], path
        if tail:
            assert head == "pick" and tail in STOCK, path
