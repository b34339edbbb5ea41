"""The README's Python API example runs as written (in a temporary folder)."""

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_python_example_runs(tmp_path, monkeypatch, capsys):
    text = README.read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert blocks, "README has no python example"
    monkeypatch.chdir(tmp_path)
    exec(compile(blocks[0], "README.md", "exec"), {})
    out = capsys.readouterr().out
    assert "particle-steps/s" in out  # the summary printed
    assert (tmp_path / "out" / "hydrostatic.h5").exists()


def test_readme_quick_start_commands():
    """The quick start is exactly two commands: run the main job, run the tests."""
    text = README.read_text()
    quick = text.split("## Quick start", 1)[1].split("##", 1)[0]
    cmds = [line.strip() for line in quick.splitlines() if line.startswith("    ")]
    assert cmds == ['pip install . && warpsph piping --out out',
                    'pip install ".[test]" && python -m pytest -q']
