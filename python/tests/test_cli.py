"""The ``topvnav`` command that ``pip install ./python`` installs: the console script runs
the same command line as the binary, through the extension."""

import gzip
import json
import pathlib
import shutil
import subprocess
import sys

import pytest

#: The console script beside this interpreter (the environment the package went into).
SCRIPT = shutil.which("topvnav", path=str(pathlib.Path(sys.executable).parent))
pytestmark = pytest.mark.skipif(SCRIPT is None, reason="the package's topvnav script is not installed here")


def run(*args, **kw):
    return subprocess.run([SCRIPT, *args], capture_output=True, text=True, timeout=600, **kw)


def test_the_installed_command_answers_help_and_version():
    help_ = run("--help")
    assert help_.returncode == 0, help_.stderr
    for command in ("eval", "episodes", "report", "demo"):
        assert command in help_.stdout
    version = run("--version")
    assert version.returncode == 0
    assert version.stdout.startswith("topvnav 0.1.0 (commit "), version.stdout
    # A usage error is said and exits non-zero, as the binary does.
    bad = run("eval", "--no-such-flag")
    assert bad.returncode == 2 and "--no-such-flag" in bad.stderr


def test_the_installed_command_writes_a_habitat_dataset(tmp_path):
    out = tmp_path / "dataset"
    done = run("episodes", "--split", "val-mini", "--habitat-dataset", str(out))
    assert done.returncode == 0, done.stderr
    with gzip.open(out / "val-mini" / "val-mini.json.gz", "rt") as f:
        index = json.load(f)
    contents = sorted((out / "val-mini" / "content").glob("*.json.gz"))
    assert len(contents) == 10, contents
    episodes = 0
    for c in contents:
        with gzip.open(c, "rt") as f:
            episodes += len(json.load(f)["episodes"])
    assert episodes == 30
    assert "category_to_task_category_id" in index or index.get("episodes") == [], index.keys()
    # An error names what is wrong and exits 1.
    missing = run("episodes", "--split", str(tmp_path / "nope.json"))
    assert missing.returncode == 1 and "nope.json" in missing.stderr
