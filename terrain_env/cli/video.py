"""``terrain-env video``: one episode rendered headless to MP4, with a terrain overlay."""

from __future__ import annotations

import argparse
from pathlib import Path

from terrain_env.cli._common import (
    ROBOTS,
    Outcome,
    add_command,
    add_controller,
    add_force,
    add_robot,
    add_seed,
    check_controller,
    check_paths,
    float_upto,
    int_upto,
    layout_name,
    layout_presets,
)
from terrain_env.utils.limits import MAX_RUN_S

COURSES = {"rover": "sarcevic2023", "quadruped": "fusion2025"}
MODULE = "terrain_env.experiments.video"

DESCRIPTION = f"""\
Render one episode of the robot headless (set MUJOCO_GL=egl or osmesa) to an MP4 file that
plays in real time, with the true and believed terrain, the speed and the reward overlaid.
The course defaults per robot: {', '.join(f'{r} {COURSES[r]}' for r in ROBOTS)}."""

EXAMPLES = (
    "MUJOCO_GL=egl terrain-env video --belief oracle --seconds 10 --out runs/video/rover.mp4",
    "MUJOCO_GL=egl terrain-env video --robot quadruped --belief "
    "classifier:runs/models/quad.safetensors --out runs/video/quad.mp4",
)


def mp4_path(text: str) -> str:
    if not text.lower().endswith(".mp4") or text.endswith(("/", "\\")):
        raise argparse.ArgumentTypeError(f"expected a file path ending in .mp4, got {text!r}")
    return text


def register(sub: argparse._SubParsersAction, parents: list) -> None:
    p = add_command(sub, "video", run, "render an episode to MP4 with a terrain overlay",
                    DESCRIPTION, EXAMPLES, parents)
    add_robot(p)
    add_controller(p)
    p.add_argument("--layout", type=layout_name, default=None, metavar="PRESET",
                   help="course preset (default: the robot's course, see above); one of "
                        + ", ".join(layout_presets()))
    p.add_argument("--belief", default="oracle",
                   help="one belief mode: none, uniform, oracle or classifier:PATH")
    add_seed(p, "episode seed (course order, textures, sensor noise)")
    p.add_argument("--seconds", type=float_upto(MAX_RUN_S), default=10.0,
                   help="simulated seconds to render (fewer if the episode ends)")
    p.add_argument("--out", type=mp4_path, default="runs/video.mp4", help="MP4 file to write")
    p.add_argument("--fps", type=float_upto(240.0), default=None,
                   help="frames per second (default: one frame per control step, 1/dt)")
    p.add_argument("--width", type=int_upto(4096), default=640, help="frame width (pixels)")
    p.add_argument("--height", type=int_upto(4096), default=480, help="frame height (pixels)")
    add_force(p)


def run(args: argparse.Namespace) -> Outcome:
    from terrain_env.utils.outputs import Output

    check_controller(args.controller)
    inputs = {"--controller": None if args.controller == "scripted" else args.controller,
              "--belief": args.belief.split(":", 1)[1]
              if args.belief.startswith("classifier:") else None}
    check_paths(args, [Output(args.out, "mp4")], inputs, record_beside=args.out)
    try:
        from terrain_env.experiments.video import render_video
    except ModuleNotFoundError as e:
        if e.name != MODULE:
            raise
        raise RuntimeError(f"'terrain-env video' needs {MODULE}, which this installation "
                           f"lacks") from e
    layout = args.layout or COURSES[args.robot]
    info = render_video(args.robot, layout, args.belief, args.controller, args.seed,
                        args.seconds, args.out, fps=args.fps, width=args.width,
                        height=args.height, rover_mode=args.rover_mode)
    shown = ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}"
                      for k, v in info.items() if isinstance(v, (int, float, str)) and k != "path")
    print(f"video: {shown}")
    out = Path(info.get("path", args.out))
    return Outcome({"seed": args.seed}, [out], out)
