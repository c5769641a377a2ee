"""``index.html``: the report's Markdown as one page, figures inline, tables as real tables.

A small converter for exactly the Markdown subset :mod:`fvsafc.report.builder` and the ledger
emit -- ATX headings, paragraphs, ``-`` lists, pipe tables (``\\|`` is a literal bar inside a
cell), images on their own line, fenced code, ``<details>`` blocks passed through, and inline
``code``, ``**bold**``, ``*italic*`` and ``[links](href)`` -- so the report needs no Markdown
package. Everything else is text, HTML-escaped. Figures are shown inline from their files
beside the page (``embed=True`` puts them into the page as ``data:`` URIs instead: one file to
mail, several times larger); each figure is captioned with the command that regenerates it.
The summary section (with the report's bottom line: the comparative claims) comes first.
"""

from __future__ import annotations

import base64
import html
import os
import re
from pathlib import Path

from fvsafc.common.files import write_text_atomic

__all__ = ["markdown_to_html", "split_row", "table_cell", "write_html_report", "report_page",
           "figure_command", "anchor"]

# Emphasis opens only after a space or bracket and closes before a non-word character, as
# CommonMark's flanking rules do for the report's text ("r* < delta" is no emphasis).
_INLINE = re.compile(r"(`[^`]+`)|((?<![\w*])\*\*[^*\s][^*]*?\*\*(?![\w*]))"
                     r"|((?<![\w*])\*[^*\s][^*]*?(?<!\s)\*(?![\w*]))"
                     r"|(\[[^\]]+\]\([^)\s]+\))")
_IMAGE = re.compile(r"^!\[([^\]]*)\]\(([^)\s]+)\)$")
_MIME = {".png": "image/png", ".svg": "image/svg+xml", ".jpg": "image/jpeg",
         ".jpeg": "image/jpeg", ".gif": "image/gif"}
_STYLE = """
body { font-family: system-ui, sans-serif; line-height: 1.45; margin: 0 auto; padding: 1em;
       max-width: 72em; color: #222; }
table { border-collapse: collapse; margin: 0.6em 0; display: block; max-width: 100%;
        overflow-x: auto; }
th, td { border: 1px solid #bbb; padding: 0.2em 0.5em; vertical-align: top;
         overflow-wrap: break-word; }
th { background: #eee; }
figure { margin: 1em 0; }
img { max-width: 100%; height: auto; }
figcaption { font-size: 0.85em; color: #555; }
pre { background: #f6f6f6; padding: 0.6em; overflow-x: auto; max-width: 100%; }
code { overflow-wrap: break-word; }
.nw { white-space: nowrap; }
.bottom-line { border-left: 4px solid #c60; padding: 0.2em 1em; background: #fff8f0; }
"""


def table_cell(text) -> str:
    """Text for a Markdown table cell: a literal ``|`` would split the cell, so it is escaped.

    Parameters
    ----------
    text : object
        The cell's content.

    Returns
    -------
    str
        One line, every ``|`` written ``\\|`` (read back by :func:`split_row`).
    """
    return str(text).replace("|", "\\|").replace("\n", " ")


def split_row(line: str) -> list[str]:
    """Cells of a pipe-table row; ``\\|`` is a literal bar, not a separator.

    Parameters
    ----------
    line : str
        ``| a | b \\| c |``.

    Returns
    -------
    list of str
        The stripped cells (``["a", "b | c"]``).
    """
    body = line.strip()
    body = body[1:] if body.startswith("|") else body
    body = body[:-1] if body.endswith("|") and not body.endswith("\\|") else body
    cells, cur, i = [], [], 0
    while i < len(body):
        if body[i] == "\\" and i + 1 < len(body) and body[i + 1] == "|":
            cur.append("|")
            i += 2
            continue
        if body[i] == "|":
            cells.append("".join(cur).strip())
            cur = []
        else:
            cur.append(body[i])
        i += 1
    cells.append("".join(cur).strip())
    return cells


def anchor(title: str) -> str:
    """The id of a heading, as GitHub makes it, so ``#...`` links work on both renderings.

    Parameters
    ----------
    title : str
        Heading text.

    Returns
    -------
    str
        Lower case, punctuation dropped, spaces as hyphens.
    """
    return re.sub(r"[^\w\- ]", "", title.strip().lower()).replace(" ", "-")


