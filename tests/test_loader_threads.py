"""A generated module asked for by several threads at once is handed out whole.

It sits in sys.modules before its body has run: threads of a fresh process (a sweep chunk's
groups, a cluster worker's chunks) that asked for the law module while another imported it
found it half-initialised, ``no attribute 'surface_fast_terminal'``, in 3 of 4 threads."""

from __future__ import annotations

import os
import subprocess
import sys

from fvsafc.control import laws

RACE = """
import threading
from fvsafc.control.laws import surface_function
errors, start = [], threading.Barrier(8)
def ask():
    start.wait()
    try:
        surface_function("fast_terminal")
    except Exception as exc:
        errors.append(repr(exc))
threads = [threading.Thread(target=ask) for _ in range(8)]
[t.start() for t in threads]
[t.join() for t in threads]
print(len(errors), errors[:1])
"""


def test_threads_of_a_fresh_process_get_the_whole_law_module():
    laws.law_module()   # the module file in this test's cache: the children only import it
    for _ in range(3):
        out = subprocess.run([sys.executable, "-c", RACE], capture_output=True, text=True,
                             env=os.environ.copy(), timeout=300, check=True).stdout
        assert out.startswith("0 []"), out
