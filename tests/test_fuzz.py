"""A seeded, bounded fuzz suite (issue 14, item 6): mutated programs against the hardening properties.

Mutants of the examples and the round-trip fixtures (``tests/fuzzing.py``)
must never meet an internal error (exit code 125) in ``rewrite``, must come
back byte for byte with an identity signature, and, when the streaming lane
takes one, must give the whole-file pipeline's bytes. A batch of mutants on
the command line always ends with its summary line, counts every program
and leaves no output for a failed one (an older output stays as it was).

``derandomize`` makes every run draw the same examples (CI stays
reproducible); ``benchmarks/fuzz.py`` runs the longer campaign.
"""

from __future__ import annotations

import random
import re
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fuzzing import (
    SEEDS,
    identity_verdict,
    lane_verdict,
    load,
    mutate,
    rewrite_verdict,
    seed_for,
    signatures,
    undo_verdict,
)
from rewriter.cli import main

SIGNATURES = signatures()
NOMINAL = SIGNATURES[Path(__file__).resolve().parents[1] / "signatures" / "prexyt-nominal.toml"]
BOUNDED = settings(max_examples=120, deadline=None, derandomize=True, database=None,
                   suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])

mutants = st.tuples(st.sampled_from(SEEDS), st.randoms(use_true_random=False), st.integers(1, 4))


def _mutant(drawn: tuple[Path, random.Random, int]):
    path, rng, edits = drawn
    seed = seed_for(path)
    return seed, mutate(load(seed), rng, edits)


@BOUNDED
@given(mutants)
def test_no_mutant_meets_an_internal_error(drawn):
    seed, text = _mutant(drawn)
    verdict = rewrite_verdict(text, seed, SIGNATURES[seed.signature])
    assert verdict.outcome in ("ok", "failed"), verdict.detail


@BOUNDED
@given(mutants)
def test_an_identity_signature_gives_every_mutant_back_byte_for_byte(drawn):
    seed, text = _mutant(drawn)
    verdict = identity_verdict(text, seed, NOMINAL)
    assert verdict.outcome in ("ok", "failed"), f"{verdict.outcome}: {verdict.detail}"


@BOUNDED
@given(mutants)
def test_the_lane_gives_the_whole_file_bytes_or_declines(tmp_path_factory, drawn):
    seed, text = _mutant(drawn)
    verdict = lane_verdict(text, seed, SIGNATURES[seed.signature], tmp_path_factory.mktemp("lane"))
    assert verdict.outcome in ("ok", "declined", "failed"), f"{verdict.outcome}: {verdict.detail}"


@BOUNDED
@given(mutants)
def test_undo_gives_every_rewritten_mutant_back(drawn):
    seed, text = _mutant(drawn)
    verdict = undo_verdict(text, seed, SIGNATURES[seed.signature])
    assert verdict.outcome in ("ok", "failed"), f"{verdict.outcome}: {verdict.detail}"


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_a_batch_of_mutants_always_ends_with_its_summary(tmp_path, capsys, jobs):
    rng = random.Random(14)
    folder = tmp_path / "in"
    out = tmp_path / "out"
    folder.mkdir()
    out.mkdir()
    prexyt = [p for p in SEEDS if p.name.startswith("prexyt")]
    names = []
    for i in range(24):
        seed = seed_for(prexyt[i % len(prexyt)])
        name = f"m{i:02d}{seed.path.suffix}"
        (folder / name).write_bytes(mutate(load(seed), rng, rng.randint(0, 3)).encode("latin-1"))
        (out / name).write_bytes(b"an older output\n")
        names.append(name)
    signature = str(Path(__file__).resolve().parents[1] / "signatures" / "prexyt-ets.toml")
    code = main(["rewrite", str(folder), "-s", signature, "-o", str(out), "--jobs", jobs, "-q"])
    err = capsys.readouterr().err
    summary = re.search(r"(\d+) programs? rewritten, (\d+) unchanged, (\d+) failed(.*)$", err.rstrip())
    assert summary is not None, err[-500:]
    rewritten, unchanged, failed = (int(summary.group(k)) for k in (1, 2, 3))
    assert rewritten + unchanged + failed == len(names)
    assert code == (123 if failed else 0) and "internal error" not in err
    failed_names = {name for name in names if f"{folder / name}:" in err or f"{folder / name} " in err}
    for name in names:
        written = (out / name).read_bytes()
        if name in failed_names:
            assert written == b"an older output\n", name  # a failed program leaves the old output alone
    assert sum((out / n).read_bytes() == b"an older output\n" for n in names) == failed
    assert sorted(p.name for p in out.iterdir()) == sorted(names)  # no temporary left


SHIPPED = sorted((Path(__file__).resolve().parents[1] / "signatures").glob("*.toml"))


@settings(max_examples=60, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(st.sampled_from(SHIPPED), st.randoms(use_true_random=False), st.integers(1, 3))
def test_a_mutated_signature_is_refused_or_crashes_nothing(tmp_path_factory, path, rng, edits):
    from fuzzing import mutate_signature, signature_verdict

    text = mutate_signature(path.read_text(encoding="utf-8"), rng, edits)
    programs = [seed_for(p) for p in SEEDS if p.parent.name == "examples" and seed_for(p).signature == path]
    verdict = signature_verdict(text, tmp_path_factory.mktemp("sig"), programs[:2])
    assert verdict.outcome in ("refused", "accepted"), verdict.detail
