"""docs/controllers.md runs as written: every code block, in order, in an empty folder.

```python file=NAME``` blocks are written to NAME (the first one must be the example file
``examples/cucker_smale.py``, so the two cannot drift apart); other python blocks run in a
fresh interpreter, sh blocks in bash (``exit=N``: the exit code they must end with, else 0),
toml blocks must parse. Nothing is allowed beforehand: the blocks' own --plugin and
plugins.allow are what let them run.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from skyflock import plugins

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "controllers.md"
FENCE = re.compile(r"^```(\w+)([^\n]*)\n(.*?)^```$", re.DOTALL | re.MULTILINE)


def blocks() -> list[tuple[str, dict[str, str], str]]:
    """(language, options, text) of every fenced block of the tutorial, in order."""
    out = []
    for lang, info, text in FENCE.findall(DOC.read_text(encoding="utf-8")):
        options = dict(item.split("=", 1) for item in info.split() if "=" in item)
        out.append((lang, options, text))
    return out


def test_the_tutorial_parses_into_blocks():
    found = blocks()
    kinds = {lang for lang, _, _ in found}
    assert {"python", "sh", "toml"} <= kinds, kinds
    lang, options, text = found[0]
    assert (lang, options) == ("python", {"file": "cucker_smale.py"})
    assert text == (ROOT / "examples" / "cucker_smale.py").read_text(), "the doc's file block"


@pytest.mark.slow
def test_every_code_block_of_the_tutorial_runs_as_written(tmp_path):
    bin_dir = str(Path(sys.executable).parent)
    env = {k: v for k, v in os.environ.items() if k != plugins.ENV}
    env["PATH"] = bin_dir + os.pathsep + env.get("PATH", "")
    for number, (lang, options, text) in enumerate(blocks()):
        where = f"block {number} ({lang} {options}):\n{text}"
        if "file" in options:
            (tmp_path / options["file"]).write_text(text)
            continue
        if lang == "toml":
            tomllib.loads(text)
            continue
        command = [sys.executable, "-c", text] if lang == "python" else ["bash", "-e", "-c", text]
        done = subprocess.run(command, cwd=tmp_path, env=env, capture_output=True, text=True,
                              timeout=900)  # fmt: skip
        want = int(options.get("exit", 0))
        said = f"{where}\nexit {done.returncode}\n{done.stdout}\n{done.stderr}"
        assert done.returncode == want, said
        if want == 2:  # a refusal is one line, no traceback
            lines = [line for line in done.stderr.splitlines() if line.strip()]
            assert len(lines) == 1 and lines[0].startswith("error: "), done.stderr
