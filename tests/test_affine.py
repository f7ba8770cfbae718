"""The correction as an affine map of program values (rewriter.pipeline.affine)."""

from pathlib import Path

import numpy as np

from rewriter.ir import Dialect
from rewriter.pipeline.affine import affine_correction
from rewriter.pipeline.binding import binding_for
from rewriter.robot.compensate import landing_poses_from_commanded_poses
from rewriter.robot.signature import load_signature

SIGNATURES = Path(__file__).resolve().parent.parent / "signatures"


def test_the_gantrys_map_sends_every_target_where_the_real_gantry_then_lands_on_it():
    signature = load_signature(SIGNATURES / "cartesian-example.toml")
    binding = binding_for(signature, Dialect.GCODE)
    affine = affine_correction(binding, signature, "mm")
    assert affine is not None
    targets = np.random.default_rng(4).uniform(-400, 400, size=(50, 3))
    # The real gantry, given the mapped commands, reaches the targets (the forward model, not the inverse).
    landed = landing_poses_from_commanded_poses(signature, affine(targets) * 1e-3) * 1e3
    assert np.max(np.abs(landed - targets)) < 1e-9
    # The example's squareness couples X to Y and Z, and leaves Z alone from X and Y.
    assert abs(affine.gain[0, 1]) > 1e-5 and affine.gain[2, 0] == 0


def test_inch_programs_get_the_offset_in_inches():
    signature = load_signature(SIGNATURES / "cartesian-example.toml")
    binding = binding_for(signature, Dialect.GCODE)
    mm, inch = affine_correction(binding, signature, "mm"), affine_correction(binding, signature, "in")
    assert np.allclose(inch.offset * 25.4, mm.offset, rtol=0, atol=1e-12)
    assert np.allclose(inch.matrix, mm.matrix, rtol=0, atol=1e-12)


def test_a_parallel_table_is_not_affine():
    signature = load_signature(SIGNATURES / "prexyt-ets.toml")
    assert affine_correction(binding_for(signature, Dialect.GCODE), signature, "mm") is None


def test_read_off_the_correction_it_agrees_with_the_analytic_counts_map_of_galil_run_time_targets():
    from rewriter.robot.compensate import affine_counts

    signature = load_signature(SIGNATURES / "cartesian-example.toml")
    counts = affine_counts(signature)
    read_off = affine_correction(binding_for(signature, Dialect.GALIL), signature, None)
    assert counts is not None and read_off is not None
    assert np.allclose(read_off.matrix, counts.matrix, rtol=0, atol=1e-11)
    assert np.allclose(read_off.offset, counts.offset, rtol=0, atol=1e-6)  # counts
