"""Render the numbers of one ``run.py`` run as ``RESULTS.md``.

``render`` only formats: every figure comes from the ``results.json`` that the same
run wrote, so the page can be regenerated from it with
``.venv/bin/python benchmarks/report.py benchmarks/.work/results.json > benchmarks/RESULTS.md``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

FLOOR = "regex floor (tokenize + re-emit)"
TARGET_RATIO = 2.0  # issue 6: end to end no worse than 2x the floor's time
TARGET_LINES = 1_000_000  # ... for a 1M-line CAM G-code file
FLAT_MEMORY = 1.2  # issue 6: 10M-line peak RSS within 20% of the 1M-line one

#: Top-level stages of ``rewrite_text`` as ``stages.py`` books them, in pipeline order.
STAGE_GROUPS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("read + decode", ("read_program",)),
    ("parse (parse_program)", ("parse_program",)),
    ("track (track_program)", ("track_program", "binding_for", "_issue_errors")),
    ("path fidelity (plan_interiors)", ("plan_interiors",)),
    ("compensate (correct / _correct_all + limit checks)", ("_correct_all", "correct", "_limit_errors")),
    ("plan (plan_edits)", ("plan_edits", "_line_length_errors", "_marker_edits")),
    ("emit (apply_edits)", ("apply_edits",)),
    ("verify (_verify: re-parse + re-track + compare)", ("_verify",)),
    ("report (_reports: landing errors)", ("_reports",)),
    ("write (write_atomically)", ("write_atomically",)),
)

#: The columnar lane's rows as ``stages.py`` books them: (label, stage keys added, nested keys taken out).
#: Both shapes of the lane are listed (a name that did not run adds nothing): ``Lane._compensate`` encloses
#: the interior check and the spelling, which get rows of their own, so they are taken out of its row;
#: the re-read and re-track inside ``Lane._verify`` / ``Checker.check`` stay in the verify row.
LANE_GROUPS: tuple[tuple[str, tuple[str, ...], tuple[str, ...]], ...] = (
    ("read (scan, Reader.read: tokenize + shapes)", ("scan", "Reader.read"), ()),
    ("track (Tracker.positions)", ("Tracker.positions",), ()),
    ("compensate (correct + limit checks)",
     ("Lane._compensate", "Kinematics._correct", "lane.correct", "Lane._check_limits", "Kinematics._check_limits"),
     ("Lane._compensate/Lane._check_interiors", "Lane._compensate/Lane._spell")),
    ("path fidelity (_check_interiors)",
     ("Lane._check_interiors", "Lane._compensate/Lane._check_interiors", "Kinematics._check_interiors"), ()),
    ("quantise + spell (Lane._spell)", ("Lane._spell", "Lane._compensate/Lane._spell"), ()),
    ("verify (Lane._verify / Checker.check: re-read + re-track + compare)", ("Lane._verify", "Checker.check"), ()),
)


def _num(value: float | None, digits: int = 0) -> str:
    return "-" if value is None else f"{value:,.{digits}f}"


def _rows(block: dict[str, Any]) -> list[dict[str, Any]]:
    return list(block["rows"])


def _reference(rows: list[dict[str, Any]]) -> dict[str, Any] | None:
    """The compensating rewriter run of a table (else the identity one)."""
    rewrites = [r for r in rows if r["tool"].startswith("rewriter rewrite")]
    compensating = [r for r in rewrites if "nominal" not in r["tool"]]
    return (compensating or rewrites or [None])[0]


def throughput_table(block: dict[str, Any]) -> list[str]:
    """One file: every tool, its speed, memory, and the ratios."""
    rows = _rows(block)
    floor = next((r for r in rows if r["tool"] == FLOOR), None)
    ref = _reference(rows)
    out = [f"**{block['file']}**: {block['lines']:,} lines, {block['bytes'] / 1e6:.1f} MB", "",
           ("| tool | status | time [s] | lines/s | peak RSS [MiB] | time / floor time | "
            f"{'rewriter (' + ref['tool'].split()[-1] + ')' if ref else 'rewriter'} lines/s ÷ tool lines/s |"),
           "|---|---|---:|---:|---:|---:|---:|"]
    for r in rows:
        ok = r["lines_per_s"] is not None
        to_floor = r["seconds"] / floor["seconds"] if ok and floor and floor["lines_per_s"] else None
        vs = (ref["lines_per_s"] / r["lines_per_s"]) if ok and ref and ref["lines_per_s"] else None
        status = r["status"] + (f": {r['message']}" if r.get("message") else "")
        out.append(f"| {r['tool']} | {status} | {_num(r['seconds'], 2)} | {_num(r['lines_per_s'])} | "
                   f"{_num(r['maxrss_mib'])} | {_num(to_floor, 2)} | {_num(vs, 2)} |")
    return out


def path_of(row: dict[str, Any]) -> str:
    """Which path a rewriter row took: ``lane``, ``whole-file``, or ``not recorded`` (no profile)."""
    prof = row.get("stages")
    if not prof:
        return "not recorded"
    return str(prof.get("path", "whole-file"))  # profiles from before the lane have no "path"


def _is_identity(row: dict[str, Any]) -> bool:
    return "nominal" in row["tool"]


def stage_table(block: dict[str, Any]) -> list[str]:
    """Share of the in-process time per stage, for each profiled compensating rewriter run of a file."""
    out: list[str] = []
    for r in _rows(block):
        prof = r.get("stages")
        if not prof or _is_identity(r):  # identity rows only read: their profile is kept for the path only
            continue
        lane = path_of(r).startswith("lane")  # "lane (failed)": the run ended inside the lane
        out += [(f"`{r['tool']}` on {block['file']} ({'columnar lane' if lane else 'whole-file pipeline'}): "
                 f"wall {r['seconds']:.1f} s = start-up and imports {r['seconds'] - prof['run_seconds']:.2f} s + "
                 f"`cli.main` {prof['run_seconds']:.1f} s"), "",
                "| stage | time [s] | share of `cli.main` |", "|---|---:|---:|"]
        out += _lane_rows(prof) if lane else _whole_file_rows(prof)
        out += [f"Timed in this run: {', '.join(f'`{n}`' for n in prof['wrapped'] if _is_lane_name(n) == lane)}.", ""]
    return out


#: Wrapped names that belong to the columnar lane (the rest are the whole-file pipeline's or the CLI's).
_LANE_NAMES = frozenset({"scan", "rewrite_file", "lane.correct"})


def _is_lane_name(name: str) -> bool:
    return name in _LANE_NAMES or name.startswith(("Reader.", "Tracker.", "Lane.", "Kinematics.", "Checker."))


def _line(label: str, seconds: float, run: float) -> str:
    return f"| {label} | {seconds:.2f} | {100 * seconds / run:.1f}% |"


def _nested_rows(stages: dict[str, float], run: float, skip: tuple[str, ...] = ()) -> list[str]:
    return [_line(f"&nbsp;&nbsp;of which {k.split('/', 1)[0]}'s {k.split('/', 1)[1]}", stages[k], run)
            for k in sorted(k for k in stages if "/" in k and k not in skip)]


def _whole_file_rows(prof: dict[str, Any]) -> list[str]:
    """The whole-file pipeline's table (plus the lane's attempt, when it ran first and declined)."""
    stages: dict[str, float] = prof["stages"]
    run = prof["run_seconds"]
    out, booked = [], 0.0
    attempt = prof.get("spans", {}).get("rewrite_file")
    if attempt is not None:  # its own stages (scan, Reader.read...) are inside it: booked through it only
        booked += attempt
        reason = "; ".join(o.removeprefix("raised ") for o in prof.get("lane_outcomes", []))
        out.append(_line(f"columnar lane attempt (rewrite_file){': ' + reason if reason else ''}", attempt, run))
    for label, names in STAGE_GROUPS:
        t = sum(stages.get(n, 0.0) for n in names)
        booked += t
        out.append(_line(label, t, run))
    out += _nested_rows({k: v for k, v in stages.items() if not _is_lane_name(k.split("/", 1)[0])}, run)
    out += [_line("not in a wrapped stage", run - booked, run), ""]
    missing = [label for label, names in STAGE_GROUPS if not any(n in prof["wrapped"] for n in names)]
    if missing:
        out += [f"Not timed in this run (absent from the rewriter, or not yet in `stages.py`): {', '.join(missing)}.", ""]
    return out


def _lane_groups(stages: dict[str, float], run: float) -> tuple[list[str], float]:
    """The lane's stage rows (with what each encloses) and the seconds they book."""
    out, booked, used = [], 0.0, set()
    for label, added, removed in LANE_GROUPS:
        t = sum(stages.get(n, 0.0) for n in added) - sum(stages.get(n, 0.0) for n in removed)
        booked += t
        used.update(removed)
        out.append(_line(label, t, run))
        # the nested stages that stay in this row
        for k in sorted(k for k in stages if "/" in k and k.split("/", 1)[0] in added and k not in used):
            out.append(_line(f"&nbsp;&nbsp;of which {k.split('/', 1)[1]}", stages[k], run))
            used.add(k)
    return out, booked


