"""The benchmark of issue 6, in one command: inputs, measurements, ``benchmarks/RESULTS.md``.

Run from the repository root (``--quick`` for a smoke run with small sizes)::

    .venv/bin/python benchmarks/run.py [--quick]

Everything measured runs as a child process; its wall time is taken around the
child and its peak RSS from ``os.wait4`` (that child's own ``ru_maxrss``, so one
measurement never inherits another's peak). Every ``rewriter`` child runs under
``RLIMIT_AS`` of 12 GiB so a run that would need more fails instead of taking
the machine down. See ``benchmarks/README.md`` for what is measured and the caveats.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import asdict, dataclass
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
WORK = HERE / ".work"
CORPUS = ROOT.parent / "shared" / "corpus" / "gcode"
SIGNATURES = ROOT / "signatures"
PY = sys.executable
REWRITER = [PY, "-m", "rewriter"]
STAGES = [PY, str(HERE / "stages.py")]
AS_LIMIT = 12 * 1024**3  # bytes: half the machine's 24 GiB

sys.path.insert(0, str(HERE))
import generate  # the benchmark's own modules, beside this file
import peers as peers_mod


@dataclass(frozen=True)
class Sizes:
    """How big each input is, and how long the one-shot runs may take (s)."""

    big: int
    mid: int
    huge_factor: int
    galil: int
    batch_programs: int
    batch_lines: int
    huge_timeout: float
    rewrite_timeout: float  # cap on one compensating rewrite of a big file
    repeats: int  # best of, for the cheap measurements
    split: int = 300_000  # lines of the programs whose long moves must be split (absolute and G91)


# huge_timeout: 10M lines at 25-50k lines/s (the columnar lane) is 200-400 s; 900 s leaves room for a
# loaded machine without letting a run that fell back to the whole-file pipeline go on for an hour.
FULL = Sizes(big=1_000_000, mid=100_000, huge_factor=10, galil=4000, batch_programs=200,
             batch_lines=2500, huge_timeout=900.0, rewrite_timeout=180.0, repeats=2)
QUICK = Sizes(big=20_000, mid=5_000, huge_factor=10, galil=2000, batch_programs=40,
              batch_lines=100, huge_timeout=120.0, rewrite_timeout=60.0, repeats=2, split=20_000)
#: A long rotating move (to a corner and across) every this many lines: issue 11's G-throughput class.
LONG_EVERY = 7000


@dataclass
class Run:
    """One child process: wall time (s), peak RSS (KiB), exit code, and what went wrong."""

    seconds: float
    maxrss_kib: int
    code: int | None
    timed_out: bool = False
    stdout: str = ""
    stderr: str = ""

    @property
    def ok(self) -> bool:
        return self.code == 0 and not self.timed_out


def measure(cmd: list[str], timeout: float | None = None, as_limit: int | None = None,
            env: dict[str, str] | None = None) -> Run:
    """Run ``cmd`` once; wall time around it, its own peak RSS from ``wait4``."""

    def limit() -> None:
        if as_limit is not None:
            resource.setrlimit(resource.RLIMIT_AS, (as_limit, as_limit))

    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        start = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=out, stderr=err, cwd=ROOT, preexec_fn=limit,  # noqa: PLW1509 - no thread runs yet
                               
                                env={**os.environ, **(env or {})})
        killed = threading.Event()

        def kill() -> None:
            killed.set()
            os.kill(proc.pid, signal.SIGKILL)

        timer = threading.Timer(timeout, kill) if timeout else None
        if timer:
            timer.start()
        _, status, usage = os.wait4(proc.pid, 0)
        seconds = time.perf_counter() - start
        if timer:
            timer.cancel()
        proc.returncode = os.waitstatus_to_exitcode(status)  # reaped here, not by Popen.wait
        out.seek(0)
        err.seek(0)
        return Run(seconds, usage.ru_maxrss, proc.returncode, killed.is_set(),
                   out.read().decode("utf-8", "replace"), err.read().decode("utf-8", "replace")[-2000:])


def best(cmd: list[str], repeats: int, **kwargs: object) -> Run:
    """The fastest of ``repeats`` successful runs (or the first failure)."""
    runs = []
    for _ in range(repeats):
        run = measure(cmd, **kwargs)  # type: ignore[arg-type]
        if not run.ok:
            return run
        runs.append(run)
    return min(runs, key=lambda r: r.seconds)


def line_count(path: Path) -> int:
    """Lines as ``wc -l`` counts them, plus one for a last line without a newline."""
    data = path.read_bytes()
    return data.count(b"\n") + (1 if data and not data.endswith(b"\n") else 0)


def log(message: str) -> None:
    print(f"[{time.strftime('%H:%M:%S')}] {message}", file=sys.stderr, flush=True)


# ---------------------------------------------------------------------------------------------
# inputs


def make_inputs(sizes: Sizes) -> dict[str, Path]:
    """Generate (or reuse) every input; names map to paths under ``.work/inputs``."""
    inputs = WORK / "inputs"
    n = sizes.big
    files = {
        "cam_prexyt": (inputs / f"cam_prexyt_{n}.ngc", {"n": n, "seed": 1, "profile": "prexyt", "arcs": True}),
        "cam_prexyt_noarcs": (inputs / f"cam_prexyt_noarcs_{n}.ngc", {"n": n, "seed": 1, "profile": "prexyt", "arcs": False}),
        "cam_gantry_noarcs": (inputs / f"cam_gantry_noarcs_{n}.ngc", {"n": n, "seed": 2, "profile": "gantry", "arcs": False}),
        "mid_prexyt_noarcs": (inputs / f"cam_prexyt_noarcs_{sizes.mid}.ngc",
                              {"n": sizes.mid, "seed": 1, "profile": "prexyt", "arcs": False}),
        "mid_gantry_noarcs": (inputs / f"cam_gantry_noarcs_{sizes.mid}.ngc",
                              {"n": sizes.mid, "seed": 2, "profile": "gantry", "arcs": False}),
    }
    out: dict[str, Path] = {}
    for name, (path, kw) in files.items():
        if not path.exists():
            log(f"generating {path.name}")
            generate.write_gcode(path, kw["n"], kw["seed"], kw["profile"], kw["arcs"])  # type: ignore[arg-type]
        out[name] = path
    for name, relative in (("split", False), ("split_g91", True)):
        path = inputs / f"cam_prexyt_{name}_{sizes.split}.ngc"
        if not path.exists():
            log(f"generating {path.name}")
            generate.write_gcode(path, sizes.split, 4, "prexyt", arcs=False, long_every=LONG_EVERY, relative=relative)
        out[name] = path
    out["huge"] = _repeat_body(out["cam_prexyt_noarcs"], sizes.huge_factor,
                               inputs / f"cam_prexyt_noarcs_{n}x{sizes.huge_factor}.ngc")
    galil = inputs / f"galil_prexyt_{sizes.galil}.dmc"
    if not galil.exists():
        generate.write_galil(galil, sizes.galil, seed=1)
    out["galil"] = galil
    out["batch"] = _batch(inputs / f"batch_{sizes.batch_programs}x{sizes.batch_lines}", sizes)
    one = inputs / "one_line.ngc"
    one.write_bytes(b"G0 X150 Y100 C0\n")
    out["one_line"] = one
    one_galil = inputs / "one_line.dmc"
    one_galil.write_bytes(b"PA 55118,157480,157480;BG ABC;AM ABC\n")
    out["one_line_galil"] = one_galil
    return out


def _repeat_body(src: Path, times: int, dst: Path) -> Path:
    """The big file's three header lines, then its body ``times`` times, then ``M2``.

    Cheap (no generation) and still one valid program: the first move after each
    repetition is an absolute move like any other.
    """
    if dst.exists():
        return dst
    log(f"writing {dst.name}")
    lines = src.read_bytes().split(b"\n")
    header, body = b"\n".join(lines[:3]) + b"\n", b"\n".join(lines[3:-2]) + b"\n"
    with open(dst, "wb") as out:
        out.write(header)
        out.writelines([body] * times)
        out.write(b"M2\n")
    return dst


def _batch(folder: Path, sizes: Sizes) -> Path:
    if not folder.exists():
        log(f"generating {sizes.batch_programs} small programs")
        for i in range(sizes.batch_programs):
            generate.write_gcode(folder / f"p{i:04d}.ngc", sizes.batch_lines, seed=1000 + i, profile="prexyt",
                                 arcs=False)
    return folder


# ---------------------------------------------------------------------------------------------
# measurements


def rewrite_cmd(path: Path, sig: str, out: Path, stages: bool = False, extra: tuple[str, ...] = ()) -> list[str]:
    return [*(STAGES if stages else REWRITER), "rewrite", str(path), "-s", str(SIGNATURES / f"{sig}.toml"),
            "-o", str(out), "-q", *extra]


#: Options of the extra rows: end points only, so the row's time without the path-fidelity check.
NO_PATH_CHECK = ("--max-deviation", "none")


def _suffix(extra: tuple[str, ...]) -> str:
    """A file-name part for a row's options (``""`` for the defaults)."""
    return "".join("." + a.lstrip("-") for a in extra)


