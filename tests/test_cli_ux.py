"""What a command-line user reads: defaults in every help, compare's progress and the files it wrote, results
sentences and tables that read right, bench columns, and one-line errors for bad durations, output suffixes and
malformed files (user errors; a programming error keeps its traceback)."""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

import pytest
import yaml

from m2r_gym import Assembly
from m2r_gym.cli import assemblies, main, parser
from m2r_gym.evaluation.report import LOCOMOTION_REPORT, TRACK_REPORT, results_markdown
from m2r_gym.evaluation.statistics import Estimate
from m2r_gym.tools.bench import text_table
from m2r_gym.util.errors import UserError
from m2r_gym.util.extras import MissingExtra

ROOT = Path(__file__).resolve().parents[1]


def subcommands() -> dict[str, argparse.ArgumentParser]:
    return next(a for a in parser()._actions if isinstance(a, argparse._SubParsersAction)).choices


def test_every_subcommand_help_shows_the_defaults():
    shown = 0
    for name, sub in subcommands().items():
        text = " ".join(sub.format_help().split())  # unwrapped
        for a in sub._actions:
            if a.default is None or a.default is False or a.default == argparse.SUPPRESS:
                continue
            if not a.option_strings and a.nargs not in ("?", "*"):
                continue
            value = " ".join(map(str, a.default)) if isinstance(a.default, (list, tuple)) else str(a.default)
            assert f"(default: {value})" in text, f"m2r {name} --help: {a.dest} without its default {value}"
            shown += 1
    assert shown >= 40
    help_text = " ".join(subcommands()["sample"].format_help().split())
    assert "(default: 2 6)" in help_text and "--chain draw chains only (no branching) --" in help_text  # no False


def _estimate(x: float) -> Estimate:
    return Estimate(x, 0.9 * x, 1.1 * x)


def _results(gain: float) -> str:
    row = {"method": "residual_rl", "n_episodes": 4, "rms_error_mean": 0.01, "ci_low": 0.009, "ci_high": 0.011,
           "iqm": 0.01, "max_error_mean": 0.02, "rms_torque_mean": 0.5, "success_rate": 0.5}  # fmt: skip
    g = {"method": "residual_rl", "reference": "adaptive", "gain_mean": gain, "ci_low": gain - 0.05,
         "ci_high": gain + 0.05}  # fmt: skip
    return results_markdown(TRACK_REPORT, [row], [g], {"residual_rl": {2: _estimate(0.01)}}, 2, 2, 0.005, "adaptive")


def test_the_gain_sentence_says_a_worse_method_is_worse():
    worse = _results(-0.12)
    assert ("- residual_rl vs adaptive: 12.0 % more error than adaptive, worse (gain -12.0 %, 95 % CI -17.0 … "
            "-7.0 %)\n") in worse  # fmt: skip
    assert "- residual_rl vs adaptive: gain +12.0 % (95 % CI +7.0 … +17.0 %)\n" in _results(0.12)
    assert "- residual_rl vs adaptive: 2× the error" in _results(-1.0)  # past −100 %: the error ratio
    assert "worse (gain -2.0 %, 95 % CI -7.0 … +3.0 %) (the CI includes 0: no difference shown)" in _results(-0.02)


def test_the_results_tables_say_what_success_means():
    assert _results(0.1).splitlines()[0].endswith("| success (stable, RMS error < 5 mrad) |")
    row = {"method": "cpg", "n_episodes": 2, "forward_speed_mean": 0.05, "ci_low": 0.04, "ci_high": 0.06, "iqm": 0.05,
           "distance_mean": 0.5, "flip_rate": 0.0, "cost_of_transport_mean": 3.0, "success_rate": 1.0}  # fmt: skip
    text = results_markdown(LOCOMOTION_REPORT, [row], [], {"cpg": {3: _estimate(0.05)}}, 1, 2, 0.01)
    assert text.splitlines()[0].endswith("| success (faster than 0.01 m/s) |")