def _lane_rows(prof: dict[str, Any]) -> list[str]:
    """The columnar lane's table: its stages, then what the enclosing calls spent outside them.

    With a worker process, this table is the main process's, and a second one gives
    the worker's busy time (it runs beside the main process, so the two overlap).
    """
    run = prof["run_seconds"]
    out, booked = _lane_groups(prof["stages"], run)
    worker = prof.get("worker")
    enclosing = prof.get("spans", {}).get("rewrite_file")
    out.append(_line("write / other (not in a lane stage" + ("; waiting for the worker" if worker else "") + ")",
                     run - booked, run))
    if enclosing is not None:
        out.append(_line("&nbsp;&nbsp;of which in rewrite_file: chunking, marker, join, writing, fsync"
                         + (", waiting" if worker else ""), enclosing - booked, run))
        out.append(_line("&nbsp;&nbsp;of which outside rewrite_file: CLI, signature, summary", run - enclosing, run))
    missing = [label for label, added, _ in LANE_GROUPS
               if not any(n in prof["wrapped"] for n in added) and not (worker and any(n in worker["stages"] for n in added))]
    out.append("")
    if worker:
        rows, busy = _lane_groups(worker["stages"], run)
        out += [(f"Beside it, {worker['processes']} forked worker process (kinematics and read-back check, "
                 f"`rewriter.pipeline.columnar.stream.Stages`): busy {busy:.2f} s in these stages, {100 * busy / run:.0f}% "
                 "of `cli.main`'s wall time (overlapping the main process's):"), "",
                "| worker stage | time [s] | share of `cli.main` |", "|---|---:|---:|"]
        out += [r for r in rows if not r.endswith("| 0.00 | 0.0% |")] + [""]
    if missing:
        out += [f"Not timed in this run (absent from the lane, or not yet in `stages.py`): {', '.join(missing)}.", ""]
    return out


