"""``terrain-env video``: one episode rendered headless to MP4, in real time, with an overlay.

Frame ``k`` shows the state at simulated time ``k / fps`` (frame 0 is the reset state), so the
video lasts exactly the simulated seconds it covers whatever the frame rate: ``fps=None`` gives
one frame per control step (``1 / env.unwrapped.dt``, 50 Hz by default); a lower ``fps`` skips
steps rather than slowing the clock. Each frame carries the true material, the believed one
(argmax of the belief, ``none`` when blind or before the first window), the speed and the step
and cumulative reward. MP4 encoding uses the ``imageio-ffmpeg`` package (an ffmpeg binary in a
wheel); rendering needs a headless GL (``MUJOCO_GL=egl`` or ``osmesa``).
"""

from __future__ import annotations

import contextlib
import math
import os
from pathlib import Path

import numpy as np

from terrain_env.experiments.compare import (
    BLIND_MODES,
    ENV_IDS,
    ModelController,
    ScriptedController,
    parse_beliefs,
)
from terrain_env.experiments.plots import colour
from terrain_env.utils.files import atomic_path


def _ffmpeg():
    try:
        import imageio_ffmpeg
    except ImportError as e:
        raise ImportError("writing MP4 needs the 'imageio-ffmpeg' package: "
                          "pip install imageio-ffmpeg") from e
    return imageio_ffmpeg


Line = tuple[str, str | None] | str  # (text, material or None: swatch) or plain text


