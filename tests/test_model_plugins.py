"""Models as plug-ins: a model declares its keys and checks, and the signature loader learns them.

A toy model written here (a one-joint linear stage with a scale key that must
be positive and an error angle bounded by the model) is registered the way a
new robot model is, and its signatures are validated, shown and rewritten
without any edit to the loader. The planar models' link lengths are checked
the same way (they used to load at zero or below).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pytest

from rewriter import cli
from rewriter.errors import SignatureError
from rewriter.robot.kinematics import JointKind, KinematicModel, ParamKey, VectorParameters, register_model
from rewriter.robot.signature import parse_signature

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class StageParameters(VectorParameters):
    gain: float
    tilt: float = 0.0
    names: ClassVar[tuple[str, ...]] = ("gain", "tilt")


class StageModel(KinematicModel):
    """x = gain · cos(tilt) · u: a stage whose screw is tilted out of the measuring direction."""

    name = "toy-stage"
    parameter_type = StageParameters
    joint_names = ("u",)
    pose_names = ("x",)
    joint_kinds = (JointKind.PRISMATIC,)
    pose_kinds = (JointKind.PRISMATIC,)
    parameter_keys = (ParamKey("gain", "length", positive=True), ParamKey("tilt", "angle", 0.0, max_abs=0.1))

    def parameters(self, values: Mapping[str, Any]) -> StageParameters:
        return StageParameters(gain=float(values["gain"]), tilt=float(values["tilt"]))

    def forward(self, params: StageParameters, joints) -> np.ndarray:
        q = np.asarray(joints, dtype=float)
        return q * (params.gain / 1e-3) * np.cos(params.tilt)  # gain in m per mm of travel: 1 mm nominal


@pytest.fixture
def toy_model(monkeypatch: pytest.MonkeyPatch) -> None:
    from rewriter.robot import kinematics

    monkeypatch.setattr(kinematics, "_MODELS", dict(kinematics._MODELS))
    register_model("toy-stage", {1: StageModel()})


def toy_signature(nominal: str = "gain = 1.0", identified: str = "gain = 1.001\ntilt = 2.0") -> str:
    return f"""schema = "rewriter-signature/1"
[robot]
serial = "TOY-1"
model = "toy-stage"
length_unit = "mm"
angle_unit = "deg"
[nominal]
{nominal}
[identified]
{identified}
[[actuator]]
joint = "u"
axis = "X"
lead = 1.0
counts_per_rev = 10000
travel = [0.0, 100.0]
[gcode]
x = "X"
space = "cartesian"
"""


def test_a_registered_model_is_loaded_shown_and_rewritten(toy_model, tmp_path: Path, capsys) -> None:
    sig = tmp_path / "toy.toml"
    sig.write_text(toy_signature())
    assert cli.main(["signature", "show", str(sig)]) == 0
    out = capsys.readouterr().out
    assert "gain" in out and "tilt" in out and "deg" in out
    program = tmp_path / "p.ngc"
    program.write_text("G21 G90\nG0 X50.0\nM2\n")
    out_path = tmp_path / "out.ngc"
    assert cli.main(["rewrite", str(program), "-s", str(sig), "-o", str(out_path), "-q"]) == 0
    # x = 1.001 cos(2°) u must be 50 mm, so u = 50 / (1.001 cos 2°): the fake target is that u at gain 1.
    expected = 50.0 / (1.001 * np.cos(np.radians(2.0)))
    assert f"X{expected:.4f}" in out_path.read_text()


@pytest.mark.parametrize(("nominal", "identified", "key", "message"), [
    ("gain = 0.0", "", "nominal.gain", "must be positive"),
    ("gain = 1.0", "gain = -1.0", "identified.gain", "must be positive"),
    ("gain = 1.0", "tilt = 6.0", "identified.tilt", "not a calibration result"),
])
def test_a_models_own_checks_are_applied_to_its_keys(toy_model, nominal: str, identified: str, key: str,
                                                     message: str) -> None:
    with pytest.raises(SignatureError, match=message) as error:
        parse_signature(toy_signature(nominal, identified), "toy.toml")
    assert key in str(error.value)


def test_an_unknown_key_names_the_models_keys(toy_model) -> None:
    with pytest.raises(SignatureError, match="allowed here: gain, tilt"):
        parse_signature(toy_signature(identified="gian = 1.0"), "toy.toml")


def test_a_model_without_structure_refuses_a_structure_table(toy_model) -> None:
    with pytest.raises(SignatureError, match=r"structure.*has no \[structure\] table"):
        parse_signature(toy_signature().replace("[nominal]", "[structure]\nkinds = []\n[nominal]"), "toy.toml")


@pytest.mark.parametrize(("name", "key", "value"), [
    ("rr", "OA", "0.0"), ("rr", "AP", "-671.0"), ("rrrrr", "B1P", "0.0"), ("rrrrr", "A1A2", "-300.0"),
    ("prrrp", "a", "0.0"), ("prrrp", "A2P", "-2100.0"),
])
def test_planar_links_of_zero_or_negative_length_are_refused(name: str, key: str, value: str) -> None:
    text = (ROOT / "signatures" / f"{name}-example.toml").read_text()
    section, _, rest = text.partition("[identified]")
    lines = [f"{key} = {value}" if line.split("=")[0].strip() == key else line for line in section.splitlines()]
    with pytest.raises(SignatureError, match="must be positive") as error:
        parse_signature("\n".join(lines) + "\n[identified]" + rest.replace(f"\n{key} =", f"\n#{key} ="),
                        f"{name}.toml")
    assert f"nominal.{key}" in str(error.value)
