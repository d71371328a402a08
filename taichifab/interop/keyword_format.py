"""Fixed-width fields of LS-DYNA keyword cards (numpy only).

A card is one 80-column line of fields, each right-aligned in its width: 10 characters in most
cards (8 fields), 8 for node and element ids, 16 for coordinates and nodal thicknesses
(LS-DYNA Keyword User's Manual, Vol. I, "General card format"). A value that does not fit its
field raises ValueError rather than spill into the next one: a shifted field is read as a
different quantity, silently. Floats are written with as many significant digits as the field
holds with one blank column before it (at least 4; "1.44e-6" for 1.44e-6 in 10 columns).

No maintained PyPI library writes the cards this deck needs without heavy dependencies
(ansys-dyna-core pulls in a DPF client, docker and pandas; dynakw writes only 18 keywords, none
of the material, contact or control ones), so the formatter is this one small module, tested on
its widths in tests/test_keyword_format.py; the deck is read back with dynakw in the tests.
"""

from __future__ import annotations

import textwrap
from typing import Iterable, Sequence

import numpy as np

CARD_WIDTH = 80  # columns of a card line


def int_field(value: int | None, width: int = 10) -> str:
    """An integer right-aligned in ``width`` columns; None is a blank field (the default)."""
    if value is None:
        return " " * width
    text = str(int(value))
    if len(text) > width:
        raise ValueError(f"integer {value} does not fit a {width}-column field")
    return text.rjust(width)


def float_field(value: float | None, width: int = 10) -> str:
    """A float right-aligned in ``width`` columns with the most significant digits that fit in
    ``width`` - 1 (at least 4, else ValueError), so a blank column always parts two numbers;
    None is a blank field."""
    if value is None:
        return " " * width
    v = float(value)
    if not np.isfinite(v):
        raise ValueError(f"{value} is not a finite number")
    if v == 0.0:
        return "0.0".rjust(width)
    for digits in range(width - 1, 3, -1):
        text = f"{v:.{digits}g}"
        if "e" in text:  # 1.44e-06 -> 1.44e-6: LS-DYNA reads either; the short one keeps a digit
            mantissa, exponent = text.split("e")
            text = f"{mantissa}e{int(exponent)}"
        if "." not in text and "e" not in text:
            text += "."  # a float field: 3 -> "3." so no reader takes it for an integer
        if len(text) < width:
            return text.rjust(width)
    raise ValueError(f"float {value} does not fit a {width}-column field with 4 significant digits")


def card(values: Sequence, widths: int | Sequence[int] = 10) -> str:
    """One card line: ints, floats or None (blank) in fields of ``widths`` (one width for every
    field, or one per field); at most 80 columns."""
    if isinstance(widths, int):
        widths = [widths] * len(values)
    if len(widths) != len(values):
        raise ValueError(f"{len(values)} values for {len(widths)} fields")
    parts = []
    for v, w in zip(values, widths):
        if v is None:
            parts.append(" " * w)
        elif isinstance(v, (bool, np.bool_)):
            parts.append(int_field(int(v), w))
        elif isinstance(v, (int, np.integer)):
            parts.append(int_field(v, w))
        else:
            parts.append(float_field(v, w))
    line = "".join(parts)
    if len(line) > CARD_WIDTH:
        raise ValueError(f"card of {len(line)} columns (at most {CARD_WIDTH})")
    return line.rstrip()


def title_card(text: str) -> str:
    """A title line (80 columns at most; longer text is cut)."""
    return text[:CARD_WIDTH]


def comment(text: str) -> str:
    """Comment lines ('$' in column 1), wrapped at 80 columns (joined by newlines)."""
    return "\n".join(f"$ {line}" for line in textwrap.wrap(text, CARD_WIDTH - 2)) or "$"


def id_rows(ids: np.ndarray, per_row: int = 8, width: int = 10) -> list[str]:
    """Ids in rows of ``per_row`` fields (the lists of *SET_NODE_LIST and the like)."""
    ids = np.asarray(ids, dtype=np.int64)
    if ids.size and ids.max() >= 10 ** width:
        raise ValueError(f"id {ids.max()} does not fit a {width}-column field")
    return ["".join(f"{int(i):>{width}d}" for i in ids[k:k + per_row]) for k in range(0, len(ids), per_row)]


def table_rows(columns: Iterable[np.ndarray], formats: Sequence[str]) -> list[str]:
    """Rows of equally long columns, each written with its printf format (e.g. '%8d', '%16.9g'),
    for the bulk cards (*NODE, *ELEMENT_*) where a Python loop over fields would be slow; every
    value is checked against its field's width, so an over-wide number raises ValueError."""
    columns = [np.asarray(c) for c in columns]
    widths = [int("".join(ch for ch in f.split(".")[0] if ch.isdigit())) for f in formats]
    for c, w, f in zip(columns, widths, formats):
        if f.endswith("d"):
            if c.size and (c.max() >= 10 ** w or c.min() <= -(10 ** (w - 1))):
                raise ValueError(f"an integer of this column does not fit {w} columns")
        elif c.size and not np.all(np.isfinite(c)):
            raise ValueError("a float of this column is not finite")
    row_format = "".join(formats)
    lines = [row_format % row for row in zip(*[c.tolist() for c in columns])]
    wide = next((line for line in lines if len(line) != sum(widths)), None)
    if wide is not None:  # a float wider than its field
        raise ValueError(f"row {wide!r} is {len(wide)} columns, its fields {sum(widths)}")
    return lines
