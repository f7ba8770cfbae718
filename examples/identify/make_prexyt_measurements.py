"""Simulate a FaroArm measurement session of the PreXYT, for the identify -> rewrite example.

The "real" robot is the paper's identified ETS prototype (signatures/prexyt-ets.toml:
s, d1, d3 and the three lead errors, Bonev et al. 2011 §5-6) with two errors the
paper names but did not identify: a leg 1 orthogonality error of 0.03° (§8) and
a tool point 0.2 mm off the platform centre. It is visited at random poses
inside the travels with |theta| <= 15°, and each visit is "measured" with noise
like the paper's FaroArm: position 1-sigma 0.010 mm per axis (its ±18 µm
point accuracy, §6), orientation 1-sigma 0.008° (two tooling balls ~100 mm
apart: sqrt(2) x 0.010 mm / 100 mm). The joints are written as commanded,
rounded to whole encoder counts, through the nominal drive.

    python examples/identify/make_prexyt_measurements.py > examples/identify/prexyt_measurements.csv

The generator is seeded: the committed CSV is this script's output.
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from rewriter.robot.drive import joints_from_counts
from rewriter.robot.signature import load_signature

ROOT = Path(__file__).resolve().parents[2]
ROWS = 40
SIGMA_POSITION_MM = 0.010
SIGMA_THETA_DEG = 0.008


def hidden_robot():
    ets = load_signature(ROOT / "signatures" / "prexyt-ets.toml")
    geometry = replace(ets.identified, leg1_angle=np.radians(0.03), tool_x=0.2e-3, tool_y=-0.1e-3)
    return ets, geometry


def main() -> None:
    rng = np.random.default_rng(20110617)
    ets, geometry = hidden_robot()
    model = ets.kinematics
    poses = np.column_stack([rng.uniform(0.125, 0.275, 4 * ROWS), rng.uniform(0.03, 0.27, 4 * ROWS),
                             np.radians(rng.uniform(-15, 15, 4 * ROWS))])
    joints = model.inverse(ets.nominal, poses).joints
    per_count = np.array([a.joint_per_count for a in ets.actuators])
    lo = np.array([a.travel[0] for a in ets.actuators]) + 5e-3
    hi = np.array([a.travel[1] for a in ets.actuators]) - 5e-3
    inside = np.all((joints >= lo) & (joints <= hi), axis=1)
    counts = np.round(joints[inside][:ROWS] / per_count)
    reached = model.forward(geometry, joints_from_counts(ets.actuators, counts, real=True))
    noise = rng.normal(size=reached.shape) * np.array([SIGMA_POSITION_MM * 1e-3, SIGMA_POSITION_MM * 1e-3,
                                                       np.radians(SIGMA_THETA_DEG)])
    measured = reached + noise
    out = sys.stdout
    out.write("# Simulated FaroArm measurements of the PreXYT (examples/identify/make_prexyt_measurements.py):\n")
    out.write(f"# joints as commanded (mm, nominal drive, whole counts); measured pose in mm and deg,\n")
    out.write(f"# noise 1-sigma {SIGMA_POSITION_MM} mm per axis and {SIGMA_THETA_DEG} deg.\n")
    out.write("rho1,rho2,rho3,measured_x,measured_y,measured_theta\n")
    for c, m in zip(counts * per_count * 1e3, measured, strict=True):
        out.write(f"{c[0]:.6f},{c[1]:.6f},{c[2]:.6f},{m[0] * 1e3:.4f},{m[1] * 1e3:.4f},{np.degrees(m[2]):.5f}\n")


if __name__ == "__main__":
    main()
