"""Issue 9's defects, one test each: exit codes that never read a crash as a verdict,
SIGTERM, limits on every size, validation when the design loads, errors that name the file,
a run that keeps its finished steps."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import tomllib
from dataclasses import replace
from pathlib import Path

import pytest

from hd_cad import resources
from hd_cad.cli import main as cli_main
from hd_cad.cli.main import main
from hd_cad.io.design_file import default_design_path, design_to_toml, load_design
from hd_cad.design import Design, FlexsplineSpec, GearData
from hd_cad.errors import (EXIT_BAD_INPUT, EXIT_INTERNAL, EXIT_RESOURCES, EXIT_SIGTERM,
                           DesignFileError, HdCadError)

PAPER = Path(str(default_design_path()))


def _paper_text() -> str:
    return PAPER.read_text(encoding="utf-8")


def _write(tmp_path, text: str, name: str = "design.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def _edited(tmp_path, **table_changes) -> Path:
    """The paper design with ``table={key: value}`` changes, written as TOML."""
    data = tomllib.loads(_paper_text())
    for table, changes in table_changes.items():
        data.setdefault(table, {}).update(changes)
    from hd_cad.io.design_file import design_from_mapping
    try:
        text = design_to_toml(design_from_mapping(data))
    except DesignFileError:              # invalid on purpose: write the raw mapping
        text = "\n".join(f"[{t}]\n" + "\n".join(f"{k} = {_toml(v)}" for k, v in kv.items())
                         for t, kv in data.items() if isinstance(kv, dict)
                         and not any(isinstance(v, dict) for v in kv.values()))
    return _write(tmp_path, text)


def _toml(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, list):
        return "[" + ", ".join(map(_toml, v)) + "]"
    return repr(v)


def _one_line(err: str) -> str:
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    return lines[0]


# ------------------------------------------------------------------ exit codes of failures

def test_an_unexpected_error_is_not_exit_1_and_logs_its_traceback(tmp_path, monkeypatch,
                                                                   capsys):
    def boom(args):
        raise RuntimeError("something inside broke")
    monkeypatch.setitem(cli_main.COMMANDS, "conjugate", boom)
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    import tempfile
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    out = tmp_path / "out"
    code = main(["conjugate", str(PAPER), "--out", str(out)])
    assert code == EXIT_INTERNAL != 1
    line = _one_line(capsys.readouterr().err)
    assert "internal error: RuntimeError: something inside broke" in line
    log = Path(line.split("traceback in ")[1].split(";")[0])
    assert log.parent == tmp_path and "Traceback" in log.read_text()
    assert "raise RuntimeError" in log.read_text()
    assert not out.exists()


def test_debug_prints_the_traceback(monkeypatch, capsys, tmp_path):
    monkeypatch.setitem(cli_main.COMMANDS, "conjugate",
                        lambda args: (_ for _ in ()).throw(ValueError("bad")))
    assert main(["--debug", "conjugate", str(PAPER), "--out", str(tmp_path / "o")]) == 3
    err = capsys.readouterr().err
    assert "Traceback (most recent call last)" in err and "traceback above" in err


def test_out_of_memory_is_its_own_code(monkeypatch, capsys, tmp_path):
    def hungry(args):
        raise MemoryError()
    monkeypatch.setitem(cli_main.COMMANDS, "check", hungry)
    monkeypatch.setattr("tempfile.tempdir", str(tmp_path))
    assert main(["check", str(PAPER), "--out", str(tmp_path / "o")]) == EXIT_RESOURCES
    assert "out of memory" in _one_line(capsys.readouterr().err)


@pytest.mark.parametrize("argv, started", [
    (["check", "--angles", "20000", "--angles-3d", "0", "--sections", "3"], "2D,"),
    (["optimize", "--workers", "2", "--progress"], "hd-cad ga:"),   # a pool of workers
], ids=["check", "optimize-workers"])
def test_sigterm_cleans_up_and_exits_143(tmp_path, argv, started):
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(
        [sys.executable, "-m", "hd_cad.cli.main", argv[0], str(PAPER), "--out", str(out),
         *argv[1:]], stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env)
    deadline = time.monotonic() + 60
    seen = ""
    while started not in seen and time.monotonic() < deadline:   # the work has started
        seen += proc.stderr.read(1)
    time.sleep(2.0)
    staging = [p for p in out.iterdir() if p.name.startswith(".hd-cad-staging")]
    assert staging, "the command should be writing into its staging folder by now"
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == EXIT_SIGTERM
    assert "terminated (SIGTERM); no output written" in err
    assert "leaked" not in err and "Traceback" not in err
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]


# ------------------------------------------------------------------ limits on every size

@pytest.mark.parametrize("table, key, value", [
    ("gear", "z_flexspline", 20000),
    ("gear", "module_mm", 1000.0),
    ("gear", "face_width_mm", 1.0e6),
    ("check", "angles", 1_000_000_000),
    ("check", "sections", 100_000),
    ("objective", "samples_per_segment", 10_000_000),
    ("optimizer", "population", 10_000_000),
    ("rigid_gear", "mounting_holes", 100_000),
])
def test_sizes_past_any_real_drive_fail_when_the_design_loads(tmp_path, table, key, value,
                                                               capsys):
    changes = {key: value}
    if key == "z_flexspline":
        changes["z_rigid"] = value + 2
    path = _edited(tmp_path, **{table: changes})
    t0 = time.perf_counter()
    assert main(["conjugate", str(path), "--out", str(tmp_path / "o")]) == EXIT_BAD_INPUT
    assert time.perf_counter() - t0 < 5.0
    line = _one_line(capsys.readouterr().err)
    assert str(path) in line and f"{table}.{key}" in line
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("argv, option", [
    (["check", "--angles", "1000000000"], "--angles"),
    (["optimize", "--population", "100000000"], "--population"),
    (["optimize", "--workers", "1000"], "--workers"),
    (["check", "--sections", "0"], "--sections"),
])
def test_cli_sizes_have_limits(tmp_path, argv, option, capsys):
    full = [argv[0], str(PAPER), "--out", str(tmp_path / "o"), *argv[1:]]
    assert main(full) == EXIT_BAD_INPUT
    assert option in _one_line(capsys.readouterr().err)
    assert not (tmp_path / "o").exists()


def test_workers_are_limited_in_the_library_too():
    from hd_cad.optimize.evaluation import Evaluator
    with pytest.raises(HdCadError, match="workers = 1000"):
        Evaluator(objective=None, workers=1000)


def test_a_check_that_would_not_fit_in_memory_is_refused_before_it_starts(monkeypatch):
    from hd_cad.check.engine2d import check_2d
    monkeypatch.setattr(resources, "available_memory_bytes", lambda: 100 * 2**20)
    need = resources.check_2d_bytes(3600, 3, 200)
    assert need > 0.8 * 100 * 2**20
    d = Design()
    d = replace(d, check=replace(d.check, angles=3600, angles_3d=0))
    t0 = time.perf_counter()
    with pytest.raises(HdCadError, match=r"check.angles = 3600: .* would need about"):
        check_2d(d, rs=None)            # refused before the rigid section is even looked at
    assert time.perf_counter() - t0 < 1.0


@pytest.mark.slow
def test_the_memory_estimate_bounds_the_measured_peak():
    """The estimate against a measured run (tracemalloc counts numpy's buffers)."""
    import tracemalloc
    from hd_cad.check.engine2d import check_2d
    from hd_cad.sections.rigid import rigid_gear_section
    d = Design()
    d = replace(d, check=replace(d.check, angles=1000, angles_3d=0, sections=1))
    rs = rigid_gear_section(d)
    tracemalloc.start()
    check_2d(d, rs, areas=False)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    estimate = resources.check_2d_bytes(1000, 1, 200)
    assert peak <= estimate <= 4 * peak


# ------------------------------------------------------------------ validation at load

@pytest.mark.parametrize("z2", [201, 203, 204, 199])
def test_tooth_difference_other_than_two_fails_at_load(tmp_path, z2):
    path = _edited(tmp_path, gear={"z_rigid": z2})
    with pytest.raises(DesignFileError, match=rf"gear.z_rigid = {z2}: must be "
                                              r"gear.z_flexspline \+ 2"):
        load_design(path)


def test_sector_count_follows_the_tooth_count():
    """z1 = 201 (prime to 20) builds: sectors of whole teeth, 10 or 11 each, whose exact
    areas add up to the ring's."""
    from hd_cad.sections.flexspline import ring_section, sector_sections
    from hd_cad.model.profile import tooth_geometry
    gear = GearData(z_flexspline=201, z_rigid=203)
    spec = FlexsplineSpec()
    n = spec.sector_count(gear.z_flexspline)
    assert n == 20
    g = tooth_geometry(gear, Design().tooth)
    sectors = sector_sections(gear, g, n)
    assert len(sectors) == 20
    assert sum(s.area() for s in sectors) == pytest.approx(ring_section(gear, g).area(),
                                                           rel=1e-12)
    assert FlexsplineSpec(n_sectors=7).sector_count(200) == 7
    assert FlexsplineSpec().sector_count(12) == 1


def test_too_many_sectors_fail_at_load(tmp_path):
    path = _edited(tmp_path, flexspline={"n_sectors": 300})
    with pytest.raises(DesignFileError, match=r"flexspline.n_sectors = 300: must be <= "
                                              r"gear.z_flexspline = 200"):
        load_design(path)


def test_a_bearing_that_leaves_no_cam_fails_at_load(tmp_path):
    path = _edited(tmp_path, wave_generator={"bearing_radial_thickness_mm": 60.0})
    with pytest.raises(DesignFileError, match=r"wave_generator.bearing_radial_thickness_mm"):
        load_design(path)


def test_a_cup_that_does_not_fit_fails_at_load(tmp_path):
    path = _edited(tmp_path, flexspline={"kind": "cup", "hub_diameter_mm": 500.0})
    with pytest.raises(DesignFileError, match=r"flexspline\.hub_diameter_mm"):
        load_design(path)


def test_a_utf8_bom_is_accepted(tmp_path):
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + PAPER.read_bytes())
    assert load_design(path) == load_design(PAPER)


