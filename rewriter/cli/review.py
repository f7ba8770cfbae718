"""``rewriter review``: a self-contained HTML page per program for the engineer who approves it.

The page is drawn from the same rewrite (and the same per-target report) as
``rewrite --report``. A program that fails to rewrite still gets a page with
its errors at their lines; with several programs ``-o`` is a folder holding
one page per program and an ``index.html`` that lists the failures first.
matplotlib and pygments are imported only here, when the command runs.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from rewriter.cli._common import (
    add_unresolved_argument,
    add_dialect_argument,
    add_path_arguments,
    add_signature_arguments,
    dialect_of,
    load_signature_cached,
    max_deviation,
    signature_path,
)
from rewriter.errors import InputError, RewriterError
from rewriter.dialects import names_a_program
from rewriter.text.files import discover, read_program, write_atomically
from rewriter.pipeline.rewrite import RewriteOptions, rewrite_text
from rewriter.text.source import SourceText

def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "review", help="an HTML review page per program: summary, plots and the side-by-side diff",
        description="Write a self-contained HTML page (no network) per program: the summary, the path and "
                    "landing-error plots, and the diff with every changed number marked. With several "
                    "programs -o is a folder with one page each and an index.html.")
    parser.add_argument("programs", nargs="+", metavar="PROGRAM", help="program files or folders")
    add_signature_arguments(parser)
    parser.add_argument("-o", "--output", metavar="OUT.html|DIR",
                        help="the page (one program; default NAME.review.html here) or a folder (several)")
    parser.add_argument("--exaggerate", type=float, metavar="N", default=None,
                        help="multiply the predicted landing errors by N on the path plot "
                             "(default: chosen so the largest shows at about a tenth of the workspace)")
    parser.add_argument("--diff-rows", type=int, metavar="N", default=2000,
                        help="at most about N rows of diff per page (default 2000); the rest is collapsed")
    add_unresolved_argument(parser)
    add_path_arguments(parser)
    add_dialect_argument(parser)
    parser.add_argument("-q", "--quiet", action="store_true", help="only errors and the summary")
    parser.set_defaults(func=run)


def _review(path: Path, dialect_name: str | None, signature, options: RewriteOptions):
    """The review of one program; an unreadable or failing program gives a review of its errors."""
    from rewriter.review.model import review_of

    try:
        dialect = dialect_of(str(path), dialect_name)
        source = SourceText.from_bytes(read_program(path), str(path))
    except RewriterError as error:
        from rewriter.ir import Dialect

        return review_of(SourceText("", str(path)), Dialect.GCODE, signature, None, error)
    try:
        return review_of(source, dialect, signature, rewrite_text(source, dialect, signature, options))
    except RewriterError as error:
        return review_of(source, dialect, signature, None, error)


def run(args: argparse.Namespace) -> int:
    from rewriter.review import require

    require("rewriter review")
    from rewriter.review.page import PageOptions, render_index, render_page

    if args.exaggerate is not None and not args.exaggerate > 0:
        raise InputError("--exaggerate must be a positive number")
    if args.diff_rows < 10:
        raise InputError("--diff-rows must be at least 10")
    signature = load_signature_cached(signature_path(args))
    options = RewriteOptions(unresolved=args.unresolved, identity_shortcut=False, report=True,
                             max_deviation=max_deviation(args, signature), arcs=args.arcs)
    if "-" in args.programs:
        raise InputError("review reads program files, not standard input: name the file")
    found = list(discover([Path(p) for p in args.programs], names_a_program))
    if not found:
        raise InputError("no programs found in " + " ".join(args.programs))
    several = len(found) > 1 or any(Path(p).is_dir() for p in args.programs)
    if several and not args.output:
        raise InputError("several programs: give -o DIR for their pages and the index")
    settings = (f"--max-deviation {args.max_deviation or 'default (5 um)'} --arcs {args.arcs} "
                f"--unresolved {args.unresolved}")
    page_options = PageOptions(args.exaggerate, args.diff_rows, settings)
    entries = []
    failed = 0
    for path, root in found:
        review = _review(path, args.dialect, signature, options)
        failed += review.failed
        if several:
            relative = path.relative_to(root)
            output = Path(args.output) / relative.with_name(relative.name + ".html")
        else:
            output = Path(args.output) if args.output else Path(path.name + ".review.html")
            if output.is_dir():
                output = output / (path.name + ".review.html")
        write_atomically(output, render_page(review, page_options).encode("utf-8"))
        entries.append((review, str(output.relative_to(args.output)) if several else output.name))
        if not args.quiet:
            print(f"{path} -> {output} ({review.status})", file=sys.stderr)
        for problem in review.errors:
            where = f"{path}:{problem.line}:{problem.column}: {problem.kind}: " if problem.line else ""
            print(f"error: {where}{problem.message}", file=sys.stderr)
    if several:
        index = Path(args.output) / "index.html"
        write_atomically(index, render_index(entries).encode("utf-8"))
        if not args.quiet:
            print(f"index -> {index}", file=sys.stderr)
    print(f"{len(entries)} review pages written, {failed} of the programs failed to rewrite", file=sys.stderr)
    return 123 if failed else 0
