"""The README's commands work as written, so the README cannot rot.

The set-up section must hold exactly two commands (the demo, the tests) and ``.ci/run`` must run the
second one verbatim. The five-minute tour starts by making a scratch folder holding a copy of
``missions/`` (the test's own temporary folder stands in for it); every ``scoutgcs`` line after
that is run in order, in-process, there; the fake autopilot the tour starts "in another terminal"
runs in a thread on a free port. The Python API example is executed as it stands.
"""

from __future__ import annotations

import re
import shlex
import shutil
import socket
import threading
from pathlib import Path

import pytest

from scoutgcs.cli import main

ROOT = Path(__file__).resolve().parents[2]
README = (ROOT / "README.md").read_text(encoding="utf-8")
TOUR_PORT = "14550"
SCRATCH_SETUP = "mkdir -p scoutgcs-tour && cp -r missions scoutgcs-tour/ && cd scoutgcs-tour"


def _section(title: str) -> str:
    match = re.search(rf"^## {re.escape(title)}\n(.*?)(?=^## |\Z)", README, re.S | re.M)
    assert match, f"README has no '## {title}' section"
    return match.group(1)


def _blocks(text: str, lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", text, re.S)


def _commands(block: str) -> list[str]:
    """Shell lines of a block, with backslash continuations joined."""
    return [c.strip() for c in block.replace("\\\n", " ").splitlines() if c.strip()]


def _free_udp_port() -> str:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return str(s.getsockname()[1])


def test_setup_has_the_demo_command_and_the_test_command_that_ci_runs() -> None:
    blocks = _blocks(_section("Set up"), "bash")
    assert len(blocks) == 2
    demo, tests = (_commands(b) for b in blocks)
    assert len(demo) == 1 and len(tests) == 1
    assert "scoutgcs demo" in demo[0]
    assert "pytest" in tests[0]
    ci_lines = (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    assert tests[0] in ci_lines, ".ci/run must run the README's test command verbatim"


@pytest.mark.timeout(120)
def test_the_five_minute_tour_runs_as_written(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    shutil.copytree(ROOT / "missions", tmp_path / "missions")
    monkeypatch.chdir(tmp_path)
    port = _free_udp_port()
    commands = [
        # 14550 + k becomes the free port + k (a fake fleet's vehicles listen on the next ports).
        re.sub(rf"\b{TOUR_PORT[:-1]}(\d)\b", lambda m: str(int(port) + int(m.group(1))), c)
        for block in _blocks(_section("A five-minute tour"), "bash")
        for c in _commands(block)
    ]
    # The first line makes the scratch folder the test stands in: tmp_path, holding missions/.
    assert commands[0] == SCRATCH_SETUP, "the tour must start in a scratch folder of its own"
    fake_threads: list[threading.Thread] = []
    ran = 0
    for command in commands[1:]:
        argv = shlex.split(command)
        assert argv[0] == "scoutgcs", f"tour line is not a scoutgcs command: {command}"
        if argv[1] == "fake-autopilot":  # "in one terminal": runs beside the rest
            fake = threading.Thread(target=main, args=([*argv[1:], "--duration", "10"],))
            fake.start()
            fake_threads.append(fake)
            continue
        code = main(argv[1:])
        assert code == 0, f"{command!r} exited {code}: {capsys.readouterr().err[-500:]}"
        ran += 1
    for fake in fake_threads:
        fake.join(30)
    assert ran >= 8 and fake_threads
    for produced in (
        "city.json",
        "city.plan",
        "city.png",
        "city.html",
        "prism.png",
        "readback.plan",
    ):
        assert (tmp_path / produced).stat().st_size > 0, produced


def test_gitignore_covers_what_the_tour_and_the_demo_write_by_default() -> None:
    ignored = (ROOT / ".gitignore").read_text(encoding="utf-8").splitlines()
    assert "/scoutgcs-tour/" in ignored and "/scoutgcs-demo/" in ignored


def test_the_python_api_example_runs() -> None:
    (example,) = _blocks(_section("Python API"), "python")
    namespace: dict[str, object] = {}
    exec(compile(example, "README.md", "exec"), namespace)
    planned = namespace["planned"]
    assert planned.metrics["status"] == "ok"  # type: ignore[attr-defined]


def test_benchmark_scripts_named_in_the_readme_exist() -> None:
    scripts = re.findall(r"python (bench/\w+\.py)", _section("Benchmarks"))
    assert scripts, "the Benchmarks section names no bench/ script"
    for script in scripts:
        assert (ROOT / script).is_file(), script
