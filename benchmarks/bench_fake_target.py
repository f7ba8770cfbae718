"""Benchmark: 10^5 random poses per model through the fake-target core.

For each shipped signature with a distinct model (``prexyt-ets``,
``xytheta-femto``, ``cartesian-example``) it draws joints uniformly inside the
actuators' travel (a revolute joint within ±30°), takes the nominal model's
poses for them as the intended poses, times :func:`rewriter.robot.compensate.fake_targets`
on the whole batch, and prints the time and the largest landing error of the
identified robot for the compensated counts (``landing_poses_from_counts``)
and for the fake Cartesian targets (``landing_poses_from_commanded_poses``),
in the signature's length unit. The issue asks for well under a second and
1e-9 mm before quantisation.

Run it from the repository root::

    .venv/bin/python benchmarks/bench_fake_target.py [N]

This is a benchmark, not a test: it asserts nothing and is not collected by pytest.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from rewriter.robot.compensate import fake_targets, landing_poses_from_commanded_poses, landing_poses_from_counts
from rewriter.robot.kinematics import JointKind
from rewriter.robot.signature import Signature, load_signature

SIGNATURES = Path(__file__).resolve().parents[1] / "signatures"
NAMES = ("prexyt-ets", "xytheta-femto", "cartesian-example")


def intended_poses(sig: Signature, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` poses the nominal robot reaches with joints inside the travel, shape (n, p), SI."""
    lo = np.array([a.travel[0] for a in sig.actuators])
    hi = np.array([a.travel[1] for a in sig.actuators])
    revolute = np.array([k is JointKind.REVOLUTE for k in sig.kinematics.joint_kinds])
    lo = np.where(revolute, np.maximum(lo, -np.pi / 6), lo)
    hi = np.where(revolute, np.minimum(hi, np.pi / 6), hi)
    return sig.kinematics.forward(sig.nominal, lo + (hi - lo) * rng.random((n, lo.size)))


def bench(name: str, n: int) -> None:
    """Time one signature and print one line."""
    sig = load_signature(SIGNATURES / f"{name}.toml")
    poses = intended_poses(sig, n, np.random.default_rng(0))
    fake_targets(sig, poses[:10])  # warm up imports and caches
    start = time.perf_counter()
    fake = fake_targets(sig, poses)
    elapsed = time.perf_counter() - start
    unit = sig.length_scale
    lengths = np.array([k is JointKind.PRISMATIC for k in sig.kinematics.pose_kinds])
    by_counts = sig.kinematics.pose_difference(landing_poses_from_counts(sig, fake.counts), poses)
    by_poses = sig.kinematics.pose_difference(landing_poses_from_commanded_poses(sig, fake.fake_poses), poses)
    print(
        f"{name:<18} {sig.model:<15} n={n:>7}  fake_targets {elapsed * 1e3:8.1f} ms  "
        f"converged {int(fake.converged.sum()):>7}/{n}  "
        f"max landing error: counts {np.max(np.abs(by_counts[:, lengths])) / unit:.2e} {sig.length_unit}, "
        f"fake poses {np.max(np.abs(by_poses[:, lengths])) / unit:.2e} {sig.length_unit}"
    )


def main(argv: list[str]) -> int:
    """Run every model; ``argv[0]`` may give the number of poses (default 10^5)."""
    n = int(argv[0]) if argv else 100_000
    for name in NAMES:
        bench(name, n)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