def rewrite_run(path: Path, sig: str, out: Path, profile: Path, extra: tuple[str, ...] = (),
                timeout: float | None = None) -> tuple[Run, dict[str, object] | None]:
    """One ``rewriter rewrite`` through ``stages.py``; its run and stage profile (None if none was written).

    Every rewriter row goes through the wrappers, so every row knows which path
    (columnar lane or whole-file pipeline) did the work; they cost a few
    ``perf_counter`` calls per ~1 MB chunk or per whole-file stage.
    """
    profile.unlink(missing_ok=True)
    run = measure(rewrite_cmd(path, sig, out, True, extra), as_limit=AS_LIMIT, timeout=timeout,
                  env={"REWRITER_BENCH_STAGES": str(profile)})
    return run, (json.loads(profile.read_text()) if profile.exists() else None)


def throughput(files: dict[str, Path], sizes: Sizes, peer_py: Path | None) -> dict[str, object]:
    """Rewriter (per signature and options), floor and peers on the big files; stage shares of each run."""
    results: dict[str, object] = {}
    out = WORK / "out"
    out.mkdir(parents=True, exist_ok=True)
    ets, gantry, nominal = ("prexyt-ets", ()), ("cartesian-example", ()), ("prexyt-nominal", ())
    plan = {  # file: (signature, extra options) rows, whether the peers run on it
        "mid_prexyt_noarcs": ([ets, ("prexyt-ets", NO_PATH_CHECK), nominal], True),
        "mid_gantry_noarcs": ([gantry], True),
        "cam_prexyt_noarcs": ([ets, ("prexyt-ets", NO_PATH_CHECK), nominal], True),
        "cam_gantry_noarcs": ([gantry, ("cartesian-example", NO_PATH_CHECK)], False),
        "cam_prexyt": ([ets, nominal], True),
    }
    for name, (sigs, with_peers) in plan.items():
        path = files[name]
        rows: list[dict[str, object]] = []
        lines = line_count(path)
        for sig, extra in sigs:
            tool = " ".join(["rewriter rewrite -s", sig, *extra])
            log(f"{tool} on {path.name}")
            cap = sizes.rewrite_timeout if "nominal" not in sig else None
            run, profile = rewrite_run(path, sig, out / f"{name}.{sig}{_suffix(extra)}.ngc",
                                       out / f"stages_{name}_{sig}{_suffix(extra)}.json", extra, cap)
            row = _row(tool, run, lines)
            if profile is not None:
                row["stages"] = profile
            rows.append(row)
        log(f"floor on {path.name}")
        rows.append(_row("regex floor (tokenize + re-emit)",
                         best([PY, str(HERE / "floor.py"), str(path), str(out / f"{name}.floor")], sizes.repeats),
                         lines))
        for peer in peers_mod.PEERS if with_peers else ():
            if peer_py is None:
                rows.append({"tool": f"{peer} parse+emit", "status": "not installed", "lines": lines})
                continue
            log(f"{peer} on {path.name}")
            run = measure([str(peer_py), str(HERE / "peers.py"), peer, str(path), str(out / f"{name}.{peer}")])
            rows.append(_row(f"{peer} parse+emit", run, lines, peer_json=True))
        results[name] = {"file": path.name, "lines": lines, "bytes": path.stat().st_size, "rows": rows}
    return results


