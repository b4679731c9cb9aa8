"""Analytic kinematics of a 3-DoF quadruped leg (abduction about x, thigh and calf about y).

Everything is vectorised over any leading shape ``(..., n_legs, 3)`` so the env can turn a whole
block of substeps of joint encoder readings into foot velocities in one call, as a real robot's
state estimator would (``v_foot = J(q) qdot``), instead of asking the simulator for world
velocities.

Leg model, in the trunk frame (all angles in radians)::

    p = hip + Rx(q_hip) @ (o_thigh + Ry(q_thigh) @ (o_calf + Ry(q_calf) @ o_foot))

with ``o_thigh`` the thigh joint offset in the hip body, ``o_calf`` the knee offset in the thigh
and ``o_foot`` the foot offset in the calf. Inverse kinematics is closed-form for the usual
layout ``o_thigh = (0, d, 0)``, ``o_calf = (0, 0, -l1)``, ``o_foot = (0, 0, -l2)`` (knee behind).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from terrain_env.robots.quadruped.kernels import foot_velocities


@dataclass(frozen=True)
class LegGeometry:
    """Offsets of the four legs, each ``[n_legs, 3]`` in metres (trunk frame at zero angles)."""

    hip: np.ndarray  # abduction joint positions in the trunk frame
    thigh: np.ndarray  # thigh joint offset in the hip body (lateral, signed)
    calf: np.ndarray  # knee offset in the thigh body (about (0, 0, -l1))
    foot: np.ndarray  # foot centre offset in the calf body (about (0, 0, -l2))

    @property
    def lengths(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(lateral offset d signed, thigh length l1, calf length l2), each ``[n_legs]``."""
        return (
            self.thigh[:, 1],
            np.linalg.norm(self.calf, axis=1),
            np.linalg.norm(self.foot, axis=1),
        )


