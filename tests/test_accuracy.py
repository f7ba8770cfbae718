"""``rewriter accuracy``: ISO 9283 AP and RP (Bonev et al. eqs. 7-10) from repeated measurements."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from independent import ROOT, prexyt_inverse

from rewriter.cli import main

NOMINAL = ROOT / "signatures" / "prexyt-nominal.toml"


def test_hand_computed_pose(tmp_path, capsys):
    # Commanded (200, 100); measured (201, 100), (199, 100), (200, 103): barycentre (200, 101), so AP = 1;
    # distances sqrt 2, sqrt 2, 2: mean 1.609476, sample sd 0.338204, RP = 1.609476 + 3 x 0.338213.
    csv = tmp_path / "m.csv"
    csv.write_text("target_x,target_y,target_theta,measured_x,measured_y\n"
                   "200,100,0,201,100\n200,100,0,199,100\n200,100,0,200,103\n")
    out = tmp_path / "a.json"
    assert main(["accuracy", str(csv), "-s", str(NOMINAL), "--json", str(out)]) == 0
    (pose,) = json.loads(out.read_text())["measured"]
    assert pose["rows"] == 3 and abs(pose["ap"] - 1.0) < 1e-12
    assert abs(pose["rp"] - (1.6094757 + 3 * 0.3382040)) < 1e-6
    assert pose["rp_angle"] is None
    assert "AP max 1.000000" in capsys.readouterr().out


def _session(path: Path, rng: np.random.Generator, bias: np.ndarray, sigma: float, joints: bool) -> Path:
    poses = np.array([[150, 100, 0], [201, 137.5, 0], [250, 200, 10], [180, 80, -5], [260, 150, 15.0]])
    rows = []
    for pose, b in zip(poses, bias, strict=True):
        for _ in range(30):
            measured = pose[:2] + b + rng.normal(0, sigma, 2)
            commanded = prexyt_inverse({"s": 394.0, "d1": 115.0, "d3": 0.0}, pose[None])[0] if joints else pose
            rows.append(",".join(f"{v:.9f}" for v in (*commanded, *measured)))
    head = "rho1,rho2,rho3" if joints else "target_x,target_y,target_theta"
    path.write_text(f"{head},measured_x,measured_y\n" + "\n".join(rows) + "\n")
    return path


def test_ap_and_rp_of_a_simulated_session_before_and_after(tmp_path, capsys):
    rng = np.random.default_rng(9)
    bias = np.array([[1.0, 0.2], [0.9, 0.5], [1.1, -0.3], [0.7, 0.1], [1.2, 0.4]])
    before = _session(tmp_path / "before.csv", rng, bias, 0.010, joints=True)
    after = _session(tmp_path / "after.csv", rng, bias * 0.01, 0.010, joints=False)
    out = tmp_path / "a.json"
    assert main(["accuracy", str(before), str(after), "-s", str(NOMINAL), "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    for label, scale in (("before", 1.0), ("after", 0.01)):
        assert len(data[label]) == 5
        for pose, b in zip(data[label], bias * scale, strict=True):
            # AP is the bias, within the barycentre's scatter (sigma sqrt(2/30) radially).
            assert abs(pose["ap"] - np.linalg.norm(b)) < 4 * 0.010 * np.sqrt(2 / 30)
            # Radial distances of a 2-D Gaussian: mean 1.2533 sigma, sd 0.6551 sigma: RP about 3.2186 sigma.
            assert abs(pose["rp"] - 3.2186 * 0.010) < 0.25 * 3.2186 * 0.010
    text = capsys.readouterr().out
    assert "before: 5 poses" in text and "after: 5 poses" in text


def test_missing_commanded_pose_is_an_error(tmp_path, capsys):
    csv = tmp_path / "m.csv"
    csv.write_text("rho1,measured_x,measured_y\n1,2,3\n")
    assert main(["accuracy", str(csv), "-s", str(NOMINAL)]) == 123
    assert "m.csv:1:1" in capsys.readouterr().err
