"""Terrain signatures: what each material does to the rover's sensors at a fixed speed.

Drives the rover straight (lane assist on) over a single-material course and reports
vibration RMS (accelerometer minus its 0.1 s moving average, i.e. gravity and slow motion
removed), sinkage (deepest wheel penetration into the ground), wheel slip (from standstill,
so the start counts) and power, following the traverse task's winding lane by default
(``lane_assist=True``). ``lane_assist=False`` drives straight: turning a skid-steer
rover scrubs its wheels sideways, which dominates vibration on high-friction ground.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from terrain_env.envs.rover import RoverEnv
from terrain_env.robots import rover as rover_robot
from terrain_env.terrain.materials import MATERIAL_NAMES


def wheel_penetration(env: RoverEnv) -> float:
    """Mean over wheels in contact of their deepest penetration (m)."""
    m, d = env.model, env.data
    wheel_geoms = {m.geom(f"wheel_{w}").id for w in rover_robot.WHEELS}
    depth: dict[int, float] = {}
    for c in d.contact[: d.ncon]:
        g = c.geom1 if c.geom1 in wheel_geoms else (c.geom2 if c.geom2 in wheel_geoms else -1)
        if g >= 0:
            depth[g] = max(depth.get(g, 0.0), -float(c.dist))
    return float(np.mean(list(depth.values()))) if depth else 0.0


def high_pass_rms(acc: np.ndarray, window: int) -> float:
    """RMS of ``acc`` [n, 3] minus its causal moving average (norm over axes)."""
    c = np.cumsum(np.concatenate([np.zeros((1, 3)), acc]), axis=0)
    idx = np.arange(1, len(acc) + 1)
    lo = np.maximum(idx - window, 0)
    avg = (c[idx] - c[lo]) / (idx - lo)[:, None]
    return float(np.sqrt(np.mean(np.sum((acc - avg)[window:] ** 2, axis=1))))


def measure_material(material: str, speed: float = 1.0, seconds: float = 6.0, seed: int = 0,
                     sensor_noise: bool = True, lane_assist: bool = True,
                     robot: str = "jackal") -> dict[str, float]:
    """Signature of one material at ``speed`` m/s (after a 1.5 s settle)."""
    length = speed * seconds + 4.0
    env = RoverEnv(layout={"kind": "stripes", "materials": [material], "length_m": length},
                   sensor_noise=sensor_noise, lane_assist=lane_assist, robot=robot)
    env.reset(seed=seed)
    a = np.array([speed / env.robot.max_speed, 0.0])
    ch = env.sensor_channels
    acc_i = [ch.index(f"acc_{k}") for k in "xyz"]
    n_settle = int(1.5 / env.dt)
    accs, sink, slip, power, speeds = [], [], [], [], []
    for i in range(int((seconds + 1.5) / env.dt)):
        _, _, term, _, info = env.step(a)
        slip.append(info["wheel_slip"])
        if i >= n_settle:
            accs.append(info["sensors"][:, acc_i])
            sink.append(wheel_penetration(env))
            cfg = env.task_config  # motor power only: the fixed on-board load removed
            power.append(-info["reward_energy"] / cfg.energy_weight / env.dt - cfg.load_power_w)
            speeds.append(info["speed"])
        if term:
            break
    env.close()
    if not accs:
        raise RuntimeError(f"{material}: episode ended during the settle ({info['termination']})")
    acc = np.concatenate(accs).astype(np.float64)
    return {
        "material": material,
        "vibration_rms": high_pass_rms(acc, int(0.1 * env.sensor_rate_hz)),
        "sinkage_mm": 1000 * float(np.mean(sink)),
        "slip_m_s": float(np.mean(slip)),
        "speed_m_s": float(np.mean(speeds)),
        "power_w": float(np.mean(power)),
        "termination": info["termination"],
    }


def measure_all(materials: Sequence[str] = MATERIAL_NAMES, **kw) -> list[dict[str, float]]:
    return [measure_material(m, **kw) for m in materials]


def markdown_table(rows: list[dict[str, float]]) -> str:
    head = ("| material | vibration RMS (m/s^2) | sinkage (mm) | slip (m/s) | speed (m/s) "
            "| motor power (W) |")
    lines = [head, "| --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        lines.append(f"| {r['material']} | {r['vibration_rms']:.3f} | {r['sinkage_mm']:.2f} | "
                     f"{r['slip_m_s']:.3f} | {r['speed_m_s']:.2f} | {r['power_w']:.1f} |")
    return "\n".join(lines)
