"""``rewriter signature show|check`` through ``rewriter.cli``: output, exit codes, messages."""

from __future__ import annotations

from pathlib import Path

import pytest

from rewriter import cli
from rewriter.robot.signature import load_signature

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = sorted((ROOT / "signatures").glob("*.toml"))
BAD = Path(__file__).resolve().parent / "data" / "signatures" / "bad"


def expected_key(path: Path) -> str:
    """The key named by a bad file's ``# expected key:`` header line ("" for a syntax error)."""
    line = next(li for li in path.read_text().splitlines() if li.startswith("# expected key:"))
    key = line.removeprefix("# expected key:").strip()
    return "" if key.startswith("(none") else key


BAD_FILES = {p.stem: expected_key(p) for p in sorted(BAD.glob("*.toml"))}


@pytest.fixture(autouse=True)
def only_the_signature_command(monkeypatch: pytest.MonkeyPatch) -> None:
    # Other sub-commands are written in parallel; these tests must not depend on them.
    monkeypatch.setattr(cli, "_COMMANDS", ("signature",))


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_check_accepts_a_shipped_signature_and_prints_its_hash(path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["signature", "check", str(path)]) == 0
    out = capsys.readouterr().out
    assert out == f"{path}: ok (hash {load_signature(path).hash})\n"


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_show_prints_the_parameters_actuators_and_hash(path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    sig = load_signature(path)
    assert cli.main(["signature", "show", str(path)]) == 0
    out = capsys.readouterr().out
    assert sig.serial in out and sig.model in out and sig.hash in out
    for name in sig.kinematics.joint_names:
        assert f"\n{name} " in out
    for actuator in sig.actuators:
        assert f" {actuator.axis} " in out
    assert "nominal" in out and "identified" in out and "difference" in out


def test_show_lists_nominal_identified_and_difference_in_file_units(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["signature", "show", str(ROOT / "signatures" / "prexyt-ets.toml")]) == 0
    rows = {line.split()[0]: line.split() for line in capsys.readouterr().out.splitlines() if line.strip()}
    assert rows["s"][1:] == ["394", "393.517", "-0.483", "mm"]
    assert rows["d1"][1:] == ["115", "116.007", "+1.007", "mm"]
    assert rows["d3"][1:] == ["0", "0.704", "+0.704", "mm"]
    assert rows["rho1"][1:6] == ["A", "5.08", "8000", "-0.00069", "[0,"]


@pytest.mark.parametrize("name", sorted(BAD_FILES))
def test_check_rejects_a_bad_file_naming_the_key(name: str, capsys: pytest.CaptureFixture[str]) -> None:
    path = BAD / f"{name}.toml"
    assert cli.main(["signature", "check", str(path)]) == 3
    captured = capsys.readouterr()
    assert captured.out == ""
    key = BAD_FILES[name]
    assert captured.err.startswith(f"error: {path}: {key}: " if key else f"error: {path}: not valid TOML")


def test_show_rejects_a_bad_file_too(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["signature", "show", str(BAD / "nan-lead-error.toml")]) == 3
    assert "actuator[0].lead_error" in capsys.readouterr().err


def test_signature_needs_an_action() -> None:
    with pytest.raises(SystemExit) as caught:
        cli.main(["signature"])
    assert caught.value.code == 2
