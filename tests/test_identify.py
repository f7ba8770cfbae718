"""``rewriter identify``: hidden robots, simulated instruments, and what the fit claims about itself.

The robots here are written out from the papers' definitions (the PreXYT of
Bonev et al. §2.1 with the leg 1 orthogonality error and tool offset as the
kinematics module documents them), never through ``rewriter.robot.kinematics``;
their parameters stay in this file. Measurements get Gaussian noise like a
FaroArm's (10 µm per axis, 0.008° in orientation).
"""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
from independent import ROOT, absolute_words, prexyt_inverse

from rewriter.cli import main
from rewriter.identify import identify, measurement_columns, problem_from_table, read_table
from rewriter.robot.signature import load_signature

NOMINAL = ROOT / "signatures" / "prexyt-nominal.toml"
SIGMA_MM, SIGMA_DEG = 0.010, 0.008
#: The hidden robot: what the tests know and identify must find (mm, deg, relative).
HIDDEN = {"s": 393.517, "d1": 116.007, "d3": 0.704, "leg1_angle": 0.03, "tool_x": 0.2, "tool_y": -0.1,
          "rho1.lead_error": -0.690e-3, "rho2.lead_error": -0.454e-3, "rho3.lead_error": -0.358e-3}
MM_PER_COUNT = 5.080 / 8000


def hidden_forward(p: dict, rho_commanded: np.ndarray) -> np.ndarray:
    """§2.1 with leg 1 at 90° + a and a tool point: C on x' and on leg 1's line; pose in mm, deg."""
    lead = np.array([p[f"rho{i}.lead_error"] for i in (1, 2, 3)])
    r1, r2, r3 = (np.round(rho_commanded / MM_PER_COUNT) * MM_PER_COUNT * (1 + lead)).T
    theta = np.arctan2(r3 + p["d3"] - r2, p["s"])
    t, ta = np.tan(theta), np.tan(np.radians(p["leg1_angle"]))
    cx = (r1 + p["d1"] - r2 * ta) / (1 + t * ta)
    cy = r2 + cx * t
    x = cx + np.cos(theta) * p["tool_x"] - np.sin(theta) * p["tool_y"]
    y = cy + np.sin(theta) * p["tool_x"] + np.cos(theta) * p["tool_y"]
    return np.stack([x, y, np.degrees(theta)], axis=-1)


def commanded_joints(rng: np.random.Generator, rows: int) -> np.ndarray:
    """Joint commands (mm) of poses spread over the workspace, |theta| <= 15°, inside the travels."""
    poses = np.column_stack([rng.uniform(125, 275, 4 * rows), rng.uniform(30, 270, 4 * rows),
                             rng.uniform(-15, 15, 4 * rows)])
    rho = prexyt_inverse({"s": 394.0, "d1": 115.0, "d3": 0.0}, poses)
    inside = np.all((rho > 5) & (rho < np.array([165, 295, 295])), axis=1)
    return np.round(rho[inside][:rows] / MM_PER_COUNT) * MM_PER_COUNT


def measure(rng: np.random.Generator, rho: np.ndarray, hidden: dict = HIDDEN) -> np.ndarray:
    reached = hidden_forward(hidden, rho)
    return reached + rng.normal(size=reached.shape) * np.array([SIGMA_MM, SIGMA_MM, SIGMA_DEG])


def write_csv(path: Path, rho: np.ndarray, measured: np.ndarray, header: str | None = None) -> Path:
    lines = [header or "rho1,rho2,rho3,measured_x,measured_y,measured_theta"]
    lines += [",".join(f"{v:.7f}" for v in (*r, *m)) for r, m in zip(rho, measured, strict=True)]
    path.write_text("\n".join(lines) + "\n")
    return path


def identified_values(path: Path) -> tuple[dict, dict]:
    """Values (mm, deg, relative) and 1-sigma by name, read back with tomllib."""
    data = tomllib.loads(path.read_text())
    values = {**data["nominal"], **data.get("identified", {})}
    tool = values.pop("tool", [0.0, 0.0])
    values.update({"tool_x": tool[0], "tool_y": tool[1], "leg1_angle": values.get("leg1_angle", 0.0)})
    for a in data["actuator"]:
        values[f"{a['joint']}.lead_error"] = a.get("lead_error", 0.0)
    u = data["uncertainty"]
    std = dict(zip(u["names"], np.sqrt(np.diag(u["covariance"])), strict=True))
    return values, std


