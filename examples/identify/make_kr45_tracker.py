"""Simulate a laser-tracker session of the KR45-sized arm, for the identify example with reflectors.

SIMULATED DATA, NOT A MEASUREMENT. The "real" arm is the illustrative robot of
signatures/kr45-example.toml ([identified] frames and gear errors, tenths of a
millimetre and hundredths of a degree off the nominal). A laser tracker stands
about 3 m from it, turned 38° and tilted by about a degree (its frame is unknown to
identify), and measures three reflectors on the tool, 70 mm around the tool
point, at 50 random configurations (70% of each travel, the wrist clear of its
singularity), with 0.02 mm of Gaussian noise per axis (about what a tracker's
±15 µm + 6 µm/m gives at 3 m). The joints are written as commanded, in whole
encoder counts, through the nominal drive.

    python examples/identify/make_kr45_tracker.py > examples/identify/kr45_tracker.csv

The generator is seeded: the committed CSV is this script's output.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from rewriter.robot.drive import joints_from_counts
from rewriter.robot.signature import load_signature

ROOT = Path(__file__).resolve().parents[2]
ROWS = 50
SIGMA_MM = 0.02
TRACKER_TURN = Rotation.from_euler("ZYX", [38.0, 1.5, -0.8], degrees=True)
TRACKER_SHIFT_MM = np.array([2500.0, -1200.0, -400.0])
REFLECTORS_MM = np.array([[60.0, 0.0, -30.0], [-30.0, 52.0, -30.0], [-30.0, -52.0, -30.0]])


def configurations(rng: np.random.Generator, travels: np.ndarray) -> np.ndarray:
    """Joints (rad) over 70% of each travel, A4 and A6 within ±120°, |A5| >= 15°."""
    travels = travels.copy()
    travels[[3, 5]] = np.clip(travels[[3, 5]], np.radians(-120), np.radians(120))
    middle, half = travels.mean(axis=1), (travels[:, 1] - travels[:, 0]) / 2
    q = rng.uniform(middle - 0.7 * half, middle + 0.7 * half, (ROWS, 6))
    q[:, 4] = np.where(np.abs(q[:, 4]) < np.radians(15), np.radians(15) * np.sign(q[:, 4] + 1e-12), q[:, 4])
    return q


def main() -> None:
    rng = np.random.default_rng(2004)  # ROSY's year
    arm = load_signature(ROOT / "signatures" / "kr45-example.toml")
    travels = np.array([a.travel for a in arm.actuators])
    per_count = np.array([a.joint_per_count for a in arm.actuators])
    counts = np.round(configurations(rng, travels) / per_count)
    tools = arm.kinematics.tool_transforms(arm.identified, joints_from_counts(arm.actuators, counts, real=True))
    points = tools[:, None, :3, 3] * 1e3 + REFLECTORS_MM @ np.swapaxes(tools[:, :3, :3], 1, 2)
    seen = TRACKER_TURN.apply(points.reshape(-1, 3)).reshape(points.shape) + TRACKER_SHIFT_MM
    seen += rng.normal(0.0, SIGMA_MM, seen.shape)
    out = sys.stdout
    out.write("# SIMULATED laser-tracker session of the KR45-sized arm (examples/identify/make_kr45_tracker.py):\n")
    out.write("# joints as commanded (deg, nominal drive, whole counts); three reflectors on the tool measured\n")
    out.write(f"# in the tracker's own frame (mm), noise 1-sigma {SIGMA_MM} mm per axis.\n")
    out.write("a1,a2,a3,a4,a5,a6," + ",".join(f"measured_r{j}_{c}" for j in (1, 2, 3) for c in "xyz") + "\n")
    for c, m in zip(np.degrees(counts * per_count), seen.reshape(ROWS, -1), strict=True):
        out.write(",".join(f"{v:.6f}" for v in c) + "," + ",".join(f"{v:.4f}" for v in m) + "\n")


if __name__ == "__main__":
    main()