def figure_command(src: str, *, seeds: int, quick: bool) -> str:
    """The command that regenerates one of the report's figures.

    Parameters
    ----------
    src : str
        The figure's path relative to the report (``figures/example1_nominal_error.png``).
    seeds : int
        Seeds of the report's comparison.
    quick : bool
        Whether the report was built with ``--quick``.

    Returns
    -------
    str
        ``fvsafc simulate ... --plot DIR``, ``fvsafc compare ... --plot DIR`` or the report's
        own command for its analytic figures.
    """
    name = Path(src).name
    m = re.match(r"^example1_(nominal|varying|step)_", name)
    if m:
        return f"fvsafc simulate example1 --variant {m.group(1)} --plot DIR"
    if name.startswith("example2_"):
        return "fvsafc simulate example2 --plot DIR"
    m = re.search(r"compare_(example\d+)", src)
    if m:
        return f"fvsafc compare {m.group(1)} --seeds {seeds} --plot DIR"
    return "fvsafc report" + (" --quick" if quick else "")


def _cell(text: str, links) -> str:
    """A table cell's HTML: a cell of one token (a number such as 1.868e-05, a name such as
    fvsafc-linear-reach) is kept on one line, not broken at its hyphen in a narrow column."""
    html = _inline(text, links)
    token = text.strip()
    return f'<span class="nw">{html}</span>' if token and not re.search(r"\s", token) else html


def _inline(text: str, links: dict[str, str]) -> str:
    """Inline Markdown of one line to HTML (escaped); ``links`` maps a Markdown href to a page
    href (the certificates)."""
    out, pos = [], 0
    for m in _INLINE.finditer(text):
        out.append(html.escape(text[pos:m.start()]))
        tok = m.group(0)
        if m.group(1):
            out.append(f"<code>{html.escape(tok[1:-1])}</code>")
        elif m.group(2):
            out.append(f"<strong>{_inline(tok[2:-2], links)}</strong>")
        elif m.group(3):
            out.append(f"<em>{_inline(tok[1:-1], links)}</em>")
        else:
            label, href = tok[1:].split("](", 1)
            href = links.get(href[:-1], href[:-1])
            out.append(f'<a href="{html.escape(href)}">{_inline(label, links)}</a>')
        pos = m.end()
    out.append(html.escape(text[pos:]))
    return "".join(out)


def _image(alt: str, src: str, base: Path | None, caption: str,
           text_caption: str | None = None) -> str:
    """A captioned figure; embedded as a data URI when ``base`` is given and the file found.

    ``text_caption`` (HTML), the Markdown's own caption line under the image, replaces the
    alt text and the command as the figure's caption (which had repeated its first words).
    """
    path = (base / src) if base is not None else None
    if path is not None and path.is_file() and path.suffix.lower() in _MIME:
        data = base64.b64encode(path.read_bytes()).decode("ascii")
        src_attr = f"data:{_MIME[path.suffix.lower()]};base64,{data}"
    else:
        src_attr = html.escape(src)
    cap = text_caption or f"{html.escape(alt)}" + (
        f" &mdash; regenerate with <code>{html.escape(caption)}</code>" if caption else "")
    return (f'<figure><img src="{src_attr}" alt="{html.escape(alt)}">'
            f"<figcaption>{cap}</figcaption></figure>")


def markdown_to_html(text: str, *, base: str | os.PathLike | None = None,
                     captions: dict[str, str] | None = None,
                     links: dict[str, str] | None = None) -> str:
    """The body HTML of Markdown in the report's subset (see the module docstring).

    Parameters
    ----------
    text : str
        Markdown.
    base : path, optional
        Folder the image paths are relative to: given, found images are embedded as data
        URIs; None leaves the paths as they are.
    captions : dict of str to str, optional
        Image path -> the command that regenerates it (shown under the figure).
    links : dict of str to str, optional
        Link target replacements (a claim's certificate file -> its anchor on the page).

    Returns
    -------
    str
        HTML fragment (no ``<html>`` wrapper).
    """
    base_path = Path(base) if base is not None else None
    captions, links = captions or {}, links or {}
    lines = text.split("\n")
    out: list[str] = []
    para: list[str] = []
    i = 0

    def flush() -> None:
        if para:
            out.append("<p>" + " ".join(_inline(p, links) for p in para) + "</p>")
            para.clear()

    while i < len(lines):
        line = lines[i]
        stripped = line.strip()
        if stripped.startswith("```"):
            flush()
            body = []
            i += 1
            while i < len(lines) and not lines[i].strip().startswith("```"):
                body.append(lines[i])
                i += 1
            out.append("<pre><code>" + html.escape("\n".join(body)) + "</code></pre>")
            i += 1
            continue
        if not stripped:
            flush()
            i += 1
            continue
        m = re.match(r"^(#{1,6})\s+(.*)$", stripped)
        if m:
            flush()
            level, title = len(m.group(1)), m.group(2)
            out.append(f'<h{level} id="{anchor(title)}">{_inline(title, links)}</h{level}>')
            i += 1
            continue
        if stripped.startswith("|") and i + 1 < len(lines) and re.match(
                r"^\|?\s*:?-{3,}", lines[i + 1].strip()):
            flush()
            head = split_row(stripped)
            rows = []
            i += 2
            while i < len(lines) and lines[i].strip().startswith("|"):
                rows.append(split_row(lines[i]))
                i += 1
            cells = "".join(f"<th>{_cell(c, links)}</th>" for c in head)
            body = "".join("<tr>" + "".join(f"<td>{_cell(c, links)}</td>" for c in r)
                           + "</tr>" for r in rows)
            out.append(f"<table><thead><tr>{cells}</tr></thead><tbody>{body}</tbody></table>")
            continue
        if stripped.startswith("- "):
            flush()
            items = []
            while i < len(lines) and lines[i].strip().startswith("- "):
                items.append(f"<li>{_inline(lines[i].strip()[2:], links)}</li>")
                i += 1
            out.append("<ul>" + "".join(items) + "</ul>")
            continue
        m = _IMAGE.match(stripped)
        if m:
            flush()
            # A caption is one emphasised line after the image (blank lines between).
            j = i + 1
            while j < len(lines) and not lines[j].strip():
                j += 1
            below = lines[j].strip() if j < len(lines) else ""
            text_caption = None
            if re.fullmatch(r"\*[^*].*[^*]\*", below) and (j + 1 == len(lines)
                                                          or not lines[j + 1].strip()):
                text_caption, i = _inline(below[1:-1], links), j
            out.append(_image(m.group(1), m.group(2), base_path, captions.get(m.group(2), ""),
                              text_caption))
            i += 1
            continue
        if stripped.startswith("<details>") or stripped.startswith("</details>"):
            flush()
            summary = re.match(r"^<details><summary>(.*)</summary>$", stripped)
            out.append(f"<details><summary>{html.escape(summary.group(1))}</summary>"
                       if summary else stripped if stripped == "</details>" else
                       html.escape(stripped))
            i += 1
            continue
        para.append(stripped)
        i += 1
    flush()
    return "\n".join(out)