def _throughput_section(data: dict[str, Any]) -> list[str]:
    out = ["## 1. Throughput and peak memory, end to end", "",
           ("Each tool is a fresh child process on the same file: wall time including interpreter start-up, "
            "reading and writing; peak RSS of that process. Floor: best of "
            f"{data['sizes']['repeats']}; the rest one run each."), ""]
    for block in data["throughput"].values():
        out += throughput_table(block) + [""]
    out += ["### Share of time per stage", "",
            ("From `benchmarks/stages.py`: the same CLI run as the row above, with a timer on each stage of the "
             "path that did the work (issue 6, item 5): the columnar lane's stages per ~1 MB chunk, or the "
             "functions `rewrite_text` chains. Shares add up to 100%; an indented row is part of the row above it."),
            ""]
    for block in data["throughput"].values():
        out += stage_table(block)
    return out


def _memory_section(data: dict[str, Any]) -> list[str]:
    mem = data["memory"]
    out = ["## 2. Memory vs file length (`rewriter rewrite -s prexyt-ets`, default options)", "",
           (f"A fresh run per length (through `stages.py`, which records the path). Child limited to RLIMIT_AS "
            f"{mem['as_limit_gib']:.0f} GiB; the longest run capped at {mem['timeout']:.0f} s."), "",
           "| lines | path | status | time [s] | lines/s | peak RSS [MiB] | RSS per line [KiB] |",
           "|---:|---|---|---:|---:|---:|---:|"]
    for r in mem["rows"]:
        status = r["status"] + (f": {r['message']}" if r.get("message") else "")
        per_line = r["maxrss_mib"] * 1024 / r["lines"] if r["maxrss_mib"] else None
        path = _mem_path(r) if "path" in r else "-"
        out.append(f"| {r['lines']:,} | {path} | {status} | {r['seconds']:.1f} | "
                   f"{_num(r['lines_per_s'])} | {r['maxrss_mib']:,.0f} | {_num(per_line, 2)} |")
    if any(r.get("worker") for r in mem["rows"]):
        out += ["", ("`+ worker`: the lane ran its kinematics and check in a forked second process. `wait4` gives the "
                     "larger of the two processes' peaks (the worker is reaped by the measured child), not their sum.")]
    big, huge = _memory_pair(mem)
    if big is not None and huge is not None:
        out += ["", (f"Peak RSS at {huge['lines']:,} lines ÷ at {big['lines']:,} lines: "
                     f"{huge['maxrss_mib'] / big['maxrss_mib']:.2f} (issue 6's target for flat memory: "
                     f"≤ {FLAT_MEMORY}).")]
    return out + [""]