def _row(tool: str, run: Run, lines: int, peer_json: bool = False) -> dict[str, object]:
    status = "ok" if run.ok else ("timeout" if run.timed_out else f"exit {run.code}")
    message = "" if run.ok else (run.stderr.strip().splitlines() or [""])[-1][:200]
    if run.ok and peer_json:
        info = json.loads(run.stdout.strip().splitlines()[-1])
        status, message = str(info["status"]), str(info["message"])
        if info["status"] == "error":
            status = "FAILED"
    return {"tool": tool, "status": status, "message": message, "seconds": run.seconds, "lines": lines,
            "lines_per_s": lines / run.seconds if status in ("ok", "ok*") else None,
            "maxrss_mib": run.maxrss_kib / 1024}


def memory(files: dict[str, Path], sizes: Sizes) -> dict[str, object]:
    """Peak RSS of the compensating ``rewriter rewrite -s prexyt-ets`` (default options) at three lengths.

    Each length is its own fresh run here (not the throughput rows), all three the
    same way, so the 1M and 10M peaks compare like with like; each records which
    path did the work. The 10M run is skipped when the 1M one did not finish.
    """
    out = WORK / "out"
    rows: list[dict[str, object]] = []
    for key, cap in (("mid_prexyt_noarcs", sizes.rewrite_timeout), ("cam_prexyt_noarcs", sizes.rewrite_timeout),
                     ("huge", sizes.huge_timeout)):
        path = files[key]
        if rows and rows[-1]["lines_per_s"] is None:  # the shorter file did not finish: the longer one cannot
            rows.append({"tool": "rewrite", "status": "not run", "message": f"the {rows[-1]['lines']:,}-line run "
                         "did not finish", "seconds": 0.0, "lines": line_count(path), "lines_per_s": None,
                         "maxrss_mib": 0.0, "path": "-"})
            continue
        log(f"memory: {path.name} (limit {AS_LIMIT / 1024**3:.0f} GiB, {cap:.0f} s)")
        target = out / f"memory_{key}.ngc"
        run, profile = rewrite_run(path, "prexyt-ets", target, out / f"stages_memory_{key}.json", timeout=cap)
        row = _row("rewrite", run, line_count(path))
        row["path"] = str(profile["path"]) if profile else "unknown (no profile: the run did not finish)"
        row["worker"] = bool(profile and profile.get("worker"))  # the lane's second process ran
        rows.append(row)
        target.unlink(missing_ok=True)  # up to 350 MB each; nothing reads them
    big, huge = rows[1], rows[2]
    ratio = (huge["maxrss_mib"] / big["maxrss_mib"]  # type: ignore[operator]
             if big["lines_per_s"] is not None and huge["lines_per_s"] is not None else None)
    return {"rows": rows, "as_limit_gib": AS_LIMIT / 1024**3, "timeout": sizes.huge_timeout,
            "ratio_huge_to_big": ratio}


