"""Gaussian splats like an imperfect 3DGS reconstruction of the same room.

Surface splats are flat: two scales along the surface (about the local sample spacing), a
thin one along the normal, the rotation from the face's frame (t1, t2, normal) with a random
spin about the normal, opacity mostly high. A fraction is blurred (larger, fainter, off the
surface) and a few floaters hang in the air with random shapes, as reconstructions have.
"""

from __future__ import annotations

import numpy as np

from graphwrit3r.model.io.types import GaussianSplat, ReadReport

from .appearance import shaded_colors
from .config import SynthConfig
from .pointcloud import bernoulli_cap
from .surface import SurfaceSamples

FLOATER_SPREAD_M = 0.2  # standard deviation of a floater's offset from the surface splat it hangs near


def spin_about_normal(q: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """``q`` (x) a rotation by ``angle`` about the local z axis (the surface normal)."""
    c, s = np.cos(angle / 2), np.sin(angle / 2)
    return np.stack([q[:, 0] * c - q[:, 3] * s, q[:, 1] * c + q[:, 2] * s,
                     q[:, 2] * c - q[:, 1] * s, q[:, 0] * s + q[:, 3] * c], axis=1)


def make_gaussians(s: SurfaceSamples, per_m2: float, cfg: SynthConfig, rng: np.random.Generator,
                   brightness: float) -> tuple[GaussianSplat, np.ndarray]:
    """Splats from their share of the surface samples (drawn at ``per_m2``) and, per splat, the
    index of its object (-1 for floaters)."""
    surface_max = int(cfg.max_splats / (1.0 + cfg.floater_fraction))
    if len(s) > surface_max:
        s = s.subset(bernoulli_cap(len(s), surface_max, rng))
    n = len(s)
    floaters = int(round(cfg.floater_fraction * n))
    quat = spin_about_normal(s.gather("frame_quat"), rng.uniform(0, np.pi, n))
    s_xyz, s_normal = s.xyz, s.gather("normal")
    spacing = 1.0 / np.sqrt(per_m2 * s.gather("density"))
    tangent = spacing[:, None] * rng.uniform(0.35, 0.7, (n, 2))
    scale = np.concatenate([tangent, rng.uniform(0.0008, 0.003, (n, 1))], axis=1)
    opacity = np.clip(1.0 - rng.exponential(0.07, n), 0.01, 1.0)
    xyz = s_xyz.copy()
    blur = rng.random(n) < cfg.blur_fraction
    nb = int(blur.sum())
    scale[blur, :2] *= rng.uniform(1.5, 3.0, (nb, 1))
    scale[blur, 2] *= rng.uniform(2.0, 5.0, nb)
    opacity[blur] *= rng.uniform(0.3, 0.7, nb)
    xyz[blur] += s_normal[blur] * rng.normal(0.0, 0.01, (nb, 1))
    rgb = shaded_colors(s.gather("color"), s_normal, brightness, 0.015, rng)
    # floaters: random blobs near the surfaces they were fitted to, some in front and some behind
    # (as outliers through windows and reflections are), so they turn with the room. Version 1 filled
    # the world-axis box around the room: that told a model how the room was turned, misled it once a
    # turned scan was turned back onto its walls, and let it read the room's extent off the floaters.
    anchors = s_xyz[rng.integers(0, n, floaters)] if n else np.zeros((0, 3), np.float32)
    f_xyz = anchors + rng.normal(0.0, FLOATER_SPREAD_M, (floaters, 3))
    f_quat = rng.normal(size=(floaters, 4))
    f_quat /= np.linalg.norm(f_quat, axis=1, keepdims=True)
    f_scale = rng.uniform(0.01, 0.08, (floaters, 3))
    f_opacity = rng.uniform(0.02, 0.35, floaters)
    f_rgb = np.clip(rgb.mean(axis=0) + rng.normal(0, 0.15, (floaters, 3)), 0, 1)
    # shuffle surface splats and floaters together by scattering both into random slots
    total = n + floaters
    slots = rng.permutation(total)
    at_surface, at_floater = slots[:n], slots[n:]

    def scatter(surface: np.ndarray, floating: np.ndarray) -> np.ndarray:
        out = np.empty((total,) + surface.shape[1:], np.float32)
        out[at_surface] = surface
        out[at_floater] = floating
        return out

    object_id = np.full(total, -1, np.int32)
    object_id[at_surface] = s.gather("object_id")
    splats = GaussianSplat(
        xyz=scatter(xyz, f_xyz), rgb=scatter(rgb, f_rgb), opacity=scatter(opacity, f_opacity),
        scale=scatter(scale, f_scale), quat=scatter(quat, f_quat),  # products of unit quaternions: unit
        report=ReadReport(format="synth", count=total, kept=total),
    )
    return splats, object_id
