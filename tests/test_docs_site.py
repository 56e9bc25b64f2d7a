"""The documentation site builds with `mkdocs build --strict` (no broken link, anchor or page)."""

from __future__ import annotations

import importlib.util
import re
import subprocess
import sys
from pathlib import Path

import pytest

from reactive_dsl.language.codes import CODES
from reactive_dsl.language.reference import EQUATIONS

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.skipif(
    importlib.util.find_spec("mkdocs") is None or importlib.util.find_spec("material") is None,
    reason="mkdocs and mkdocs-material are not installed (the `docs` extra)",
)


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("site")
    proc = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-f", str(ROOT / "mkdocs.yml"),
         "-d", str(out)],
        capture_output=True, text=True, cwd=ROOT, check=False,
        env={"NO_MKDOCS_2_WARNING": "1", **__import__("os").environ},
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out


def test_the_site_builds_strictly_with_every_page_in_the_nav(site: Path) -> None:
    nav = (ROOT / "mkdocs.yml").read_text(encoding="utf-8")
    for page in sorted((ROOT / "docs").glob("*.md")):
        assert f": {page.name}" in nav, f"{page.name} is not in mkdocs.yml's nav"
        built = site / ("index.html" if page.stem == "index" else f"{page.stem}/index.html")
        assert built.is_file(), page.name


def test_every_diagnostic_code_and_equation_is_on_the_language_page(site: Path) -> None:
    html = (site / "language" / "index.html").read_text(encoding="utf-8")
    for code in CODES:
        assert re.search(rf"<code>{code}</code>", html), code
    for keyword, equation in EQUATIONS.items():
        assert equation.replace("&", "&amp;").replace("<", "&lt;") in html, keyword


def test_the_figures_are_published(site: Path) -> None:
    md = (ROOT / "docs" / "reproduction.md").read_text(encoding="utf-8")
    images = re.findall(r"\]\((img/[^)]+\.png)\)", md)
    assert images, "the reproduction page shows its figures"
    for img in images:
        assert (site / img).is_file(), img
