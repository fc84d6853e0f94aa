"""The one source of truth for the scene-graph format."""

from .decoder_language import BinnedObject, BinnedRelationship, BinnedSceneGraph, BinRanges
from .graph import Frame, ModelInfo, Relationship, ScanInput, SceneGraph, SceneObject, wrap_yaw
from .options import GenerateOptions, GivenObject, RelationPass, UpAxis

__all__ = [
    "BinRanges",
    "BinnedObject",
    "BinnedRelationship",
    "BinnedSceneGraph",
    "Frame",
    "GenerateOptions",
    "GivenObject",
    "ModelInfo",
    "RelationPass",
    "UpAxis",
    "Relationship",
    "ScanInput",
    "SceneGraph",
    "SceneObject",
    "wrap_yaw",
]