def _rot_y(v: np.ndarray, c: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Ry(angle) @ v for stacked vectors ``v[..., 3]`` and cos/sin ``[...]``."""
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    return np.stack((x * c + z * s, y, z * c - x * s), axis=-1)


def _rot_x(v: np.ndarray, c: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Rx(angle) @ v for stacked vectors ``v[..., 3]``."""
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    return np.stack((x, y * c - z * s, y * s + z * c), axis=-1)


class LegKinematics:
    """Forward/inverse kinematics and Jacobians of all legs at once."""

    def __init__(self, geometry: LegGeometry) -> None:
        self.geometry = geometry
        self._d, self._l1, self._l2 = geometry.lengths
        # the usual layout: thigh offset purely lateral, knee and foot straight below
        #: per leg: hip x, y, z, abduction offset, thigh and calf lengths (compiled IK)
        self.leg_consts = np.column_stack((geometry.hip, self._d, self._l1, self._l2)).astype(
            np.float64)
        self._planar = bool(np.allclose(geometry.thigh[:, [0, 2]], 0)
                            and np.allclose(geometry.calf[:, :2], 0)
                            and np.allclose(geometry.foot[:, :2], 0))

    def _chain(self, q: np.ndarray) -> tuple[np.ndarray, ...]:
        """Intermediate vectors of the chain, shared by FK and the Jacobian."""
        g = self.geometry
        c = np.cos(q)
        s = np.sin(q)
        foot_in_thigh = g.calf + _rot_y(np.broadcast_to(g.foot, q.shape), c[..., 2], s[..., 2])
        knee_to_foot = foot_in_thigh - g.calf  # Ry(q_calf) o_foot, thigh frame
        v = g.thigh + _rot_y(foot_in_thigh, c[..., 1], s[..., 1])  # abduction frame
        knee_to_foot_ab = _rot_y(knee_to_foot, c[..., 1], s[..., 1])
        return c, s, v, knee_to_foot_ab

    def forward(self, q: np.ndarray) -> np.ndarray:
        """Foot positions ``[..., n_legs, 3]`` in the trunk frame from joint angles, same shape."""
        c, s, v, _ = self._chain(q)
        return self.geometry.hip + _rot_x(v, c[..., 0], s[..., 0])

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """d foot / d q, ``[..., n_legs, 3 (xyz), 3 (joints)]`` in the trunk frame."""
        c, s, v, r2 = self._chain(q)
        r1 = v - self.geometry.thigh  # thigh joint -> foot, abduction frame

        def ey_cross(r: np.ndarray) -> np.ndarray:
            return np.stack((r[..., 2], np.zeros_like(r[..., 0]), -r[..., 0]), axis=-1)

        cols_ab = np.stack((ey_cross(r1), ey_cross(r2)), axis=-1)  # [..., 3, 2]
        c0, s0 = c[..., 0, None], s[..., 0, None]
        x, y, z = cols_ab[..., 0, :], cols_ab[..., 1, :], cols_ab[..., 2, :]
        cols = np.stack((x, y * c0 - z * s0, y * s0 + z * c0), axis=-2)
        p = _rot_x(v, c[..., 0], s[..., 0])  # hip -> foot, trunk frame
        col0 = np.stack((np.zeros_like(p[..., 0]), -p[..., 2], p[..., 1]), axis=-1)
        return np.concatenate((col0[..., None], cols), axis=-1)

    def foot_velocity(self, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """Foot velocities relative to the trunk, in the trunk frame: ``J(q) @ qdot``.

        Written out per joint on ``[..., n_legs]`` arrays (no ``einsum``, no stacking of
        columns) because it runs on every control step over a block of substeps.
        """
        g = self.geometry
        if not self._planar:
            return np.einsum("...ij,...j->...i", self.jacobian(q), qdot)
        q0, q1, q2 = q[..., 0], q[..., 1], q[..., 2]
        qd0, qd1, qd2 = qdot[..., 0], qdot[..., 1], qdot[..., 2]
        q12 = q1 + q2
        l2c12 = self._l2 * np.cos(q12)
        l2s12 = self._l2 * np.sin(q12)
        x_ab = -self._l1 * np.sin(q1) - l2s12
        z_ab = -self._l1 * np.cos(q1) - l2c12
        out = np.empty(q.shape)
        out[..., 0] = z_ab * qd1 - l2c12 * qd2
        vz_ab = l2s12 * qd2 - x_ab * qd1
        c0, s0 = np.cos(q0), np.sin(q0)
        d = g.thigh[:, 1]
        out[..., 1] = -vz_ab * s0 - qd0 * (d * s0 + z_ab * c0)
        out[..., 2] = vz_ab * c0 + qd0 * (d * c0 - z_ab * s0)
        return out

    def foot_velocity_block(self, s: np.ndarray, jp: int, fv: int) -> None:
        """Foot velocities of a stream block in place: encoder positions ``s[:, jp:jp+12]``
        and velocities ``s[:, jp+12:jp+24]`` -> ``s[:, fv:fv+12]`` (leg x (x, y, z)).

        The env's hot path: a compiled loop for the usual planar legs, numpy otherwise."""
        if self._planar:
            foot_velocities(s, jp, fv, self._d, self._l1, self._l2)
            return
        n = s.shape[0]
        enc = s[:, jp : jp + 24].astype(np.float64)
        v = self.foot_velocity(enc[:, :12].reshape(n, 4, 3), enc[:, 12:].reshape(n, 4, 3))
        s[:, fv : fv + 12] = v.reshape(n, 12)

    def inverse(self, p: np.ndarray) -> np.ndarray:
        """Joint angles ``[..., n_legs, 3]`` that put the feet at trunk-frame positions ``p``.

        Closed form (knee-behind branch); unreachable targets are clipped to the workspace.
        """
        rel = p - self.geometry.hip
        x, y, z = rel[..., 0], rel[..., 1], rel[..., 2]
        d, l1, l2 = self._d, self._l1, self._l2
        r2 = y * y + z * z
        zp = -np.sqrt(np.maximum(r2 - d * d, 1e-8))
        q0 = np.arctan2(z, y) - np.arctan2(zp, d)
        q0 = (q0 + np.pi) % (2.0 * np.pi) - np.pi
        cos_knee = (x * x + zp * zp - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
        q2 = -np.arccos(np.clip(cos_knee, -1.0, 1.0))
        q1 = np.arctan2(-x, -zp) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
        return np.stack((q0, q1, q2), axis=-1)