@pytest.fixture(scope="module")
def measured_session(tmp_path_factory) -> tuple[Path, Path, Path]:
    """60 measured poses of the hidden robot, identified once from the nominal start file."""
    folder = tmp_path_factory.mktemp("identify")
    rng = np.random.default_rng(7)
    rho = commanded_joints(rng, 60)
    csv = write_csv(folder / "session.csv", rho, measure(rng, rho))
    out, report = folder / "identified.toml", folder / "report.json"
    assert main(["identify", str(csv), "-s", str(NOMINAL), "-o", str(out), "--report", str(report)]) == 0
    return csv, out, report


def test_identify_recovers_the_hidden_prexyt_within_its_reported_uncertainty(measured_session):
    _, out, _ = measured_session
    values, std = identified_values(out)
    assert set(std) == set(HIDDEN)  # every parameter is identifiable from poses spread like these
    for name, truth in HIDDEN.items():
        assert abs(values[name] - truth) < 4 * std[name], (name, values[name], truth, std[name])
    # Far better than the start: d1 started 1 mm off and s 0.5 mm.
    assert abs(values["d3"] - HIDDEN["d3"]) < 0.05 and abs(values["s"] - HIDDEN["s"]) < 0.1


def test_identified_file_keeps_the_start_layout_and_loads(measured_session):
    csv, out, _ = measured_session
    text, start = out.read_text(), NOMINAL.read_text()
    # Every comment line of the start file is still there, in order.
    comments = [line for line in start.splitlines() if line.startswith("#")]
    kept = [line for line in text.splitlines() if line.startswith("#")]
    assert kept[: len(comments)] == comments
    assert text.index("[nominal]") < text.index("[identified]") < text.index("[[actuator]]")
    signature = load_signature(out)
    assert signature.uncertainty is not None and len(signature.uncertainty.names) == len(HIDDEN)
    provenance = signature.provenance
    assert provenance["rows"] == 60 and provenance["measurements"] == str(csv)
    assert 0.005 < provenance["residual_rms"] < 0.03  # the noise is 10 µm per axis: 14 µm radially


def test_report_lists_parameters_residuals_and_correlations(measured_session):
    _, _, report = measured_session
    data = json.loads(report.read_text())
    names = [p["name"] for p in data["parameters"]]
    assert names == list(HIDDEN)
    assert all(p["std"] > 0 for p in data["parameters"])
    assert len(data["residuals"]) == 60 and set(data["residuals"][0]["after"]) == {"x", "y", "theta"}
    assert data["after"]["residual_rms"] < data["before"]["residual_rms"] / 20
    # d1 and tool_x move x alike (cos theta stays near 1 for |theta| <= 15°): reported, not hidden.
    assert any({c["a"], c["b"]} == {"d1", "tool_x"} for c in data["correlations"])
    assert abs(data["noise"]["length_mm"] - SIGMA_MM) < 0.003


def _library_fit(rng: np.random.Generator, rows: int, frame_free: bool = False, transform=None):
    signature = load_signature(NOMINAL)
    rho = commanded_joints(rng, rows)
    measured = measure(rng, rho)
    if transform is not None:
        measured = transform(measured)
    required, optional = measurement_columns(signature)
    table = read_table(write_csv(Path(rng.bytes(4).hex()).with_suffix(".csv").resolve(), rho, measured),
                       required, optional)
    Path(table.path).unlink()
    return identify(problem_from_table(signature, table, frame_free), None)


def _scaled_errors(fit) -> dict[str, float]:
    """(identified - hidden) / reported sigma per parameter."""
    std = fit.std()
    out = {}
    for name, value, unit in zip(fit.space.names, fit.identified, fit.space.units, strict=True):
        out[name] = (value / unit.scale - HIDDEN[name]) / (std[name] / unit.scale)
    return out