def _sections(text: str) -> list[str]:
    """The Markdown cut before each ``## `` heading (the first part is the title block)."""
    parts, cur = [], []
    fence = False
    for line in text.split("\n"):
        if line.strip().startswith("```"):
            fence = not fence
        if line.startswith("## ") and not fence and cur:
            parts.append("\n".join(cur))
            cur = []
        cur.append(line)
    parts.append("\n".join(cur))
    return parts


def write_html_report(markdown: str, path: str | os.PathLike, *, title: str,
                      captions: dict[str, str] | None = None,
                      links: dict[str, str] | None = None,
                      bottom_line: list[str] | None = None, embed: bool = False) -> Path:
    """Write the report as one self-contained HTML page beside its Markdown.

    Parameters
    ----------
    markdown : str
        The content of ``index.md``.
    path : str or path-like
        Destination (``index.html``); images are found relative to its folder.
    title : str
        The page title.
    captions : dict of str to str, optional
        Image path -> regenerating command (:func:`markdown_to_html`).
    links : dict of str to str, optional
        Link replacements (:func:`markdown_to_html`).
    bottom_line : list of str, optional
        Sentences (Markdown) shown boxed right after the summary.
    embed : bool
        Put the figures into the page as data URIs (one self-contained file).

    Returns
    -------
    Path
        The page, written atomically.
    """
    path = Path(path)
    parts = _sections(markdown)
    summary = [p for p in parts if p.startswith("## Summary")]
    ordered = parts[:1] + summary + [p for p in parts[1:] if p not in summary]
    body = []
    for k, part in enumerate(ordered):
        body.append(markdown_to_html(part, base=path.parent if embed else None,
                                     captions=captions, links=links))
        if k == len(summary) and bottom_line:
            items = "".join(f"<li>{_inline(s, links or {})}</li>" for s in bottom_line)
            body.append(f'<section class="bottom-line"><h2 id="bottom-line">Bottom line</h2>'
                        f"<ul>{items}</ul></section>")
    page = ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
            f"<title>{html.escape(title)}</title><style>{_STYLE}</style></head><body>\n"
            + "\n".join(body) + "\n</body></html>\n")
    return write_text_atomic(path, page)


def report_page(markdown: str, path: str | os.PathLike, *, seeds: int, quick: bool) -> Path:
    """The report's ``index.html``: its Markdown with every figure captioned by its command.

    Parameters
    ----------
    markdown : str
        The content of ``index.md``.
    path : str or path-like
        Destination, beside ``index.md``.
    seeds : int
        Seeds of the report (for the captions' commands).
    quick : bool
        Whether the report was built with ``--quick``.

    Returns
    -------
    Path
        The page.
    """
    captions = {src: figure_command(src, seeds=seeds, quick=quick)
                for src in re.findall(r"^!\[[^\]]*\]\(([^)\s]+)\)$", markdown, flags=re.M)}
    return write_html_report(markdown, path, captions=captions,
                             title="fvsafc report: Montazeri et al. (2022), checked")