# ------------------------------------------------------------------ errors name the file

@pytest.mark.parametrize("changes, text", [
    (dict(tooth={"rho_a_mm": 0.2}), "not a tooth"),
])
def test_design_errors_name_the_file_and_table(tmp_path, changes, text, capsys):
    # (a tooth whose profiles 2 and 5 share no x2 domain is a result since issue 11, not an
    # error: tests/test_t_undefined.py)
    path = _edited(tmp_path, **changes)
    assert main(["conjugate", str(path), "--out", str(tmp_path / "o")]) == EXIT_BAD_INPUT
    line = _one_line(capsys.readouterr().err)
    assert line.startswith(f"hd-cad conjugate: error: {path}: tooth: ") and text in line


def test_the_default_design_is_named_too(monkeypatch, capsys, tmp_path):
    from hd_cad.errors import NotAToothError

    def fail(args):
        raise NotAToothError("tooth: not a tooth: test")
    monkeypatch.setitem(cli_main.COMMANDS, "run", fail)
    assert main(["run", "--out", str(tmp_path / "o")]) == EXIT_BAD_INPUT
    assert "paper_case.toml: tooth: not a tooth" in capsys.readouterr().err


def test_output_errors_are_not_blamed_on_the_design(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["conjugate", str(PAPER), "--out", str(blocker)]) == EXIT_BAD_INPUT
    line = _one_line(capsys.readouterr().err)
    assert "--out" in line and str(PAPER) not in line


