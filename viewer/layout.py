"""The Foxglove layout shipped in ``docs/foxglove/blockcopy-layout.json``, built with the
``foxglove-sdk``'s own layout classes (``foxglove.layouts``), so the file is one Foxglove reads.

It uses only the scene channels (:mod:`runtime.scene`), whose topics are the same in every
recording and live view: a 3D panel of ``/scene/update`` in the ``screen`` frame, a plot of the
prediction (the predicted candidate's probability, the four stock pieces' pick probabilities,
and the gaze's distance to the predicted candidate on the right axis), a state transitions panel
of ``/scene/events`` (the game's events and the launcher's), a raw messages panel of
``/scene/intent``, and buttons for the live view's pause, resume and annotate services.

``python -m viewer.layout --write`` regenerates the file; a test checks it is current.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import foxglove.layouts as fl

from runtime.scene import SCENE_EVENTS_TOPIC, SCENE_INTENT_TOPIC, SCENE_UPDATE_TOPIC

LAYOUT_PATH = Path(__file__).resolve().parents[1] / "docs" / "foxglove" / "blockcopy-layout.json"
#: The four stock pieces (``stock/0`` .. ``stock/3``), as the plot names them.
STOCK = [f"stock_{i}" for i in range(4)]
STOCK_COLOURS = ["#444444", "#5959bf", "#bf5959", "#59a659"]  # runtime.scene.BLOCK_COLOURS


def _service_button(
    service: str, text: str, colour: str, payload: str = '{"text": ""}'
) -> fl.ServiceCallPanel:
    return fl.ServiceCallPanel(
        title=text,
        config=fl.ServiceCallConfig(
            service_name=service,
            request_payload=payload,
            button_text=text,
            button_color=colour,
            layout="horizontal",
            timeout_seconds=15,
        ),
    )


def blockcopy_layout() -> fl.Layout:
    scene = fl.ThreeDeePanel(
        title="the screen: pieces, cells, tip, gaze, prediction",
        config=fl.ThreeDeeConfig(
            follow_tf="screen",
            # the frame transforms (/scene/transforms) are read without a topic entry
            topics={SCENE_UPDATE_TOPIC: fl.BaseRendererSceneUpdateTopicSettings(visible=True)},
        ),
    )
    series = [
        fl.PlotSeries(value=f"{SCENE_INTENT_TOPIC}.probability", label="predicted (p)", color="#ffd900"),
        *(
            fl.PlotSeries(value=f"{SCENE_INTENT_TOPIC}.pick.{s}", label=f"pick {s}", color=c, line_size=1)
            for s, c in zip(STOCK, STOCK_COLOURS, strict=True)
        ),
        fl.PlotSeries(
            value=f"{SCENE_INTENT_TOPIC}.gaze_distance_mm",
            label="gaze to predicted (mm)",
            color="#ff3030",
            use_right_y_axis=True,
        ),
    ]
    plot = fl.PlotPanel(
        title="prediction: probabilities and gaze distance",
        config=fl.PlotConfig(
            paths=series,
            min_y_value=0,
            max_y_value=1,
            show_legend=True,
            y_axis_label="probability",
            right_y_axis=fl.PlotRightAxis(label="gaze to predicted (mm)", min=0, max=600),
        ),
    )
    events = fl.StateTransitionsPanel(
        title="events: game and launcher",
        config=fl.StateTransitionsConfig(
            paths=[
                fl.StateTransitionsSeries(value=f'{SCENE_EVENTS_TOPIC}{{source=="game"}}.kind', label="game"),
                fl.StateTransitionsSeries(
                    value=f'{SCENE_EVENTS_TOPIC}{{source=="launcher"}}.kind', label="launcher"
                ),
            ],
            show_points=True,
        ),
    )
    raw = fl.RawMessagesPanel(
        title="the prediction", config=fl.RawMessagesConfig(topic_path=SCENE_INTENT_TOPIC)
    )
    controls = fl.SplitContainer(
        direction="row",
        items=[
            fl.SplitItem(content=_service_button("/blockcopy/pause", "pause", "#d08000")),
            fl.SplitItem(content=_service_button("/blockcopy/resume", "resume", "#2a8a2a")),
            fl.SplitItem(
                content=_service_button(
                    "/blockcopy/annotate", "annotate", "#3060c0", '{"text": "write the note here"}'
                )
            ),
        ],
    )
    return fl.Layout(
        content=fl.SplitContainer(
            direction="row",
            items=[
                fl.SplitItem(
                    proportion=3,
                    content=fl.SplitContainer(
                        direction="column",
                        items=[
                            fl.SplitItem(proportion=3, content=scene),
                            fl.SplitItem(proportion=2, content=plot),
                        ],
                    ),
                ),
                fl.SplitItem(
                    proportion=2,
                    content=fl.SplitContainer(
                        direction="column",
                        items=[
                            fl.SplitItem(proportion=2, content=events),
                            fl.SplitItem(proportion=3, content=raw),
                            fl.SplitItem(proportion=1, content=controls),
                        ],
                    ),
                ),
            ],
        )
    )


def render() -> str:
    """The layout file's text: the SDK's JSON, indented."""
    return json.dumps(json.loads(blockcopy_layout().to_json()), indent=2) + "\n"


if __name__ == "__main__":
    if sys.argv[1:] == ["--write"]:
        LAYOUT_PATH.parent.mkdir(parents=True, exist_ok=True)
        LAYOUT_PATH.write_text(render())
    else:
        sys.stdout.write(render())
