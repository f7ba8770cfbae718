"""Signature loading: validation errors name the key, values are SI and read-only, hashing is stable."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from rewriter.errors import SignatureError
from rewriter.robot.kinematics import Table
from rewriter.robot.signature import load_signature, parse_signature

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = sorted((ROOT / "signatures").glob("*.toml"))
DATA = Path(__file__).resolve().parent / "data" / "signatures"



def expected_key(path: Path) -> str:
    """The key a bad file's error must name, from its ``# expected key:`` header line."""
    for line in path.read_text().splitlines():
        if line.startswith("# expected key:"):
            key = line.removeprefix("# expected key:").strip()
            return "" if key.startswith("(none") else key
    raise AssertionError(f"{path} has no '# expected key:' line")


#: Each bad file and the key its error must name ("" for a TOML syntax error).
BAD_FILES = {p.stem: expected_key(p) for p in sorted((DATA / "bad").glob("*.toml"))}


def test_the_bad_file_table_covers_the_validation_rules() -> None:
    # One file per rule the issue lists, at least: unknown key, missing key, wrong
    # unit, non-monotone table, wrong actuator count, NaN.
    assert len(BAD_FILES) >= 30
    assert {"unknown-top-key", "missing-nominal-s", "wrong-length-unit", "non-monotone-table",
            "too-few-actuators", "nan-lead-error"} <= set(BAD_FILES)


@pytest.mark.parametrize("name", sorted(BAD_FILES))
def test_a_bad_file_raises_signature_error_naming_the_file_and_key(name: str) -> None:
    path = DATA / "bad" / f"{name}.toml"
    with pytest.raises(SignatureError) as caught:
        load_signature(path)
    error = caught.value
    assert error.key == BAD_FILES[name]
    assert error.path == str(path)
    assert str(error).startswith(f"{path}: {BAD_FILES[name]}" if BAD_FILES[name] else f"{path}: not valid TOML")
    assert error.exit_code == 3


def test_a_missing_file_is_a_signature_error() -> None:
    with pytest.raises(SignatureError, match="cannot read"):
        load_signature(DATA / "no-such-file.toml")


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_every_shipped_signature_loads(path: Path) -> None:
    signature = load_signature(path)
    assert signature.path == str(path)
    assert len(signature.actuators) == len(signature.kinematics.joint_names)
    assert len(signature.hash) == 64


def test_the_four_issue_signatures_are_shipped() -> None:
    assert {p.name for p in SHIPPED} >= {
        "prexyt-ets.toml",
        "prexyt-nominal.toml",
        "xytheta-femto.toml",
        "cartesian-example.toml",
    }


def test_prexyt_ets_holds_the_papers_values_in_si() -> None:
    sig = load_signature(ROOT / "signatures" / "prexyt-ets.toml")
    assert sig.serial == "ETS-PREXYT-001"
    assert (sig.model, sig.length_unit, sig.angle_unit) == ("prexyt", "mm", "deg")
    assert sig.length_scale == 1e-3 and sig.angle_scale == math.pi / 180
    mm = 1e-3  # the loader multiplies by the unit's scale, once
    # §6.3 and §6.4 of the PreXYT paper.
    assert (sig.nominal.s, sig.nominal.d1, sig.nominal.d3) == (394.0 * mm, 115.0 * mm, 0.0)
    assert (sig.identified.s, sig.identified.d1, sig.identified.d3) == (393.517 * mm, 116.007 * mm, 0.704 * mm)
    assert [a.lead_error for a in sig.actuators] == [-0.690e-3, -0.454e-3, -0.358e-3]
    assert [a.axis for a in sig.actuators] == ["A", "B", "C"]
    assert all(a.counts_per_rev == 8000 and a.lead == 5.080 * mm for a in sig.actuators)
    assert [a.travel for a in sig.actuators] == [(0.0, 170.0 * mm), (0.0, 300.0 * mm), (0.0, 300.0 * mm)]
    assert sig.gcode is not None and sig.gcode.space == "cartesian"
    assert dict(sig.gcode.words) == {"x": "X", "y": "Y", "theta": "C"}
    assert not sig.is_identity


def test_the_nominal_prexyt_signature_is_an_identity() -> None:
    sig = load_signature(ROOT / "signatures" / "prexyt-nominal.toml")
    assert sig.is_identity
    assert sig.identified == sig.nominal


def test_xytheta_femto_is_model_v_of_table_iv_in_micrometres() -> None:
    sig = load_signature(ROOT / "signatures" / "xytheta-femto.toml")
    um, deg = 1e-6, math.pi / 180
    assert sig.nominal.x_r == pytest.approx(9572.902 * um, rel=1e-15)
    assert sig.nominal.xi == pytest.approx(math.pi, rel=1e-15)
    assert sig.identified.x_r == pytest.approx(9572.904 * um, rel=1e-15)
    assert sig.identified.y_r == pytest.approx(7795.858 * um, rel=1e-15)
    assert sig.identified.xi == pytest.approx(177.685 * deg, rel=1e-15)
    assert sig.identified.alpha == pytest.approx(-0.107 * deg, rel=1e-15)
    for name in ("ex", "ey", "hax", "hay"):
        assert isinstance(getattr(sig.identified, name), Table)
        assert getattr(sig.nominal, name) is None
    # The period of the illustrative lead-screw table is the 400 µm thread pitch.
    ex = sig.identified.ex
    assert ex(np.array([100e-6, 500e-6, 900e-6])) == pytest.approx([3.0e-6] * 3, abs=1e-12)


