"""index.html: the Markdown converter's subset, and the page in a real (headless) browser.

The browser test needs Debian's ``chromium`` and ``chromium-driver`` (``.ci/run`` installs
them when missing) and selenium (the test extra); without them it skips, naming what is
missing.
"""

from __future__ import annotations

import io
import os
import re
import shutil

import numpy as np
import pytest

from fvsafc.report.html import anchor, figure_command, markdown_to_html, split_row


def test_an_escaped_bar_stays_in_its_cell():
    assert split_row(r"| |s| written \|s\| | b |") == ["", "s", "written |s|", "b"]
    assert split_row(r"| a \| b | c |") == ["a | b", "c"]
    page = markdown_to_html("| h1 | h2 |\n| --- | --- |\n| a \\| b | c |\n| d | e |")
    assert page.count("<tr>") == 3 and "<td>a | b</td>" in page


def test_the_builders_cells_escape_bars_so_a_row_keeps_its_columns():
    from fvsafc.report.html import table_cell

    row = f"| {table_cell('|e| <= delta')} | {table_cell('holds: |s| < 1')} |"
    assert split_row(row) == ["|e| <= delta", "holds: |s| < 1"]


def test_inline_markup_code_links_and_no_false_emphasis():
    out = markdown_to_html("r* < delta and r*, **bold** *it* `a*b|c` [cert](c/x.txt) <b>",
                           links={"c/x.txt": "#x"})
    assert "<strong>bold</strong>" in out and "<em>it</em>" in out
    assert "r* &lt; delta" in out and "r*," in out          # no emphasis across the stars
    assert "<code>a*b|c</code>" in out and '<a href="#x">cert</a>' in out
    assert "&lt;b&gt;" in out                                 # raw HTML is text


def test_headings_lists_code_and_details():
    md = ("## The paper's claims\n\n- one\n- two\n\n```\nx < 1\n```\n\n"
          "<details><summary>Lemma 1 certificate</summary>\n\ntext\n\n</details>")
    out = markdown_to_html(md)
    assert '<h2 id="the-papers-claims">' in out
    assert anchor("The paper's claims") == "the-papers-claims"       # GitHub's slug
    assert "<ul><li>one</li><li>two</li></ul>" in out
    assert "<pre><code>x &lt; 1</code></pre>" in out
    assert "<details><summary>Lemma 1 certificate</summary>" in out and "</details>" in out


def test_embedded_figures_make_one_file(tmp_path):
    from fvsafc.report.html import write_html_report

    (tmp_path / "figures").mkdir()
    png = b"\x89PNG\r\n\x1a\n" + b"0" * 16
    (tmp_path / "figures" / "a.png").write_bytes(png)
    md = "# t\n\n## Summary\n\ntext\n\n## Later\n\n![a](figures/a.png)"
    page = write_html_report(md, tmp_path / "index.html", title="t", embed=True).read_text()
    assert "data:image/png;base64,iVBORw0KGgo" in page and 'src="figures/' not in page


def test_a_figure_with_a_caption_line_says_it_once():
    # The caption line under an image became a second caption beside the alt text (the plant
    # report's pages said "Lemma 1 per loop" twice).
    md = ("![Lemma 1 per loop](figures/l.png)\n\n*Lemma 1 per loop: exact T. Regenerate: "
          "`fvsafc report F`.*\n\nNext paragraph.")
    page = markdown_to_html(md, captions={"figures/l.png": "fvsafc report --quick"})
    assert page.count("Lemma 1 per loop") == 2          # the alt text and the caption
    assert ("<figcaption>Lemma 1 per loop: exact T. Regenerate: <code>fvsafc report F</code>."
            "</figcaption>") in page and "<em>" not in page
    assert "<p>Next paragraph.</p>" in page
    # Without a caption line: the alt text and the command, and the next paragraph kept.
    bare = markdown_to_html("![a](figures/l.png)\n\n*emphasis* in a sentence.",
                            captions={"figures/l.png": "fvsafc report --quick"})
    assert "<figcaption>a &mdash; regenerate with <code>fvsafc report --quick</code>" in bare
    assert "<p><em>emphasis</em> in a sentence.</p>" in bare