#: The whole-file pipeline alone, in a child: ``python -c WHOLE_FILE SRC SIGNATURE OUT [none]``.
#: The options are the CLI's defaults (``none``: ``--max-deviation none``), so its output must be the CLI's.
WHOLE_FILE = """\
import sys
from pathlib import Path
from rewriter.ir import Dialect
from rewriter.pipeline.rewrite import RewriteOptions, rewrite_text
from rewriter.robot.signature import load_signature
from rewriter.text.source import SourceText
src, sig, out = sys.argv[1:4]
options = RewriteOptions(max_deviation=None) if sys.argv[4:] == ["none"] else RewriteOptions()
result = rewrite_text(SourceText.from_bytes(Path(src).read_bytes(), src), Dialect.GCODE, load_signature(sig), options)
Path(out).write_bytes(result.text.encode("latin-1"))
"""


def equivalence(files: dict[str, Path], sizes: Sizes, tp: dict[str, dict[str, object]]) -> list[dict[str, object]]:
    """Is the CLI's output (the columnar lane's, when it ran) byte for byte the whole-file pipeline's?

    ``rewrite_text`` runs in a child on the mid-size files with the options of the
    CLI row it is compared with; its output is compared with ``cmp`` to that
    throughput run's output.
    """
    out = WORK / "out"
    rows = []
    for name, sig, extra in (("mid_prexyt_noarcs", "prexyt-ets", ()), ("mid_gantry_noarcs", "cartesian-example", ()),
                             ("mid_prexyt_noarcs", "prexyt-ets", NO_PATH_CHECK)):
        path = files[name]
        stem = f"{name}.{sig}{_suffix(extra)}"
        cli_out, whole_out = out / f"{stem}.ngc", out / f"{stem}.whole-file.ngc"
        tool = " ".join(["rewriter rewrite -s", sig, *extra])
        cli_row = next(r for r in tp[name]["rows"] if r["tool"] == tool)  # type: ignore[attr-defined]
        row: dict[str, object] = {"file": path.name, "tool": tool,
                                  "cli_path": cli_row.get("stages", {}).get("path", "unknown")}
        whole_out.unlink(missing_ok=True)
        log(f"whole-file pipeline on {path.name} ({sig}{' '.join(('', *extra))})")
        run = measure([PY, "-c", WHOLE_FILE, str(path), str(SIGNATURES / f"{sig}.toml"), str(whole_out),
                       *(["none"] if extra == NO_PATH_CHECK else [])],
                      timeout=sizes.rewrite_timeout, as_limit=AS_LIMIT)
        row.update(whole_seconds=run.seconds, whole_maxrss_mib=run.maxrss_kib / 1024, cli_seconds=cli_row["seconds"])
        if cli_row["status"] != "ok" or not cli_out.exists():
            row.update(status="not compared", message=f"the CLI run did not finish ({cli_row['status']})")
        elif not run.ok or not whole_out.exists():
            failed = _row("", run, 1)
            row.update(status="not compared",
                       message=f"the whole-file run did not finish ({failed['status']}) {failed['message']}".strip())
        else:
            cmp = subprocess.run(["cmp", str(cli_out), str(whole_out)], capture_output=True, text=True, check=False)
            row.update(status="identical" if cmp.returncode == 0 else "differs",
                       message=(cmp.stdout or cmp.stderr).strip().replace(str(out) + "/", ""))
        rows.append(row)
    return rows


