"""The Foxglove layout that ships with the live view (``config/foxglove_layout.json``), made from the channel names.

    python -m fuzzy_irl_ros.liveview.layout --out config/foxglove_layout.json

Panels: the 3D scene (fixed frame ``field``, seen from above at an angle), ω's image, ‖Δμ‖ and the
dissimilarity against the iteration, the iteration against time, the run's phase as an indicator and its
status as raw JSON, and the Teleop panel preconfigured on the live view's client-publish topic.

The file is in the format the app's *Import from file…* reads and *Export to file…* writes (``configById``
and a ``layout`` tree of panel ids), the format of the Foxglove SDK's own example layouts. Each panel's
configuration is made with the SDK's typed layout classes (``foxglove.layouts``), so its keys are the app's.
``test/liveview/test_layout.py`` checks that the committed file is this module's output.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import foxglove.layouts as fl

from . import channels as ch

__all__ = ["TELEOP_BUTTONS", "layout", "topics_of"]

#: the Teleop panel's buttons: (field, value); within the live view's default limits (0.5 m/s, 4 rad/s)
TELEOP_BUTTONS = {"up": ("linear-x", 0.3), "down": ("linear-x", -0.3), "left": ("angular-z", 1.5),
                  "right": ("angular-z", -1.5), "stop": ("linear-x", 0.0)}
TELEOP_RATE_HZ = 10.0  # well above the simulator's 2 Hz command timeout

PHASE_COLORS = {"waiting_for_demonstrations": "#9e9e9e", "learning": "#2196f3", "matched": "#4caf50",
                "failed": "#f44336", "canceled": "#ff9800"}


def _config(model) -> dict:
    return json.loads(model.to_json())


def _panels() -> dict:
    three_d = fl.ThreeDeeConfig(
        follow_tf=ch.FIELD_FRAME, follow_mode="follow-none",
        camera_state=fl.ThreeDeeCameraState(distance=3.2, perspective=True, phi=35.0, theta_offset=0.0,
                                            target=(0.0, 0.0, 0.0), target_offset=(0.0, 0.0, 0.0),
                                            target_orientation=(0.0, 0.0, 0.0, 1.0), fovy=45.0, near=0.01,
                                            far=100.0),
        topics={ch.SCENE: fl.BaseRendererSceneUpdateTopicSettings(visible=True)},
        layers={"grid": fl.BaseRendererGridLayerSettings(instance_id="grid", frame_id=ch.FIELD_FRAME, size=4.0,
                                                         divisions=20, line_width=0.5, color="#ffffff20",
                                                         position=(0.0, 0.0, -0.012), rotation=(0.0, 0.0, 0.0))})
    image = fl.ImageConfig(image_mode=fl.ImageModeConfig(image_topic=ch.OMEGA_IMAGE))
    by_iteration = fl.PlotConfig(
        paths=[fl.PlotSeries(value=f"{ch.ITERATIONS}.delta_mu_norm", label="‖Δμ‖", enabled=True,
                             timestamp_method="receiveTime"),
               fl.PlotSeries(value=f"{ch.ITERATIONS}.dissimilarity", label="dissimilarity (eq. 11)", enabled=True,
                             timestamp_method="receiveTime")],
        x_axis_val="custom", x_axis_path=fl.PlotXAxisPath(value=f"{ch.ITERATIONS}.iteration", enabled=True),
        x_axis_label="iteration", show_legend=True)
    over_time = fl.PlotConfig(
        paths=[fl.PlotSeries(value=f"{ch.RUN}.iteration", label="iteration", enabled=True,
                             timestamp_method="receiveTime")],
        x_axis_val="timestamp", show_legend=True)
    phase = fl.IndicatorConfig(
        path=f"{ch.RUN}.phase", style="background", fallback_color="#9e9e9e", fallback_label="no run yet",
        rules=[fl.IndicatorRule(raw_value=p, operator="=", color=c, label=p) for p, c in PHASE_COLORS.items()])
    run = fl.RawMessagesConfig(topic_path=ch.RUN, expansion="all")

    def button(key):
        f, v = TELEOP_BUTTONS[key]
        return fl.TeleopButton(field=f, value=v)

    teleop = fl.TeleopConfig(topic=ch.TELEOP, publish_rate=TELEOP_RATE_HZ, up_button=button("up"),
                             down_button=button("down"), left_button=button("left"),
                             right_button=button("right"), stop_button=button("stop"),
                             auto_send_stop_on_release=True)
    return {"3D!scene": three_d, "Image!omega": image, "Plot!delta_mu": by_iteration, "Plot!iteration": over_time,
            "Indicator!phase": phase, "RawMessages!run": run, "Teleop!drive": teleop}


def _split(first, second, direction: str, percent: float | None = None) -> dict:
    node = {"first": first, "second": second, "direction": direction}
    if percent is not None:
        node["splitPercentage"] = percent
    return node


def layout() -> dict:
    """The layout file's content."""
    tree = _split(
        "3D!scene",
        _split("Image!omega",
               _split(_split("Plot!delta_mu", "Plot!iteration", "column", 60),
                      _split(_split("Indicator!phase", "RawMessages!run", "column", 25), "Teleop!drive", "row", 55),
                      "column", 55),
               "column", 30),
        "row", 55)
    return {"configById": {pid: _config(cfg) for pid, cfg in _panels().items()}, "globalVariables": {},
            "userNodes": {}, "playbackConfig": {"speed": 1}, "layout": tree}


def topics_of(doc: dict) -> set[str]:
    """Every topic a layout's panels name (the part of a message path before its first field)."""
    found = set()

    def walk(v):
        if isinstance(v, dict):
            for key, x in v.items():
                if key in ("topic", "imageTopic", "topicPath", "path", "value") and isinstance(x, str) and \
                        x.startswith("/"):
                    found.add("/" + x[1:].split(".", 1)[0])
                elif key == "topics" and isinstance(x, dict):
                    found.update(x)
                walk(x)
        elif isinstance(v, list):
            for x in v:
                walk(x)

    walk(doc["configById"])
    return found


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m fuzzy_irl_ros.liveview.layout", description=__doc__.split("\n")[0])
    p.add_argument("--out", default="-", help="file to write (default: standard output)")
    args = p.parse_args(argv)
    text = json.dumps(layout(), indent=2, ensure_ascii=False) + "\n"
    if args.out == "-":
        sys.stdout.write(text)
    else:
        Path(args.out).write_text(text)
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
