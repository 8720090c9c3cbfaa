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
    """Text as HTML (quotes included): no tag from a file or product name reaches the page, and
    no control or bidirectional character acts on it (shown as escapes). None shows as nothing."""
    from .cells import visible

    return "" if value is None else _html.escape(visible(value))


def page(title: str, body: Iterable[str], css: str = "") -> str:
    """A whole page: UTF-8, a viewport for narrow screens, the base styles and ``css``, the title
    as its heading, then ``body`` (already HTML)."""
    head = ("<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
            "<meta name='viewport' content='width=device-width, initial-scale=1'>"
            f"<title>{esc(title)}</title><style>{BASE_CSS}{css}</style></head><body><h1>{esc(title)}</h1>")
    return "\n".join([head, *body, "</body></html>"])


def _attr(name: str, value) -> str:
    """`` name='value'`` (escaped), or nothing for an empty value."""
    return f" {name}='{esc(value)}'" if value else ""


def table(header: Iterable[str], rows: Iterable[Iterable[str]], *, id: str = "", row_classes: Iterable[str] = (),
          widths: Iterable[str] | None = None, column_classes: Iterable[str] = (), escape: bool = True) -> str:
    """A table; ``header`` and the cells are text (escaped) unless ``escape`` is False (cells
    already HTML). ``row_classes``: a class per row ('' for none); ``widths``: a CSS width per
    column (a fixed layout); ``column_classes``: a class per column's cells."""
    cols = [_attr("class", c) for c in column_classes]
    classes = list(row_classes)
    parts = [f"<table{_attr('id', id)}>"]
    if widths is not None:
        parts.append("<colgroup>" + "".join(f"<col style='width:{esc(w)}'>" for w in widths) + "</colgroup>")
    parts.append("<tr>" + "".join(f"<th>{esc(h)}</th>" for h in header) + "</tr>")
    for r, row in enumerate(rows):
        cells = "".join(f"<td{cols[k] if k < len(cols) else ''}>{esc(c) if escape else c}</td>" for k, c in enumerate(row))
        parts.append(f"<tr{_attr('class', classes[r] if r < len(classes) else '')}>{cells}</tr>")
    parts.append("</table>")
    return "".join(parts)


def facts(items: Iterable[tuple[str, str]], id: str = "") -> str:
    """A two-column table of named values (a heading cell and a value per row), escaped."""
    return f"<table{_attr('id', id)}>" + "".join(f"<tr><th>{esc(k)}</th><td>{esc(v)}</td></tr>" for k, v in items) + "</table>"


def png(data: str, alt: str, cls: str = "", id: str = "") -> str:
    """An inline image from base64 PNG data."""
    return f"<img{_attr('class', cls)}{_attr('id', id)} alt='{esc(alt)}' src='data:image/png;base64,{data}'>"


def verdict_class(verdict) -> str:
    """A verdict as a CSS class ('file differs' → 'file-differs')."""
    return str(verdict or "").replace(" ", "-")