def test_compare_says_what_it_is_doing_and_lists_every_file_it_wrote(tmp_path, capsys):
    doc = yaml.safe_load((ROOT / "configs" / "protocol.yaml").read_text())
    doc.update(module_counts=[2, 3], episode_seconds=0.2)
    doc["sets"]["test"]["assemblies_per_count"] = doc["sets"]["test"]["episodes"] = 1
    doc["bootstrap"]["reps"] = 50
    (tmp_path / "protocol.yaml").write_text(yaml.safe_dump(doc))
    out = tmp_path / "out"
    args = ["compare", "--out", str(out), "--protocol", str(tmp_path / "protocol.yaml"), "--methods", "pd", "adaptive"]
    assert main(args) == 0
    text = capsys.readouterr().out
    assert re.search(r"warming up: one agent step of each method \(numba compiles .*\) \.\.\. ready in [\d.]+ s\n",
                     text)  # fmt: skip
    listed = text.split("wrote:\n")[1].split()
    assert sorted(listed) == sorted(str(p) for p in out.iterdir())  # every file, one a line


def test_paper_refuses_a_duration_its_metrics_cannot_use(tmp_path, capsys):
    for duration in ("6.9", "nan", "inf"):
        assert main(["paper", "--out", str(tmp_path), "--duration", duration]) == 2
        err = capsys.readouterr().err
        assert err.startswith("m2r paper: error: duration: the metrics need a finite duration of at least 7.0 s")
        assert err.count("\n") == 1 and f"got {float(duration)}" in err
    assert not any(tmp_path.iterdir())  # refused before any work


def _record(name: str, value: float, unit: str, ref: float, spread: float = 0.0) -> dict:
    return {"suite": "s", "name": name, "value": value, "unit": unit, "reference_value": ref, "ratio": value / ref,
            "spread": spread, "reference": "Pinocchio rnea; ratio < 1: ours faster"}  # fmt: skip


def test_bench_output_is_aligned_with_units_and_the_ratio_direction():
    records = [_record("inverse dynamics (2 modules)", 1.5, "us", 2.0, 0.1),
               _record("a much longer figure name than the first (16 modules)", 1234.5, "us", 900.0, 12.0)]  # fmt: skip
    lines = text_table(records, {("s", "inverse dynamics (2 modules)"): 0.7}).splitlines()
    head, rows, note = lines[0], lines[1:3], lines[3]
    assert head.split() == "figure median IQR ratio ratio means stored reference: its median".split()
    # right-aligned: each number ends where its head does (the second figure has no stored ratio)
    for column, checked in (("median", rows), ("IQR", rows), ("ratio", rows), ("stored", rows[:1])):
        end = head.index(column) + len(column)
        assert all(row[end - 1] != " " and row[end] == " " for row in checked), column
    assert "1.50 µs" in rows[0] and "0.100 µs" in rows[0] and "Pinocchio rnea: 2.00 µs" in rows[0]
    assert "1 234 µs" in rows[1] and "12.0 µs" in rows[1]
    assert rows[0][head.index("ratio means") :].startswith("< 1: ours faster")
    assert note == "ratio = median ÷ the reference's median, both measured in this run"


@pytest.mark.parametrize(
    ("args", "suffixes"),
    [
        (["sample", "--out", "a.txt"], ".json or .yaml or .yml"),
        (["show", "ASM", "--out", "a.jpg"], ".png"),
        (["export", "ASM", "--out", "a.mjcf"], ".xml"),
        (["video", "m2r_gym/Track-v0", "--out", "a.avi"], ".mp4 or .gif"),
        (["soak", "--json", "a.yaml"], ".json"),
        (["tune", "pd", "--out", "gains.json"], ".yaml or .yml"),
        (["bench", "build", "--json", "b.csv"], ".json"),
        (["bench", "build", "--markdown", "b.txt"], ".md"),
        (["bench", "scaling", "--plot", "s.pdf"], ".png"),
    ],
)
def test_an_output_file_of_the_wrong_kind_is_refused_before_any_work(args, suffixes, tmp_path, capsys):
    asm = tmp_path / "a.json"
    Assembly.paper_config("c").save(asm)
    args = [str(asm) if a == "ASM" else str(tmp_path / a) if "." in a and "/" not in a else a for a in args]
    with pytest.raises(SystemExit) as exit_:
        main(args)
    assert exit_.value.code == 2 and not list(tmp_path.glob("[!a]*")) and len(list(tmp_path.iterdir())) == 1
    assert f"error: argument --{args[-2].lstrip('-')}: expected a {suffixes} file, got " in capsys.readouterr().err