def test_reported_sigma_is_honest_over_thirty_seeds(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    z = np.array([[e for e in _scaled_errors(_library_fit(np.random.default_rng(seed), 40)).values()]
                  for seed in range(30)])
    # Honest sigmas make z standard normal: mean z² is chi-square(30)/30 per parameter (sd 0.26), and
    # chi-square(270)/270 pooled (sd 0.086). Bounds at about 3.5 sd, on the side of a too-small sigma too.
    per_parameter = np.mean(z**2, axis=0)
    assert np.all(per_parameter < 2.0) and np.all(per_parameter > 0.35), per_parameter
    assert 0.7 < np.mean(z**2) < 1.3, np.mean(z**2)
    assert np.all(np.abs(np.mean(z, axis=0)) < 3.5 / math.sqrt(30) + 0.3)  # no bias beyond the scatter


def test_frame_free_recovers_the_instrument_and_the_robot(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    angle, shift = np.radians(31.0), np.array([512.0, -233.0])
    rotation = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])

    def instrument(measured):
        out = measured.copy()
        out[:, :2] = measured[:, :2] @ rotation.T + shift
        out[:, 2] += 31.0
        return out

    fit = _library_fit(np.random.default_rng(3), 60, frame_free=True, transform=instrument)
    std = fit.std()
    frame = dict(zip(fit.observation.extra_names, fit.extra_identified, strict=True))
    assert abs(frame["frame_x"] * 1e3 - 512.0) < 4 * std["frame_x"] * 1e3
    assert abs(frame["frame_y"] * 1e3 + 233.0) < 4 * std["frame_y"] * 1e3
    assert abs(np.degrees(frame["frame_theta"]) - 31.0) < 4 * np.degrees(std["frame_theta"])
    assert all(abs(e) < 4 for e in _scaled_errors(fit).values())


def test_unidentifiable_pose_set_is_named_and_left_at_start(tmp_path):
    rng = np.random.default_rng(11)
    rho = commanded_joints(rng, 40)
    rho[:, 0] = 80.0  # leg 1 never moves: its lead error and d1 shift x alike
    csv = write_csv(tmp_path / "stuck.csv", rho, measure(rng, rho))
    out, report = tmp_path / "out.toml", tmp_path / "report.json"
    assert main(["identify", str(csv), "-s", str(NOMINAL), "-o", str(out), "--report", str(report)]) == 0
    data = json.loads(report.read_text())
    left = {d["name"]: d for d in data["not_identifiable"]}
    assert len(left) == 1 and set(left) <= {"d1", "rho1.lead_error"}
    (name, dependency), = left.items()
    other = ({"d1", "rho1.lead_error"} - {name}).pop()
    assert other in dependency["looks_like"]
    values, std = identified_values(out)
    assert name not in std and other in std
    start = {"d1": 115.0, "rho1.lead_error": 0.0}
    assert values[name] == start[name]
    # Asked for explicitly, the pair is an error (exit 4) and nothing is written.
    out2 = tmp_path / "out2.toml"
    assert main(["identify", str(csv), "-s", str(NOMINAL), "-o", str(out2), "--free", "d1,rho1.lead_error"]) == 4
    assert not out2.exists()


def test_free_fits_only_the_named_parameters(tmp_path):
    rng = np.random.default_rng(5)
    rho = commanded_joints(rng, 30)
    csv = write_csv(tmp_path / "m.csv", rho, measure(rng, rho))
    out = tmp_path / "out.toml"
    assert main(["identify", str(csv), "-s", str(NOMINAL), "-o", str(out), "--free", "s,d1,d3"]) == 0
    values, std = identified_values(out)
    assert set(std) == {"s", "d1", "d3"}
    assert values["rho1.lead_error"] == 0.0 and values["leg1_angle"] == 0.0
    assert main(["identify", str(csv), "-s", str(NOMINAL), "-o", str(out), "--free", "s,bogus"]) == 2