def test_figure_captions_name_the_command_of_each_figure():
    assert figure_command("figures/example1_step_error.png", seeds=2, quick=True) == \
        "fvsafc simulate example1 --variant step --plot DIR"
    assert figure_command("figures/compare_example2/example2-nominal.png", seeds=3,
                          quick=False) == "fvsafc compare example2 --seeds 3 --plot DIR"
    assert figure_command("figures/lemma1_bounds.png", seeds=2, quick=True) == \
        "fvsafc report --quick"


def _browser():
    """A headless Chromium driven by selenium, or a skip naming what is missing."""
    chromium = next((p for p in map(shutil.which, ("chromium", "chromium-browser")) if p), None)
    driver = shutil.which("chromedriver")
    if chromium is None or driver is None:
        pytest.skip("headless Chromium not installed here (apt-get install chromium "
                    "chromium-driver; .ci/run installs them)")
    webdriver = pytest.importorskip("selenium.webdriver", reason="selenium (test extra) missing")
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = chromium
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                "--window-size=1280,900"):
        opts.add_argument(arg)
    os.environ.setdefault("SE_OFFLINE", "true")   # the driver is given: fetch nothing
    return webdriver.Chrome(service=Service(driver), options=opts)


@pytest.fixture(scope="module")
def small_report(tmp_path_factory):
    """A report of two real stages (Lemma 1 bounds, Example 2 with one seed and one k)."""
    from fvsafc.report import builder

    out = tmp_path_factory.mktemp("report")
    cfg = builder.ReportConfig(out=out, quick=True, seeds=1, progress=lambda msg: None)
    cfg.spring_k = (1.0,)
    stages = [("bounds", builder._section_bounds), ("example2", builder._section_example2)]
    mp = pytest.MonkeyPatch()
    mp.setattr(builder, "_STAGES", stages)
    mp.setattr(builder, "EXTRA_SECTIONS", [])
    try:
        builder.build_report(cfg)
    finally:
        mp.undo()
    return out


def test_the_report_writes_index_html_beside_index_md(small_report):
    page = (small_report / "index.html").read_text()
    md = (small_report / "index.md").read_text()
    assert page.count("<figure>") == md.count("![") >= 5
    assert page.count("<table>") == sum(1 for ln in md.splitlines() if ln.startswith("| ---"))
    srcs = re.findall(r'<img src="([^"]+)"', page)
    assert srcs and all((small_report / src).is_file() for src in srcs)
    assert page.index('id="summary"') < page.index('id="example-2')
    assert "regenerate with <code>fvsafc simulate example2 --plot DIR</code>" in page


def test_the_page_in_a_real_browser(small_report, tmp_path):
    browser = _browser()
    try:
        browser.get((small_report / "index.html").as_uri())
        images = browser.execute_script(
            "return Array.from(document.images).map(i => [i.complete, i.naturalWidth]);")
        assert images and all(done and width > 0 for done, width in images), images
        rows = browser.execute_script(
            "return Array.from(document.querySelectorAll('table')).map("
            "t => t.tBodies.length ? t.tBodies[0].rows.length : 0);")
        assert rows and all(n > 0 for n in rows), rows
        for width in (1280, 700):
            browser.set_window_size(width, 900)
            over = browser.execute_script(
                "return [document.documentElement.scrollWidth, "
                "document.documentElement.clientWidth];")
            assert over[0] <= over[1], f"page overflows at {width} px: {over}"
        browser.set_window_size(1280, 900)
        shot = tmp_path / "report.png"
        assert browser.save_screenshot(str(shot))
    finally:
        browser.quit()
    import matplotlib.image as mpimg

    pixels = mpimg.imread(io.BytesIO(shot.read_bytes()))[..., :3]
    assert pixels.shape[0] > 100 and pixels.shape[1] > 100
    # Not blank: text, rules and figures give many distinct grey levels and dark pixels.
    assert pixels.std() > 0.05 and (pixels.mean(axis=2) < 0.5).mean() > 0.002
    assert len(np.unique((pixels * 255).astype(int).reshape(-1, 3), axis=0)) > 20
