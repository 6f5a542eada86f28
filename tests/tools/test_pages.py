"""The analysis report and the sweep page opened in headless Chromium as a person opens them: every image loads,
the page fits the window (the sweep's wide table scrolls inside it), every link reaches its file, and a
screenshot is kept in the test's output folder (printed); the screenshot is not blank."""

import numpy as np
import pytest
from matplotlib.image import imread

from cranehil.cli import main
from cranehil.rig.operator.bundled import SUITE_DIR
from tests.browser import links, look


def _not_blank(png) -> bool:
    pixels = imread(png)[..., :3]
    return len(np.unique((pixels * 255).astype(int).reshape(-1, 3), axis=0)) > 50 and pixels.std() > 0.05


@pytest.mark.slow
def test_the_report_of_a_faulted_run_compared_with_another_reads_in_a_browser(tmp_path, capsys):
    case = tmp_path / "drop.toml"
    case.write_text((SUITE_DIR / "command-drop.toml").read_text())
    for name, extra in (("faulted", []), ("kp2", ["--set", "controller.kp_per_s=2.0"])):
        main(["run", str(case), *extra, "--out", str(tmp_path / f"{name}.mcap")])
    out = tmp_path / "report"
    assert main(["analyze", str(tmp_path / "faulted.mcap"), "--compare", str(tmp_path / "kp2.mcap"),
                 "--out", str(out)]) == 0
    capsys.readouterr()
    page = out / "report.html"
    text = page.read_text()
    assert "faults injected" in text and "frame_drop" in text and "kp2.mcap" in text   # the compared column
    seen = look(page, tmp_path / "report.png")
    print(f"screenshot: {tmp_path / 'report.png'}")
    assert seen["images"] == len(list(out.glob("*.png"))) >= 8 and not seen["broken"]
    assert seen["width"] <= seen["window"] and _not_blank(tmp_path / "report.png")


@pytest.mark.slow
def test_the_sweep_page_over_seeds_reads_in_a_browser(tmp_path, capsys, dask_cluster):
    out = tmp_path / "sweep"
    main(["sweep", "line", "--seeds", "3", "--set", "lead_in_s=0.5", "--set", "path.legs_m=[[0.2,0.0]]",
          "--set", "bounds.path_error_max_m=0.012", "--keep-mcap", "--out", str(out),
          "--scheduler", dask_cluster.scheduler.address])
    capsys.readouterr()
    page = out / "index.html"
    text = page.read_text()
    assert "<tr class='FAIL'>" in text and "<tr class='pass'>" in text   # a tight bound some seeds miss
    targets = links(page)
    assert len(targets) == 3 and all(t.exists() and t.suffix == ".mcap" for t in targets)
    seen = look(page, tmp_path / "sweep.png")
    print(f"screenshot: {tmp_path / 'sweep.png'}")
    assert seen["images"] == 1 and not seen["broken"] and (out / "seeds.png").exists()   # the spread over seeds
    assert seen["width"] <= seen["window"] and _not_blank(tmp_path / "sweep.png")
