"""A self-contained HTML page of a report: its Markdown, its figures inlined, its trials linked.

`WriteHtmlReport(markdown, out, figures, trials)` writes `out` (atomically): the report's
Markdown rendered (the subset the reports use: headings, paragraphs, bullet lists, pipe tables,
`code`, **bold**, links), each figure as an inline PNG (a data: URI), and a table of the
trials, each linked to its files beside the report (result.json, logs, a recording or a video
when the run made one). The page loads nothing from the network and runs no script.
"""

from __future__ import annotations

import base64
import html
import re
from pathlib import Path

from nauts_drake.io import AtomicWriteText

STYLE = """
body { font-family: sans-serif; margin: 2em auto; max-width: 1100px; color: #222; }
table { border-collapse: collapse; margin: 1em 0; font-size: 13px; }
th, td { border: 1px solid #bbb; padding: 3px 7px; }
th { background: #eee; }
td.num { text-align: right; }
img { max-width: 100%; border: 1px solid #ddd; margin: 0.5em 0; }
code { background: #f4f4f4; padding: 0 3px; }
"""


def WriteHtmlReport(markdown: str, out: str | Path, figures: list[Path] | None = None,
                    trials: list[dict] | None = None, title: str = "nauts-drake report") -> Path:
    """Writes the page (see the module docstring); `trials` rows: "label" cells (a dict of
    column -> text) and "files" (name -> path relative to the page)."""
    out = Path(out)
    parts = [f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
             f"<title>{html.escape(title)}</title><style>{STYLE}</style></head><body>",
             MarkdownToHtml(markdown)]
    for figure in figures or []:
        if figure.exists():
            data = base64.b64encode(figure.read_bytes()).decode()
            parts.append(f"<figure><img alt=\"{html.escape(figure.name)}\" "
                         f"src=\"data:image/png;base64,{data}\"><figcaption>"
                         f"{html.escape(figure.name)}</figcaption></figure>")
    if trials:
        columns = list(trials[0]["label"])
        parts.append("<h2>Trials</h2><table><thead><tr>"
                     + "".join(f"<th>{html.escape(c)}</th>" for c in columns)
                     + "<th>files</th></tr></thead><tbody>")
        for trial in trials:
            cells = "".join(f"<td>{html.escape(str(trial['label'][c]))}</td>" for c in columns)
            links = " ".join(f"<a href=\"{html.escape(path)}\">{html.escape(name)}</a>"
                             for name, path in trial["files"].items())
            parts.append(f"<tr>{cells}<td>{links}</td></tr>")
        parts.append("</tbody></table>")
    parts.append("</body></html>\n")
    AtomicWriteText(out, "\n".join(parts))
    return out


def MarkdownToHtml(text: str) -> str:
    """The Markdown subset the reports write, as HTML."""
    out: list[str] = []
    lines = text.splitlines()
    k = 0
    while k < len(lines):
        line = lines[k]
        if line.startswith("|") and k + 1 < len(lines) and re.match(r"^\|[\s:|-]+\|$",
                                                                   lines[k + 1]):
            header = _Cells(line)
            k += 2
            rows = []
            while k < len(lines) and lines[k].startswith("|"):
                rows.append(_Cells(lines[k]))
                k += 1
            out.append("<table><thead><tr>" + "".join(f"<th>{_Inline(c)}</th>" for c in header)
                       + "</tr></thead><tbody>" + "".join(
                           "<tr>" + "".join(_Cell(c) for c in row) + "</tr>" for row in rows)
                       + "</tbody></table>")
            continue
        heading = re.match(r"^(#{1,4}) (.*)$", line)
        if heading:
            level = len(heading.group(1))
            out.append(f"<h{level}>{_Inline(heading.group(2))}</h{level}>")
        elif line.startswith("- "):
            items = []
            while k < len(lines) and lines[k].startswith("- "):
                items.append(f"<li>{_Inline(lines[k][2:])}</li>")
                k += 1
            out.append("<ul>" + "".join(items) + "</ul>")
            continue
        elif line.strip():
            paragraph = [line]
            while k + 1 < len(lines) and lines[k + 1].strip() and not re.match(
                    r"^(#|- |\|)", lines[k + 1]):
                k += 1
                paragraph.append(lines[k])
            out.append(f"<p>{_Inline(' '.join(paragraph))}</p>")
        k += 1
    return "\n".join(out)


def _Cells(line: str) -> list[str]:
    return [cell.strip() for cell in line.strip().strip("|").split("|")]


def _Cell(text: str) -> str:
    numeric = re.match(r"^[\d.,/%\s\[\]−-]+", text) is not None
    return f"<td class=\"num\">{_Inline(text)}</td>" if numeric else f"<td>{_Inline(text)}</td>"


def _Inline(text: str) -> str:
    text = html.escape(text, quote=False)
    text = re.sub(r"`([^`]+)`", r"<code>\1</code>", text)
    text = re.sub(r"\*\*([^*]+)\*\*", r"<strong>\1</strong>", text)
    return re.sub(r"\[([^\]]+)\]\(([^)\s]+)\)",
                  lambda m: f"<a href=\"{m.group(2)}\">{m.group(1)}</a>", text)