def _memory_pair(mem: dict[str, Any]) -> tuple[dict[str, Any] | None, dict[str, Any] | None]:
    """The 1M- and 10M-line rows, when both finished."""
    rows = mem["rows"]
    if len(rows) < 2 or rows[-1]["lines_per_s"] is None or rows[-2]["lines_per_s"] is None:
        return None, None
    return rows[-2], rows[-1]


def _equivalence_section(data: dict[str, Any]) -> list[str]:
    rows = data.get("equivalence")
    if not rows:
        return []
    out = ["## 6. Same output as the whole-file pipeline", "",
           ("`rewriter.pipeline.rewrite.rewrite_text` alone in a child process (the CLI's options, no columnar lane) on the "
            "mid-size files, its output compared with `cmp` to the CLI run of section 1."), "",
           "| file | CLI run | CLI path | CLI time [s] | whole-file time [s] | whole-file peak RSS [MiB] | output |",
           "|---|---|---|---:|---:|---:|---|"]
    for r in rows:
        result = r["status"] + (f" ({r['message']})" if r.get("message") else "")
        out.append(f"| {r['file']} | `{r['tool']}` | {r['cli_path']} | {r['cli_seconds']:.2f} | "
                   f"{r['whole_seconds']:.2f} | {r['whole_maxrss_mib']:,.0f} | {result} |")
    return out + [""]


def _galil_section(data: dict[str, Any]) -> list[str]:
    rows = data["galil"]
    out = ["## 3. A long Galil program (start-up included)", "",
           f"{rows[0]['lines']:,} lines of `PA`/`LI`/labels/comments, best of {data['sizes']['repeats']}.", "",
           "| tool | status | time [s] | lines/s | peak RSS [MiB] |", "|---|---|---:|---:|---:|"]
    for r in rows:
        out.append(f"| {r['tool']} | {r['status']} | {r['seconds']:.2f} | {_num(r['lines_per_s'])} | "
                   f"{r['maxrss_mib']:.0f} |")
    return out + [""]


def _real_cam_section(data: dict[str, Any]) -> list[str]:
    real = data.get("real_cam")
    if real is None:
        return []
    title = "## 3b. A real CAM program (`../shared/corpus/gcode`, start-up included)"
    if "skipped" in real:
        return [title, "", f"Skipped: {real['skipped']}.", ""]
    rows = real["rows"]
    out = [title, "", (f"`{real['file']}`, {rows[0]['lines']:,} lines; its first move states only Z, so its head "
                       "goes through the whole-file pipeline and the rest streams. Best of "
                       f"{data['sizes']['repeats']}."), "",
           "| tool | status | time [s] | lines/s | peak RSS [MiB] | x floor |", "|---|---|---:|---:|---:|---:|"]
    floor = rows[-1]["seconds"]
    for r in rows:
        out.append(f"| {r['tool']} | {r['status']} | {r['seconds']:.2f} | {_num(r['lines_per_s'])} | "
                   f"{r['maxrss_mib']:.0f} | {r['seconds'] / floor:.2f} |")
    return out + [""]


