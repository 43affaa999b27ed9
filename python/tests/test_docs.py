"""docs/python.md runs: its python and sh blocks, in order, in a fresh directory, with the command
line on the PATH; every figure it saves is a real image."""

import os
import re
import subprocess

import pytest

SOURCE = os.environ.get("FORESTPILOT_SOURCE_DIR",
                        os.path.join(os.path.dirname(__file__), "..", ".."))
FORESTPILOT = os.environ.get("FORESTPILOT", "forestpilot")


def blocks():
    with open(os.path.join(SOURCE, "docs", "python.md")) as f:
        text = f.read()
    return re.findall(r"```(python|sh)\n(.*?)```", text, flags=re.S)


def test_every_block_of_docs_python_md_runs(tmp_path, monkeypatch):
    found = blocks()
    assert sum(1 for kind, _ in found if kind == "python") >= 5
    monkeypatch.chdir(tmp_path)
    env = dict(os.environ)
    env["PATH"] = os.path.dirname(os.path.abspath(FORESTPILOT)) + os.pathsep + env["PATH"]
    namespace = {}
    for kind, code in found:
        if kind == "sh":
            subprocess.run(["bash", "-euo", "pipefail", "-c", code], check=True, env=env)
        else:
            exec(compile(code, "docs/python.md", "exec"), namespace)
    from PIL import Image

    for name in ("trajectory.png", "contributions.png"):
        with Image.open(tmp_path / name) as image:
            assert image.size[0] >= 400 and image.size[1] >= 200, name
    assert namespace["summary"]["samples"] > 500
    assert namespace["data"]["features"].shape[1] == 6099
