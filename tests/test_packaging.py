"""The package works from a wheel: templates ship inside it, the console script is declared."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps",
                    "--quiet", "-w", str(out), str(ROOT)], check=True, timeout=300)
    (whl,) = out.glob("hd_cad-*.whl")
    return whl


def test_wheel_carries_every_template(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    templates = [p.relative_to(ROOT / "templates") for p in (ROOT / "templates").rglob("*")
                 if p.is_file() and p.suffix in {".toml", ".FCMacro", ".md", ".txt"}]
    assert templates
    for rel in templates:
        assert f"hd_cad/templates/{rel.as_posix()}" in names


def test_wheel_declares_console_script(wheel):
    with zipfile.ZipFile(wheel) as z:
        entry = next(n for n in z.namelist() if n.endswith("entry_points.txt"))
        text = z.read(entry).decode()
    assert "hd-cad = hd_cad.cli.main:main" in text


def test_installed_wheel_loads_default_design(wheel, tmp_path):
    """Unpack the wheel alone on sys.path (no source tree) and load the built-in design."""
    target = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(target)
    code = ("import hd_cad.config as c, hd_cad.design as d; "
            "assert c.load_default_design() == d.Design(); print(c.default_design_path())")
    res = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                         text=True, env={"PYTHONPATH": str(target), "PATH": "/usr/bin:/bin"},
                         timeout=120)
    assert res.returncode == 0, res.stderr
    assert str(target) in res.stdout


def test_import_is_light():
    """``import hd_cad`` pulls in neither plotting nor the optimiser libraries."""
    code = ("import sys, hd_cad; heavy = [m for m in ('matplotlib', 'pymoo', 'OCP', 'cadquery', "
            "'build123d') if m in sys.modules]; print(heavy); assert not heavy")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stdout + res.stderr
