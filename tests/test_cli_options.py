"""The shared CLI options (cpfkit.cli.options) and the law options --sigma/--delta."""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from cpfkit.cli.main import build_parser, main
from cpfkit.symbolic.control_law import PathFollowingLaw, SmoothSigmaLaw
from tests._scenarios import crossing_toml

CLI = Path(__file__).resolve().parents[1] / "src" / "cpfkit" / "cli"
SHARED = ("--scenario", "--out", "--force", "--format", "--sigma", "--delta")

#: A short scenario with the smooth sigma: one robot crossing its line.
SMOOTH_TOML = crossing_toml(0.1)


@pytest.fixture(autouse=True)
def cache(monkeypatch, build_cache):
    monkeypatch.setenv("CPFKIT_CACHE_DIR", str(build_cache))
    return build_cache


@pytest.fixture
def smooth_file(tmp_path):
    path = tmp_path / "smooth.toml"
    path.write_text(SMOOTH_TOML)
    return path


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    (action,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(action.choices)


def test_shared_options_are_declared_only_in_the_options_module():
    for module in CLI.glob("*.py"):
        if module.name == "options.py":
            continue
        text = module.read_text()
        for option in SHARED:
            assert not re.search(rf"add_argument\(\s*\"{option}\"", text), (module.name, option)


def test_each_shared_option_has_one_help_text_where_it_means_the_same():
    helps: dict[str, set[str]] = {}
    for sub in _subparsers().values():
        for action in sub._actions:
            for option in set(action.option_strings) & {"--scenario", "--sigma", "--delta"}:
                helps.setdefault(option, set()).add(action.help)
    assert set(helps) == {"--scenario", "--sigma", "--delta"}
    # verify has no scenario, so its defaults are the paper's: two texts for --sigma, --delta
    assert len(helps["--scenario"]) == 1
    assert len(helps["--sigma"]) == 2 and len(helps["--delta"]) == 2
    which = {name: {o for a in sub._actions for o in a.option_strings}
             for name, sub in _subparsers().items()}
    for name in ("verify", "codegen", "simulate", "run"):
        assert {"--sigma", "--delta", "--format"} <= which[name], name
    assert {"--scenario", "--out", "--force"} <= which["codegen"] & which["simulate"] \
        & which["run"]
    assert "--sigma" not in which["eigen"]  # the eigen-analysis does not involve sigma


def test_law_help_is_clear(capsys):
    assert main(["codegen", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "--sigma {paper,smooth}" in text and "--delta D" in text
    assert "sqrt(y_e^2 + delta^2) - delta" in text and "0 < delta < eps0" in text
    assert "default: the scenario's gains.sigma" in text


# ------------------------------------------------------------------------------ verify
def test_verify_builds_the_context_with_the_law(monkeypatch, capsys):
    from cpfkit.verification import registry

    seen = []

    def fake(ids, context, jobs):
        seen.append(context)
        return [registry.ClaimResult("S1", "(4)", "exact", True, "ok", 0.0)]

    monkeypatch.setattr(registry, "run_claims", fake)
    assert main(["verify", "--sigma", "smooth", "--delta", "0.05", "--claim", "S1"]) == 0
    assert seen[-1].law == SmoothSigmaLaw(0.05) and type(seen[-1].law) is SmoothSigmaLaw
    out = capsys.readouterr().out
    assert out.splitlines()[0].startswith("law: sigma = 'smooth', delta = 0.05 m")
    assert main(["verify", "--sigma", "smooth", "--claim", "S1"]) == 0
    assert seen[-1].law == SmoothSigmaLaw(0.05)  # the default delta
    capsys.readouterr()
    assert main(["verify", "--claim", "S1", "--format", "json"]) == 0
    assert seen[-1].law == PathFollowingLaw()
    (obj,) = json.loads(capsys.readouterr().out)
    assert (obj["sigma"], obj["delta"]) == ("paper", None)


def test_verify_json_names_the_sigma_checked(capsys):
    assert main(["verify", "--claim", "S1", "--sigma", "smooth", "--delta", "0.1",
                 "--format", "json", "--jobs", "1"]) == 0
    (obj,) = json.loads(capsys.readouterr().out)
    assert obj["id"] == "S1" and (obj["sigma"], obj["delta"]) == ("smooth", 0.1)


@pytest.mark.parametrize(("argv", "message"), [
    (["--sigma", "smooth", "--delta", "0.5"],
     "gains.delta must be < gains.eps0 = 0.5 (the smooth sigma needs 0 < delta < eps0), "
     "got 0.5"),
    (["--sigma", "smooth", "--delta", "0.3", "--eps0", "0.2"],
     "gains.delta must be < gains.eps0 = 0.2"),
    (["--sigma", "smooth", "--delta", "-1"], "gains.delta must be finite and > 0, got -1.0"),
    (["--sigma", "smooth", "--delta", "nan"], "gains.delta must be finite and > 0, got nan"),
    (["--delta", "0.1"], "gains.delta applies only to sigma = 'smooth', got sigma = 'paper'"),
    (["--sigma", "bumpy"], "argument --sigma: invalid choice: 'bumpy'"),
    (["--sigma", "smooth", "--delta", "x"], "argument --delta: invalid float value: 'x'"),
])
def test_verify_bad_law_exits_2_naming_the_field(capsys, argv, message):
    assert main(["verify", "--claim", "S1", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


# ------------------------------------------------------------------------------ codegen
def test_codegen_takes_the_law_from_the_scenario_or_the_options(tmp_path, smooth_file, capsys):
    out = tmp_path / "a"
    assert main(["codegen", "--scenario", str(smooth_file), "--out", str(out),
                 "--format", "json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["law"] == {"sigma": "smooth", "delta": 0.1}
    assert "#define CPF_SIGMA_DELTA 0.1\n" in (out / "cpf_config.h").read_text()
    assert main(["codegen", "--scenario", str(smooth_file), "--out", str(tmp_path / "b"),
                 "--sigma", "paper"]) == 0
    text = capsys.readouterr().out
    assert "law: sigma = 'paper'" in text
    assert '#define CPF_SIGMA "paper"' in (tmp_path / "b" / "cpf_config.h").read_text()
    assert main(["codegen", "--out", str(tmp_path / "c"), "--sigma", "smooth",
                 "--precision", "float"]) == 0
    capsys.readouterr()
    config = (tmp_path / "c" / "cpf_config.h").read_text()
    assert '#define CPF_SIGMA "smooth"' in config and "CPF_SIGMA_DELTA 0.05\n" in config
    assert "hypotf(" in (tmp_path / "c" / "cpf_gen.c").read_text()
    assert main(["codegen", "--scenario", str(smooth_file), "--out", str(tmp_path / "d"),
                 "--delta", "0.2"]) == 0  # the scenario's sigma is smooth already
    assert "CPF_SIGMA_DELTA 0.2\n" in (tmp_path / "d" / "cpf_config.h").read_text()


@pytest.mark.parametrize(("argv", "message"), [
    (["--delta", "0.1"], "gains.delta applies only to sigma = 'smooth', got sigma = 'paper'"),
    (["--sigma", "smooth", "--delta", "0.7"], "gains.delta must be < gains.eps0 = 0.5"),
])
def test_codegen_bad_law_exits_2_and_writes_nothing(tmp_path, capsys, argv, message):
    out = tmp_path / "pkg"
    assert main(["codegen", "--out", str(out), *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("cpfkit codegen: error: ") and message in err
    assert "Traceback" not in err and not out.exists()


# ------------------------------------------------------------------------------ simulate, run
def test_simulate_uses_the_law(tmp_path, smooth_file, capsys):
    out = tmp_path / "sim"
    assert main(["simulate", "--scenario", str(smooth_file), "--out", str(out),
                 "--backend", "casadi"]) == 0
    assert "sigma smooth (delta 0.1 m)" in capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    assert summary["law"] == {"sigma": "smooth", "delta": 0.1}
    assert main(["simulate", "--scenario", str(smooth_file), "--out", str(tmp_path / "p"),
                 "--sigma", "paper", "--format", "json"]) == 0
    assert json.loads(capsys.readouterr().out)["law"] == {"sigma": "paper", "delta": None}
    assert main(["simulate", "--scenario", str(smooth_file), "--out", str(tmp_path / "x"),
                 "--delta", "0.6"]) == 2
    assert "gains.delta must be < gains.eps0 = 0.5" in capsys.readouterr().err


def test_run_checks_the_claims_for_the_scenarios_law(tmp_path, smooth_file, monkeypatch,
                                                     capsys):
    """The claims of `cpfkit run` get the law (a stand-in for ClaimRun records it)."""
    from cpfkit.reports import run as run_module
    from cpfkit.verification.registry import ClaimResult

    contexts = []

    class Recorded:
        jobs, in_background, seconds = 1, False, 0.0

        def __init__(self, ids=None, context=None, jobs=None):
            contexts.append(context)

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return None

        def results(self):
            return [ClaimResult("S1", "(4)", "exact", True, "ok", 0.0)]

    monkeypatch.setattr(run_module, "ClaimRun", Recorded)
    out = tmp_path / "run"
    code = main(["run", "--scenario", str(smooth_file), "--out", str(out), "--sigma", "smooth",
                 "--delta", "0.2", "--format", "json", "--jobs", "1"])
    summary = json.loads(capsys.readouterr().out)
    assert contexts[-1].law == SmoothSigmaLaw(0.2)
    assert summary["claims"][0]["sigma"] == "smooth" and summary["claims"][0]["delta"] == 0.2
    assert summary["simulation"]["law"] == {"sigma": "smooth", "delta": 0.2}
    assert "CPF_SIGMA_DELTA 0.2\n" in (out / "c" / "cpf_config.h").read_text()
    assert "delta = 0.2 m" in (out / "report.md").read_text()
    assert code == 1, summary["verdict"]  # 1 s is too short to settle: the verdict says so
    assert any("did not settle" in f for f in summary["verdict"]["failures"])
    assert main(["run", "--out", str(tmp_path / "bad"), "--delta", "0.1"]) == 2
    assert "gains.delta applies only to sigma = 'smooth'" in capsys.readouterr().err
    assert not (tmp_path / "bad").exists()


def test_law_options_as_a_real_subprocess(tmp_path):
    bad = subprocess.run([sys.executable, "-m", "cpfkit.cli.main", "verify", "--sigma", "smooth",
                          "--delta", "0.5"], capture_output=True, text=True, check=False)
    assert bad.returncode == 2
    assert bad.stderr.strip() == ("cpfkit verify: error: gains.delta must be < gains.eps0 = 0.5 "
                                  "(the smooth sigma needs 0 < delta < eps0), got 0.5")
    ok = subprocess.run([sys.executable, "-m", "cpfkit.cli.main", "codegen", "--sigma",
                         "smooth", "--out", str(tmp_path / "pkg"), "--format", "json"],
                        capture_output=True, text=True, check=False)
    assert ok.returncode == 0, ok.stderr
    assert json.loads(ok.stdout)["law"] == {"sigma": "smooth", "delta": 0.05}
