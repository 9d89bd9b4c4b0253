"""A small document model rendered twice: Markdown (with PNG files beside it) and one
self-contained HTML page (the PNGs inlined). One source, so the two cannot disagree."""

from __future__ import annotations

import base64
import html
import re
from dataclasses import dataclass, field
from pathlib import Path


@dataclass
class Heading:
    text: str
    level: int = 2


@dataclass
class Paragraph:
    text: str


@dataclass
class Bullets:
    items: list[str]


@dataclass
class Code:
    """Preformatted text: commands and snippets, shown as they must be typed."""

    text: str


@dataclass
class Table:
    header: list[str]
    rows: list[list[str]]
    caption: str = ""


@dataclass
class Figure:
    path: Path  # a PNG in the report folder
    caption: str


_NUMBER = re.compile(r"^[-+]?(\d[\d,]*\.?\d*|\.\d+)([eE][-+]?\d+)?( ?%| s| ms| MB)?$")


def _cell(text: str) -> str:
    """A table cell: a number right-aligned (digits line up), text left (prose reads)."""
    return f"<td class='n'>{html.escape(text)}</td>" if _NUMBER.match(text.strip()) else f"<td>{html.escape(text)}</td>"


@dataclass
class Document:
    title: str
    blocks: list = field(default_factory=list)

    def add(self, *blocks) -> None:
        self.blocks.extend(blocks)

    def markdown(self, folder: Path | None = None) -> str:
        """The Markdown text; figures linked relative to `folder` (where the file goes), else by name."""
        out = [f"# {self.title}", ""]
        for b in self.blocks:
            if isinstance(b, Heading):
                out += ["#" * b.level + " " + b.text, ""]
            elif isinstance(b, Paragraph):
                out += [b.text, ""]
            elif isinstance(b, Bullets):
                out += [f"- {item}" for item in b.items] + [""]
            elif isinstance(b, Code):
                out += ["```", b.text.rstrip("\n"), "```", ""]
            elif isinstance(b, Table):
                if b.caption:
                    out += [f"*{b.caption}*", ""]
                cell = lambda text: text.replace("|", "\\|")  # a '|' inside a cell would split it
                out += ["| " + " | ".join(map(cell, b.header)) + " |", "|" + "---|" * len(b.header)]
                out += ["| " + " | ".join(map(cell, row)) + " |" for row in b.rows] + [""]
            elif isinstance(b, Figure):
                link = (b.path.relative_to(folder).as_posix() if folder is not None and b.path.is_relative_to(folder)
                        else b.path.name)
                out += [f"![{b.caption}]({link})", "", f"*{b.caption}*", ""]
        return "\n".join(out)

    def html(self) -> str:
        body = [f"<h1>{html.escape(self.title)}</h1>"]
        for b in self.blocks:
            if isinstance(b, Heading):
                body.append(f"<h{b.level}>{html.escape(b.text)}</h{b.level}>")
            elif isinstance(b, Paragraph):
                body.append(f"<p>{html.escape(b.text)}</p>")
            elif isinstance(b, Bullets):
                body.append("<ul>" + "".join(f"<li>{html.escape(i)}</li>" for i in b.items) + "</ul>")
            elif isinstance(b, Code):
                body.append(f"<pre><code>{html.escape(b.text.rstrip(chr(10)))}</code></pre>")
            elif isinstance(b, Table):
                cap = f"<caption>{html.escape(b.caption)}</caption>" if b.caption else ""
                head = "".join(f"<th>{html.escape(h)}</th>" for h in b.header)
                rows = "".join("<tr>" + "".join(_cell(c) for c in r) + "</tr>" for r in b.rows)
                body.append(f"<div class='wide'><table>{cap}<tr>{head}</tr>{rows}</table></div>")
            elif isinstance(b, Figure):
                data = base64.b64encode(b.path.read_bytes()).decode()
                body.append(f'<figure><img src="data:image/png;base64,{data}" alt="{html.escape(b.caption)}">'
                            f"<figcaption>{html.escape(b.caption)}</figcaption></figure>")
        style = ("body{font-family:sans-serif;max-width:1100px;margin:2em auto;line-height:1.4}"
                 "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #999;padding:3px 8px;"
                 "text-align:left;vertical-align:top}td.n{text-align:right}.wide{overflow-x:auto}"
                 "caption{font-style:italic;margin-bottom:.3em}img{max-width:100%}"
                 "figcaption{font-style:italic}pre{background:#f4f4f4;padding:.6em;overflow-x:auto}")
        return (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(self.title)}</title>"
                f"<style>{style}</style></head><body>{''.join(body)}</body></html>\n")

    def write(self, folder: Path, stem: str = "report") -> tuple[Path, Path]:
        md, page = folder / f"{stem}.md", folder / f"{stem}.html"
        md.write_text(self.markdown(folder))
        page.write_text(self.html())
        return md, page