def _splits_section(data: dict[str, Any]) -> list[str]:
    blocks = data.get("splits")
    if not blocks:
        return []
    out = ["## 3c. Moves that must be split, absolute and in G91 (start-up included)", "",
           ("PreXYT CAM programs with a long rotating move (to a corner and across) every "
            f"{blocks[0]['every']:,} lines, which bows off its path and is split: the lane hands each "
            "to the whole-file pipeline and streams the rest. The second file is the same moves in G91. Best of "
            f"{data['sizes']['repeats']}."), "",
           "| file | tool | status | time [s] | lines/s | peak RSS [MiB] | lines added | x floor |",
           "|---|---|---|---:|---:|---:|---:|---:|"]
    for block in blocks:
        floor = block["rows"][-1]["seconds"]
        for r in block["rows"]:
            added = block["added"] if r["tool"].startswith("rewriter") and block["added"] is not None else ""
            out.append(f"| {block['file']} | {r['tool']} | {r['status']} | {r['seconds']:.2f} | "
                       f"{_num(r['lines_per_s'])} | {r['maxrss_mib']:.0f} | {added} | {r['seconds'] / floor:.2f} |")
    return out + [""]


def _batch_section(data: dict[str, Any]) -> list[str]:
    b = data["batch"]
    rows = b["batch"]
    out = ["## 4. Batch and start-up", "",
           (f"`rewriter rewrite DIR -s prexyt-ets -o OUT --jobs N` over {rows[0]['programs']} programs "
            f"({rows[0]['lines']:,} lines in all); {data['machine']['nproc']} cores."), "",
           "| jobs | status | time [s] | programs/s | speed-up |", "|---:|---|---:|---:|---:|"]
    for r in rows:
        speedup = rows[0]["seconds"] / r["seconds"]
        out.append(f"| {r['tool'].split()[-1]} | {r['status']} | {r['seconds']:.2f} | "
                   f"{r['programs'] / r['seconds']:.1f} | {speedup:.2f}x |")
    cap = b.get("capacity")
    if cap:
        note = " (measured after the main run, same machine)" if cap.get("after_run") else ""
        out += ["", (f"Parallel capacity of the machine{note}: a pure-Python loop takes {cap['alone']:.2f} s alone "
                     f"and {cap['two_at_once']:.2f} s as two copies at once ({cap['slowdown']:.2f}x; 1.0 would be "
                     "two independent cores, 2.0 one core's worth). That bounds any `--jobs 2` speed-up here.")]
    out += ["", "Start-up (best of 3, fresh process each):", "", "| command | status | time [s] | peak RSS [MiB] |",
            "|---|---|---:|---:|"]
    for s in b["startup"]:
        out.append(f"| `{s['what']}` | {s['status']} | {s['seconds']:.3f} | {s['maxrss_mib']:.0f} |")
    return out + [""]


def _corpus_section(data: dict[str, Any]) -> list[str]:
    c = data["corpus"]
    if "skipped" in c:
        return ["## 5. Byte-identical round trips on the corpus", "", f"Skipped: {c['skipped']}.", ""]
    tools = c["tools"]
    files = c["files"]
    out = ["## 5. Byte-identical round trips on the corpus (`../shared/corpus/gcode`)", "",
           ("rewriter: `rewriter rewrite FILE -s signatures/prexyt-nominal.toml -o OUT` end to end (identity "
            "signature), output compared byte for byte with the input. Peers: parse + emit as in section 1. "
            "RT = identical, `*` = parsed with soft errors (tree-sitter ERROR nodes), ERR = the tool failed."), "",
           "| tool | byte-identical | differs | failed |", "|---|---:|---:|---:|"]
    for t in tools:
        cells = [files[f].get(t, "") for f in files]
        rt = sum(1 for x in cells if x.startswith("RT"))
        err = sum(1 for x in cells if x.startswith("ERR"))
        out.append(f"| {t} | {rt}/{len(files)} | {len(files) - rt - err} | {err} |")
    out += ["", "<details><summary>per file</summary>", "", "| file | " + " | ".join(tools) + " |",
            "|---|" + "---|" * len(tools)]
    for f, cells in files.items():
        out.append(f"| {f} | " + " | ".join(cells.get(t, "") for t in tools) + " |")
    return out + ["", "</details>", ""]


