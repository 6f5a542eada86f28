"""Packaging: every Python package folder is installed under the one `cranehil` namespace, with its data."""

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_every_package_folder_is_listed_and_mapped_under_cranehil():
    tool = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    mapping, packages = tool["package-dir"], set(tool["packages"])
    assert all(name == "cranehil" or name.startswith("cranehil.") for name in packages)
    found = set()
    for package, folder in mapping.items():
        for init in (ROOT / folder).rglob("__init__.py"):
            rel = init.parent.relative_to(ROOT / folder)
            found.add(".".join([package, *rel.parts]))
    assert found == packages


def test_data_files_ship_with_their_packages():
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]
    assert {"*.dbc", "*.md"} <= set(data["cranehil.dbc"])
    assert list((ROOT / "rig" / "cranes").glob("*.toml")) and list((ROOT / "rig" / "scenarios").glob("*.toml"))
