"""Packaging: every folder of the source tree is installed under the one `cranehil` namespace, with its data.

setuptools warns (and will one day drop the files) for a folder Python could import that is not in
`packages`, which is what data folders such as the crane sets were; so every folder is a listed package.
"""

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SETUPTOOLS = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]


def _folder_of(package: str) -> Path:
    """The source folder of a package, through its nearest mapped ancestor in `package-dir`."""
    parts = package.split(".")
    for n in range(len(parts), 0, -1):
        mapped = SETUPTOOLS["package-dir"].get(".".join(parts[:n]))
        if mapped is not None:
            return ROOT / mapped / Path(*parts[n:])
    raise AssertionError(f"{package} is not under a mapped package")


def test_every_folder_is_listed_and_mapped_under_cranehil():
    packages = set(SETUPTOOLS["packages"])
    assert all(name == "cranehil" or name.startswith("cranehil.") for name in packages)
    found = {".".join([package, *d.relative_to(ROOT / folder).parts])
             for package, folder in SETUPTOOLS["package-dir"].items()
             for d in [ROOT / folder, *(ROOT / folder).rglob("*")] if d.is_dir() and "__pycache__" not in d.parts}
    assert found == packages


def test_data_files_ship_with_their_packages():
    data = SETUPTOOLS["package-data"]
    assert {"*.dbc", "*.md"} <= set(data["cranehil.dbc"])
    for package, globs in data.items():
        assert all(list(_folder_of(package).glob(g)) for g in globs), package
    assert "cranehil.model.cranes" in data and "cranehil.rig.operator.scenarios" in data
