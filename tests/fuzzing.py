"""Program mutators and the properties the fuzz suite checks (issue 14, item 6).

Shared by ``tests/test_fuzz.py`` (seeded, bounded, in CI) and
``benchmarks/fuzz.py`` (a longer campaign that prints counts). A mutation is
a list of small edits a hypothesis strategy or a seeded ``random.Random``
draws; each edit is one of the ways real files go wrong, or one of the
inputs the issue's campaign found crashes with.
"""

from __future__ import annotations

import random
import re
from decimal import Decimal
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from rewriter.pipeline.columnar import Declined, rewrite_file
from rewriter.errors import EXIT_INTERNAL, RewriterError
from rewriter.ir import Dialect
from rewriter.pipeline.rewrite import RewriteOptions, rewrite_text
from rewriter.robot.signature import Signature, load_signature
from rewriter.text.source import SourceText

ROOT = Path(__file__).resolve().parents[1]
SIGNATURES = ROOT / "signatures"
#: Seed programs: the examples and the round-trip fixtures (never the corpus: it is not ours to copy).
SEEDS = sorted([*(p for p in (ROOT / "examples").glob("*.*") if p.suffix != ".txt"),  # not the probe log
                *(ROOT / "tests" / "data" / "roundtrip").glob("*.*")])
CORPUS = ROOT.parent / "shared" / "corpus"

_NUMBER = re.compile(r"[-+]?\d+\.?\d*")
#: Pieces of text the issue's campaign and real files put into programs.
_INSERTS = [
    "0" * 29, "9" * 40, "." + "1" * 30, "1e308", "nan", "inf", "-inf", " 0", " .5", "\r", "\n", "\r\n", ";", "'",
    "(", ")", "[", "]", "#1", "G91", "G2 X1 Y1 I1 J0", "PA 1,2,3", "BG", "%", "\t", "\x00", "é", "`",
    "[" * 80, "(" * 80, "M2", "G20", "N10", "O100 sub",
]


@dataclass(frozen=True)
class Seed:
    """A seed program with the dialect and the signature it is rewritten with."""

    path: Path
    dialect: Dialect
    signature: Path


def seed_for(path: Path) -> Seed:
    """The dialect by extension, and the shipped signature the file name points at (else PreXYT's)."""
    dialect = Dialect.GALIL if path.suffix.lower() in (".dmc", ".gal", ".gmc") else Dialect.GCODE
    name = path.name
    if path.suffix.lower() in (".waypoints", ".plan", ".mission"):
        return Seed(path, Dialect.MAVLINK, SIGNATURES / "site-example.toml")
    # An example is named for its robot: arm_pick on the KR45-sized arm, prrrp_square on the PRRRP, ...
    owners = {"gantry": "cartesian-example", "femto": "xytheta-femto", "arm_": "kr45-example",
              "mprs3": "mprs3-example", "pcb": "pcb-bedmap", "rrrrr_": "rrrrr-example", "prrrp_": "prrrp-example",
              "rr_": "rr-example"}
    signature = next((owner for key, owner in owners.items() if name.startswith(key) or key in name),
                     "prexyt-ets")
    return Seed(path, dialect, SIGNATURES / f"{signature}.toml")


def mutate(text: str, rng: random.Random, edits: int) -> str:
    """``text`` with ``edits`` random edits (insert, delete, duplicate, respell a number...)."""
    for _ in range(edits):
        text = rng.choice(_EDITS)(text, rng)
    return text


def _insert(text: str, rng: random.Random) -> str:
    at = rng.randrange(len(text) + 1)
    return text[:at] + rng.choice(_INSERTS) + text[at:]


def _delete(text: str, rng: random.Random) -> str:
    if not text:
        return text
    at = rng.randrange(len(text))
    return text[:at] + text[at + rng.randint(1, 8):]


def _duplicate_line(text: str, rng: random.Random) -> str:
    lines = text.splitlines(keepends=True)
    if not lines:
        return text
    at = rng.randrange(len(lines))
    return "".join(lines[: at + 1] + [lines[at]] * rng.randint(1, 3) + lines[at + 1:])


