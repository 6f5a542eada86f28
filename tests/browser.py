"""Headless Chromium (Debian's `chromium`) for the tests that look at the project's pages as a person would: it is
installed with apt-get when it is missing (as root, as CI runs), never skipped. `look` opens a page, reports what
its images and width came to once it loaded, and keeps a screenshot."""

from __future__ import annotations

import html
import json
import os
import re
import shutil
import subprocess
from pathlib import Path

CHECK = """<script>window.addEventListener('load', () => {
  const images = [...document.images];
  document.body.setAttribute('data-check', JSON.stringify({
    images: images.length,
    broken: images.filter(i => !(i.complete && i.naturalWidth > 0)).map(i => i.alt || i.src.slice(0, 60)),
    width: document.documentElement.scrollWidth, window: window.innerWidth}));
});</script>"""
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars", "--window-size=1280,1000",
         "--virtual-time-budget=10000"]


def chromium() -> str:
    """The browser's path, installing Debian's package first if it is not there."""
    found = shutil.which("chromium")
    if found:
        return found
    if os.geteuid() != 0:
        raise RuntimeError("chromium is missing and this is not root: apt-get install chromium")
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    for cmd in (["apt-get", "update", "-qq"], ["apt-get", "install", "-y", "-qq", "chromium"]):
        subprocess.run(cmd, env=env, capture_output=True, check=True, timeout=900)
    return shutil.which("chromium") or "chromium"


def look(page: Path, screenshot: Path) -> dict:
    """Open `page` (its images and links relative to it): what the check script saw once it loaded (images,
    broken ones, the page's and the window's width, px); a screenshot of it at `screenshot`."""
    browser = chromium()
    probe = page.with_name(f".probe-{page.name}")
    probe.write_text(page.read_text().replace("</body>", CHECK + "</body>"))
    try:
        dom = subprocess.run([browser, *FLAGS, "--dump-dom", probe.as_uri()], capture_output=True, text=True,
                             timeout=120, check=True).stdout
    finally:
        probe.unlink()
    subprocess.run([browser, *FLAGS, f"--screenshot={screenshot}", page.as_uri()], capture_output=True,
                   timeout=120, check=True)
    found = re.search(r'data-check="([^"]*)"', dom)
    if found is None:
        raise AssertionError(f"{page}: the page's load event never ran its check")
    return json.loads(html.unescape(found.group(1)))


def links(page: Path) -> list[Path]:
    """The files the page's links point to (relative ones resolved against its folder)."""
    out = []
    for href in re.findall(r"href='([^']*)'", page.read_text()):
        target = Path(href.removeprefix("file://")) if href.startswith("file://") else page.parent / href
        out.append(target)
    return out