def galil(files: dict[str, Path], sizes: Sizes) -> list[dict[str, object]]:
    """The long Galil program, start-up included (each run is a fresh process)."""
    path, out, lines = files["galil"], WORK / "out", line_count(files["galil"])
    rows = []
    for sig in ("prexyt-ets", "prexyt-nominal"):
        log(f"galil {sig}")
        rows.append(_row(f"rewriter rewrite -s {sig}",
                         best(rewrite_cmd(path, sig, out / f"galil.{sig}.dmc"), sizes.repeats, as_limit=AS_LIMIT),
                         lines))
    rows.append(_row("regex floor (tokenize + re-emit)",
                     best([PY, str(HERE / "floor.py"), str(path), str(out / "galil.floor")], sizes.repeats), lines))
    return rows


#: A real CAM program of the corpus (169,220 lines) whose first move states only Z, with the wide-travel
#: gantry of the tests: its head goes through the whole-file pipeline, the rest through the lane.
REAL_CAM = "stellabee1.ngc"
WIDE_GANTRY = ROOT / "tests" / "data" / "signatures" / "wide-gantry.toml"


def real_cam(sizes: Sizes) -> dict[str, object]:
    """A real CAM program end to end (``--unresolved warn`` for its leading move) against the floor."""
    path = CORPUS / REAL_CAM
    if not path.is_file():
        return {"skipped": f"{REAL_CAM} not found in {CORPUS}"}
    out, lines = WORK / "out", line_count(path)
    command = [*REWRITER, "rewrite", str(path), "-s", str(WIDE_GANTRY), "-o", str(out / f"real.{REAL_CAM}"), "-q",
               "--unresolved", "warn"]
    log(f"real CAM program {REAL_CAM}")
    return {"file": REAL_CAM, "rows": [
        _row("rewriter rewrite -s wide-gantry --unresolved warn", best(command, sizes.repeats, as_limit=AS_LIMIT),
             lines),
        _row("regex floor (tokenize + re-emit)",
             best([PY, str(HERE / "floor.py"), str(path), str(out / "real.floor")], sizes.repeats), lines)]}


def splits(files: dict[str, Path], sizes: Sizes) -> list[dict[str, object]]:
    """Programs whose long moves must be split, absolute and in G91, end to end against the floor on each."""
    out, blocks = WORK / "out", []
    for name in ("split", "split_g91"):
        path = files[name]
        lines = line_count(path)
        log(f"split moves: {path.name}")
        run = best([*REWRITER, "rewrite", str(path), "-s", str(SIGNATURES / "prexyt-ets.toml"), "-o",
                    str(out / f"{name}.ngc"), "-q"], sizes.repeats, timeout=sizes.rewrite_timeout, as_limit=AS_LIMIT)
        added = line_count(out / f"{name}.ngc") - lines - 1 if run.ok else None  # less the marker line
        floor = best([PY, str(HERE / "floor.py"), str(path), str(out / f"{name}.floor")], sizes.repeats)
        blocks.append({"file": path.name, "lines": lines, "added": added, "every": LONG_EVERY,
                       "rows": [_row("rewriter rewrite -s prexyt-ets", run, lines),
                                _row("regex floor (tokenize + re-emit)", floor, lines)]})
    return blocks


