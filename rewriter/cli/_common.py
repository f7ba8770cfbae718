"""What several sub-commands share: choosing the signature and the dialect."""

from __future__ import annotations

import argparse
import contextlib
import functools
import os
from collections.abc import Iterator
from pathlib import Path

from rewriter.pipeline.options import ArcMode, Unresolved
from rewriter.errors import InputError, InternalError, RewriterError
from rewriter.ir import Dialect
from rewriter.dialects import dialect_for_path
from rewriter.robot.signature import Signature

#: The signatures shipped with the project (a checkout or an installed wheel).
_SHIPPED = (Path(__file__).resolve().parents[2] / "signatures",
            Path(__file__).resolve().parents[1] / "signatures")


def add_signature_arguments(parser: argparse.ArgumentParser) -> None:
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("-s", "--signature", metavar="SIG.toml", help="the robot's signature file")
    group.add_argument("--robot", metavar="SERIAL",
                       help="look the signature up by serial in signatures/ and in REWRITER_SIGNATURES")


def add_dialect_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--dialect", choices=[d.value for d in Dialect],
                        help="the program language (default: from the file extension)")


def add_unresolved_argument(parser: argparse.ArgumentParser) -> None:
    """--unresolved, shared by rewrite, simulate and review."""
    parser.add_argument("--unresolved", type=Unresolved, choices=list(Unresolved), default=Unresolved.ERROR,
                        help="targets whose position cannot be known offline fail the program (default) or are "
                             "left as written, with a warning (moves before the program states an axis, or after "
                             "homing, are left as written with a warning either way: see --start)")


def add_path_arguments(parser: argparse.ArgumentParser) -> None:
    """--max-deviation and --arcs, shared by rewrite and simulate."""
    parser.add_argument(
        "--max-deviation", metavar="LENGTH", default=None,
        help="largest distance the rewritten path may stray from the intended one, in the signature's "
             "length unit (default: 5 um); lines are split where needed; 'none' checks end points only")
    parser.add_argument("--arcs", type=ArcMode, choices=list(ArcMode), default=ArcMode.KEEP,
                        help="keep arcs as arcs where the correction allows (default), or turn them into chords")
    parser.add_argument("--start", metavar="AXIS=VALUE[,...]", type=start_position, default=(),
                        help="G-code: where the machine is when the program starts, in program words and "
                             "units (e.g. Y=0 or X=0,Y=0,Z=50)")


def start_position(text: str) -> tuple[tuple[str, float], ...]:
    """``X=0,Y=0`` as ((letter, value), ...); argparse turns the ValueError into a usage error."""
    pairs = []
    for item in text.split(","):
        word, sep, number = item.partition("=")
        word = word.strip().upper()
        if not sep or len(word) != 1 or not word.isalpha():
            raise argparse.ArgumentTypeError(f"{item!r} is not AXIS=VALUE (e.g. Y=0)")
        try:
            value = float(number)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{number!r} is not a number") from None
        if value != value or abs(value) == float("inf"):
            raise argparse.ArgumentTypeError(f"{number!r} is not a finite number")
        pairs.append((word, value))
    return tuple(pairs)


def max_deviation(args: argparse.Namespace, signature: Signature) -> float | None:
    """The --max-deviation in SI (metres), None for 'none'."""
    from rewriter.pipeline.rewrite import DEFAULT_MAX_DEVIATION

    if args.max_deviation is None:
        return DEFAULT_MAX_DEVIATION
    if args.max_deviation.lower() == "none":
        return None
    try:
        value = float(args.max_deviation)
    except ValueError:
        raise InputError(f"--max-deviation takes a length or 'none', not {args.max_deviation!r}") from None
    if not value > 0:
        raise InputError("--max-deviation must be a positive length")
    return value * signature.length_scale


def signature_folders() -> list[Path]:
    """Where ``--robot`` looks: the REWRITER_SIGNATURES folders, then the shipped ones."""
    extra = [Path(p) for p in os.environ.get("REWRITER_SIGNATURES", "").split(os.pathsep) if p]
    return extra + [p for p in _SHIPPED if p.is_dir()]


@functools.cache
def load_signature_cached(path: str) -> Signature:
    from rewriter.robot.signature import load_signature  # imported late: the CLI starts faster

    return load_signature(path)


def signature_path(args: argparse.Namespace) -> str:
    """The signature file the arguments name, looking a serial up if need be."""
    if args.signature:
        return args.signature
    seen = []
    for folder in signature_folders():
        for candidate in sorted(folder.glob("*.toml")):
            try:
                signature = load_signature_cached(str(candidate))
            except RewriterError:
                continue  # a broken file elsewhere must not hide the one asked for
            seen.append(signature.serial)
            if signature.serial == args.robot:
                return str(candidate)
    where = ", ".join(str(f) for f in signature_folders()) or "(no folders)"
    raise InputError(f"no signature for robot {args.robot!r} in {where} (found: {', '.join(seen) or 'none'});"
                     " pass -s SIG.toml or add its folder to REWRITER_SIGNATURES")


def dialect_of(path: str, requested: str | None) -> Dialect:
    if requested:
        return Dialect(requested)
    if path == "-":
        raise InputError("-: reading standard input needs --dialect galil|gcode|mavlink")
    return dialect_for_path(path)


@contextlib.contextmanager
def internal_errors_name(path: str) -> Iterator[None]:
    """Turn an exception that is not a :class:`RewriterError` into an :class:`InternalError` naming ``path``.

    Such an exception is a bug of the rewriter (exit code 125); the message
    says which program met it, so the user can report it with the file.
    """
    try:
        yield
    except RewriterError:
        raise
    except Exception as error:  # noqa: BLE001 - the bug is reported, with its file
        raise InternalError(f"{path}: internal error: {type(error).__name__}: {error} "
                            "(please report this; nothing was written)") from error
