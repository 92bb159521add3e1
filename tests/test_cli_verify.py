import json
import subprocess
import sys

import pytest

from cpfkit import __version__
from cpfkit.cli.main import main

KEYS = {"id", "equation", "method", "passed", "detail", "seconds", "sigma", "delta"}


def test_verify_json_has_exactly_the_documented_keys(capsys):
    assert main(["verify", "--claim", "S1", "D1", "--format", "json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [o["id"] for o in out] == ["S1", "D1"]
    assert all(set(o) == KEYS for o in out)
    assert all(o["passed"] is True for o in out)


def test_verify_text_lists_each_claim(capsys):
    assert main(["verify", "--claim", "S1", "K1"]) == 0
    out = capsys.readouterr().out
    assert "S1" in out and "K1" in out and "2 of 2 claims hold" in out


def test_verify_exits_1_when_a_claim_fails(capsys, monkeypatch):
    from cpfkit.verification import registry

    original = registry.CLAIMS["S1"]
    monkeypatch.setitem(registry.CLAIMS, "S1", original.__class__(
        original.id, original.equation, original.method, original.statement,
        lambda ctx: registry.Outcome(False, "forced failure")))
    assert main(["verify", "--claim", "S1"]) == 1
    assert "NO" in capsys.readouterr().out


@pytest.mark.parametrize(("argv", "message"), [
    (["--k2", "1.5"], "gains.k2 must be in (0, 1], got 1.5"),
    (["--k1", "-1"], "gains.k1 must be > 0, got -1.0"),
    (["--eps0", "nan"], "gains.eps0 must be finite, got nan"),
    (["--claim", "Z9"], "claim must be one of"),
    (["--samples", "10"], "--samples must be >= 10000, got 10"),
])
def test_bad_arguments_exit_2_with_a_clear_message(capsys, argv, message):
    assert main(["verify", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_unparseable_gain_exits_2(capsys):
    assert main(["verify", "--k1", "abc"]) == 2
    assert "invalid float value: 'abc'" in capsys.readouterr().err


def test_version_and_help(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"cpfkit {__version__}"
    assert main(["verify", "--help"]) == 0
    help_text = capsys.readouterr().out
    assert "receives" in help_text and "(-pi, pi]" in help_text


def test_no_command_prints_help_and_exits_2(capsys):
    assert main([]) == 2
    assert "verify" in capsys.readouterr().out


def test_verify_as_a_real_subprocess():
    ok = subprocess.run([sys.executable, "-m", "cpfkit.cli.main", "verify", "--claim", "S1",
                         "--format", "json"], capture_output=True, text=True, check=False)
    assert ok.returncode == 0, ok.stderr
    assert json.loads(ok.stdout)[0]["id"] == "S1"
    bad = subprocess.run([sys.executable, "-m", "cpfkit.cli.main", "verify", "--k4", "0"],
                         capture_output=True, text=True, check=False)
    assert bad.returncode == 2
    assert bad.stderr.strip() == "cpfkit verify: error: gains.k4 must be > 0, got 0.0"
