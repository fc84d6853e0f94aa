"""Procedural indoor rooms with ground-truth scene graphs, as point clouds and Gaussian splats.

The bundled model trains on an endless stream of these scenes (one per step), so generation
is fast (tens of milliseconds on one core), deterministic per seed, and split by seed range.
"""

from graphwrit3r.model.synth.config import GENERATOR_PRESETS, SynthConfig, SynthConfigError
from graphwrit3r.model.synth.scene import SyntheticScene, generate_scene, stream_scenes
from graphwrit3r.model.synth.splits import SPLITS, scene_name, scene_seed, split_of_seed

__all__ = [
    "GENERATOR_PRESETS", "SPLITS", "SynthConfig", "SynthConfigError", "SyntheticScene", "generate_scene", "scene_name", "scene_seed",
    "split_of_seed", "stream_scenes",
]
