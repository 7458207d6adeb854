"""The scripts whose figures the README quotes run, and print the README's figures.

Each runs as a person would run it (a fresh interpreter, small settings where it
has them). Where the README quotes a figure that does not depend on the machine's
speed (closure in mm, individualization error in mm), the test reads it from the
README and from the script's output and compares them, so that a change of the
head or the method updates both or fails here. Speed figures are only checked to
be printed (tests never assert time).
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from festvis.resources import asset_path

REPO = Path(__file__).resolve().parents[1]
SCRIPTS = REPO / "scripts"


def _readme() -> str:
    return " ".join((REPO / "README.md").read_text(encoding="utf-8").split())


def _run(script: str, *args: str, cwd: Path, timeout: int = 600) -> str:
    done = subprocess.run([sys.executable, str(SCRIPTS / script), *args], cwd=cwd,
                          capture_output=True, text=True, timeout=timeout)
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout + done.stderr


@pytest.mark.parametrize("script, args, printed", [
    ("bench_coarticulation.py", ["--repeat", "1", "--lengths", "5", "--models", "spline",
                                 "--fps", "25"], r"spline\s+5s\s+25\s+\d+\s+\d+\s+[\d.]+\s+\d+"),
    ("bench_model_load.py", [str(asset_path("generic_head.npz")), "--repeat", "1"],
     r"load \+ validate: median [\d.]+ ms"),
    ("bench_render.py", ["--seconds", "0.4", "--size", "64x48", "--backends", "moderngl",
                         "--repeat", "1", "--memory-seconds", "2"],
     r"moderngl\s+render\b[^\n]*[\d.]+ frames/s(?s:.*)memory: 2 s of speech"),
    ("bench_batch.py", ["--items", "2", "--size", "64x48", "--jobs", "1"],
     r"jobs=1: 2 stimuli .* [\d.]+ stimuli/min"),
    ("bench_kinematics.py", ["--items", "2", "--models", "linear", "--repeat", "1"],
     r"linear\s+[\d.]+\s+[\d.]+\s+[\d.]+\s+[\d.]+x\s+yes"),
    ("report_curves.py", [], r"strumpf\.pho\s+U\s+onset"),
    ("individualize_diagram.py", ["-o", "diagram.png"], r"wrote .*diagram\.png"),
])
def test_script_runs_and_prints_its_figures(tmp_path, script, args, printed):
    out = _run(script, *args, cwd=tmp_path)
    assert re.search(printed, out), out[-2000:]


def test_bench_batch_outputs_are_identical_across_job_counts(tmp_path):
    out = _run("bench_batch.py", "--items", "2", "--size", "64x48", "--jobs", "1", "2",
               cwd=tmp_path)
    assert "outputs identical across job counts: yes" in out


def _table_max(block: str) -> dict[str, float]:
    """Largest value per model column in the report's tables (all frame rates)."""
    best: dict[str, float] = {}
    header: list[str] = []
    for line in block.splitlines():
        words = line.split()
        if words[:3] == ["utterance", "ph", "start"]:
            header = words[3:]
            continue
        numbers = re.findall(r"(\d+\.\d+)\*?", line)
        if header and len(numbers) == len(header) + 1:  # start, then one per model
            for model, value in zip(header, numbers[1:], strict=True):
                best[model] = max(best.get(model, 0.0), float(value))
    return best


def test_report_closure_prints_the_readme_figures(tmp_path):
    out = _run("report_closure.py", "--fps", "25", "30", "100", cwd=tmp_path)
    lips, _, teeth = out.partition("largest lower-lip-to-teeth distance")
    assert teeth, out[-2000:]
    lips_max, teeth_max = _table_max(lips), _table_max(teeth.split("corpus target")[0])
    text = _readme()
    m = re.search(r"every bilabial frame is at most ([\d.]+) mm open \(cohen-massaro; ([\d.]+) "
                  r"mm cosi, ([\d.]+) mm ohman, ([\d.]+) mm spline, ([\d.]+) mm pchip, linear\) "
                  r"and every f, v frame within ([\d.]+) mm of the teeth", text)
    assert m, "the README's closure sentence changed: update this test with it"
    readme = dict(zip(("cohen-massaro", "cosi", "ohman", "spline", "pchip"),
                      map(float, m.groups()[:5]), strict=True))
    readme["linear"] = readme["pchip"]
    assert set(lips_max) == set(readme)
    for model, figure in readme.items():
        assert lips_max[model] == pytest.approx(figure, abs=0.005), model
    assert max(teeth_max.values()) <= float(m.group(6))
    assert not re.search(r"\d\*", out)  # nothing over its limit


def test_individualize_example_prints_the_readme_figures(tmp_path):
    out = _run("individualize_example.py", "--work", str(tmp_path / "example"), cwd=tmp_path,
               timeout=900)
    m = re.search(r"incremental, index order \(default\)\s+([\d.]+) /\s+([\d.]+)", out)
    assert m, out[-2000:]
    text = _readme()
    readme = re.search(r"recovers the person's 3D points to \*\*([\d.]+) mm RMS for the neutral "
                       r"shape and ([\d.]+) mm over all 98 visemes\*\*, where simply scaling the "
                       r"base head to the landmarks leaves ([\d.]+) mm and ([\d.]+) mm", text)
    assert readme, "the README's individualization sentence changed: update this test"
    assert (m.group(1), m.group(2)) == readme.group(1, 2)
    base = re.search(r"baseline .*: neutral ([\d.]+) mm, all visemes ([\d.]+) mm", out)
    assert base and base.group(1, 2) == readme.group(3, 4)
    assert (tmp_path / "example" / "front.png").is_file()


def test_profile_compare_prints_every_part(realdata, tmp_path):
    from conftest import require_tool

    require_tool("mbrola", "the profile synthesizes its utterance with MBROLA")
    out = _run("profile_compare.py", "--size", "64x48", "--pho",
               str(realdata / "pho" / "mbrolav_de1_w9.pho"), cwd=tmp_path)
    for part in ("start-up", "SciPy's interpolators", "matplotlib", "MBROLA",
                 "curves: 4 models at 25 frames/s", "kinematic limiter", "plots", "report:",
                 "renderer set-up", "grid: frames", "encoding: 98 frames of 128x", "(yuv420p)"):
        assert part in out, out[-2000:]
    assert re.search(r"on two cores at least [\d.]+ s; the video's chain .* [\d.]+ s", out)