def test_tables_and_parameters_are_read_only() -> None:
    sig = load_signature(DATA / "good-prexyt.toml")
    table = sig.actuators[1].error_table
    assert table is not None
    with pytest.raises(ValueError):
        table.error[0] = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        sig.serial = "other"  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        sig.identified.s = 1.0  # type: ignore[misc]
    with pytest.raises(TypeError):
        sig.gcode.words["x"] = "Z"  # type: ignore[index, union-attr]


def test_identified_keys_left_out_keep_their_nominal_values() -> None:
    sig = load_signature(DATA / "good-prexyt.toml")
    assert sig.identified.s == 393.5 * 1e-3 and sig.identified.d1 == 116.0 * 1e-3
    assert sig.identified.d3 == sig.nominal.d3 == 0.0
    assert sig.identified.leg1_angle == 0.0 and (sig.identified.tool_x, sig.identified.tool_y) == (0.0, 0.0)


def test_units_are_converted_once_at_the_edge() -> None:
    sig = load_signature(DATA / "good-cartesian-2axis.toml")
    inch = 0.0254
    assert sig.length_scale == inch and sig.angle_scale == 1.0
    assert sig.identified.xy == 0.0005
    assert (sig.identified.origin_x, sig.identified.origin_y) == (0.002 * inch, -0.001 * inch)
    y = sig.actuators[1]
    assert y.lead == 0.2 * inch and y.travel == (0.0, 8.0 * inch)
    assert y.error_table is not None and y.error_table_reverse is not None
    np.testing.assert_array_equal(y.error_table.at, np.array([0.0, 2.0, 4.0, 6.0, 8.0]) * inch)
    np.testing.assert_array_equal(y.error_table_reverse.error, np.array([0.0003, 0.0005, 0.0006]) * inch)


def test_the_same_robot_in_micrometres_and_millimetres_has_the_same_si_values() -> None:
    text = (DATA / "good-prexyt.toml").read_text()
    in_mm = parse_signature(text)
    in_um = parse_signature(
        text.replace('length_unit = "mm"', 'length_unit = "um"')
        .replace("394.0", "394000.0")
        .replace("393.5", "393500.0")
        .replace("116.0", "116000.0")
        .replace("115.0", "115000.0")
        .replace("lead = 5.08", "lead = 5080.0")
        .replace("170.0", "170000.0")
        .replace("300.0", "300000.0")
        .replace("100.0, 200.0", "100000.0, 200000.0")
        .replace("0.004, -0.002, 0.001", "4.0, -2.0, 1.0")
    )
    assert in_um.identified.s == pytest.approx(in_mm.identified.s, rel=1e-15)
    assert in_um.actuators[1].lead == pytest.approx(in_mm.actuators[1].lead, rel=1e-15)
    np.testing.assert_allclose(in_um.actuators[1].error_table.error, in_mm.actuators[1].error_table.error, rtol=1e-15)


def test_hash_ignores_key_order_comments_and_number_spelling() -> None:
    text = (DATA / "good-prexyt.toml").read_text()
    reordered = (
        text.replace(
            'length_unit = "mm"\nangle_unit = "deg"', '# units\nangle_unit = "deg"\nlength_unit = "mm"   # metric'
        )
        .replace("s = 394.0\nd1 = 115.0", "d1 = 115\ns = 3.94e2")
        .replace('x = "X"\ny = "Y"', 'y = "Y"\nx = "X"')
    )
    assert reordered != text
    assert parse_signature(reordered).hash == parse_signature(text).hash


def test_hash_treats_an_explicit_nominal_value_like_a_left_out_key() -> None:
    text = (DATA / "good-prexyt.toml").read_text()
    explicit = text.replace("d1 = 116.0\n", "d1 = 116.0\nd3 = 0.0\nleg1_angle = 0.0\n")
    assert parse_signature(explicit).hash == parse_signature(text).hash


@pytest.mark.parametrize(
    ("old", "new"),
    [
        ("s = 393.5", "s = 393.6"),
        ('axis = "C"', 'axis = "D"'),
        ("0.004, -0.002", "0.004, -0.003"),
        ('serial = "TEST-PREXYT"', 'serial = "TEST-2"'),
    ],
)
def test_hash_changes_with_any_value(old: str, new: str) -> None:
    text = (DATA / "good-prexyt.toml").read_text()
    assert old in text
    assert parse_signature(text.replace(old, new)).hash != parse_signature(text).hash


def test_provenance_is_kept_read_only() -> None:
    sig = load_signature(ROOT / "signatures" / "prexyt-ets.toml")
    assert sig.provenance["identified"] == "2011-06-17"
    with pytest.raises(TypeError):
        sig.provenance["method"] = "x"  # type: ignore[index]