def _respell_number(text: str, rng: random.Random) -> str:
    numbers = list(_NUMBER.finditer(text))
    if not numbers:
        return _insert(text, rng)
    match = rng.choice(numbers)
    digits = match.group()
    new = rng.choice([
        digits + "0" * rng.randint(1, 30),  # many digits
        digits[:1] + " " + digits[1:],  # a blank inside the number (RS274NGC reads it whole)
        digits + "." + "0" * 25 + "1",
        str(rng.uniform(-1000, 1000)),
        "-" + digits,
        digits + "e5",
    ])
    return text[: match.start()] + new + text[match.end():]


def _swap_lines(text: str, rng: random.Random) -> str:
    lines = text.splitlines(keepends=True)
    if len(lines) < 2:
        return text
    i, j = rng.randrange(len(lines)), rng.randrange(len(lines))
    lines[i], lines[j] = lines[j], lines[i]
    return "".join(lines)


def _long_line(text: str, rng: random.Random) -> str:
    piece = rng.choice(["X1 ", "PA 1,2,3;", "(c)", "1"])
    return text + piece * rng.randint(1000, 8000) + "\n"


_EDITS: list[Callable[[str, random.Random], str]] = [
    _insert, _insert, _delete, _duplicate_line, _respell_number, _respell_number, _swap_lines, _long_line,
]


# --- the properties -----------------------------------------------------------------------------

@dataclass(frozen=True)
class Verdict:
    """What one mutant did: 'ok', 'failed' (a located error), or a property broken ('internal', ...)."""

    outcome: str
    detail: str = ""


def rewrite_verdict(text: str, seed: Seed, signature: Signature) -> Verdict:
    """Rewrite ``text``: a result, or a :class:`RewriterError` that is not internal; anything else is a bug."""
    try:
        rewrite_text(SourceText(text, str(seed.path)), seed.dialect, signature, RewriteOptions())
    except RewriterError as error:
        if error.exit_code == EXIT_INTERNAL:
            return Verdict("internal", str(error)[:300])
        return Verdict("failed")
    except Exception as error:  # noqa: BLE001 - this is what the fuzz suite looks for
        return Verdict("internal", f"{type(error).__name__}: {error}"[:300])
    return Verdict("ok")


#: A Galil arc every rewrite turns into VP segments: undone, the segments stay (on the nominal arc).
_GALIL_ARC = re.compile(r"\bCR\b", re.IGNORECASE)


def undo_verdict(text: str, seed: Seed, signature: Signature) -> Verdict:
    """``--undo`` of a rewrite gives the program back, or refuses with a located error; never a bug.

    For Galil, whose numbers are whole counts, "back" is byte for byte (unless a ``CR`` arc was turned into
    segments); G-code may come back with other decimals and added words, which the tests judge elsewhere.
    """
    source = SourceText(text, str(seed.path))
    try:
        done = rewrite_text(source, seed.dialect, signature, RewriteOptions())
    except Exception:  # noqa: BLE001 - rewrite_verdict judges the rewrite itself
        return Verdict("failed")
    if not done.changed:
        return Verdict("ok")
    try:
        undone = rewrite_text(SourceText(done.text, str(seed.path)), seed.dialect, signature,
                              RewriteOptions(undo=True))
    except RewriterError as error:
        if error.exit_code == EXIT_INTERNAL:
            return Verdict("internal", str(error)[:300])
        return Verdict("failed")
    except Exception as error:  # noqa: BLE001
        return Verdict("internal", f"{type(error).__name__}: {error}"[:300])
    if seed.dialect is Dialect.GALIL and not _GALIL_ARC.search(text) and not _same_program(text, undone.text):
        return Verdict("undo differs", next((f"{a!r} -> {b!r}" for a, b in zip(text.splitlines(),
                                                                               undone.text.splitlines()) if a != b),
                                            "line count"))
    return Verdict("ok")


def _same_program(before: str, after: str) -> bool:
    """The same bytes around the numbers, and the same values (``000`` and ``0`` are one count)."""
    if _NUMBER.split(before) != _NUMBER.split(after):
        return False
    return [Decimal(n) for n in _NUMBER.findall(before)] == [Decimal(n) for n in _NUMBER.findall(after)]