def batch_and_startup(files: dict[str, Path], sizes: Sizes) -> dict[str, object]:
    """``--jobs 1`` vs ``--jobs 2`` over the small programs; start-up of three tiny commands."""
    folder = files["batch"]
    lines = sum(line_count(p) for p in folder.iterdir())
    rows = []
    for jobs in (1, 2):
        log(f"batch --jobs {jobs}")
        target = WORK / "out" / f"batch_j{jobs}"
        shutil.rmtree(target, ignore_errors=True)
        run = measure([*REWRITER, "rewrite", str(folder), "-s", str(SIGNATURES / "prexyt-ets.toml"), "-o",
                       str(target), "-q", "--jobs", str(jobs)], as_limit=AS_LIMIT)
        row = _row(f"--jobs {jobs}", run, lines)
        row["programs"] = sizes.batch_programs
        rows.append(row)
    one = files["one_line"]
    starts = []
    for label, cmd in (("rewriter --version", [*REWRITER, "--version"]),
                       ("rewriter parse (1-line file)", [*REWRITER, "parse", str(one)]),
                       ("rewriter rewrite -s prexyt-ets (1-line file)",
                        rewrite_cmd(one, "prexyt-ets", WORK / "out" / "one_line.out.ngc")),
                       # Issue 11's start-up bar: import, grammar and signature of a Galil rewrite.
                       ("rewriter rewrite -s prexyt-ets (1-line Galil file)",
                        rewrite_cmd(files["one_line_galil"], "prexyt-ets", WORK / "out" / "one_line.out.dmc")),
                       # What any run that loads a signature pays before the rewriter's own code.
                       ("python -c 'import numpy' (the numerical floor)", [PY, "-c", "import numpy"]),
                       ("python -c pass (interpreter alone)", [PY, "-c", "pass"])):
        run = best(cmd, 3)
        starts.append({"what": label, "status": "ok" if run.ok else f"exit {run.code}", "seconds": run.seconds,
                       "maxrss_mib": run.maxrss_kib / 1024})
    return {"batch": rows, "startup": starts}


SPIN = "import time\nt = time.perf_counter()\nx = 0\nfor i in range(10_000_000):\n    x += i\n"


def parallel_capacity() -> dict[str, float]:
    """How much two CPU-bound processes slow each other down here (1.0: two real cores; 2.0: one).

    A pure-Python loop alone, then two copies at once; the ratio of their wall times
    bounds what ``--jobs 2`` can gain on this machine whatever the rewriter does.
    """
    alone = best([PY, "-c", SPIN], 2).seconds
    start = time.perf_counter()
    procs = [subprocess.Popen([PY, "-c", SPIN]) for _ in range(2)]
    for proc in procs:
        proc.wait()
    together = time.perf_counter() - start
    return {"alone": alone, "two_at_once": together, "slowdown": together / alone}


def corpus(peer_py: Path | None) -> dict[str, object]:
    """Byte-identical round trips on ``../shared/corpus/gcode``: rewriter (identity), floor, peers."""
    if not CORPUS.is_dir():
        return {"skipped": f"corpus not found at {CORPUS}"}
    names = sorted(p.name for p in CORPUS.iterdir() if p.suffix.lower() in (".ngc", ".nc", ".gcode", ".tap", ".cnc"))
    out = WORK / "out" / "corpus"
    shutil.rmtree(out, ignore_errors=True)
    results: dict[str, dict[str, str]] = {n: {} for n in names}
    for n in names:  # one process per file: a failure is that file's, and the outputs are compared per file
        run = measure(rewrite_cmd(CORPUS / n, "prexyt-nominal", out / "rewriter" / n), as_limit=AS_LIMIT)
        results[n]["rewriter"] = _identical(run.ok, CORPUS / n, out / "rewriter" / n, run)
    log("corpus: floor and peers")
    (out / "floor").mkdir(parents=True)
    args = [a for n in names for a in (str(CORPUS / n), str(out / "floor" / n))]
    for line in measure([PY, str(HERE / "floor.py"), *args]).stdout.splitlines():
        info = json.loads(line)
        results[Path(info["file"]).name]["floor"] = "RT" if info["identical"] else "differs"
    for peer in peers_mod.PEERS:
        if peer_py is None:
            continue
        (out / peer).mkdir(parents=True)
        args = [a for n in names for a in (str(CORPUS / n), str(out / peer / n))]
        for line in measure([str(peer_py), str(HERE / "peers.py"), peer, *args]).stdout.splitlines():
            info = json.loads(line)
            cell = "RT" if info["identical"] else ("ERR" if info["status"] == "error" else "differs")
            results[Path(info["file"]).name][peer] = cell + ("*" if info["status"] == "ok*" else "")
    return {"files": results, "tools": ["rewriter", "floor", *([*peers_mod.PEERS] if peer_py else [])]}