def _summary(data: dict[str, Any]) -> list[str]:
    """The issue's targets, met or not, with the numbers."""
    out = ["## Summary against the issue's targets", ""]
    for block in data["throughput"].values():
        rows = _rows(block)
        floor = next((r for r in rows if r["tool"] == FLOOR), None)
        for r in rows:
            if not r["tool"].startswith("rewriter rewrite") or floor is None:
                continue
            if r["lines_per_s"] is None:
                why = (f"did not finish within {r['seconds']:.0f} s (peak RSS {r['maxrss_mib']:,.0f} MiB by then)"
                       if r["status"] == "timeout" else f"failed ({r['status']}: {r['message']})")
                out.append(f"- {r['tool']} on {block['file']} [{path_of(r)}]: **{why}**: targets not met.")
                continue
            path = f" [{path_of(r)}]"
            ratio = r["seconds"] / floor["seconds"]
            # Issue 6 states its throughput target for a 1M-line file; smaller files show the trend
            # (start-up weighs more there) and are not judged.
            judged = block["lines"] >= TARGET_LINES
            met = ("met" if ratio <= TARGET_RATIO else "**not met**") if judged else "not judged below 1M lines"
            peers = [p for p in rows if p["tool"].endswith("parse+emit")]
            behind = [p["tool"].split()[0] for p in peers if p["lines_per_s"] and p["lines_per_s"] > r["lines_per_s"]]
            failed = [p["tool"].split()[0] for p in peers if p["lines_per_s"] is None]
            if not peers:
                versus = "no peers ran on this file"
            elif behind:
                versus = f"behind {', '.join(behind)}" + (" (ahead of every peer: **not met**)" if judged else "")
            else:
                versus = "ahead of every peer that ran" + (" (met)" if judged else "")
            out.append(f"- {r['tool']} on {block['file']}{path}: {r['lines_per_s']:,.0f} lines/s, "
                       f"{ratio:.1f}x the floor's time (target ≤ {TARGET_RATIO:.0f}x: {met}); " + versus
                       + (f"; peers that failed or did not run: {', '.join(failed)}" if failed else "") + ".")
    out += _path_check_costs(data) + _memory_summary(data["memory"])
    for e in data.get("equivalence", []):
        out.append(f"- Same output as the whole-file pipeline: `{e['tool']}` on {e['file']} "
                   f"({e['cli_path']}): **{e['status']}**" + (f" ({e['message']})" if e.get("message") else "") + ".")
    for block in data.get("splits", []):
        run, floor = block["rows"]
        ratio = run["seconds"] / floor["seconds"]
        out.append(f"- Split moves, {block['file']} ({block['lines']:,} lines, {block['added']} added): "
                   f"{ratio:.2f}x the floor's time (issue 11's target ≤ {TARGET_RATIO:.0f}x: "
                   f"{'met' if run['status'] == 'ok' and ratio <= TARGET_RATIO else '**not met**'}).")
    g = data["galil"][0]
    out.append(f"- Galil, {g['lines']:,} lines, start-up included: {g['seconds']:.2f} s ({g['status']}) "
               f"(target: well under a second: {'met' if g['seconds'] < 1.0 else '**not met**'}).")
    rows = data["batch"]["batch"]
    out.append(f"- Batch: --jobs 2 is {rows[0]['seconds'] / rows[1]['seconds']:.2f}x --jobs 1 over "
               f"{rows[0]['programs']} programs on {data['machine']['nproc']} cores.")
    c = data["corpus"]
    if "files" in c:
        n = len(c["files"])
        rt = sum(1 for cells in c["files"].values() if cells.get("rewriter", "").startswith("RT"))
        out.append(f"- Byte-identical round trips (identity signature, end to end): {rt}/{n} "
                   f"({'met' if rt == n else '**not met**'}).")
    return out + [""]


def _path_check_costs(data: dict[str, Any]) -> list[str]:
    """What the path-fidelity check costs: the default row against its ``--max-deviation none`` twin."""
    out = []
    for block in data["throughput"].values():
        rows = {r["tool"]: r for r in _rows(block)}
        for tool, r in rows.items():
            twin = rows.get(tool.removesuffix(" --max-deviation none"))
            if not tool.endswith(" --max-deviation none") or twin is None:
                continue
            if r["lines_per_s"] is None or twin["lines_per_s"] is None:
                out.append(f"- Path-fidelity check on {block['file']}: not measured (a run did not finish).")
                continue
            cost = twin["seconds"] - r["seconds"]
            timed = _path_check_seconds(twin)
            out.append(f"- Path-fidelity check (`{twin['tool'].removeprefix('rewriter rewrite ')}` vs "
                       f"`--max-deviation none`) on {block['file']}: {twin['seconds']:.2f} s vs {r['seconds']:.2f} s, "
                       f"{cost:+.2f} s ({100 * cost / twin['seconds']:.0f}% of the default run"
                       + ("" if timed is None else f"; the check's own stage time in the profile: {timed:.2f} s")
                       + f"; paths {path_of(twin)} / {path_of(r)}).")
    return out


