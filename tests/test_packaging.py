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
    code = ("import hd_cad.io.design_file as c, hd_cad.design as d; "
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


# --------------------------------------------------------------------------- dependency ranges

def _project() -> dict:
    import tomllib

    return tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]


def _requirements(*extras: str) -> list:
    """The runtime requirements and those of the extras named (packaging Requirements)."""
    from packaging.requirements import Requirement

    project = _project()
    lines = list(project["dependencies"])
    for extra in extras:
        lines += project["optional-dependencies"][extra]
    return [Requirement(line) for line in lines]


def _lowest_constraints() -> dict[str, str]:
    from packaging.utils import canonicalize_name

    out = {}
    for line in (ROOT / ".ci" / "constraints-lowest.txt").read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            name, sep, ver = line.partition("==")
            assert sep and ver.strip(), f"constraints-lowest.txt: {line!r} is not NAME==VERSION"
            out[canonicalize_name(name.strip())] = ver.strip()
    return out


def test_every_dependency_has_a_tested_range():
    """Each requirement is a pin (==) or a range with a lower (>=) and an upper (<) bound."""
    project = _project()
    for req in _requirements(*project["optional-dependencies"]):
        ops = {s.operator for s in req.specifier}
        assert ops == {"=="} or ops == {">=", "<"}, f"{req}: want ==V or >=LOW,<HIGH"


def test_lowest_constraints_pin_the_lower_bounds():
    """.ci/constraints-lowest.txt pins each runtime and test requirement's lower bound."""
    from packaging.utils import canonicalize_name
    from packaging.version import Version

    pins = _lowest_constraints()
    lows = {}
    for req in _requirements("test"):
        low = [s.version for s in req.specifier if s.operator == ">="]
        if low:
            lows[canonicalize_name(req.name)] = low[0]
    assert set(pins) == set(lows)
    for name, low in lows.items():
        assert Version(pins[name]) == Version(low), (name, pins[name], low)


def test_installed_versions_lie_in_the_declared_ranges():
    """What this environment runs (the newest in CI's main job, the lowest in its second)
    is what pyproject.toml allows: a new major that slipped in shows here first."""
    from importlib.metadata import PackageNotFoundError, version

    for req in _requirements("test"):
        if req.marker is not None and not req.marker.evaluate():
            continue
        try:
            have = version(req.name)
        except PackageNotFoundError:
            pytest.fail(f"{req.name} is not installed ({req})")
        assert req.specifier.contains(have, prereleases=True), f"{req.name} {have}: not {req}"
