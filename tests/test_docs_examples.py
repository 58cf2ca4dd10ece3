"""The README example and every script in examples/ run as shipped and show what they claim."""

from __future__ import annotations

import re
import runpy
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_readme_example_runs_and_the_soft_fixture_yields_f_over_k(capsys):
    text = (ROOT / "README.md").read_text()
    code = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    exec(compile(code, "README.md", "exec"), {"__name__": "readme"})
    out = capsys.readouterr().out
    mm = float(re.search(r"tool pushed ([0-9.]+) mm", out).group(1))
    # 20 N against k_perp = 5 kN/m is 4 mm; overshoot of the (m, d, k) = (3, 150, 5000)
    # impedance and the push's 0.2 s ramps keep it within 4 mm +- 15 %
    assert 3.4 <= mm <= 4.6
    claimed = re.search(r"prints `tool pushed ([0-9.]+) mm", text).group(1)
    assert abs(float(claimed) - mm) < 0.05, "README's printed output is out of date"


@pytest.mark.parametrize("script", sorted((ROOT / "examples").glob("*.py")), ids=lambda p: p.name)
def test_example_script_runs_headless(script):
    proc = subprocess.run(
        [sys.executable, str(script)],
        capture_output=True,
        text=True,
        timeout=600,
        env={"MPLBACKEND": "Agg", "PATH": "", "HOME": str(ROOT)},
        cwd=ROOT,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip(), "an example must print what it shows"


def test_examples_have_a_docstring_title_and_main():
    for script in sorted((ROOT / "examples").glob("*.py")):
        mod = runpy.run_path(str(script), run_name="not_main")
        assert mod.get("__doc__"), f"{script.name} has no docstring title"
        assert callable(mod.get("main")), f"{script.name} has no main()"