def _identical(ok: bool, src: Path, dst: Path, run: Run) -> str:
    if not ok:
        return "ERR"
    return "RT" if dst.exists() and dst.read_bytes() == src.read_bytes() else "differs"


# ---------------------------------------------------------------------------------------------
# report


def machine() -> dict[str, str]:
    """What the numbers were measured on."""
    cpu = next((line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                if line.startswith("model name")), "unknown")
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True, check=False)
    dirty = subprocess.run(["git", "status", "--porcelain", "rewriter"], cwd=ROOT, capture_output=True, text=True, check=False)
    return {"commit": head.stdout.strip() or "unknown",
            "rewriter_changes": str(len(dirty.stdout.splitlines())),
            "date": time.strftime("%Y-%m-%d %H:%M %Z"), "nproc": str(os.cpu_count()), "cpu": cpu,
            "python": platform.python_version(), "platform": platform.platform(),
            "memory": f"{os.sysconf('SC_PAGE_SIZE') * os.sysconf('SC_PHYS_PAGES') / 1024**3:.1f} GiB"}


def _byte_compile() -> None:
    """Measure the rewriter as installed: byte-compiled, as ``pip install`` leaves it.

    A shell with ``PYTHONDONTWRITEBYTECODE`` would make every child recompile
    the package (about 60 ms of start-up here), which no installed copy does.
    """
    os.environ.pop("PYTHONDONTWRITEBYTECODE", None)
    subprocess.run([PY, "-m", "compileall", "-q", str(ROOT / "rewriter")], check=True)


def main(argv: list[str] | None = None) -> int:
    """Generate, measure, and write ``RESULTS.md`` (and the raw numbers to ``.work/results.json``)."""
    parser = argparse.ArgumentParser(description="issue 6 benchmark harness")
    parser.add_argument("--quick", action="store_true", help="small sizes, for a smoke run")
    parser.add_argument("--no-peers", action="store_true", help="skip installing and running the peers")
    parser.add_argument("--results", type=Path, default=HERE / "RESULTS.md")
    args = parser.parse_args(argv)
    sizes = QUICK if args.quick else FULL
    start = time.perf_counter()
    peer_py, peer_error = None, ""
    if not args.no_peers:
        try:
            peer_py = peers_mod.ensure_env(WORK / "peers-venv", python=sys.executable)
        except (subprocess.CalledProcessError, OSError) as error:
            peer_error = f"peers not installed: {error}"
            log(peer_error)
    files = make_inputs(sizes)
    _byte_compile()
    data: dict[str, object] = {"machine": machine(), "sizes": asdict(sizes), "peer_error": peer_error,
                               "command": "python benchmarks/run.py" + (" --quick" if args.quick else "")}
    data["throughput"] = throughput(files, sizes, peer_py)
    data["equivalence"] = equivalence(files, sizes, data["throughput"])  # type: ignore[arg-type]
    data["memory"] = memory(files, sizes)
    data["galil"] = galil(files, sizes)
    data["real_cam"] = real_cam(sizes)
    data["splits"] = splits(files, sizes)
    data["batch"] = batch_and_startup(files, sizes)
    data["batch"]["capacity"] = parallel_capacity()  # type: ignore[index]
    log("corpus")
    data["corpus"] = corpus(peer_py)
    if peer_py is not None:
        data["peer_versions"] = measure([str(peer_py), "-m", "pip", "list", "--format=freeze"]).stdout
    data["elapsed"] = time.perf_counter() - start
    (WORK / "results.json").write_text(json.dumps(data, indent=1))
    import report

    args.results.write_text(report.render(data))
    log(f"wrote {args.results} in {data['elapsed']:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