def test_program_rewritten_with_the_identified_signature_lands_on_the_hidden_robot(measured_session, tmp_path):
    _, identified, _ = measured_session
    program = ROOT / "examples" / "prexyt_pick.ngc"
    out = tmp_path / "pick.ngc"
    assert main(["rewrite", str(program), "-s", str(identified), "-o", str(out), "-q",
                 "--max-deviation", "none"]) == 0
    intended, _ = absolute_words(program, "XYC")
    commanded, _ = absolute_words(out, "XYC")
    # The controller runs the nominal model: nominal inverse, whole counts, then the hidden robot.
    rho = prexyt_inverse({"s": 394.0, "d1": 115.0, "d3": 0.0}, commanded)
    landed = hidden_forward(HIDDEN, rho)
    error = np.linalg.norm(landed[:, :2] - intended[:, :2], axis=1)
    as_written = np.linalg.norm(hidden_forward(HIDDEN, prexyt_inverse(
        {"s": 394.0, "d1": 115.0, "d3": 0.0}, intended))[:, :2] - intended[:, :2], axis=1)
    assert as_written.min() > 0.5  # the hidden robot is a millimetre off as written
    # Within a few sigma of the measurement noise (10 µm per axis) after identification from 60 poses.
    assert error.max() < 3 * SIGMA_MM, error


# --- bad input -----------------------------------------------------------------------------


def run_identify(tmp_path: Path, text: str, capsys, *extra: str) -> tuple[int, str]:
    csv = tmp_path / "bad.csv"
    csv.write_text(text)
    code = main(["identify", str(csv), "-s", str(NOMINAL), "-o", str(tmp_path / "o.toml"), *extra])
    assert not (tmp_path / "o.toml").exists()
    return code, capsys.readouterr().err


def test_missing_column_is_located(tmp_path, capsys):
    code, err = run_identify(tmp_path, "rho1,rho2,measured_x,measured_y\n1,2,3,4\n", capsys)
    assert code == 123 and "bad.csv:1:1" in err and "missing column(s) rho3" in err


def test_misnamed_column_is_located(tmp_path, capsys):
    code, err = run_identify(tmp_path, "rho1,rho2,rho3,x,measured_y\n1,2,3,4,5\n", capsys)
    assert code == 123 and "bad.csv:1:16" in err and "unknown column 'x'" in err and "measured_x" in err


def test_nan_and_text_are_located(tmp_path, capsys):
    head = "rho1,rho2,rho3,measured_x,measured_y\n"
    code, err = run_identify(tmp_path, head + "1,2,3,4,5\n1,2,nan,4,5\n", capsys)
    assert code == 123 and "bad.csv:3:5" in err and "rho3" in err and "not a finite number" in err
    code, err = run_identify(tmp_path, head + "1,2,3,4,5\n1,2,3,4,five\n", capsys)
    assert code == 123 and "bad.csv:3:9" in err and "'five' is not a number" in err


def test_too_few_rows_for_the_free_parameters(tmp_path, capsys):
    rng = np.random.default_rng(1)
    rho = commanded_joints(rng, 2)
    csv = write_csv(tmp_path / "few.csv", rho, measure(rng, rho))
    code, err = run_identify(tmp_path, csv.read_text(), capsys)
    assert code == 4 and "too few" in err and "bad.csv" in err