def identity_verdict(text: str, seed: Seed, nominal: Signature) -> Verdict:
    """An identity signature changes no byte, and fails only for the documented limits."""
    try:
        result = rewrite_text(SourceText(text, str(seed.path)), seed.dialect, nominal, RewriteOptions())
    except RewriterError as error:
        if error.exit_code == EXIT_INTERNAL or "limit" not in str(error):
            return Verdict("identity failed", str(error)[:300])
        return Verdict("failed")
    except Exception as error:  # noqa: BLE001
        return Verdict("internal", f"{type(error).__name__}: {error}"[:300])
    if result.text != text:
        return Verdict("identity changed bytes")
    return Verdict("ok")


def lane_verdict(text: str, seed: Seed, signature: Signature, folder: Path) -> Verdict:
    """G-code: when the streaming lane takes a program, its bytes are the whole-file pipeline's."""
    if seed.dialect is not Dialect.GCODE:
        return Verdict("ok")
    program = folder / "mutant.ngc"
    program.write_bytes(text.encode("latin-1"))
    out = folder / "lane-out.ngc"
    out.unlink(missing_ok=True)
    try:
        # With the options, the lane hands what it declines to the whole-file pipeline (a head, later parts).
        rewrite_file(program, out, signature, RewriteOptions().max_deviation, head_options=RewriteOptions())
    except Declined:
        return Verdict("declined") if not out.exists() else Verdict("declined but wrote")
    except RewriterError as error:
        if error.exit_code == EXIT_INTERNAL:
            return Verdict("internal", str(error)[:300])
        return Verdict("failed")
    except Exception as error:  # noqa: BLE001
        return Verdict("internal", f"lane: {type(error).__name__}: {error}"[:300])
    source = SourceText.from_bytes(program.read_bytes(), str(program))
    try:
        expected = rewrite_text(source, Dialect.GCODE, signature, RewriteOptions()).text.encode("latin-1")
    except RewriterError:
        return Verdict("lane took what the whole-file path refuses")
    if out.read_bytes() != expected:
        return Verdict("lane output differs from the whole-file output")
    return Verdict("ok")


def load(seed: Seed) -> str:
    return seed.path.read_bytes().decode("latin-1")


def signatures() -> dict[Path, Signature]:
    return {p: load_signature(p) for p in SIGNATURES.glob("*.toml")}


# --- mutated signatures ---------------------------------------------------------------------------

_TOML_NUMBER = re.compile(r"(?<=[=\[,{ ])-?\d+(?:\.\d+)?(?:e-?\d+)?(?=[\s,\]}])")
_ABSURD = ["0", "-1", "1e300", "-1e300", "5e-324", "1e-300", "1e308", "0.99", "-0.5", "1e9", "123456789"]


def mutate_signature(text: str, rng: random.Random, edits: int) -> str:
    """A signature file with some of its numbers scaled, negated or replaced by absurd values."""
    for _ in range(edits):
        numbers = list(_TOML_NUMBER.finditer(text))
        if not numbers:
            return text
        match = rng.choice(numbers)
        value = match.group()
        new = rng.choice([rng.choice(_ABSURD), f"{float(value) * 10 ** rng.randint(-6, 6):g}", f"-{value}",
                          value + "0" * rng.randint(1, 3)])
        text = text[: match.start()] + new + text[match.end():]
    return text


def signature_verdict(text: str, folder: Path, programs: list[Seed]) -> Verdict:
    """A mutated signature is refused (SignatureError) or, once accepted, crashes no rewrite."""
    from rewriter.errors import SignatureError
    from rewriter.robot.signature import parse_signature

    try:
        signature = parse_signature(text, str(folder / "mutant.toml"))
    except SignatureError:
        return Verdict("refused")
    except Exception as error:  # noqa: BLE001
        return Verdict("internal", f"load: {type(error).__name__}: {error}"[:300])
    for seed in programs:
        verdict = rewrite_verdict(load(seed), seed, signature)
        if verdict.outcome not in ("ok", "failed"):
            return Verdict(verdict.outcome, f"{seed.path.name}: {verdict.detail}")
    return Verdict("accepted")
