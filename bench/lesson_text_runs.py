"""The longest run of lesson text before a student runs something or sees a figure, per lesson.

A *text run* is the words of consecutive markdown cells between two code cells (a figure or a
table is made by a code cell, so a code cell ends a run). The course's rule is about 400 words
at most (issue 37). Counts words as whitespace-separated tokens of the markdown source, with
code spans, links and table rows counted as they stand (so tables count, which overstates a
little). A second column counts the same runs in the lesson's jupytext source, where every line
of markdown starts with ``#``, counted as a word too (the count a reviewer running ``wc -w`` over
the ``.py`` source gets):

    python bench/lesson_text_runs.py            # a table, the longest run of each lesson
    python bench/lesson_text_runs.py --json     # the same as JSON
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import nbformat

ROOT = Path(__file__).resolve().parent.parent


def text_runs(notebook: Path, with_comment_marks: bool = False) -> list[tuple[int, int]]:
    """``(words, index of the run's first cell)`` for every run of markdown cells in ``notebook``;
    ``with_comment_marks``: each line counts one word more, its ``#`` in the jupytext source."""
    cells = nbformat.read(notebook, as_version=4).cells
    runs: list[tuple[int, int]] = []
    words, first = 0, None
    for index, cell in enumerate(cells):
        if cell.cell_type == "markdown":
            words += len(cell.source.split())
            if with_comment_marks:
                words += len(cell.source.splitlines())
            first = index if first is None else first
        elif first is not None:
            runs.append((words, first))
            words, first = 0, None
    if first is not None:
        runs.append((words, first))
    return runs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    rows = []
    for notebook in sorted((ROOT / "notebooks").glob("[0-9][0-9]*_*.ipynb")):
        words, first = max(text_runs(notebook), default=(0, 0))
        in_source, _ = max(text_runs(notebook, with_comment_marks=True), default=(0, 0))
        rows.append(
            {"lesson": notebook.stem, "longest_run_words": words, "first_cell": first, "in_source": in_source}
        )
    if args.json:
        print(json.dumps(rows, indent=1))
        return
    print(
        "| lesson | longest text run (words) | starts at cell | longest in the .py source, each `#` a word |"
    )
    print("|---|---|---|---|")
    for row in rows:
        print(f"| {row['lesson']} | {row['longest_run_words']} | {row['first_cell']} | {row['in_source']} |")


if __name__ == "__main__":
    main()
