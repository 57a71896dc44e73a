"""`agb ... --json`: stdout holds the JSON document alone, even when a library
writes to file descriptor 1 directly while the command runs (Fast DDS prints
its transport errors there, e.g. "RTPS_TRANSPORT_SHM Error: Failed init_port"
when a killed process left its shared-memory port behind)."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from agb_tools import cli


def test_library_output_on_fd1_goes_to_stderr_with_json(capfd: pytest.CaptureFixture[str],
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    def noisy(args: object) -> cli.Result:
        os.write(1, b"[RTPS_TRANSPORT_SHM Error] Failed init_port\n")   # as a C library does
        return cli.Result(text="text", data={"peak_m": 1.5e-5})

    parser = cli.build_parser()
    real = parser.parse_args
    monkeypatch.setattr(cli, "build_parser", lambda: parser)
    monkeypatch.setattr(parser, "parse_args", lambda argv: real(["params", "show", "plant", "--json"]))
    args = real(["params", "show", "plant", "--json"])
    monkeypatch.setattr(args, "func", noisy, raising=False)
    monkeypatch.setattr(parser, "parse_args", lambda argv: args)
    assert cli.main([]) == 0
    out, err = capfd.readouterr()
    assert json.loads(out) == {"peak_m": 1.5e-5}
    assert "Failed init_port" in err


def test_a_process_prints_only_the_document_on_stdout() -> None:
    code = ("import os, json\n"
            "from agb_tools import cli\n"
            "with cli._stdout_kept_for_json(True):\n"
            "    os.write(1, b'[RTPS_TRANSPORT_SHM Error] Failed init_port\\n')\n"
            "    print('progress line')\n"
            "print(json.dumps({'a': 1}))\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout) == {"a": 1}
    assert "Failed init_port" in r.stderr and "progress line" in r.stderr


def test_without_json_stdout_is_left_alone(capfd: pytest.CaptureFixture[str]) -> None:
    with cli._stdout_kept_for_json(False):
        os.write(1, b"plain\n")
    out, err = capfd.readouterr()
    assert out == "plain\n" and err == ""
