"""A seeded fuzz of malformed design files and CLI values (slow set).

Every run must end with exit 0; 1 only from a check that found interference (its
check.json says so); or 2 with one line on stderr that names the design file and the key
(or the option, or the TOML syntax error's line); and on failure nothing in ``--out``.
"""

from __future__ import annotations

import json
import random
import re
import tomllib
from pathlib import Path

import pytest

from hd_cad.cli.main import main
from hd_cad.io.design_file import default_design_path

pytestmark = pytest.mark.slow

SEED = 9
PAPER_TEXT = Path(str(default_design_path())).read_text(encoding="utf-8")
PAPER = tomllib.loads(PAPER_TEXT)
KNOWN = set(PAPER) | {".".join(k.split(".")[:i + 1]) for k in
                      (lambda d: [f"{t}.{k}" for t, v in d.items() for k in v])(PAPER)
                      for i in range(2)}
VALUES = [-1, 0, 1, 3, 201, 10**9, -1e9, 0.5, 1e-12, 1e308, float("inf"), float("nan"), "x",
          "", True, [1, 2], {"a": 1}]


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, float):
        return {float("inf"): "inf", float("-inf"): "-inf"}.get(v, "nan" if v != v else repr(v))
    if isinstance(v, list):
        return "[" + ", ".join(map(_toml_value, v)) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + "}"
    return repr(v)


def _dump(data: dict) -> str:
    lines = []

    def table(name, body):
        lines.append(f"[{name}]")
        subs = []
        for k, v in body.items():
            if isinstance(v, dict) and name:
                subs.append((f"{name}.{k}", v))
            else:
                lines.append(f"{k} = {_toml_value(v)}")
        lines.append("")
        for sub_name, sub in subs:
            table(sub_name, sub)
    for name, body in data.items():
        if isinstance(body, dict):
            table(name, body)
        else:
            lines.insert(0, f"{name} = {_toml_value(body)}")
    return "\n".join(lines)


def _keys(data: dict, prefix: str = ""):
    for k, v in data.items():
        dotted = f"{prefix}{k}"
        if isinstance(v, dict):
            yield from _keys(v, dotted + ".")
        else:
            yield dotted


def _mutate(rng: random.Random) -> tuple[str, bytes, set[str]]:
    """(what was done, the file's bytes, the names an error message may name)."""
    data = json.loads(json.dumps(PAPER))
    keys = list(_keys(data))
    kind = rng.choice(["value", "value", "value", "delete", "unknown", "table", "bytes"])
    if kind == "bytes":
        raw = bytearray(PAPER_TEXT.encode())
        how = rng.choice(["truncate", "garbage", "latin1", "bom"])
        if how == "truncate":
            raw = raw[:rng.randrange(len(raw))]
        elif how == "garbage":
            at = rng.randrange(len(raw))
            raw[at:at] = bytes(rng.randrange(256) for _ in range(rng.randint(1, 6)))
        elif how == "latin1":
            raw += "\n# caf\xe9\n".encode("latin-1")
        else:
            raw = b"\xef\xbb\xbf" + raw
        # a cut file may still parse and lack a table or key: any of the schema's names
        return f"bytes:{how}", bytes(raw), {"TOML", "UTF-8", "utf-8", *KNOWN}
    if kind == "table":
        name = rng.choice(list(data))
        del data[name]
        return f"delete table {name}", _dump(data).encode(), {name}
    if kind == "unknown":
        name = rng.choice(list(data))
        data[name]["no_such_key"] = 1
        return f"unknown key in {name}", _dump(data).encode(), {f"{name}.no_such_key"}
    dotted = rng.choice(keys)
    *path, last = dotted.split(".")
    node = data
    for p in path:
        node = node[p]
    if kind == "delete":
        del node[last]
        return f"delete {dotted}", _dump(data).encode(), {dotted}
    value = rng.choice(VALUES)
    node[last] = value
    # a value valid on its own may fail a rule across keys or tables: those name the table
    return f"{dotted} = {value!r}", _dump(data).encode(), {dotted, path[0] if path else last}


def _files(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file())


def _judge(code: int, err: str, out: Path, names: set[str], path: Path, command: str,
           what: str) -> None:
    assert code in (0, 1, 2), (what, code, err)
    if code == 0:
        assert out.is_dir() and _files(out), what
        return
    if code == 1:
        assert command == "check", (what, err)
        report = json.loads((out / "check.json").read_text())
        assert report["passed"] is False, what
        return
    lines = [x for x in err.splitlines() if x.strip()]
    assert len(lines) == 1, (what, err)
    line = lines[0]
    assert "Traceback" not in err
    assert str(path) in line or "--" in line, (what, line)
    assert any(n in line for n in names) or re.search(r"\w+\.\w+ = ", line), (what, line)
    assert not out.exists(), (what, _files(out))


def test_fuzz_design_files(tmp_path, capsys):
    rng = random.Random(SEED)
    codes = {0: 0, 1: 0, 2: 0}
    for i in range(60):
        what, raw, names = _mutate(rng)
        path = tmp_path / f"case{i}.toml"
        path.write_bytes(raw)
        out = tmp_path / f"out{i}"
        command = rng.choice(["conjugate", "conjugate", "check"])
        extra = ["--angles", "4", "--angles-3d", "0", "--sections", "1"] \
            if command == "check" else []
        code = main([command, str(path), "--out", str(out), *extra])
        _judge(code, capsys.readouterr().err, out, names, path, command, what)
        codes[code] = codes.get(code, 0) + 1
    assert codes[2] >= 30 and codes[0] >= 3          # the fuzz reached both ends


OPTION_VALUES = ["0", "-1", "abc", "1e3", "", "100000000", "2", "3", "inf", "nan", "0.001"]


def test_fuzz_cli_values(tmp_path, capsys):
    rng = random.Random(SEED + 1)
    paper = Path(str(default_design_path()))
    options = {
        "check": ["--angles", "--angles-3d", "--sections"],
        "optimize": ["--workers", "--population", "--generations", "--min-overlap", "--seed"],
        "build": ["--stl-tolerance", "--parts", "--formats"],
    }
    base = {"check": ["--angles", "2", "--angles-3d", "0", "--sections", "1"],
            "optimize": ["--population", "4", "--generations", "1", "--no-polish",
                         "--no-progress"],
            "build": ["--parts", "wave_generator", "--formats", "dxf"]}
    for i in range(30):
        command = rng.choice(list(options))
        option = rng.choice(options[command])
        value = rng.choice(OPTION_VALUES)
        argv = list(base[command])
        if option in argv:
            argv[argv.index(option) + 1] = value
        else:
            argv += [option, value]
        out = tmp_path / f"cli{i}"
        what = f"{command} {option} {value!r}"
        code = main([command, str(paper), "--out", str(out), *argv])
        _judge(code, capsys.readouterr().err, out, {option, option.lstrip("-")}, paper,
               command, what)