def _path_check_seconds(row: dict[str, Any]) -> float | None:
    """The path-fidelity stage's time in a row's profile (main process and worker), None without a profile.

    Unlike the difference of two wall times it does not carry start-up noise.
    """
    prof = row.get("stages")
    if not prof:
        return None
    if path_of(row).startswith("lane"):
        _, added, removed = next(g for g in LANE_GROUPS if g[0].startswith("path fidelity"))
        tables = [prof["stages"], (prof.get("worker") or {}).get("stages", {})]
        return sum(t.get(n, 0.0) for t in tables for n in added) - sum(t.get(n, 0.0) for t in tables for n in removed)
    _, names = next(g for g in STAGE_GROUPS if g[0].startswith("path fidelity"))
    return sum(prof["stages"].get(n, 0.0) for n in names)


def _mem_path(row: dict[str, Any]) -> str:
    return row.get("path", "?") + (" + worker" if row.get("worker") else "")


def _memory_summary(memory: dict[str, Any]) -> list[str]:
    """Issue 6's flat-memory target: the 10M-line peak RSS within 20% of the 1M-line one."""
    mem = memory["rows"]
    big, huge = _memory_pair(memory)
    if big is not None and huge is not None:
        growth = huge["maxrss_mib"] / big["maxrss_mib"]
        met = "met" if growth <= FLAT_MEMORY else "**not met**"
        return [(f"- Flat memory: {big['maxrss_mib']:,.0f} MiB at {big['lines']:,} lines [{_mem_path(big)}], "
                 f"{huge['maxrss_mib']:,.0f} MiB at {huge['lines']:,} [{_mem_path(huge)}] "
                 f"({growth:.2f}x; target ≤ {FLAT_MEMORY}x: {met}).")]
    done = [r for r in mem if r["lines_per_s"] is not None]
    huge = mem[-1]
    if huge["status"] == "not run":
        what = f"was not attempted ({huge['message']})"
    elif huge["lines_per_s"] is None:
        what = (f"did not complete ({huge['status']}: {huge['message'] or 'no message'}; peak RSS "
                f"{huge['maxrss_mib']:,.0f} MiB after {huge['seconds']:.0f} s)")
    else:
        what = "finished but the shorter one did not"
    line = f"- Flat memory {mem[-2]['lines']:,} → {huge['lines']:,} lines: **not met**. The {huge['lines']:,}-line run {what}"
    if done:
        big = done[-1]
        line += (f"; the largest that ran is {big['lines']:,} lines at {big['maxrss_mib']:,.0f} MiB, "
                 f"{big['maxrss_mib'] * 1024 / big['lines']:.2f} KiB per line")
    return [line + "."]


def render(data: dict[str, Any]) -> str:
    """``RESULTS.md`` for one run's ``results.json`` data."""
    m = data["machine"]
    out = ["# Benchmark results (issue 6)", "",
           (f"- date: {m['date']}; commit {m.get('commit', '?')} plus {m.get('rewriter_changes', '?')} "
            "uncommitted files under `rewriter/` (other work in progress in the same checkout)"),
           f"- machine: {m['nproc']} cores ({m['cpu']}), {m['memory']}, {m['platform']}",
           (f"- Python {m['python']}; command: `{data['command']}` from the repository root "
            f"({data['elapsed'] / 60:.1f} min)"), ""]
    if data.get("peer_versions"):
        out += ["- peers (own virtual environment): " + ", ".join(
            line for line in data["peer_versions"].split() if line.split("==")[0] in
            ("gcode-lib", "gcodeparser", "pygcode", "tree-sitter-gcode", "tree-sitter")), ""]
    if data.get("peer_error"):
        out += [f"- {data['peer_error']}", ""]
    out += ["Single measurements on a shared machine: expect a few percent of noise; ratios are from the same run.", ""]
    out += _summary(data) + _throughput_section(data) + _memory_section(data) + _galil_section(data)
    out += _real_cam_section(data) + _splits_section(data)
    out += _batch_section(data) + _corpus_section(data) + _equivalence_section(data)
    return "\n".join(out) + "\n"


if __name__ == "__main__":
    print(render(json.loads(Path(sys.argv[1]).read_text())), end="")