def test_bad_start_signature_is_exit_3(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(NOMINAL.read_text().replace("s = 394.0", "s = -1.0"))
    csv = write_csv(tmp_path / "m.csv", np.ones((3, 3)), np.ones((3, 3)))
    assert main(["identify", str(csv), "-s", str(bad), "-o", str(tmp_path / "o.toml")]) == 3


# --- the [uncertainty] section of the schema ------------------------------------------------

UNCERTAINTY = """
[uncertainty]
names = ["s", "rho1.lead_error"]
covariance = [[0.0004, 1e-7], [1e-7, 1e-9]]
"""


def test_uncertainty_section_loads_in_si():
    from rewriter.robot.signature import parse_signature

    signature = parse_signature(NOMINAL.read_text() + UNCERTAINTY)
    assert signature.uncertainty.names == ("s", "rho1.lead_error")
    assert signature.uncertainty.covariance[0, 0] == pytest.approx(0.0004e-6)  # mm² -> m²
    assert signature.uncertainty.covariance[0, 1] == pytest.approx(1e-10)  # mm x relative -> m
    # A file without the section keeps the hash it always had; the section enters the hash.
    assert parse_signature(NOMINAL.read_text()).hash == load_signature(NOMINAL).hash
    assert signature.hash != load_signature(NOMINAL).hash


@pytest.mark.parametrize("section, key, message", [
    (UNCERTAINTY + "units = 'mm'\n", "uncertainty.units", "unknown key"),
    (UNCERTAINTY.replace('"s"', '"q"'), "uncertainty.names[0]", "'q' is not one of"),
    (UNCERTAINTY.replace("[1e-7, 1e-9]", "[2e-7, 1e-9]"), "uncertainty.covariance", "symmetric"),
    (UNCERTAINTY.replace("0.0004", "-0.0004"), "uncertainty.covariance", "positive semi-definite"),
    (UNCERTAINTY.replace(", [1e-7, 1e-9]]", "]"), "uncertainty.covariance", "2 x 2"),
    (UNCERTAINTY.replace('"rho1.lead_error"', '"s"'), "uncertainty.names", "twice"),
])
def test_bad_uncertainty_sections_are_signature_errors(section, key, message):
    from rewriter.errors import SignatureError
    from rewriter.robot.signature import parse_signature

    with pytest.raises(SignatureError) as raised:
        parse_signature(NOMINAL.read_text() + section)
    assert raised.value.key == key and message in raised.value.message


# --- the other shipped models ----------------------------------------------------------------


def _fit_file(tmp_path: Path, start: Path, header: str, joints: np.ndarray, measured: np.ndarray) -> tuple[dict, dict]:
    csv = write_csv(tmp_path / "m.csv", joints, measured, header)
    out = tmp_path / "out.toml"
    assert main(["identify", str(csv), "-s", str(start), "-o", str(out)]) == 0
    data = tomllib.loads(out.read_text())
    u = data["uncertainty"]
    return data, dict(zip(u["names"], np.sqrt(np.diag(u["covariance"])), strict=True))


def test_xytheta_stage_position_only_measurements(tmp_path):
    from test_examples_landing import stage_forward

    start = ROOT / "signatures" / "xytheta-femto.toml"
    data = tomllib.loads(start.read_text())
    hidden = {**data["nominal"], **data["identified"]}
    hidden.update(x_r=hidden["x_r"] + 3.0, y_r=hidden["y_r"] - 2.0, xi=hidden["xi"] + 0.02, alpha=hidden["alpha"] - 0.01)
    lead = np.array([1.5e-4, -2.0e-4, 0.0])
    rng = np.random.default_rng(2)
    joints = np.column_stack([rng.uniform(-3800, 3800, 80), rng.uniform(-3800, 3800, 80), rng.uniform(-4.5, 4.5, 80)])
    joints = np.round(joints / np.array([0.05, 0.05, 1e-6])) * np.array([0.05, 0.05, 1e-6])  # whole counts
    measured = stage_forward(hidden, joints * (1 + lead))[:, :2] + rng.normal(0, 0.1, (80, 2))  # 0.1 µm vision
    out, std = _fit_file(tmp_path, start, "X,Y,theta,measured_x,measured_y", joints, measured)
    ident = out["identified"]
    for name in ("x_r", "y_r", "xi", "alpha"):
        assert abs(ident[name] - hidden[name]) < 4 * std[name], name
    leads = {a["joint"]: a.get("lead_error", 0.0) for a in out["actuator"]}
    assert abs(leads["X"] - lead[0]) < 4 * std["X.lead_error"]
    assert abs(leads["Y"] - lead[1]) < 4 * std["Y.lead_error"]
    assert "ex" in ident and ident["ex"]["at"] == data["identified"]["ex"]["at"]  # the tables are kept


def test_cartesian_gantry_squareness_scale_and_origin(tmp_path):
    from independent import gantry_landing

    example = ROOT / "signatures" / "cartesian-example.toml"
    text = example.read_text()
    start_text = text[: text.index("[identified]")] + text[text.index("[[actuator]]"):]
    start = tmp_path / "gantry-start.toml"
    start.write_text("\n".join(line for line in start_text.splitlines() if not line.startswith("lead_error")))
    hidden = tomllib.loads(text)
    rng = np.random.default_rng(4)
    joints = np.column_stack([rng.uniform(0, 600, 50), rng.uniform(0, 400, 50), rng.uniform(0, 150, 50)])
    joints = np.round(joints / 0.0025) * 0.0025
    measured = gantry_landing(hidden, joints) + rng.normal(0, 0.002, (50, 3))  # a 2 µm laser tracker
    out, std = _fit_file(tmp_path, start, "x,y,z,measured_x,measured_y,measured_z", joints, measured)
    for name in ("xy", "xz", "yz"):
        assert abs(out["identified"][name] - hidden["identified"][name]) < 4 * std[name], name
    for axis, value in zip("xyz", hidden["identified"]["origin"], strict=True):
        assert abs(out["identified"]["origin"]["xyz".index(axis)] - value) < 4 * std[f"origin_{axis}"]
    for found, truth in zip(out["actuator"], hidden["actuator"], strict=True):
        assert abs(found["lead_error"] - truth["lead_error"]) < 4 * std[f"{truth['joint']}.lead_error"]


# --- uncertainty of rewritten targets ---------------------------------------------------------


def test_landing_uncertainty_matches_monte_carlo_over_the_covariance(measured_session):
    from rewriter.robot import compensate
    from rewriter.identify import ParameterSpace
    from rewriter.identify.uncertainty import landing_uncertainty, with_parameters

    signature = load_signature(measured_session[1])
    poses = np.array([[0.150, 0.100, 0.0], [0.201, 0.1375, 0.0], [0.26, 0.15, np.radians(15)]])
    predicted = landing_uncertainty(signature, poses)
    space = ParameterSpace.of(signature)
    where = [space.names.index(n) for n in signature.uncertainty.names]
    counts = compensate.fake_targets(signature, poses).counts
    rng = np.random.default_rng(0)
    errors = []
    for draw in rng.multivariate_normal(np.zeros(len(where)), signature.uncertainty.covariance, 600):
        vector = space.start()
        vector[where] += draw
        errors.append(compensate.landing_poses_from_counts(with_parameters(signature, vector), counts) - poses)
    sampled = np.sqrt(np.mean(np.sum(np.array(errors)[:, :, :2] ** 2, axis=2), axis=0))
    from_parameters = np.sqrt(np.trace(predicted.from_parameters[:, :2, :2], axis1=1, axis2=2))
    assert np.allclose(sampled, from_parameters, rtol=0.12), (sampled, from_parameters)
    # One count of 0.635 µm, uniform: about 0.18 µm per joint, well under the parameters' part here.
    resolution = np.sqrt(np.trace(predicted.from_resolution[:, :2, :2], axis1=1, axis2=2))
    assert np.all((resolution > 1e-7) & (resolution < 5e-7))


def test_rewritten_targets_land_within_their_predicted_uncertainty(measured_session, tmp_path):
    from rewriter.identify.uncertainty import landing_uncertainty

    identified = load_signature(measured_session[1])
    program = ROOT / "examples" / "prexyt_pick.ngc"
    out = tmp_path / "pick.ngc"
    assert main(["rewrite", str(program), "-s", str(identified.path), "-o", str(out), "-q",
                 "--max-deviation", "none"]) == 0
    intended, _ = absolute_words(program, "XYC")
    commanded, _ = absolute_words(out, "XYC")
    landed = hidden_forward(HIDDEN, prexyt_inverse({"s": 394.0, "d1": 115.0, "d3": 0.0}, commanded))
    error = np.linalg.norm(landed[:, :2] - intended[:, :2], axis=1)
    sigma = landing_uncertainty(identified, intended * np.array([1e-3, 1e-3, np.pi / 180])).position_sigma() * 1e3
    assert np.all(error < 3.5 * sigma + 1e-4), (error, sigma)  # + the 4 printed decimals


def test_simulate_prints_the_landing_sigma_beside_the_error(measured_session, capsys):
    assert main(["simulate", str(ROOT / "examples" / "prexyt_pick.ngc"), "-s", str(measured_session[1])]) == 0
    lines = capsys.readouterr().out.splitlines()
    header = lines[1].split("  ")
    assert "1 sigma rewritten [mm]" in [h.strip() for h in header if h.strip()]
    assert main(["simulate", str(ROOT / "examples" / "prexyt_pick.ngc"), "-s", str(NOMINAL)]) == 0
    assert "sigma" not in capsys.readouterr().out


# --- planning the poses -------------------------------------------------------------------------


def _fill_template(template: Path, rng: np.random.Generator) -> tuple[Path, np.ndarray]:
    lines = [line for line in template.read_text().splitlines() if not line.startswith("#")]
    assert lines[0] == "rho1,rho2,rho3,measured_x,measured_y,measured_theta"
    rho = np.array([[float(v) for v in line.split(",")[:3]] for line in lines[1:]])
    return write_csv(template.with_name("filled.csv"), rho, measure(rng, rho)), rho


def test_plan_writes_a_galil_program_and_a_template_that_identify_reads(tmp_path, capsys):
    program = tmp_path / "poses.dmc"
    assert main(["identify", "--plan", "15", "-s", str(NOMINAL), "-o", str(program)]) == 0
    printed = capsys.readouterr().out
    assert "maximise O1" in printed and "O4" in printed
    template = tmp_path / "poses.csv"
    # The template as written is not measurements yet: its empty cells are located errors.
    assert main(["identify", str(template), "-s", str(NOMINAL), "-o", str(tmp_path / "x.toml")]) == 123
    assert "poses.csv:4:" in capsys.readouterr().err
    filled, rho = _fill_template(template, np.random.default_rng(21))
    # The program drives exactly the template's joints, in whole counts.
    assert main(["parse", str(program), "--json"]) == 0
    targets = [t for t in json.loads(capsys.readouterr().out)["targets"]]
    counts = np.array([[slot["value"] for slot in t["slots"]] for t in targets], dtype=float)
    assert np.allclose(counts * MM_PER_COUNT, rho, atol=1e-6)
    out = tmp_path / "identified.toml"
    assert main(["identify", str(filled), "-s", str(NOMINAL), "-o", str(out)]) == 0
    values, std = identified_values(out)
    assert set(std) == set(HIDDEN)
    assert all(abs(values[n] - HIDDEN[n]) < 4 * std[n] for n in HIDDEN)


def test_planned_poses_identify_better_than_random_ones(tmp_path, capsys):
    program = tmp_path / "poses.ngc"
    assert main(["identify", "--plan", "15", "-s", str(NOMINAL), "-o", str(program), "--report",
                 str(tmp_path / "plan.json")]) == 0
    plan = json.loads((tmp_path / "plan.json").read_text())
    assert plan["maximised"] == "O1"
    assert all(plan["observability"][k] > plan["random_set_observability"][k] for k in ("O1", "O2", "O3", "O4"))
    text = program.read_text()
    assert text.startswith("%\n") and text.count("\nM0\n") == 15 and "G21 G90" in text
    filled, _ = _fill_template(tmp_path / "poses.csv", np.random.default_rng(22))
    assert main(["identify", str(filled), "-s", str(NOMINAL), "-o", str(tmp_path / "a.toml")]) == 0
    rng = np.random.default_rng(22)
    rho = commanded_joints(rng, 15)
    random_csv = write_csv(tmp_path / "random.csv", rho, measure(rng, rho))
    assert main(["identify", str(random_csv), "-s", str(NOMINAL), "-o", str(tmp_path / "b.toml")]) == 0
    planned, random = identified_values(tmp_path / "a.toml")[1], identified_values(tmp_path / "b.toml")[1]
    # The geometric mean of the sigmas (what D-optimality shrinks) is smaller for the planned poses.
    assert np.mean(np.log([planned[n] for n in HIDDEN])) < np.mean(np.log([random[n] for n in HIDDEN]))


def test_measurements_in_the_wrong_units_are_refused(tmp_path, capsys):
    rng = np.random.default_rng(8)
    rho = commanded_joints(rng, 30)
    measured = measure(rng, rho)
    measured[:, :2] /= 1000.0  # written in metres for a millimetre signature
    code, err = run_identify(tmp_path, write_csv(tmp_path / "m.csv", rho, measured).read_text(), capsys)
    assert code == 4 and "are the rows in mm and deg" in err and "--frame free" in err
