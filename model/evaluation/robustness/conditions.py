"""The perturbations of the robustness benchmark: each one a function of a clean generated room.

Why these: each one breaks a shortcut the bundled model was found to take on its own test
rooms (the room shell read off the scan's extremes, class templates instead of measured sizes,
z-up and a floor near z = 0 taken for granted). The ground truth stays the room's graph, moved
with the scan where the scan itself moves (the floor at z = -1.3 m), and left in the canonical
z-up frame where only the file's axes change (y-up, y-down): a writer that finds gravity must
give the canonical graph back.

A condition that needs generator features this checkout lacks raises :class:`ConditionUnavailable`
with the reason, so the benchmark runs (and says what it skipped) before and after they land.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from graphwrit3r.model.preprocess.rigid import RigidTransform
from graphwrit3r.model.synth import SynthConfig, SynthConfigError, SyntheticScene, generate_scene
from graphwrit3r.schemas.graph import SceneGraph, wrap_yaw

FLOOR_LABEL = "floor"
LOW_FLOOR_Z = -1.3  # a single RGB-D frame: the camera at z = 0, the floor about 1.3 m below it
HELD_OUT_STYLE = "heldout"

# File axes -> canonical axes. A y-up file stores canonical (x, y, z) as (x, z, -y); a
# y-down (COLMAP/OpenCV camera-style) file as (x, -z, y). Both are proper rotations.
Y_UP_FILE = np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]])
Y_DOWN_FILE = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])


class ConditionUnavailable(Exception):
    """A condition this checkout cannot build; ``reason`` says what is missing."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


# (clean room, its seed, the generator config) -> the perturbed room
Perturb = Callable[[SyntheticScene, int, SynthConfig], SyntheticScene]


@dataclass(frozen=True)
class Condition:
    name: str
    description: str
    perturb: Perturb
    furniture_scale: float | None = None  # set where furniture was scaled: sizes should come back scaled


def keep_clean(scene: SyntheticScene, seed: int, config: SynthConfig) -> SyntheticScene:
    return scene