@pytest.mark.parametrize(
    ("args", "name", "text"),
    [
        (["show", "BAD", "--out", "OUT/a.png"], "asm.json", '{"n_modules": 3, "edges": ['),
        (["dynamics", "BAD"], "asm.yaml", "n_modules: [3\n"),
        (["compare", "--protocol", "BAD", "--out", "OUT"], "protocol.yaml", "sets: {test: [1\n"),
        (["export", "GOOD", "--params", "BAD", "--out", "OUT/a.xml"], "module.yaml", "d: [0.05\n"),
    ],
)
def test_a_malformed_file_error_names_the_file(args, name, text, tmp_path, capsys):
    bad, good = tmp_path / name, tmp_path / "c.json"
    bad.write_text(text)
    Assembly.paper_config("c").save(good)
    paths = {"BAD": str(bad), "GOOD": str(good)}
    assert main([paths.get(a, a.replace("OUT", str(tmp_path / "out"))) for a in args]) == 2
    err = capsys.readouterr().err
    assert f"error: {bad}: malformed {'JSON' if name.endswith('json') else 'YAML'}: " in err and err.count("\n") == 1


def test_the_printed_bench_table_is_text_table(capsys, tmp_path):
    js = tmp_path / "b.json"
    assert main(["bench", "build", "--quick", "--json", str(js)]) == 0
    records = json.loads(js.read_text())
    assert capsys.readouterr().out == f"\n[build]\n{text_table(records)}"


USER_ERRORS = [ValueError("a bad value"), FileNotFoundError("no such file: a.json"), UserError("no display"),
               MissingExtra("statistics: needs rliable: pip install 'm2r_gym[eval]'")]  # fmt: skip


@pytest.mark.parametrize("error", USER_ERRORS)
def test_a_user_error_is_one_line_with_status_2(error, monkeypatch, capsys):
    def fail(args):
        raise error

    monkeypatch.setattr(assemblies, "cmd_enumerate", fail)
    assert main(["enumerate"]) == 2
    assert capsys.readouterr().err == f"m2r enumerate: error: {error}\n"


@pytest.mark.parametrize(
    "error", [TypeError("unsupported operand"), KeyError("pd"), AttributeError("no attribute"), RuntimeError("bug")]
)
def test_a_programming_error_keeps_its_traceback(error, monkeypatch, capsys):
    def fail(args):
        raise error

    monkeypatch.setattr(assemblies, "cmd_enumerate", fail)
    with pytest.raises(type(error)) as raised:
        main(["enumerate"])
    assert raised.value is error and capsys.readouterr().err == ""


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["show", "{dir}/missing.json"], "m2r show: error: cannot read {dir}/missing.json: No such file or directory"),
        (["tune", "pd", "--evaluate", "kp"], "m2r tune: error: --evaluate: expected NAME=NUMBER, got 'kp'"),
        (["tune", "all", "--evaluate", "kp=1"], "m2r tune: error: --evaluate: name one controller, not 'all'"),
        (["video", "m2r_gym/Walk-v9"], "m2r video: error: ENV_ID: expected one of "),
    ],
)
def test_commands_refuse_bad_values_in_one_line(args, message, tmp_path, capsys):
    assert main([a.format(dir=tmp_path) for a in args]) == 2
    err = capsys.readouterr().err
    assert err.startswith(message.format(dir=tmp_path)) and err.count("\n") == 1
