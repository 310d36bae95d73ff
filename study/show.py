"""How the notebooks show a figure or a table: inline in Jupyter, as a line of text in a script.

No units: whatever the caller's numbers are, formatted as given.

Run as a script (``python notebooks/02_phase_diagram.py``), IPython's ``display(Image(...))``
prints ``<IPython.core.display.Image object>``, and a table printed row by row runs to hundreds
of lines.  :func:`show_image` displays the PNG in a kernel and prints its path in a script;
:func:`show_table` shows the first rows of a table (a markdown table in a kernel, aligned text in a
script) and says how many there are.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

__all__ = ["in_kernel", "markdown_table", "show_image", "show_table"]


def in_kernel() -> bool:
    """Whether this runs in an IPython kernel (Jupyter, nbclient), where display() draws."""
    try:
        from IPython import get_ipython
    except ImportError:
        return False
    shell = get_ipython()
    return shell is not None and getattr(shell, "kernel", None) is not None


def show_image(path: str | Path) -> None:
    """The PNG at ``path``, inline in a kernel; its path in a script."""
    if in_kernel():
        from IPython.display import Image, display

        display(Image(filename=str(path)))
    else:
        print(f"figure: {path}")


def markdown_table(header: Sequence[str], rows: Sequence[Sequence]) -> str:
    """A markdown table of ``rows`` (already formatted cells) under ``header``.

    Examples
    --------
    >>> print(markdown_table(["mu", "F_c"], [["1", "0.55"]]))
    | mu | F_c |
    |---|---|
    | 1 | 0.55 |
    """
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def show_table(header: Sequence[str], rows: Sequence[Sequence], head: int = 8) -> None:
    """The first ``head`` rows of a table and how many there are (markdown in a kernel, aligned
    text in a script)."""
    shown = [[str(c) for c in r] for r in rows[:head]]
    more = f"{len(rows)} rows" + (f", the first {len(shown)} shown" if len(rows) > head else "")
    if in_kernel():
        from IPython.display import Markdown, display

        display(Markdown(markdown_table(header, shown) + f"\n\n({more})"))
        return
    widths = [max(len(h), *(len(r[k]) for r in shown)) for k, h in enumerate(header)]
    for r in (list(header), *shown):
        print("  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)))
    print(f"({more})")
