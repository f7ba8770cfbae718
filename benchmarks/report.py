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


def stage_table(block: dict[str, Any]) -> list[str]:
    """Share of the in-process time per stage, for each profiled rewriter run of a file."""
    out: list[str] = []
    for r in _rows(block):
        prof = r.get("stages")
        if not prof:
            continue
        stages: dict[str, float] = prof["stages"]
        run = prof["run_seconds"]
        out += [(f"`{r['tool']}` on {block['file']}: wall {r['seconds']:.1f} s = start-up and imports "
                 f"{r['seconds'] - run:.2f} s + `cli.main` {run:.1f} s"), "",
                "| stage | time [s] | share of `cli.main` |", "|---|---:|---:|"]
        booked = 0.0
        for label, names in STAGE_GROUPS:
            t = sum(stages.get(n, 0.0) for n in names)
            booked += t
            out.append(f"| {label} | {t:.2f} | {100 * t / run:.1f}% |")
        for inner in sorted(k for k in stages if "/" in k):
            outer, name = inner.split("/", 1)
            out.append(f"| &nbsp;&nbsp;of which {outer}'s {name} | {stages[inner]:.2f} | "
                       f"{100 * stages[inner] / run:.1f}% |")
        missing = [label for label, names in STAGE_GROUPS if not any(n in prof["wrapped"] for n in names)]
        out += [f"| not in a wrapped stage | {run - booked:.2f} | {100 * (run - booked) / run:.1f}% |", ""]
        if missing:
            out += [f"Not timed in this run (absent from the rewriter, or not yet in `stages.py`): {', '.join(missing)}.", ""]
        out += [f"Wrapped in this run: {', '.join(f'`{n}`' for n in prof['wrapped'])}.", ""]
    return out


def _throughput_section(data: dict[str, Any]) -> list[str]:
    out = ["## 1. Throughput and peak memory, end to end", "",
           ("Each tool is a fresh child process on the same file: wall time including interpreter start-up, "
            "reading and writing; peak RSS of that process. Floor: best of "
            f"{data['sizes']['repeats']}; the rest one run each."), ""]
    for block in data["throughput"].values():
        out += throughput_table(block) + [""]
    out += ["### Share of time per stage", "",
            ("From `benchmarks/stages.py`: the same CLI run as the row above, with a timer on each function "
             "`rewrite_text` chains (issue 6, item 5)."), ""]
    for block in data["throughput"].values():
        out += stage_table(block)
    return out


def _memory_section(data: dict[str, Any]) -> list[str]:
    mem = data["memory"]
    out = ["## 2. Memory vs file length (`rewriter rewrite -s prexyt-ets`)", "",
           (f"Child limited to RLIMIT_AS {mem['as_limit_gib']:.0f} GiB; the longest run capped at "
            f"{mem['timeout']:.0f} s."), "",
           "| lines | status | time [s] | peak RSS [MiB] | RSS per line [KiB] |", "|---:|---|---:|---:|---:|"]
    for r in mem["rows"]:
        status = r["status"] + (f": {r['message']}" if r.get("message") else "")
        per_line = r["maxrss_mib"] * 1024 / r["lines"] if r["maxrss_mib"] else None
        out.append(f"| {r['lines']:,} | {status} | {r['seconds']:.1f} | {r['maxrss_mib']:,.0f} | {_num(per_line, 2)} |")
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
                out.append(f"- {r['tool']} on {block['file']}: **{why}**: targets not met.")
                continue
            ratio = r["seconds"] / floor["seconds"]
            met = "met" if ratio <= TARGET_RATIO else "**not met**"
            peers = [p for p in rows if p["tool"].endswith("parse+emit")]
            behind = [p["tool"].split()[0] for p in peers if p["lines_per_s"] and p["lines_per_s"] > r["lines_per_s"]]
            failed = [p["tool"].split()[0] for p in peers if p["lines_per_s"] is None]
            if not peers:
                versus = "no peers ran on this file"
            elif behind:
                versus = f"behind {', '.join(behind)} (ahead of every peer: **not met**)"
            else:
                versus = "ahead of every peer that ran (met)"
            out.append(f"- {r['tool']} on {block['file']}: {r['lines_per_s']:,.0f} lines/s, "
                       f"{ratio:.1f}x the floor's time (target ≤ {TARGET_RATIO:.0f}x: {met}); " + versus
                       + (f"; peers that failed or did not run: {', '.join(failed)}" if failed else "") + ".")
    mem = data["memory"]["rows"]
    done = [r for r in mem if r["lines_per_s"] is not None]
    big, huge = (done or mem)[-1], mem[-1]
    if huge["lines_per_s"] is None:
        if huge["status"] == "not run":
            what = f"was not attempted ({huge['message']})"
        else:
            what = (f"did not complete ({huge['status']}: {huge['message'] or 'no message'}; peak RSS "
                    f"{huge['maxrss_mib']:,.0f} MiB after {huge['seconds']:.0f} s)")
        out.append(f"- Flat memory {mem[-2]['lines']:,} → {huge['lines']:,} lines: **not met**. The {huge['lines']:,}-line run {what}; "
                   f"the largest that ran is {big['lines']:,} lines at {big['maxrss_mib']:,.0f} MiB, "
                   f"{big['maxrss_mib'] * 1024 / big['lines']:.2f} KiB per line.")
    else:
        growth = huge["maxrss_mib"] / big["maxrss_mib"]
        met = "met" if growth <= FLAT_MEMORY else "**not met**"
        out.append(f"- Flat memory: {big['maxrss_mib']:,.0f} MiB at {big['lines']:,} lines, "
                   f"{huge['maxrss_mib']:,.0f} MiB at {huge['lines']:,} ({growth:.2f}x; target ≤ {FLAT_MEMORY}x: {met}).")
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
    out += _batch_section(data) + _corpus_section(data)
    return "\n".join(out) + "\n"


if __name__ == "__main__":
    print(render(json.loads(Path(sys.argv[1]).read_text())), end="")
