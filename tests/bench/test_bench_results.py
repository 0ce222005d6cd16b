"""bench.result and bench.results_md: result files, targets, and docs/RESULTS.md from them."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import pytest

import bench.__main__ as runner
from bench import catalog, machine, result, results_md

MACHINE = {"cpu_model": "Test CPU", "cpu_count": 2, "cpus_allowed": [0, 1], "memory_gb": 7.8,
           "kernel": "Linux 6.1 x86_64", "virtual_machine": True, "python": "3.11.7",
           "rclpy": "7.1.5", "load_avg": "0.10 0.20 0.30", "git_commit": "0123456789abcdef",
           "git_tree_modified": False}


@pytest.fixture(autouse=True)
def fixed_machine(monkeypatch: pytest.MonkeyPatch) -> None:
    """The same machine facts everywhere: the output depends on the figures alone."""
    monkeypatch.setattr(machine, "facts", lambda: dict(MACHINE))
    monkeypatch.setattr(machine, "load_avg", lambda: "0.40 0.50 0.60")


def _record(name: str, figures: list[tuple[str, str, str, list[float]]],
            quick: bool = False, argv: tuple[str, ...] = ()) -> result.Record:
    args = argparse.Namespace(quick=quick, out=Path("unused"), fail_on_miss=False, repeats=3)
    rec = result.Record(name, f"bench.{name.replace('-', '_')}", list(argv), args)
    for key, label, unit, samples in figures:
        rec.add(key, label, unit, samples)
    return rec


GRAPH = [("lockstep_bus", "lockstep, one process, in-process bus", "periods/s",
          [3100.0, 2900.0, 3500.0]),
         ("lockstep_per_node", "lockstep, one process per node", "periods/s", [600.0]),
         ("bus_over_dds", "bus over DDS, per repeat", "x", [2.8, 2.9, 2.7])]


def _write(folder: Path, rec: result.Record) -> Path:
    assert rec.finish(folder) == 0
    return folder / f"{rec.benchmark.name}.json"


def test_a_result_file_holds_samples_summary_target_and_verdict(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _write(tmp_path, _record("graph", GRAPH, argv=("--repeats", "3")))
    d = json.loads(path.read_text())
    assert d["format"] == result.FORMAT and d["benchmark"] == "graph"
    assert d["command"].endswith("-m bench.graph --repeats 3")
    assert d["machine"]["cpu_model"] == "Test CPU"
    assert d["machine_end"] == {"load_avg": "0.40 0.50 0.60"}
    figs = {f["key"]: f for f in d["figures"]}
    assert figs["lockstep_bus"]["samples"] == [3100.0, 2900.0, 3500.0]
    assert figs["lockstep_bus"]["summary"]["median"] == 3100.0
    assert figs["lockstep_bus"]["target"]["op"] == ">="
    assert [figs[k]["met"] for k in ("lockstep_bus", "lockstep_per_node", "bus_over_dds")] == [
        True, False, None]
    out = capsys.readouterr().out
    assert ("lockstep, one process, in-process bus: median 3100 periods/s (2900–3500, n 3) | "
            "target ≥ 3000 periods/s (1.5x real time): met") in out
    assert "lockstep, one process per node: 600 periods/s | target ≥ 2000 periods/s" in out
    assert "bus over DDS, per repeat: median 2.80 x (2.70–2.90, n 3) | reported" in out


def test_a_target_on_another_figure_compares_with_its_median() -> None:
    aa = ("aa_abs_diff_cpu_us", "A/A |difference|", "µs", [10.0, 12.0, 11.0])
    within = _record("live-view", [aa, ("view_copies_minus_mean_without_cpu_us", "view", "µs",
                                        [4.0, 6.0, 5.0])])
    beyond = _record("live-view", [aa, ("view_copies_minus_mean_without_cpu_us", "view", "µs",
                                        [15.0, 14.0, 16.0])])
    assert result.evaluate(within.figures)["view_copies_minus_mean_without_cpu_us"] is True
    assert result.evaluate(beyond.figures)["view_copies_minus_mean_without_cpu_us"] is False
    assert result.target_text(within.figures[1], within.figures).startswith(
        "≤ A/A |difference| (11 µs)")


def test_a_target_on_the_max_needs_every_sample() -> None:
    rec = _record("watchdog", [("null_us", "null", "µs", [100.0, 200.0, 600.0])])
    assert rec.figures[0].summary.median == 200.0
    assert result.evaluate(rec.figures) == {"null_us": False}
    assert result.target_text(rec.figures[0]).startswith("max ≤ 500 µs")


def test_a_figure_without_samples_added_twice_or_in_another_unit_is_refused() -> None:
    rec = _record("graph", [])
    with pytest.raises(ValueError, match=r"in 'x real time'; its target .* is in 'periods/s'"):
        rec.add("lockstep_bus", "lockstep", "x real time", [1.0])
    with pytest.raises(ValueError, match="no samples"):
        rec.add("lockstep_bus", "lockstep", "periods/s", [])
    rec.add("lockstep_bus", "lockstep", "periods/s", [1.0])
    with pytest.raises(ValueError, match="added twice"):
        rec.add("lockstep_bus", "lockstep", "periods/s", [2.0])


def test_fail_on_miss_gives_exit_status_3(tmp_path: Path) -> None:
    rec = _record("graph", GRAPH)
    assert rec.finish(tmp_path, fail_on_miss=True) == 3


@pytest.mark.parametrize(("x", "text"), [
    (4356.0, "4356"), (4356.4, "4356"), (152.34, "152"), (12.345, "12.3"), (2.184, "2.18"),
    (0.42, "0.420"), (0.0185, "0.0185"), (-3.5, "-3.50"), (0.0, "0"),
])
def test_numbers_print_to_about_three_digits(x: float, text: str) -> None:
    assert result.fmt(x) == text


def _results(tmp_path: Path) -> list[result.Result]:
    _write(tmp_path, _record("graph", GRAPH))
    _write(tmp_path, _record("watchdog", [("null_us", "null | applied 0 V", "µs",
                                           [100.0, 200.0, 600.0])]))
    return results_md.load_all(tmp_path)


def test_results_md_has_a_table_per_benchmark(tmp_path: Path) -> None:
    text = results_md.render(_results(tmp_path))
    assert text.startswith("# Benchmark results\n")
    assert "| graph | kept | 1 | 1 | 1 |" in text
    assert "| floor | none kept | | | |" in text
    assert "## graph: Node graph:" in text
    assert "Command: `" in text and "-m bench.graph`" in text
    assert ("Machine: Test CPU, 2 CPUs (this process on 0, 1); 7.80 GB; Linux 6.1 x86_64; "
            "virtual machine; Python 3.11.7, rclpy 7.1.5; tree 0123456789; load average "
            "0.10 0.20 0.30 at the start, 0.40 0.50 0.60 at the end.") in text
    assert ("| lockstep, one process, in-process bus | 3100 periods/s | 2900–3500 | 3 | "
            "≥ 3000 periods/s (1.5x real time) | met |") in text
    assert "| lockstep, one process per node | 600 periods/s | — | 1 | ≥ 2000 periods/s" in text
    assert "| bus over DDS, per repeat | 2.80 x | 2.70–2.90 | 3 | — | reported |" in text
    assert "| null \\| applied 0 V | 200 µs | 100–600 (max 600) | 3 | max ≤ 500 µs" in text
    assert "## floor: What this machine gives" in text
    assert "No result kept (`bench/results/floor.json`). Measured by `make bench-floor`" in text
    assert "Its figures have no target in the docs: reported." in text
    assert "| `lockstep_bus` |" not in text


def test_results_md_lists_the_targets_of_a_benchmark_without_a_result() -> None:
    text = results_md.render([])
    assert "| `lockstep_bus` | ≥ 3000 periods/s (1.5x real time) | docs/GRAPH.md |" in text
    assert "| `null_us` | max ≤ 500 µs (the null within one control period" in text
    assert ("| `view_copies_minus_mean_without_cpu_us` | ≤ the median of `aa_abs_diff_cpu_us` "
            "(must not slow the control loop") in text


def test_results_md_depends_on_the_results_alone(tmp_path: Path) -> None:
    results = _results(tmp_path)
    assert results_md.render(results) == results_md.render(list(reversed(results)))
    with pytest.raises(ValueError, match="two results of benchmark 'graph'"):
        results_md.render(results + results[:1])


def test_a_quick_result_is_marked_and_not_kept(tmp_path: Path) -> None:
    out = tmp_path / "out"
    _write(out, _record("graph", GRAPH, quick=True))
    text = results_md.render(results_md.load_all(out))
    assert "| graph | --quick |" in text and "**Measured with `--quick`" in text
    with pytest.raises(ValueError, match="measured with --quick"):
        results_md.keep(out, [], tmp_path / "kept")
    assert not (tmp_path / "kept").exists()
    assert results_md.keep(out, ["graph"], tmp_path / "kept", allow_quick=True) == [
        tmp_path / "kept" / "graph.json"]


def _bad(tmp_path: Path, content: Any) -> Path:
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(content) if not isinstance(content, str) else content)
    return p


def test_a_bad_result_file_gets_one_message_naming_it(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="not a readable JSON result file"):
        result.load(_bad(tmp_path, "{not json"))
    with pytest.raises(ValueError, match="expected 'boom-bench-result/1'"):
        result.load(_bad(tmp_path, {"format": "other"}))
    good = json.loads(_write(tmp_path, _record("graph", GRAPH)).read_text())
    good["figures"][0]["samples"] = []
    with pytest.raises(ValueError, match=r"figure 0 \('lockstep_bus'\): .*no samples"):
        result.load(_bad(tmp_path, good))


def test_main_writes_and_checks_the_document(tmp_path: Path) -> None:
    _results(tmp_path)
    doc = tmp_path / "RESULTS.md"
    assert results_md.main(["--results", str(tmp_path), "--out", str(doc)]) == 0
    assert results_md.main(["--results", str(tmp_path), "--out", str(doc), "--check"]) == 0
    doc.write_text(doc.read_text() + "edited by hand\n")
    assert results_md.main(["--results", str(tmp_path), "--out", str(doc), "--check"]) == 1


def test_the_committed_results_md_is_what_the_kept_results_give() -> None:
    assert results_md.RESULTS_MD.read_text(encoding="utf-8") == results_md.render(
        results_md.load_all(results_md.RESULTS_DIR))


def test_the_catalog_names_modules_that_exist_and_unique_names() -> None:
    names = [b.name for b in catalog.BENCHMARKS]
    assert len(names) == len(set(names))
    for b in catalog.BENCHMARKS:
        assert (machine.ROOT / Path(*b.module.split("."))).with_suffix(".py").is_file(), b
    with pytest.raises(ValueError, match="no benchmark 'nope'; there are: offline, graph"):
        catalog.benchmark("nope")


def test_the_runner_takes_leading_names_and_passes_the_rest_on() -> None:
    chosen, rest = runner._split(["graph", "floor", "--quick", "--repeats", "2"])
    assert [b.name for b in chosen] == ["graph", "floor"] and rest == ["--quick", "--repeats",
                                                                       "2"]
    chosen, rest = runner._split(["--quick"])
    assert [b.name for b in chosen] == [b.name for b in catalog.standard_set()]
    assert rest == ["--quick"]
