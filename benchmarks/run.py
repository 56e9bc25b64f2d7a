"""The product benchmark (same as ``rtask bench``): ``python benchmarks/run.py [--out F.json]``.

Needs: the ``bench`` extra for the comparison with mink (``pip install '.[bench]'``);
without it every other figure is measured and the table says mink is not installed.
"""

from __future__ import annotations

import sys

from reactive_dsl.cli import app

if __name__ == "__main__":
    sys.argv = ["rtask", "bench", *sys.argv[1:]]
    app()
