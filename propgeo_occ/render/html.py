"""The one HTML helper every page is built with: escaping, a self-contained page (styles inline,
no network), tables, and inline PNG images."""

from __future__ import annotations

import html as _html
from collections.abc import Iterable

BASE_CSS = (
    "body{font-family:system-ui,sans-serif;margin:1.2em auto;max-width:1240px;padding:0 12px;color:#222}"
    "h1{font-size:1.5em;margin:.2em 0}h2{font-size:1.15em;margin:1.2em 0 .3em}"
    "table{border-collapse:collapse;font-size:12px}td,th{border:1px solid #ccc;padding:3px 6px;vertical-align:top}"
    "th{background:#f0f0f0;text-align:left}")


def esc(value) -> str:
    """Text as HTML (quotes included): no tag from a file or product name reaches the page.
    None shows as nothing."""
    return "" if value is None else _html.escape(str(value))


def page(title: str, body: Iterable[str], css: str = "") -> str:
    """A whole page: UTF-8, a viewport for narrow screens, the base styles and ``css``, the title
    as its heading, then ``body`` (already HTML)."""
    head = ("<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
            "<meta name='viewport' content='width=device-width, initial-scale=1'>"
            f"<title>{esc(title)}</title><style>{BASE_CSS}{css}</style></head><body><h1>{esc(title)}</h1>")
    return "\n".join([head, *body, "</body></html>"])


def table(header: Iterable[str], rows: Iterable[Iterable[str]], *, id: str = "", row_classes: Iterable[str] | None = None,
          widths: Iterable[str] | None = None, column_classes: Iterable[str] | None = None, escape: bool = True) -> str:
    """A table; ``header`` and the cells are text (escaped) unless ``escape`` is False (cells
    already HTML). ``row_classes``: a class per row ('' for none); ``widths``: a CSS width per
    column (a fixed layout); ``column_classes``: a class per column's cells."""
    cols = [f" class='{esc(c)}'" if c else "" for c in column_classes] if column_classes is not None else []

    def cell(k: int, c) -> str:
        return f"<td{cols[k] if k < len(cols) else ''}>{esc(c) if escape else c}</td>"

    id_attr = f" id='{esc(id)}'" if id else ""
    parts = [f"<table{id_attr}>"]
    if widths is not None:
        parts.append("<colgroup>" + "".join(f"<col style='width:{esc(w)}'>" for w in widths) + "</colgroup>")
    parts.append("<tr>" + "".join(f"<th>{esc(h)}</th>" for h in header) + "</tr>")
    classes = iter(row_classes) if row_classes is not None else None
    for row in rows:
        cls = next(classes, "") if classes is not None else ""
        attr = f" class='{esc(cls)}'" if cls else ""
        parts.append(f"<tr{attr}>" + "".join(cell(k, c) for k, c in enumerate(row)) + "</tr>")
    parts.append("</table>")
    return "".join(parts)


def facts(items: Iterable[tuple[str, str]], id: str = "") -> str:
    """A two-column table of named values (a heading cell and a value per row), escaped."""
    id_attr = f" id='{esc(id)}'" if id else ""
    return f"<table{id_attr}>" + "".join(f"<tr><th>{esc(k)}</th><td>{esc(v)}</td></tr>" for k, v in items) + "</table>"


def png(data: str, alt: str, cls: str = "", id: str = "") -> str:
    """An inline image from base64 PNG data."""
    attrs = (f" class='{esc(cls)}'" if cls else "") + (f" id='{esc(id)}'" if id else "")
    return f"<img{attrs} alt='{esc(alt)}' src='data:image/png;base64,{data}'>"


def verdict_class(verdict) -> str:
    """A verdict as a CSS class ('file differs' → 'file-differs')."""
    return str(verdict or "").replace(" ", "-")
