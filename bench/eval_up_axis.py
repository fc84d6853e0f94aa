"""What ``up_axis='auto'`` decides, and whether it is right, on scans it was not tuned on.

Why: ``auto`` can only be the default if it never turns a room the wrong way and keeps the
file's frame where it cannot tell (a wrong vertical axis costs every box). Scans, each written
z-up, y-up ((x, z, -y)) and y-down, COLMAP-style ((x, -z, y)):

* generated rooms with the v3 scan artifacts (``SynthConfig.preset('v3', scan_artifact_strength=1)``:
  strays, outlier clusters, under-floor points, corridors, unscanned walls, partial ceilings,
  tilts up to 1.5 degrees, offsets), every v3 room type including hallways and bathrooms (rooms
  narrower than they are tall), plus rooms with a full ceiling and one or two unscanned walls;
* the same rooms tilted by 2 degrees about a random horizontal axis;
* scans that are not rooms: one piece of furniture alone and outdoor blobs (``eval_grounding.py``);
* real Gaussian-splat captures (``--splats DIR``): no ground truth, the decision and the evidence
  are printed for inspection.

Truth for generated scans: the floor object's points, fitted with a plane in the file's frame
(the generator's floor is flat, so its normal is gravity, tilt included). A decision is *right*
when ``auto`` turns it to within 1 degree of +z; *kept* when it stays where the file had it (up to
a small turn: no worse than ``up_axis='z'``); anything else (a quarter or half turn to the wrong
place) is *wrong*. Non-room scans have no floor: their truth is the
generator's +z.

    python bench/eval_up_axis.py --rooms 20 --splats DIR --out up_axis.json
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from graphwrit3r.model.evaluation.robustness.conditions import Y_DOWN_FILE, Y_UP_FILE
from graphwrit3r.model.io.read import read_scan
from graphwrit3r.model.io.types import GaussianSplat, PointCloud
from graphwrit3r.model.preprocess.gravity import MAX_TILT_DEG, _sample, estimate_up, scan_gravity
from graphwrit3r.model.preprocess.rigid import RigidTransform
from graphwrit3r.model.synth import SynthConfig, generate_scene, scene_seed
from graphwrit3r.model.synth.scan_artifacts import ScanArtifacts, apply_artifacts
from graphwrit3r.schemas import UpAxis

sys.path.insert(0, str(Path(__file__).resolve().parent))
from eval_grounding import outdoor_blob, single_object  # noqa: E402

FILES = {"z_up": np.eye(3), "y_up": Y_UP_FILE, "y_down": Y_DOWN_FILE}
RIGHT_DEG = 1.0
TILT_DEG = 2.0


def decided_up(gravity: RigidTransform) -> np.ndarray:
    """The file-frame direction that ``auto`` turns to +z."""
    return gravity.rotation.T @ np.array([0.0, 0.0, 1.0])


def floor_normal(xyz: np.ndarray) -> np.ndarray:
    """Unit normal of the best plane through ``xyz`` (sign free)."""
    centred = xyz - xyz.mean(axis=0)
    return np.linalg.svd(centred, full_matrices=False)[2][-1]


def verdict(gravity: RigidTransform, truth: np.ndarray) -> tuple[str, float]:
    """('right' | 'kept' | 'wrong', angle in degrees between +z and where ``auto`` turns the true up).

    *kept*: the true up stays within ``MAX_TILT_DEG`` of where the file had it (no quarter or half
    turn: what ``up_axis='z'`` does); *wrong*: any other turn."""
    turned = gravity.rotation @ truth
    error = math.degrees(math.acos(float(np.clip(turned[2], -1.0, 1.0))))
    if error <= RIGHT_DEG:
        return "right", error
    moved = math.degrees(math.acos(float(np.clip(turned @ truth, -1.0, 1.0))))
    return ("kept" if moved <= MAX_TILT_DEG else "wrong"), error


def judge(name: str, kind: str, cloud: PointCloud | None, splats: GaussianSplat | None, true_up: np.ndarray) -> list[dict]:
    """One scan written z-up, y-up and y-down: what auto decides on each, against the truth."""
    rows = []
    for file, axes in FILES.items():
        to_file = RigidTransform(axes)
        c = None if cloud is None else to_file.point_cloud(cloud)
        s = None if splats is None else to_file.gaussians(splats)
        gravity = scan_gravity(c, s, UpAxis.AUTO)
        truth = axes @ true_up
        result, error = verdict(gravity, truth)
        rows.append({"scan": name, "kind": kind, "file": file, "result": result, "error_deg": round(error, 3),
                     "identity": gravity.is_identity, "decided_up": [round(float(v), 4) for v in decided_up(gravity)],
                     "true_up": [round(float(v), 4) for v in truth]})
    return rows


def true_up_of(scene) -> np.ndarray:
    floor_ids = [o.id for o in scene.graph.objects if o.label == "floor"]
    keep = np.isin(scene.point_object_ids, floor_ids)
    normal = floor_normal(scene.point_cloud.xyz[keep].astype(np.float64))
    return normal if normal[2] > 0 else -normal


def tilted(scene, seed: int):
    rng = np.random.default_rng(seed)
    axis = np.array([*rng.normal(size=2), 0.0])
    axis /= np.linalg.norm(axis)
    from scipy.spatial.transform import Rotation

    turn = RigidTransform.about(Rotation.from_rotvec(math.radians(TILT_DEG) * axis).as_matrix(),
                                scene.point_cloud.xyz.mean(axis=0))
    return replace(scene, point_cloud=turn.point_cloud(scene.point_cloud))


def room_scans(rooms: int, start: int = 0):
    """(name, kind, scene) of the generated rooms: test-split indices from ``start`` on."""
    v3 = SynthConfig.preset("v3", scan_artifact_strength=1.0, make_gaussians=False)
    for i in range(rooms):
        yield f"v3-art-{i}", "room v3+artifacts", generate_scene(scene_seed("test", start + i), v3)
    for room_type in ("hallway", "bathroom"):
        config = SynthConfig.preset("v3", scan_artifact_strength=1.0, make_gaussians=False, room_types=[room_type])
        for i in range(max(2, rooms // 4)):
            yield f"{room_type}-{i}", f"room {room_type}+artifacts", generate_scene(scene_seed("test", start + 1000 + i), config)
    ceiling = SynthConfig.preset("v3", make_gaussians=False, ceiling_probability=1.0)
    for i in range(max(2, rooms // 4)):
        scene = generate_scene(scene_seed("test", start + 2000 + i), ceiling)
        for walls, keep in ((1, 1.0), (2, 1.0), (2, 0.3)):
            yield (f"ceiling-{i}-unscanned{walls}-keep{keep:g}", "room full/partial ceiling, unscanned walls",
                   apply_artifacts(scene, ScanArtifacts(unscanned_walls=walls, ceiling_keep=keep), np.random.default_rng(i)))


def splat_rows(folder: Path | None) -> list[dict]:
    """The real captures: what auto decides and the evidence (no ground truth)."""
    rows = []
    for path in sorted(folder.iterdir()) if folder is not None else []:
        if path.suffix not in (".ply", ".spz", ".splat"):
            continue
        scan = read_scan(path)
        splats = scan if isinstance(scan, GaussianSplat) else None
        cloud = scan if isinstance(scan, PointCloud) else None
        gravity = scan_gravity(cloud, splats, UpAxis.AUTO)
        xyz = _sample(cloud, splats, 0)
        estimate = None if xyz is None else estimate_up(xyz)
        row = {"scan": path.name, "kind": "real splat", "n": len(scan), "identity": gravity.is_identity,
               "decided_up": [round(float(v), 4) for v in decided_up(gravity)],
               "extent_xyz": [round(float(v), 3) for v in np.ptp(np.asarray(scan.xyz), axis=0)]}
        if estimate is not None:
            row |= {"axes": estimate.axes.round(3).tolist(), "extents": estimate.extents.round(3).tolist(),
                    "skews": estimate.skews.round(3).tolist(),
                    "furniture_skews": estimate.furniture_skews.round(3).tolist(), "chosen": estimate.chosen}
        rows.append(row)
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rooms", type=int, default=20, help="v3 test rooms with artifacts (plus smaller sets)")
    parser.add_argument("--start", type=int, default=0, help="first test-split index (rooms the thresholds were not set on)")
    parser.add_argument("--objects", type=int, default=8)
    parser.add_argument("--blobs", type=int, default=4)
    parser.add_argument("--splats", type=Path, default=None, help="a folder of real splat captures (.ply, .spz, .splat)")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    started = time.perf_counter()
    rows = splat_rows(args.splats)
    for i in range(args.objects):
        cloud, gt = single_object(i)
        rows += judge(f"object-{i}:{gt.objects[0].label}", "single object", cloud, None, np.array([0.0, 0.0, 1.0]))
    for i in range(args.blobs):
        rows += judge(f"outdoor-{i}", "outdoor blob", outdoor_blob(i), None, np.array([0.0, 0.0, 1.0]))
    for name, kind, scene in room_scans(args.rooms, args.start):
        rows += judge(name, kind, scene.point_cloud, None, true_up_of(scene))
        if kind == "room v3+artifacts":
            turned = tilted(scene, len(rows))
            rows += judge(f"{name}+tilt{TILT_DEG:g}", "room v3+artifacts tilted 2 deg", turned.point_cloud, None,
                          _tilted_up(scene, turned))
        print(f"{name}: {[r['result'] for r in rows[-3:]]}", flush=True)
    for row in rows:
        print(json.dumps(row))
    print("summary (kind, file): right / kept / wrong")
    keys = sorted({(r["kind"], r.get("file", "-")) for r in rows if "result" in r})
    for kind, file in keys:
        picked = [r for r in rows if r["kind"] == kind and r.get("file") == file]
        counts = {k: sum(r["result"] == k for r in picked) for k in ("right", "kept", "wrong")}
        worst = max(r["error_deg"] for r in picked if r["result"] == "right") if counts["right"] else float("nan")
        print(f"  {kind:45s} {file:7s} {counts['right']:3d} / {counts['kept']:3d} / {counts['wrong']:3d}"
              f"   (max error when right {worst:.2f} deg)")
    print(f"{time.perf_counter() - started:.0f} s")
    if args.out is not None:
        args.out.write_text(json.dumps(rows, indent=1), encoding="utf-8")
    return 0


def _tilted_up(scene, turned) -> np.ndarray:
    """Gravity of the tilted room: its floor plane after the turn."""
    return true_up_of(replace(scene, point_cloud=turned.point_cloud))


if __name__ == "__main__":
    raise SystemExit(main())