# ------------------------------------------------------------------ a late failure in run

def _small_run_design(tmp_path) -> Path:
    """The paper design with a two-generation GA and a three-step sweep, as a file."""
    d = Design()
    d = replace(d, optimizer=replace(d.optimizer, population=8, generations=2, polish=False),
                sensitivity=replace(d.sensitivity, n_steps=3))
    return _write(tmp_path, design_to_toml(d))


@pytest.mark.slow
def test_run_keeps_the_steps_that_finished(tmp_path, monkeypatch, capsys):
    from hd_cad.cad import build
    from hd_cad.errors import DesignError

    def fail(*args, **kwargs):
        raise DesignError("flexspline.n_sectors = 7: something the build refuses")
    monkeypatch.setattr(build, "build", fail)
    path = _small_run_design(tmp_path)
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--no-progress"]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    line = [x for x in err.splitlines() if "error:" in x]
    assert len(line) == 1
    assert "step 4/6 (building the parts of the optimum) failed" in line[0]
    assert f"the results of steps 1-3 are kept in {out}: design/, optimum/, sensitivity/" \
        in line[0]
    kept = sorted(p.name for p in out.iterdir())
    assert kept == ["design", "optimum", "sensitivity"]
    assert (out / "optimum" / "optimum.toml").is_file()
    assert (out / "sensitivity" / "sensitivity.csv").is_file()
    assert not (out / "report.md").exists()


@pytest.mark.slow
def test_run_interrupted_keeps_nothing(tmp_path, monkeypatch):
    from hd_cad.cad import build

    def interrupt(*args, **kwargs):
        raise KeyboardInterrupt
    monkeypatch.setattr(build, "build", interrupt)
    path = _small_run_design(tmp_path)
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--no-progress"]) == 130
    assert not out.exists()