def drop_half(scene: SyntheticScene, seed: int, config: SynthConfig) -> SyntheticScene:
    """Every other point and splat gone at random (a sparser scanner or a coarser export)."""
    rng = np.random.default_rng(seed)
    update: dict = {}
    if scene.point_cloud is not None:
        keep = np.sort(rng.permutation(len(scene.point_cloud))[: len(scene.point_cloud) // 2])
        update["point_cloud"] = _cloud_rows(scene.point_cloud, keep)
        update["point_object_ids"] = scene.point_object_ids[keep]
    if scene.gaussians is not None:
        keep = np.sort(rng.permutation(len(scene.gaussians))[: len(scene.gaussians) // 2])
        update["gaussians"] = _splat_rows(scene.gaussians, keep)
        update["splat_object_ids"] = scene.splat_object_ids[keep]
    return replace(scene, **update)


def floor_at_camera_height(scene: SyntheticScene, seed: int, config: SynthConfig) -> SyntheticScene:
    """The room moved down so its floor surface is at z = -1.3 m; the graph moves with it."""
    floors = [o for o in scene.graph.objects if o.label == FLOOR_LABEL]
    if not floors:
        raise ConditionUnavailable("the room has no floor object")
    floor_top = max(o.center[2] + o.size[2] / 2 for o in floors)
    shift = RigidTransform(translation=np.array([0.0, 0.0, LOW_FLOOR_Z - floor_top]))
    return _moved(scene, shift, move_graph=True)


def y_up_file(scene: SyntheticScene, seed: int, config: SynthConfig) -> SyntheticScene:
    """The scan written with y up (many mesh tools); the ground truth stays canonical z-up."""
    return _moved(scene, RigidTransform(Y_UP_FILE), move_graph=False)


def y_down_file(scene: SyntheticScene, seed: int, config: SynthConfig) -> SyntheticScene:
    """The scan written with y down (COLMAP, most splat captures); the ground truth stays canonical z-up."""
    return _moved(scene, RigidTransform(Y_DOWN_FILE), move_graph=False)


def regenerated(**fields) -> Perturb:
    """The same seed generated again with ``fields`` set on the config (generator features)."""

    def perturb(scene: SyntheticScene, seed: int, config: SynthConfig) -> SyntheticScene:
        known = {f.name for f in dataclasses.fields(SynthConfig)}
        missing = sorted(set(fields) - known)
        if missing:
            raise ConditionUnavailable(f"SynthConfig has no field {', '.join(missing)} in this checkout")
        try:
            return generate_scene(seed, replace(config, **fields))
        except SynthConfigError as exc:
            raise ConditionUnavailable(f"SynthConfig refused {fields}: {exc.message}") from exc

    return perturb


def scan_artifact(**strength) -> Perturb:
    """The room with ``ScanArtifacts(**strength)`` applied (``model/synth/scan_artifacts.py``)."""

    def perturb(scene: SyntheticScene, seed: int, config: SynthConfig) -> SyntheticScene:
        try:
            from graphwrit3r.model.synth.scan_artifacts import ScanArtifacts, apply_artifacts
        except ImportError as exc:
            raise ConditionUnavailable("graphwrit3r.model.synth.scan_artifacts is not in this checkout") from exc
        # observed boxes (generator v4) are measured again on the imperfect scan, as the generator does
        observed = {"observed_boxes": True} if getattr(config, "box_convention", "") == "observed" else {}
        # an opened door stands open one way in both modalities: else its observed box spans two
        # leaves, one of which a single-modality scan never shows
        return apply_artifacts(scene, ScanArtifacts(**strength), np.random.default_rng(seed), shared_openings=True,
                               **observed)

    return perturb


CONDITIONS: tuple[Condition, ...] = (
    Condition("clean", "the test room as generated", keep_clean),
    Condition("strays", "0.3 % of the points scattered around the room", scan_artifact(stray_fraction=0.003)),
    Condition("under_floor", "50 points under the floor", scan_artifact(under_floor_points=50)),
    Condition("corridor", "each door open, a corridor scanned through it", scan_artifact(corridor_probability=1.0)),
    Condition("unscanned_wall", "one wall left unscanned", scan_artifact(unscanned_walls=1)),
    Condition("furniture_x0.8", "every piece of furniture scaled by 0.8", regenerated(furniture_scale=0.8), 0.8),
    Condition("furniture_x1.25", "every piece of furniture scaled by 1.25", regenerated(furniture_scale=1.25), 1.25),
    Condition("half_points", "half the points and splats dropped at random", drop_half),
    Condition("floor_-1.3m", "the room moved so its floor is at z = -1.3 m", floor_at_camera_height),
    Condition("y_up", "the file written with y up", y_up_file),
    Condition("y_down", "the file written with y down (COLMAP)", y_down_file),
    Condition("tilt_1.5deg", "gravity tilted by 1.5 degrees about the room centre", scan_artifact(tilt_degrees=1.5)),
    Condition("held_out_style", "generator styles the training never draws", regenerated(style_family=HELD_OUT_STYLE)),
)


def condition_named(name: str) -> Condition:
    for condition in CONDITIONS:
        if condition.name == name:
            return condition
    raise KeyError(f"unknown condition {name!r}; known: {', '.join(c.name for c in CONDITIONS)}")


def _moved(scene: SyntheticScene, transform: RigidTransform, move_graph: bool) -> SyntheticScene:
    update: dict = {
        "point_cloud": None if scene.point_cloud is None else transform.point_cloud(scene.point_cloud),
        "gaussians": None if scene.gaussians is None else transform.gaussians(scene.gaussians),
    }
    if move_graph:
        update["graph"] = _moved_graph(scene.graph, transform)
    return replace(scene, **update)


def _moved_graph(graph: SceneGraph, transform: RigidTransform) -> SceneGraph:
    """The graph's boxes moved by a transform that turns about z only (or not at all)."""
    yaw = math.atan2(transform.rotation[1, 0], transform.rotation[0, 0])
    objects = []
    for obj in graph.objects:
        center = transform.points(np.asarray([obj.center], np.float64))[0]
        objects.append(obj.model_copy(update={"center": tuple(float(v) for v in center), "yaw": wrap_yaw(obj.yaw + yaw)}))
    return graph.model_copy(update={"objects": objects})


def _cloud_rows(cloud, rows: np.ndarray):
    normals = None if cloud.normals is None else cloud.normals[rows]
    return replace(cloud, xyz=cloud.xyz[rows], rgb=cloud.rgb[rows], normals=normals)


def _splat_rows(splats, rows: np.ndarray):
    return replace(
        splats,
        xyz=splats.xyz[rows],
        rgb=splats.rgb[rows],
        opacity=splats.opacity[rows],
        scale=splats.scale[rows],
        quat=splats.quat[rows],
    )
