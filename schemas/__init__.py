"""The one source of truth for the scene-graph format."""

from .decoder_language import BinnedObject, BinnedRelationship, BinnedSceneGraph, BinRanges
from .graph import (
    Frame,
    GraphWarning,
    ModelInfo,
    Relationship,
    Room,
    ScanInput,
    SceneGraph,
    SceneObject,
    wrap_yaw,
)
from .options import BoxFit, GenerateOptions, GivenObject, Grounding, RelationPass, UpAxis

__all__ = [
    "BinRanges",
    "BinnedObject",
    "BinnedRelationship",
    "BinnedSceneGraph",
    "Frame",
    "GenerateOptions",
    "GivenObject",
    "GraphWarning",
    "BoxFit",
    "Grounding",
    "ModelInfo",
    "RelationPass",
    "UpAxis",
    "Relationship",
    "Room",
    "ScanInput",
    "SceneGraph",
    "SceneObject",
    "wrap_yaw",
]
