"""A tiny document model rendered to both Markdown and HTML, so the two reports always say the same."""

from __future__ import annotations

import html
from dataclasses import dataclass, field
from typing import Union


@dataclass
class Heading:
    level: int
    text: str


@dataclass
class Paragraph:
    text: str


@dataclass
class Bullets:
    items: list[str]


@dataclass
class Table:
    header: list[str]
    rows: list[list[str]]
    numeric: list[bool] = field(default_factory=list)  # right-align these columns


@dataclass
class Image:
    src: str  # relative to the report
    alt: str
    link: str | None = None  # e.g. the PDF version


@dataclass
class Details:
    summary: str
    blocks: list["Block"]


Block = Union[Heading, Paragraph, Bullets, Table, Image, Details]


def _md_cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def to_markdown(blocks: list[Block]) -> str:
    out: list[str] = []
    for b in blocks:
        if isinstance(b, Heading):
            out.append(f"{'#' * b.level} {b.text}")
        elif isinstance(b, Paragraph):
            out.append(b.text)
        elif isinstance(b, Bullets):
            out.append("\n".join(f"- {item}" for item in b.items))
        elif isinstance(b, Table):
            align = [("---:" if b.numeric and b.numeric[i] else "---") for i in range(len(b.header))]
            lines = ["| " + " | ".join(_md_cell(h) for h in b.header) + " |", "| " + " | ".join(align) + " |"]
            lines += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in b.rows]
            out.append("\n".join(lines))
        elif isinstance(b, Image):
            image = f"![{b.alt}]({b.src})"
            out.append(f"{image}\n\n[{b.alt} (PDF)]({b.link})" if b.link else image)
        elif isinstance(b, Details):
            out.append(f"<details><summary>{html.escape(b.summary)}</summary>\n\n{to_markdown(b.blocks)}\n</details>")
    return "\n\n".join(out) + "\n"


_STYLE = """
body { font-family: system-ui, sans-serif; max-width: 1200px; margin: 2em auto; padding: 0 1em; color: #222; }
table { border-collapse: collapse; margin: 0.6em 0; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.2em 0.6em; }
th { background: #f2f2f2; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
img { max-width: 100%; border: 1px solid #eee; }
details { margin: 0.6em 0; }
"""


def to_html(blocks: list[Block], title: str) -> str:
    body = _html_blocks(blocks)
    return (f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{html.escape(title)}</title>"
            f"<style>{_STYLE}</style></head>\n<body>\n{body}\n</body></html>\n")


def _html_blocks(blocks: list[Block]) -> str:
    e = html.escape
    out: list[str] = []
    for b in blocks:
        if isinstance(b, Heading):
            out.append(f"<h{b.level}>{e(b.text)}</h{b.level}>")
        elif isinstance(b, Paragraph):
            out.append(f"<p>{e(b.text)}</p>")
        elif isinstance(b, Bullets):
            out.append("<ul>" + "".join(f"<li>{e(item)}</li>" for item in b.items) + "</ul>")
        elif isinstance(b, Table):
            head = "".join(f"<th>{e(h)}</th>" for h in b.header)
            rows = []
            for row in b.rows:
                cells = "".join(f"<td class=\"num\">{e(c)}</td>" if b.numeric and b.numeric[i] else f"<td>{e(c)}</td>"
                                for i, c in enumerate(row))
                rows.append(f"<tr>{cells}</tr>")
            out.append(f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(rows)}</tbody></table>")
        elif isinstance(b, Image):
            image = f"<img src=\"{e(b.src)}\" alt=\"{e(b.alt)}\">"
            link = f"<br><a href=\"{e(b.link)}\">PDF</a>" if b.link else ""
            out.append(f"<figure>{image}<figcaption>{e(b.alt)}{link}</figcaption></figure>")
        elif isinstance(b, Details):
            out.append(f"<details><summary>{e(b.summary)}</summary>\n{_html_blocks(b.blocks)}\n</details>")
    return "\n".join(out)