class Overlay:
    """Text box drawn onto frames with Pillow, in matplotlib's DejaVu Sans Mono (always
    installed, and monospaced so the values line up)."""

    def __init__(self, height: int):
        from matplotlib import font_manager
        from PIL import ImageFont

        self.size = max(7, round(height / 28))
        self.font = ImageFont.truetype(font_manager.findfont("DejaVu Sans Mono"), self.size)

    def draw(self, frame: np.ndarray, lines: list[Line]) -> np.ndarray:
        """A tuple line gets a swatch in the material's plot colour (an empty box for None)."""
        from matplotlib.colors import to_rgb
        from PIL import Image, ImageDraw

        img = Image.fromarray(np.ascontiguousarray(frame))
        d = ImageDraw.Draw(img, "RGBA")
        pad, step, sw = max(2, self.size // 3), self.size + max(2, self.size // 4), self.size
        indent = sw + pad if any(isinstance(ln, tuple) for ln in lines) else 0
        texts = [ln[0] if isinstance(ln, tuple) else ln for ln in lines]
        width = indent + max(d.textlength(t, font=self.font) for t in texts)
        d.rectangle((0, 0, width + 2 * pad, pad + step * len(lines)), fill=(0, 0, 0, 160))
        for i, (line, text) in enumerate(zip(lines, texts, strict=True)):
            y = pad + i * step
            if isinstance(line, tuple):
                fill = None if line[1] is None else \
                    tuple(round(255 * c) for c in to_rgb(colour(line[1])))
                d.rectangle((pad, y + 1, pad + sw - 2, y + sw - 1), fill=fill,
                            outline=(255, 255, 255))
            d.text((pad + indent, y), text, fill=(255, 255, 255), font=self.font)
        return np.asarray(img)


def _believed(wrapper, info: dict) -> tuple[str, str | None]:
    """Overlay text and material of the belief: argmax name and its probability."""
    b = info.get("belief")
    if wrapper is None or b is None or not np.isfinite(info.get("belief_age_s", math.inf)):
        return "belief none", None
    classes = wrapper.belief_classes
    if wrapper.multilabel:  # (roughness, slippage, softness, slope) scores, no argmax class
        return "belief " + " ".join(f"{c[:4]} {v:.1f}" for c, v in zip(classes, b,
                                                                        strict=True)), None
    k = int(np.argmax(b))
    return f"belief {classes[k]} {float(b[k]):.2f}", classes[k]


def _speed(robot: str, info: dict) -> float:
    """Rover: signed forward speed; quadruped: horizontal speed (the body also bobs in z)."""
    if robot == "rover":
        return float(info["speed"])
    return float(np.linalg.norm(np.asarray(info["velocity"])[:2]))


def _frame_steps(seconds: float, fps: float, dt: float) -> list[int]:
    """Control step shown by each frame: frame k is the state at time k / fps."""
    return [round(k / (fps * dt)) for k in range(max(1, round(seconds * fps)))]


def render_video(robot: str, layout: str | dict, belief: str, controller: str, seed: int,
                 seconds: float, out: str | os.PathLike, fps: float | None = None,
                 width: int = 640, height: int = 480, rover_mode: str = "argmax") -> dict:
    """Render ``seconds`` of one episode (fewer if it ends first) to the MP4 file ``out``.

    ``belief``: ``none``, ``uniform``, ``oracle`` or ``classifier:PATH`` (as in ``compare``);
    ``controller``: ``scripted`` or the path of an SB3 model zip (its ``config.json`` gives the
    observation fields and env options it was trained with). Returns ``path``, ``frames``,
    ``fps``, ``seconds`` (simulated = video duration), ``seed``, ``return`` and ``termination``.
    """
    import gymnasium as gym

    import terrain_env  # noqa: F401  (registers the ids)
    from terrain_env.registration import time_limit_steps
    from terrain_env.wrappers.belief import find_belief

    if robot not in ENV_IDS:
        raise ValueError(f"unknown robot {robot!r}; allowed: {list(ENV_IDS)}")
    if controller != "scripted" and not os.path.isfile(controller):
        raise ValueError(f"controller must be 'scripted' or a path to an SB3 model, got "
                         f"{controller!r} (no such file)")
    if not (isinstance(belief, str) and belief.strip() and "," not in belief):
        raise ValueError(f"belief must be one mode (none, uniform, oracle or classifier:PATH), "
                         f"got {belief!r}")
    if not (math.isfinite(seconds) and seconds > 0):
        raise ValueError(f"seconds must be a positive number, got {seconds!r}")
    if width < 16 or height < 16:
        raise ValueError(f"width and height must be >= 16 pixels, got {width}x{height}")
    if fps is not None and not (math.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be a positive number or None, got {fps!r}")
    mode = parse_beliefs(belief)[0]
    imageio_ffmpeg = _ffmpeg()  # fail before the (slow) env is built
    cfg: dict = {}
    if controller != "scripted":
        from policies.rl import model_config

        cfg = model_config(controller)
    env_kwargs = dict(cfg.get("env_kwargs") or {})
    steps = env_kwargs.pop("max_episode_steps", None) or \
        time_limit_steps(ENV_IDS[robot], env_kwargs.get("frame_skip"))
    env = gym.make(ENV_IDS[robot], layout=layout, belief=mode.source,
                   belief_kwargs=mode.kwargs or None, obs_fields=cfg.get("obs_fields"),
                   render_mode="rgb_array", width=width, height=height,
                   max_episode_steps=steps, **env_kwargs)
    try:
        dt = float(env.unwrapped.dt)
        rate = 1.0 / dt
        if fps is not None and fps > rate * (1 + 1e-9):
            raise ValueError(f"fps {fps!r} exceeds the control rate {rate:g} Hz (one frame per "
                             f"step at most); pass fps <= {rate:g} or None")
        fps = rate if fps is None else float(fps)
        ctrl = ScriptedController(robot, env, mode.source in BLIND_MODES, rover_mode) \
            if controller == "scripted" else ModelController(controller, env)
        wrapper = find_belief(env)
        overlay = Overlay(height)
        path = Path(out)
        with atomic_path(path, suffix=".mp4") as tmp, contextlib.closing(
                imageio_ffmpeg.write_frames(str(tmp), (width, height), fps=fps,
                                            codec="libx264", pix_fmt_out="yuv420p",
                                            macro_block_size=2,
                                            ffmpeg_log_level="error")) as writer:
            writer.send(None)  # start ffmpeg
            obs, info = env.reset(seed=seed)
            step, r, ret, done, frames = 0, 0.0, 0.0, False, 0
            for target in _frame_steps(seconds, fps, dt):
                while step < target and not done:
                    obs, r, term, trunc, info = env.step(ctrl.act(obs, info))
                    ret, step, done = ret + float(r), step + 1, term or trunc
                if step < target:  # the episode ended before this frame's time
                    break
                text, believed = _believed(wrapper, info)
                writer.send(overlay.draw(env.render(), [
                    f"t      {step * dt:.2f} s",
                    (f"true   {info['terrain']}", info["terrain"]),
                    (text, believed),
                    f"speed  {_speed(robot, info):.2f} m/s",
                    f"reward {r:+.3f}  sum {ret:+.2f}"]))
                frames += 1
        termination = info.get("termination") or ("time_limit" if done else None)
    finally:
        env.close()
    return {"path": str(path), "frames": frames, "fps": fps, "seconds": frames / fps,
            "seed": seed, "return": ret, "termination": termination}
