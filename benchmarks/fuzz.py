"""The longer fuzz campaign of issue 14 (item 6): counts like the issue's table, not a timed test.

    .venv/bin/python benchmarks/fuzz.py --programs 3000 --signatures 500 --seed 1

Mutates the examples and the round-trip fixtures (and, with ``--corpus``,
the shared corpus read in place, never copied) with ``tests/fuzzing.py``,
and counts per check: rewrite with the program's signature, the identity
rewrite, the streaming lane against the whole-file pipeline, and mutated
signatures. Any count outside ok/failed/refused/accepted is a broken
property; the first few are printed with the mutant's file kept for replay.
"""

from __future__ import annotations

import argparse
import collections
import random
import sys
import tempfile
import time
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import fuzzing  # noqa: E402

_FINE = {"ok", "declined", "failed", "refused", "accepted"}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--programs", type=int, default=1000)
    parser.add_argument("--signatures", type=int, default=200)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--corpus", action="store_true", help="also mutate ../shared/corpus programs")
    args = parser.parse_args()
    warnings.simplefilter("ignore")  # numpy's on absurd values: the verdicts are what counts
    rng = random.Random(args.seed)
    seeds = list(fuzzing.SEEDS)
    if args.corpus and fuzzing.CORPUS.is_dir():
        seeds += sorted(p for p in fuzzing.CORPUS.rglob("*") if p.suffix.lower() in (".ngc", ".nc", ".gcode", ".dmc"))
    signatures = fuzzing.signatures()
    nominal = signatures[fuzzing.SIGNATURES / "prexyt-nominal.toml"]
    folder = Path(tempfile.mkdtemp(prefix="rewriter-fuzz-"))
    counts: collections.Counter = collections.Counter()
    broken: list[str] = []
    began = time.perf_counter()
    for i in range(args.programs):
        seed = fuzzing.seed_for(rng.choice(seeds))
        text = fuzzing.mutate(fuzzing.load(seed), rng, rng.randint(1, 4))
        signature = signatures[seed.signature]
        checks = {
            "rewrite": lambda: fuzzing.rewrite_verdict(text, seed, signature),
            "identity": lambda: fuzzing.identity_verdict(text, seed, nominal),
            "lane": lambda: fuzzing.lane_verdict(text, seed, signature, folder),
            "undo": lambda: fuzzing.undo_verdict(text, seed, signature),
        }
        for name, check in checks.items():
            verdict = check()
            counts[(name, verdict.outcome)] += 1
            if verdict.outcome not in _FINE:
                kept = folder / f"program-{i}-{name}{seed.path.suffix}"
                kept.write_bytes(text.encode("latin-1"))
                broken.append(f"{name}: {verdict.outcome}: {kept}: {verdict.detail}")
    shipped = sorted(fuzzing.SIGNATURES.glob("*.toml"))
    examples = [fuzzing.seed_for(p) for p in fuzzing.SEEDS if p.parent.name == "examples"]
    for i in range(args.signatures):
        path = rng.choice(shipped)
        text = fuzzing.mutate_signature(path.read_text(encoding="utf-8"), rng, rng.randint(1, 3))
        programs = [s for s in examples if s.signature == path][:2]
        verdict = fuzzing.signature_verdict(text, folder, programs)
        counts[("signature", verdict.outcome)] += 1
        if verdict.outcome not in _FINE:
            kept = folder / f"signature-{i}.toml"
            kept.write_text(text, encoding="utf-8")
            broken.append(f"signature: {verdict.outcome}: {kept}: {verdict.detail}")
    print(f"{args.programs} mutated programs, {args.signatures} mutated signatures, seed {args.seed}, "
          f"{time.perf_counter() - began:.0f} s")
    print(f"{'check':<10} {'outcome':<48} {'count':>6}")
    for (name, outcome), count in sorted(counts.items()):
        print(f"{name:<10} {outcome:<48} {count:>6}")
    for line in broken[:20]:
        print(line)
    print(f"broken properties: {len(broken)} (mutants kept in {folder})")
    return 1 if broken else 0


if __name__ == "__main__":
    sys.exit(main())
