"""``graphwrit3r inspect`` prints one JSON object, or a typed error with a non-zero exit.

One test goes through a real ``python -m graphwrit3r inspect`` subprocess; the others call the
same dispatcher in-process (a subprocess pays the package's full import time again).
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np

from graphwrit3r.cli import main
from graphwrit3r.cli_output import EXIT_BAD_INPUT
from graphwrit3r.model.io import write_point_cloud_ply, write_spz


def test_inspect_point_cloud_subprocess(tmp_path, make_cloud):
    cloud = make_cloud(64)
    cloud.xyz[0] = np.nan
    write_point_cloud_ply(tmp_path / "a.ply", cloud)
    proc = subprocess.run([sys.executable, "-m", "graphwrit3r", "inspect", str(tmp_path / "a.ply")],
                          capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["format"] == "ply_point_cloud" and out["modality"] == "point_cloud"
    assert (out["count"], out["kept"], out["dropped"]) == (64, 63, {"non_finite": 1})
    np.testing.assert_allclose(out["bounds"], [cloud.xyz[1:].min(0), cloud.xyz[1:].max(0)], rtol=1e-6)


def test_inspect_bad_file(tmp_path, capsys):
    (tmp_path / "bad.ply").write_bytes(b"ply\nformat ascii 1.0\nelement vertex 3\n")
    rc = main(["inspect", str(tmp_path / "bad.ply")])
    captured = capsys.readouterr()
    out = json.loads(captured.err.splitlines()[-1])
    assert rc == EXIT_BAD_INPUT and not captured.out
    assert out["error"]["code"] == "ply_header_invalid" and out["error"]["message"]


def test_inspect_splats_with_budget(tmp_path, capsys, make_splat):
    write_spz(tmp_path / "s.spz", make_splat(500), version=3)
    rc = main(["inspect", str(tmp_path / "s.spz"), "--max-points", "100", "--notes"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0
    assert out["modality"] == "gaussians" and out["format"] == "spz"
    assert out["kept"] <= 100 and out["dropped"]["downsampled"] == 500 - out["kept"]
    assert any("downsampled" in note for note in out["notes"])
