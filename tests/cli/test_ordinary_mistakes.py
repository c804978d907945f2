"""Ordinary mistakes (issue 17, item 7): each is one line ``mavsurv: error: ...`` and exit 2, no traceback,
nothing half-written, and checked before any long work starts."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from click.testing import CliRunner

from mavsurv.cli import main
from mavsurv.errors import InputError
from mavsurv.wire import signing

ROOT = Path(__file__).resolve().parents[2]
MAP = str(ROOT / "missions" / "paper-6x6.yaml")


def _invoke(*args: str):
    return CliRunner().invoke(main, list(args))


def _one_line(res, code: int = 2) -> str:
    assert isinstance(res.exception, SystemExit), repr(res.exception)
    assert res.exit_code == code, res.output
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith("mavsurv: error: "), lines
    assert "Traceback" not in res.output
    return lines[0]


# -- signing keygen ------------------------------------------------------------------------------
# Tests run as root, for whom a chmod'ed folder is still writable: the places below fail for root too.
@pytest.mark.parametrize(("where", "want"), [
    ("{afile}/key", "KEY_FILE {afile}/key: {afile} is not a directory"),
    ("{tmp}/missing/key", "KEY_FILE {tmp}/missing/key: directory {tmp}/missing does not exist"),
    ("/proc/self/key", "KEY_FILE /proc/self/key: cannot write in /proc/self"),
])
def test_keygen_into_a_place_that_cannot_hold_a_file_is_one_line(tmp_path, where, want):
    afile = tmp_path / "file.txt"
    afile.write_text("not a folder")
    path = where.format(tmp=tmp_path, afile=afile)
    line = _one_line(_invoke("signing", "keygen", path))
    assert want.format(tmp=tmp_path, afile=afile) in line
    assert not os.path.lexists(path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file.txt"]  # no probe or key left behind


def test_keygen_writes_a_0600_key_once_and_never_overwrites(tmp_path):
    key = tmp_path / "v.key"
    res = _invoke("signing", "keygen", str(key))
    assert res.exit_code == 0, res.output
    first = key.read_bytes()
    assert len(first) == 32 and (key.stat().st_mode & 0o777) == 0o600
    assert "exists; not overwriting a key" in _one_line(_invoke("signing", "keygen", str(key)))
    assert key.read_bytes() == first


def test_write_key_file_refuses_an_existing_file_and_a_missing_folder(tmp_path):
    key = tmp_path / "k"
    key.write_bytes(b"keep me")
    with pytest.raises(InputError, match="exists; not overwriting"):
        signing.write_key_file(key, bytes(32))
    assert key.read_bytes() == b"keep me"
    with pytest.raises(InputError, match=r"cannot create the key file \(No such file or directory\)"):
        signing.write_key_file(tmp_path / "no" / "k", bytes(32))
