"""Every figure of a plant's ``index.html`` is captioned with the command that regenerates it
(README: "every figure captioned with the command that regenerates it"), including the figures
of a group whose Markdown caption stands under the group's last figure only."""

from __future__ import annotations

import re
from types import SimpleNamespace

from fvsafc.report.plant_report import _html_page

MARKDOWN = """# fvsafc study: p

## Closed-loop runs

![run_tracking](figures/run_tracking.png)

![run_error](figures/run_error.png)

*Seed 0: tracking and error. Regenerate: `fvsafc report p.toml --out OUT --quick`.*
"""


def test_every_figure_of_a_group_names_the_command(tmp_path):
    ctx = SimpleNamespace(config=SimpleNamespace(out=tmp_path,
                                                 command="fvsafc report p.toml --out OUT --quick"),
                          subject=SimpleNamespace(name="p"))
    page = _html_page(ctx, MARKDOWN).read_text()
    caps = re.findall(r"<figcaption>(.*?)</figcaption>", page)
    assert len(caps) == 2, caps
    assert all("fvsafc report p.toml --out OUT --quick" in c for c in caps), caps
    assert caps[1].startswith("Seed 0: tracking and error"), caps
